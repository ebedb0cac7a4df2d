"""The run's phases, each a resumable function of (args, seed) writing under `out`.

* `train_table`: learns one Q-table: Q^g in shoot (with easy missions), Q^r in
  avoid, or Q^c for `learn` / `scratch` in shoot_avoid; or the tables of a
  modular learner in shoot_avoid (`w_learning`'s W^g and W^r, `gm_sarsa`'s
  relearned Q^g and Q^r: `mjsoccer.learners.modular`). It checkpoints every
  `checkpoint_interval` steps at a trial boundary; a rerun resumes from the
  last checkpoint and, because every generator's state is saved with it,
  reaches the same table bit for bit.
* `evaluate`: tests one coordination method with one seed's tables on the
  common placements (trial i always starts from the same placement and
  enemy stream for every method).
"""

from __future__ import annotations

import dataclasses
import math
import pathlib
import time
from collections.abc import Callable

import numpy as np

from mjsoccer import files
from mjsoccer import run_folder
from mjsoccer import tasks
from mjsoccer.checks import check_choice
from mjsoccer.learners import coordination
from mjsoccer.learners import dyna
from mjsoccer.learners import exploration
from mjsoccer.learners import modular
from mjsoccer.learners import qtable_io
from mjsoccer.learners import traces
from mjsoccer.learners.decisions import decision_space
from mjsoccer.learners.decisions import split_job
from mjsoccer.learners.decisions import with_design
from mjsoccer.perception import memory
from mjsoccer.perception import states
from mjsoccer.rollout import episodes
from mjsoccer.rollout import greedy
from mjsoccer.rollout import loop
from mjsoccer.run_folder import done_path
from mjsoccer.run_folder import eval_path
from mjsoccer.run_folder import qtable_path
from mjsoccer.run_folder import reference_path
from mjsoccer.tasks import memory_env
from mjsoccer.tasks import vector
from mjsoccer.training import agents
from mjsoccer.training.config import LEARNED_ENEMY
from mjsoccer.training.config import TrainArgs

Progress = Callable[[int, dict], None]  # (steps done, live figures)


@dataclasses.dataclass(frozen=True)
class TableJob:
  """How one Q-table (or one modular learner's tables) is learned."""
  name: str  # qg, qr, or a learning method
  task: str
  space: str  # Its decision key (`loop.DECISION_KEYS`): a table's state space, or "gr".
  rewards: str  # A key of loop.REWARDS.


TABLE_JOBS = {
    "qg": TableJob("qg", "shoot", "g", "shoot"),
    "qr": TableJob("qr", "avoid", "r", "avoid"),
    "learn": TableJob("learn", "shoot_avoid", "c", "combined"),
    "scratch": TableJob("scratch", "shoot_avoid", "c", "combined"),
    "w_learning": TableJob("w_learning", "shoot_avoid", "gr", "collision_count"),
    "gm_sarsa": TableJob("gm_sarsa", "shoot_avoid", "gr", "collision_count"),
}
SELFPLAY_JOB = "selfplay"
"""Learns the enemy of ``--enemy-mode learned`` (`mjsoccer.training.selfplay`)."""
MODULAR_JOBS = ("w_learning", "gm_sarsa")
"""Jobs of `mjsoccer.learners.modular` learners: fixed or relearned Q^g, Q^r."""


def make_env(args: TrainArgs, task: str, seed, *, training: bool,
             state_source: str = "rendered"):
  limit = args.train_time_limit_steps if training else args.time_limit_steps
  return tasks.load(task, seed=seed, image_width=args.image_width,
                    image_height=args.image_height, camera_fov_deg=args.camera_fov_deg,
                    time_limit_steps=limit,
                    enemy_mode=args.enemy_mode, state_source=state_source)


def job_tables(name: str) -> tuple[str, ...]:
  """The tables that learning job ``name`` (of any design) writes."""
  base, design = split_job(name)
  if base in ("qg", "qr"):
    return (name,)
  if base == SELFPLAY_JOB:
    return tuple(t.name for t in coordination.SELFPLAY_TABLES)
  return tuple(with_design(t.name, design) for t in coordination.get_coordination(base).learned)


