"""The environments and learners of a training job, built from the run's
arguments: the paper's devices (eqs. 4-9, LEM) and the ablation's, each named
by a `TrainArgs` field."""

from __future__ import annotations

import dataclasses

import numpy as np

from mjsoccer import tasks
from mjsoccer.learners import coordination
from mjsoccer.learners import dyna
from mjsoccer.learners import exploration
from mjsoccer.learners import modular
from mjsoccer.learners import qtable_io
from mjsoccer.learners import scales
from mjsoccer.learners import traces
from mjsoccer.learners.decisions import split_job
from mjsoccer.learners.decisions import with_design
from mjsoccer.perception import memory
from mjsoccer.perception import states
from mjsoccer.run_folder import qtable_path
from mjsoccer.tasks import memory_env
from mjsoccer.tasks import vector
from mjsoccer.training import agents
from mjsoccer.training.config import LEARNED_ENEMY
from mjsoccer.training.config import TrainArgs
from mjsoccer.training.jobs import MODULAR_JOBS
from mjsoccer.training.jobs import TABLE_JOBS


def make_env(args: TrainArgs, task: str, seed, *, training: bool,
             state_source: str = "rendered"):
  limit = args.train_time_limit_steps if training else args.time_limit_steps
  return tasks.load(task, seed=seed, image_width=args.image_width,
                    image_height=args.image_height, camera_fov_deg=args.camera_fov_deg,
                    time_limit_steps=limit,
                    enemy_mode=args.enemy_mode, state_source=state_source)


def _budget(args: TrainArgs, name: str) -> int:
  return {"qg": args.qg_steps, "qr": args.qr_steps}.get(name, args.coord_steps)


def _trace_lambda(args: TrainArgs, name: str) -> float:
  """Table ``name``'s Q(lambda) trace decay (0: one-step Q-learning; Q^r has none)."""
  return {"qg": args.qg_lambda, "qr": 0.0}.get(name, args.coord_lambda)


def _hyperparameters(args: TrainArgs, name: str) -> dict:
  discounting = args.qr_discounting if name == "qr" else args.qg_discounting
  trace_lambda = _trace_lambda(args, name)
  common = dict(max_hold_steps=args.max_hold_steps, discounting=discounting,
                trace_lambda=trace_lambda, trace_cut=args.trace_cut,
                replay_updates=args.replay_updates, replay_capacity=args.replay_capacity,
                planning=[args.planning_sweeps, args.planning_interval, args.planning_min_count],
                sim=args.sim, image_size=[args.image_width, args.image_height],
                time_limit_steps=args.train_time_limit_steps, steps=_budget(args, name))
  if name == "qg":
    return common | dict(alpha=args.qg_alpha, gamma=args.qg_gamma,
                         initial_value=args.qg_initial_value, temperature=[
        args.qg_temperature_start, args.qg_temperature_end], mission_start=args.mission_start,
        mission_step=args.mission_step, mission_threshold=args.mission_threshold,
        mission_window=args.mission_window)
  common["collision_cost"] = args.collision_cost  # Every table but Q^g is paid for contacts.
  if name == "qr":
    return common | dict(alpha=args.qr_alpha, gamma=args.qr_gamma, temperature=[
        args.qr_temperature_start, args.qr_temperature_end])
  if name in MODULAR_JOBS:
    temperature = args.w_temperature if name == "w_learning" else args.gm_sarsa_temperature
    return common | dict(alpha=args.coord_alpha, temperature=list(temperature),
                         enemy_mode=args.enemy_mode, missions=args.coord_missions,
                         modules=[dataclasses.asdict(m) for m in _modules(args)])
  temperature = (dict(normal_temperature=list(args.learn_normal_temperature),
                      substate_temperature=list(args.learn_substate_temperature),
                      initial_scale=args.coord_scale)
                 if name == "learn" else dict(temperature=list(args.scratch_temperature)))
  return common | dict(alpha=args.coord_alpha, gamma=args.qg_gamma, enemy_mode=args.enemy_mode,
                       missions=args.coord_missions) | temperature


def _schedule(start_end, steps) -> exploration.TemperatureSchedule:
  start, end = start_end
  return exploration.TemperatureSchedule(start, end, steps)


def make_learner(args: TrainArgs, name: str, q: np.ndarray,
                 replay_rng: np.random.Generator, num_envs: int = 1) -> agents.TabularLearner:
  """Table ``name``'s learner, for ``num_envs`` environments (traces are per env)."""
  steps = _budget(args, name)
  n_states = q.shape[0]
  replay = dict(replay=agents.ReplayBuffer(args.replay_capacity) if args.replay_updates else None,
                replay_updates=args.replay_updates, replay_rng=replay_rng,
                model=dyna.TransitionModel(n_states, q.shape[1]) if args.planning_sweeps else None,
                planning_interval=args.planning_interval, planning_sweeps=args.planning_sweeps,
                planning_min_count=args.planning_min_count,
                visits=np.zeros(q.shape, np.int64))
  trace_lambda = _trace_lambda(args, name)
  if trace_lambda > 0:
    replay["traces"] = traces.EligibilityTraces(num_envs, n_states, q.shape[1], trace_lambda,
                                                cut=args.trace_cut)
  if name == "qg":
    temperature = agents.schedule_temperature(
        _schedule((args.qg_temperature_start, args.qg_temperature_end), steps))
    return agents.TabularLearner(q, args.qg_alpha, args.qg_gamma, agents.BACKUP_MAX,
                                 args.qg_discounting, temperature, **replay)
  if name == "qr":
    temperature = agents.schedule_temperature(
        _schedule((args.qr_temperature_start, args.qr_temperature_end), steps))
    return agents.TabularLearner(q, args.qr_alpha, args.qr_gamma, agents.BACKUP_MIN,
                                 args.qr_discounting, temperature, **replay)
  memory_size = memory.table_memory_size("Q^c", q, states.N_STATES_C)
  if name == "learn":
    config = coordination.LearnConfig(
        alpha=args.coord_alpha, gamma=args.qg_gamma, discounting=args.qg_discounting,
        memory_size=memory_size,
        normal_temperature=_schedule(args.learn_normal_temperature, steps),
        substate_temperature=_schedule(args.learn_substate_temperature, steps))
  else:
    config = coordination.ScratchConfig(
        alpha=args.coord_alpha, gamma=args.qg_gamma, discounting=args.qg_discounting,
        memory_size=memory_size,
        temperature_schedule=_schedule(args.scratch_temperature, steps))
  return agents.TabularLearner(q, config.alpha, config.gamma, agents.BACKUP_MAX,
                               config.discounting, config.temperatures, **replay)


def _modules(args: TrainArgs) -> tuple[modular.Module, modular.Module]:
  return modular.paper_modules(gamma_g=args.qg_gamma, discounting_g=args.qg_discounting,
                               gamma_r=args.qr_gamma, discounting_r=args.qr_discounting)


def make_modular_learner(args: TrainArgs, name: str, seed: int, num_envs: int,
                         design: str = memory.PAPER):
  """A `w_learning` or `gm_sarsa` learner over this seed's learned Q^g (of
  ``design``) and Q^r."""
  steps = _budget(args, name)
  q_g, q_r = load_table(args, with_design("qg", design), seed), load_table(args, "qr", seed)
  if name == "w_learning":
    config = modular.WLearningConfig(args.coord_alpha, _schedule(args.w_temperature, steps))
    return modular.WLearner(q_g, q_r, _modules(args), config, num_envs)
  config = modular.GMSarsaConfig(args.coord_alpha, _schedule(args.gm_sarsa_temperature, steps))
  return modular.GMSarsaLearner(q_g, q_r, _modules(args), config, num_envs)


def _initial_table(args: TrainArgs, name: str, seed: int) -> np.ndarray:
  base, design = split_job(name)
  if base in ("qg", "qr"):
    value = args.qg_initial_value if base == "qg" else 0.0
    space = memory.space_name(TABLE_JOBS[base].space, design)
    return np.full((memory.space_size(space), memory.space_actions(space)), value)
  q_g, q_r = load_pair(args, design, seed)
  return np.array(coordination.get_coordination(base).initial_table(q_g, q_r), dtype=np.float64)


def load_pair(args: TrainArgs, design: str, seed: int) -> tuple[np.ndarray, np.ndarray]:
  """``seed``'s Q^g (of ``design``) and Q^r, Q^r on Q^g's scale as
  ``args.coord_scale`` says (`mjsoccer.learners.scales.on_goal_scale`)."""
  paths = (qtable_path(args.out, with_design("qg", design), seed), qtable_path(args.out, "qr", seed))
  spaces = (memory.space_name("g", design), "r")
  loaded_g, loaded_r = (qtable_io.load_qtable(path, expected_space=space)
                        for path, space in zip(paths, spaces))
  try:
    q_r = scales.on_goal_scale(loaded_g.values, loaded_g.visits, loaded_r.values,
                               loaded_r.visits, args.coord_scale)
  except ValueError as error:
    raise ValueError(f"{paths[0].name} and {paths[1].name}: {error}") from None
  return loaded_g.values, q_r


def load_table(args: TrainArgs, name: str, seed: int) -> np.ndarray:
  """Table ``name`` of ``seed`` (`coordination.table_spec`; ``name@design``
  for a memory design's), validated."""
  base, design = split_job(name)
  table = coordination.table_spec(base)
  return qtable_io.load_qtable(qtable_path(args.out, name, seed),
                               expected_space=memory.space_name(table.space, design),
                               expected_kind=table.kind).values


def make_train_env(args: TrainArgs, task: str, seed, table_seed: int,
                   design: str = memory.PAPER) -> vector.VectorEnv:
  """The environments a table of ``table_seed`` learns in: `--sim batched` or
  `--sim rendered`, with the states of ``design``."""
  if args.sim == "batched":
    env = batched_env_for(args, task, args.num_envs, seed, table_seed)
  else:
    env = vector.DmControlVectorEnv([make_env(args, task, seed, training=True)])
  return memory_env.with_memory(env, design)


def batched_env_for(args: TrainArgs, task: str, num_envs: int, seed, table_seed: int):
  """A batched simulator of ``task`` with the run's enemy; the learned enemy
  (``--enemy-mode learned``) is ``table_seed``'s, and plays shoot_avoid only:
  Q^r learns to avoid in avoid, where there is no ball to guard, against the
  paper's enemy."""
  mode, table = args.enemy_mode, None
  if mode == LEARNED_ENEMY:
    if task == "shoot_avoid":
      table = load_table(args, "enemy", table_seed)
    else:
      mode = "paper"
  return batched_env(args, task, num_envs, seed, mode, enemy_table=table)


def batched_env(args: TrainArgs, task: str, num_envs: int, seed, enemy_mode: str, **tables):
  """A batched simulator of ``task`` with the run's threads, camera and hold
  cap, against ``enemy_mode`` (``tables``: its enemy_table or robot_table)."""
  from mjsoccer.tasks import batched_env as batched_env_lib
  return batched_env_lib.BatchedVectorEnv(
      task, num_envs, seed=seed, nthread=args.sim_threads, enemy_mode=enemy_mode,
      image_width=args.image_width, image_height=args.image_height,
      camera_fov_deg=args.camera_fov_deg, max_hold_steps=args.max_hold_steps, **tables)