def table_job_done(out, name: str, seed: int) -> bool:
  """Whether learning job ``name`` of ``seed`` has finished and written its tables."""
  return done_path(out, name, seed).exists() and all(
      qtable_path(out, table, seed).exists() for table in job_tables(name))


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
  if name == "qr":
    return common | dict(alpha=args.qr_alpha, gamma=args.qr_gamma, temperature=[
        args.qr_temperature_start, args.qr_temperature_end])
  if name in MODULAR_JOBS:
    temperature = args.w_temperature if name == "w_learning" else args.gm_sarsa_temperature
    return common | dict(alpha=args.coord_alpha, temperature=list(temperature),
                         enemy_mode=args.enemy_mode, missions=args.coord_missions,
                         modules=[dataclasses.asdict(m) for m in _modules(args)])
  temperature = (dict(normal_temperature=list(args.learn_normal_temperature),
                      substate_temperature=list(args.learn_substate_temperature))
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
                planning_min_count=args.planning_min_count)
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
    return np.full((memory.space_size(space), tasks.NUM_ACTIONS), value)
  q_g = load_table(args, with_design("qg", design), seed)
  q_r = load_table(args, "qr", seed)
  return np.array(coordination.get_coordination(base).initial_table(q_g, q_r), dtype=np.float64)


def load_table(args: TrainArgs, name: str, seed: int) -> np.ndarray:
  """Table ``name`` of ``seed`` (`coordination.table_spec`; ``name@design``
  for a memory design's), validated."""
  base, design = split_job(name)
  table = coordination.table_spec(base)
  return qtable_io.load_qtable(qtable_path(args.out, name, seed),
                               expected_space=memory.space_name(table.space, design),
                               expected_kind=table.kind).values


@dataclasses.dataclass
class Curriculum:
  """Learning from easy missions [8]: the start moves out as the robot succeeds.

  Promotions are judged on cohorts: the first ``mission_window`` trials
  started at the current distance, once every one of them has ended. With
  many environments in parallel, judging trials in the order they end would
  see the quick successes first and promote on them alone.
  """
  distance: float | None
  started: int = 0  # Cohort trials started at this distance.
  results: list = dataclasses.field(default_factory=list)  # Outcomes of cohort trials ended.
  members: list = dataclasses.field(default_factory=list)  # Envs running a cohort trial.

  def start(self, env_index: int, args: TrainArgs) -> float | None:
    """The distance of ``env_index``'s next trial (None: a random start)."""
    if self.distance is not None and self.started < args.mission_window:
      self.started += 1
      self.members.append(int(env_index))
    return self.distance

  def record(self, env_index: int, success: bool, args: TrainArgs) -> None:
    if int(env_index) not in self.members:
      return  # Not a cohort trial: started at an older distance, or after the cohort.
    self.members.remove(int(env_index))
    self.results.append(bool(success))
    if len(self.results) < args.mission_window:
      return
    rate = float(np.mean(self.results))
    self.started, self.results, self.members = 0, [], []
    if rate >= args.mission_threshold:
      self.distance += args.mission_step
      if self.distance > MISSION_FULL_FIELD:
        self.distance = None  # Graduated: placements anywhere on the field.

  def state(self) -> dict:
    return dict(distance=self.distance, started=self.started, results=self.results,
                members=self.members)


# Beyond this ball-to-goal distance (m) an easy mission is no easier than a
# random start, so the curriculum hands over to random placements.
MISSION_FULL_FIELD = 2.0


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


@dataclasses.dataclass
class CurveWindow:
  """The training trials ended since the last point of a learning curve."""

  trials: int = 0
  successes: int = 0
  steps: int = 0
  collisions: int = 0

  def add(self, outcome: loop.TrialOutcome) -> None:
    self.trials += 1
    self.successes += int(outcome.success)
    self.steps += outcome.steps
    self.collisions += outcome.collisions

  def as_list(self) -> list[int]:
    """For the checkpoint: [trials, successes, steps, collisions]."""
    return [self.trials, self.successes, self.steps, self.collisions]


def train_table(args: TrainArgs, name: str, seed: int, progress: Progress | None = None) -> None:
  """Learns table `name` for `seed`, resuming from its last checkpoint."""
  base, design = split_job(name)
  job = TABLE_JOBS[base]
  if base == "qr" and design != memory.PAPER:
    raise ValueError(f"table job {name!r}: Q^r learns on S^r, which takes no memory; "
                     "every design shares 'qr'")
  phase = run_folder.phase_dir(args.out, name, seed)
  if done_path(args.out, name, seed).exists():
    return
  with_modules = base in MODULAR_JOBS
  budget = _budget(args, base)
  started = time.monotonic()
  # A design's table learns from the same seeds as the paper's: paired runs.
  env = make_train_env(args, job.task, [seed, _JOB_SALT[base]], seed, design)
  rng = np.random.default_rng([seed, _JOB_SALT[base], 1])
  replay_rng = np.random.default_rng([seed, _JOB_SALT[base], 2])
  checkpoint = phase / "checkpoint.npz"
  if checkpoint.exists():
    saved = np.load(checkpoint, allow_pickle=False)
    meta = files.read_json(phase / "checkpoint.json")
    q = None if with_modules else np.array(saved["q"])
    trials, curves = meta["trials"], meta["curves"]
    window = CurveWindow(*meta["curve_window"])
    curriculum = Curriculum(**meta["curriculum"])
    started -= meta.get("wall_s", 0.0)  # The invocations before this one.
  else:
    saved = meta = None
    q = None if with_modules else _initial_table(args, name, seed)
    trials = 0
    curves, window = [], CurveWindow()
    with_missions = base == "qg" or (args.coord_missions and job.task == "shoot_avoid")
    curriculum = Curriculum(args.mission_start if with_missions else None)
  if with_modules:
    learner = make_modular_learner(args, base, seed, env.num_envs, design)
  else:
    learner = make_learner(args, base, q, replay_rng, num_envs=env.num_envs)

  def next_trial(index):
    return vector.TrialStart(seed=None, mission_distance=curriculum.start(index, args))

  def on_trial_end(index, outcome):
    nonlocal trials
    trials += 1
    curriculum.record(index, outcome.success, args)
    window.add(outcome)

  runner = loop.TrialRunner(
      env, key=job.space, decide=lambda states, decision, ids: learner.choose(decision[ids], rng, envs=ids),
      next_trial=next_trial, on_trial_end=on_trial_end, max_hold_steps=args.max_hold_steps,
      time_limit_steps=args.train_time_limit_steps, learner=learner,
      rewards=loop.REWARDS[job.rewards])
  if saved is not None:
    runner.restore(saved)
    env.set_state({k[len("env_"):]: saved[k] for k in saved.files if k.startswith("env_")},
                  meta["env"])
    rng.bit_generator.state = meta["agent_rng"]
    replay_rng.bit_generator.state = meta["replay_rng"]
    _restore_learner(learner, saved, meta)
  next_checkpoint = (runner.total_steps // args.checkpoint_interval + 1) * args.checkpoint_interval
  next_curve = (runner.total_steps // args.curve_interval + 1) * args.curve_interval
  with_greedy = args.greedy_trials > 0 and job.name in args.greedy_tables
  next_greedy = ((runner.total_steps // args.greedy_interval + 1) * args.greedy_interval
                 if with_greedy else math.inf)
  greedy_env = _greedy_env(args, job, seed, design) if with_greedy else None
  done = False
  while not done:
    done = runner.run(until_steps=min(next_checkpoint, next_curve, next_greedy), budget=budget)
    steps = runner.total_steps
    if with_greedy and (steps >= next_greedy or done):
      curves.append(_greedy_point(args, job, greedy_env, learner.q, steps, trials))
      next_greedy = (steps // args.greedy_interval + 1) * args.greedy_interval
    if (steps >= next_curve or done) and window.trials:
      curves.append(dict(step=steps, episodes=trials,
                         shoot_rate=(100.0 * window.successes / window.trials
                                     if job.task != "avoid" else None),
                         collisions_per_step=(window.collisions / window.steps
                                              if job.task != "shoot" else None),
                         mission_distance=curriculum.distance))
      window = CurveWindow()
    next_curve = (steps // args.curve_interval + 1) * args.curve_interval
    if progress is not None:
      progress(min(steps, budget), _live_figures(curves, curriculum))
    if steps >= next_checkpoint and not done:
      env_arrays, env_values = env.get_state()
      files.write_npz_atomic(checkpoint, **_learner_arrays(learner), **runner.arrays(),
                             **{f"env_{k}": v for k, v in env_arrays.items()})
      files.write_json_atomic(phase / "checkpoint.json", dict(
          steps=steps, trials=trials, curves=curves, curve_window=window.as_list(),
          curriculum=curriculum.state(),
          env=env_values, agent_rng=rng.bit_generator.state,
          decisions_since_planning=getattr(learner, "decisions_since_planning", 0),
          replay_rng=replay_rng.bit_generator.state, wall_s=time.monotonic() - started))
      next_checkpoint = (steps // args.checkpoint_interval + 1) * args.checkpoint_interval
  qtable_path(args.out, name, seed).parent.mkdir(parents=True, exist_ok=True)
  learned = ({f"{base}_{k}": v for k, v in learner.tables().items()} if with_modules
             else {base: learner.q})
  for table_name, values in learned.items():
    table = coordination.table_spec(table_name)
    qtable_io.save_qtable(qtable_path(args.out, with_design(table_name, design), seed), values,
                          space=memory.space_name(table.space, design),
                          kind=table.kind,
                          hyperparameters=_hyperparameters(args, base), seed=seed,
                          extra=dict(trials=trials, steps=runner.total_steps,
                                     final_mission_distance=curriculum.distance))
  files.write_json_atomic(run_folder.curve_path(args.out, name, seed), curves)
  files.write_json_atomic(done_path(args.out, name, seed), dict(
      steps=runner.total_steps, trials=trials, wall_s=time.monotonic() - started))
  env.close()


def _learner_arrays(learner) -> dict[str, np.ndarray]:
  """What a checkpoint keeps of the learner: its tables and any replay,
  model or traces (a modular learner's own `arrays`, prefixed "learner_")."""
  if not isinstance(learner, agents.TabularLearner):
    return {f"learner_{k}": v for k, v in learner.arrays().items()}
  arrays = {"q": learner.q}
  arrays |= learner.replay.arrays() if learner.replay is not None else {}
  arrays |= learner.model.arrays() if learner.model is not None else {}
  return arrays | (learner.traces.arrays() if learner.traces is not None else {})


def _restore_learner(learner, saved, meta: dict) -> None:
  """The inverse of `_learner_arrays` (with the checkpoint's JSON ``meta``)."""
  if not isinstance(learner, agents.TabularLearner):
    learner.restore({k[len("learner_"):]: saved[k] for k in saved.files
                     if k.startswith("learner_")})
    return
  if learner.replay is not None:
    learner.replay.restore(saved)
  if learner.model is not None:
    learner.model.restore(saved)
    learner.decisions_since_planning = meta["decisions_since_planning"]
  if learner.traces is not None:
    learner.traces.restore(saved)


GREEDY_SEED_OFFSET = 1
"""Greedy curves test on placements seeded eval_seed + this: held out from the test's."""


def _greedy_env(args: TrainArgs, job: TableJob, seed: int,
                design: str = memory.PAPER) -> vector.VectorEnv:
  """The batched simulator that greedy curves of ``seed``'s table are tested in."""
  return memory_env.with_memory(
      batched_env_for(args, job.task, min(args.num_envs, args.greedy_trials), 0, seed), design)


def _greedy_point(args: TrainArgs, job: TableJob, env: vector.VectorEnv, q: np.ndarray,
                  steps: int, trials: int) -> dict:
  """A learning-curve point: the greedy policy of ``q`` from random starts.

  Every trial starts from its own seed, so the point depends on ``q`` only,
  not on what ``env`` ran before.
  """
  result = greedy.run_greedy(env, q.copy(), key=job.space, trials=args.greedy_trials,
                             seed=args.eval_seed + GREEDY_SEED_OFFSET,
                             max_hold_steps=args.max_hold_steps,
                             time_limit_steps=args.time_limit_steps)
  collisions = sum(o.collisions for o in result.outcomes)
  total = sum(o.steps for o in result.outcomes)
  return dict(step=steps, episodes=trials, greedy_shoot_rate=result.shoot_rate,
              greedy_collisions_per_step=collisions / total if job.task == "shoot_avoid" else None,
              greedy_steps_to_shoot=result.steps_to_shoot)


_JOB_SALT = {"qg": 11, "qr": 12, "learn": 13, "scratch": 14, "w_learning": 15, "gm_sarsa": 16}


def _live_figures(curves, curriculum) -> dict:
  figures = {}
  behaviour = [p for p in curves if "shoot_rate" in p]
  tests = [p for p in curves if "greedy_shoot_rate" in p]
  if behaviour:
    last = behaviour[-1]
    if last["shoot_rate"] is not None:
      figures["shoot%"] = round(last["shoot_rate"], 1)
    if last["collisions_per_step"] is not None:
      figures["coll/step"] = round(last["collisions_per_step"], 4)
  if tests:
    figures["greedy%"] = round(tests[-1]["greedy_shoot_rate"], 1)
  if curriculum.distance is not None:
    figures["mission_m"] = round(curriculum.distance, 2)
  return figures


# --- Evaluation -------------------------------------------------------------

def build_policy(args: TrainArgs, method: str, seed: int) -> coordination.CoordinatedPolicy:
  """``method``'s policy on ``seed``'s tables (of its design, for ``method@design``)."""
  base, design = split_job(method)
  spec = coordination.get_coordination(base)
  tables = {name: load_table(args, with_design(name, design), seed) for name in spec.tables}
  return spec.policy_from_tables(tables, None if spec.learns else method_config(args, base))


def method_config(args: TrainArgs, method: str):
  """A fixed method's configuration from the run's arguments (None: it has none)."""
  return coordination.fixed_method_config(method, switch_rule=args.switch_rule,
                                          soft_sum_temperature=args.soft_sum_temperature)


def trial_seed(eval_seed: int, trial: int) -> list[int]:
  """The task seed of test trial `trial` of a run whose test seed is
  ``eval_seed``: the same for every method and seed (common trials)."""
  return [eval_seed, trial]


def tie_breaking_rng(eval_seed: int, trial: int, seed: int) -> np.random.Generator:
  """The generator that breaks a policy's ties in test trial `trial` of `seed`."""
  return np.random.default_rng([eval_seed, trial, seed, _TIE_SALT])


_TIE_SALT = 7


def decide(policy, rng):
  def choose(obs, state):
    return policy.act(obs.get("state_g"), obs.get("state_r"), obs.get("state_c"), rng)
  return choose


TRANSFER_METHOD = "only_qg"
"""The method tested with rendered and with projected states: the transfer gap."""

TESTS = ("main", "easy")
"""Test sets: "main" (Table 1: random starts unless --eval-mission-distance) and
"easy" (a second Table 1 from easy missions at --easy-eval-distance)."""


def test_distance(args: TrainArgs, test: str) -> float | None:
  """The mission distance of a test set (None: random placements anywhere)."""
  check_choice("test set", test, TESTS)
  return args.eval_mission_distance if test == "main" else args.easy_eval_distance


def tests_run(args: TrainArgs) -> tuple[str, ...]:
  """The test sets of this run: the main one, and the easy one when it differs."""
  if args.easy_eval_distance is None or args.easy_eval_distance == args.eval_mission_distance:
    return ("main",)
  return TESTS


def gap_test(args: TrainArgs) -> str:
  """Where the transfer gap is measured: the easy set (shots happen there) if any."""
  return tests_run(args)[-1]


def evaluate(args: TrainArgs, method: str, seed: int, progress: Progress | None = None,
             test: str = "main", gap_source: str | None = None) -> None:
  """Tests `method` with seed `seed`'s tables on the common placements.

  Trial i starts from the placement seeded `trial_seed` for every method and
  seed. Table 1's trials run where ``args.eval_sim`` says; ``gap_source``
  ("rendered" or "projected") runs the transfer-gap copy in one dm_control
  env instead, where the two sources share placements, enemy streams and ties.
  """
  source = gap_source or args.eval_sim
  path = eval_path(args.out, method, seed, test, gap_source)
  if path.exists():
    return
  trials = args.gap_trials if gap_source else args.eval_trials
  policy = build_policy(args, method, seed)
  if source == "batched":
    outcomes = _evaluate_batched(args, method, seed, policy, trials, test_distance(args, test))
  else:
    outcomes = _evaluate_single(args, method, seed, policy, trials, test_distance(args, test),
                                source, path.with_suffix(".partial.json"), progress)
  files.write_json_atomic(path, outcomes)
  path.with_suffix(".partial.json").unlink(missing_ok=True)
  if progress is not None:
    progress(sum(t["steps"] for t in outcomes), {"trials": len(outcomes)})


def _evaluate_batched(args: TrainArgs, method: str, seed: int, policy, trials: int,
                      distance: float | None) -> list[dict]:
  """The trials on the batched simulator; each trial's ties from its own generator.

  Placements are common to every method; the enemy's random stream is the
  batch's, so it is not (unlike the dm_control tests').
  """
  def chooser(trial):
    rng = tie_breaking_rng(args.eval_seed, trial, seed)
    return lambda g, r, c, poses: policy.act(g, r, c, rng)
  return run_batched_trials(args, decision_space(method), chooser, trials, distance,
                            env_seed=[args.eval_seed, seed, _TIE_SALT], table_seed=seed,
                            design=split_job(method)[1])


def run_batched_trials(args: TrainArgs, key: str, chooser, trials: int,
                       distance: float | None, env_seed, *,
                       max_hold_steps: int | None = None,
                       table_seed: int | None = None,
                       design: str = memory.PAPER) -> list[dict]:
  """Common test trials 0..trials-1 of shoot_avoid on the batched simulator.

  ``chooser(trial)`` gives, at the start of each trial, the function
  ``(state_g, state_r, state_c, poses) -> action`` that decides for it (a
  fresh one per trial, so a policy's memory or tie-breaking stream is its
  own); ``poses()`` gives that simulation's true ``{object: (x, y, yaw)}``,
  for the ground-truth controller. ``max_hold_steps`` defaults to the args'.
  The learned enemy is ``table_seed``'s (default: the first seed's). The
  states are ``design``'s.
  """
  env = memory_env.with_memory(
      batched_env_for(args, "shoot_avoid", min(args.num_envs, trials), env_seed,
                      args.seeds[0] if table_seed is None else table_seed), design)
  deciders: list = [None] * env.num_envs

  def on_start(index, trial):
    deciders[index] = chooser(trial)

  def choose(all_states, decision, ids):
    g, r, c = (all_states[s] for s in ("g", "r", "c"))
    current: dict = {}

    def poses_of(index):
      def poses():
        if not current:
          current.update(env.physics.poses())
        return {name: tuple(values[index]) for name, values in current.items()}
      return poses
    return np.array([deciders[i](int(g[i]), int(r[i]), int(c[i]), poses_of(i))
                     for i in ids.tolist()], np.int64)

  outcomes = greedy.run_common_trials(
      env, key=key, decide=choose, trials=trials, seed=args.eval_seed,
      max_hold_steps=args.max_hold_steps if max_hold_steps is None else max_hold_steps,
      time_limit_steps=args.time_limit_steps, mission_distance=distance, on_start=on_start)
  env.close()
  return [dataclasses.asdict(o) for o in outcomes]


def _evaluate_single(args: TrainArgs, method: str, seed: int, policy, trials: int,
                     distance: float | None, source: str, partial: pathlib.Path,
                     progress: Progress | None) -> list[dict]:
  """The trials in one dm_control env (rendered or projected), resumable per trial."""
  done = files.read_json(partial) if partial.exists() else []
  env = make_env(args, "shoot_avoid", seed=0, training=False,
                 state_source="rendered" if source == "rendered" else "projected")
  steps = sum(t["steps"] for t in done)
  env.task.mission_distance = distance
  for index in range(len(done), trials):
    env.task.reseed(trial_seed(args.eval_seed, index))
    rng = tie_breaking_rng(args.eval_seed, index, seed)
    outcome = episodes.run_trial(env, key=decision_space(method), choose=decide(policy, rng),
                                 max_hold_steps=args.max_hold_steps,
                                 design=split_job(method)[1])
    done.append(dataclasses.asdict(outcome))
    steps += outcome.steps
    files.write_json_atomic(partial, done)
    if progress is not None:
      rate = 100.0 * float(np.mean([t["success"] for t in done]))
      progress(steps, {"shoot%": round(rate, 1), "trials": len(done)})
  env.physics.close_renderers()
  return done


def evaluate_reference(args: TrainArgs, policy_name: str, test: str,
                       progress: Progress | None = None) -> None:
  """Tests a hand-written reference policy (`mjsoccer.baselines`) on the
  common trials of ``test``, in shoot_avoid (it ignores the enemy), on the
  batched simulator: the state policies read the projected S^g, the states
  Table 1's batched tests see; the ground-truth controller reads the true
  poses and decides every step."""
  from mjsoccer.baselines import evaluate as baselines
  from mjsoccer.baselines import ground_truth
  path = reference_path(args.out, policy_name, test)
  if path.exists():
    return
  distance = test_distance(args, test)
  hold = None
  if policy_name == "ground_truth":
    hold = 1

    def chooser(trial):
      return lambda g, r, c, poses: ground_truth.ground_truth_action(
          poses()["robot"], poses()["ball"])
  else:
    make = baselines.state_policy_maker(policy_name)

    def chooser(trial):
      policy = make(tie_breaking_rng(args.eval_seed, trial, 0))
      return lambda g, r, c, poses: policy(g)
  outcomes = run_batched_trials(args, "g", chooser, args.eval_trials, distance,
                                env_seed=[args.eval_seed, _TIE_SALT], max_hold_steps=hold)
  files.write_json_atomic(path, outcomes)
  if progress is not None:
    progress(sum(t["steps"] for t in outcomes), {"trials": len(outcomes)})
