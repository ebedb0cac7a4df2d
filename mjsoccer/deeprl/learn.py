"""`train_seed`: one agent's training, resumable at its checkpoints.

Training runs in chunks of about `DeepArgs.checkpoint_steps` control steps;
each chunk starts its simulations afresh (trial k of simulation i placed by
``[seed, chunk, i, k]``) and ends at the first rollout boundary past its
share, then the agent, its replay buffer (DQN) and every random generator it
draws from are saved. A rerun after an interruption restores them and goes on
from the last saved chunk; because an uninterrupted run also restarts its
simulations at every chunk, both reach the same agent.

After each chunk the agent is tested deterministically on held-out trials
(`evaluate.GreedyCurve`): the learning curve in control steps of experience.

The budget is in control steps: with held actions a decision lasts several,
and the libraries' schedules (DQN's exploration) run over decisions. The
training trials start as Q^g's do, from easy missions that move out as the
agent succeeds (`MissionCurriculum`; its state is part of the checkpoint).
"""

from __future__ import annotations

import pathlib
import pickle
import random
import time

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

from mjsoccer import atomic
from mjsoccer import files
from mjsoccer import run_folder
from mjsoccer.deeprl import agents
from mjsoccer.deeprl import evaluate
from mjsoccer.deeprl.config import DeepArgs
from mjsoccer.training.config import TrainArgs
from mjsoccer.training.curriculum import Curriculum


def seed_dir(out, seed: int) -> pathlib.Path:
  """Training seed ``seed``'s folder: model.zip, progress.json, done.json."""
  return run_folder.deeprl_seed_dir(out, seed)


def model_path(out, seed: int) -> pathlib.Path:
  return seed_dir(out, seed) / "model.zip"


class MissionCurriculum:
  """Learning from easy missions ([8]) for an adapter's trials: Q^g's
  curriculum (`mjsoccer.training.curriculum.Curriculum`, `TrainArgs`' settings),
  the same for the deep agents as for the tabular ones."""

  def __init__(self, state: dict | None = None):
    self.settings = TrainArgs()
    self.curriculum = (Curriculum(**state) if state is not None
                       else Curriculum(self.settings.mission_start))

  def start(self, index: int) -> float | None:
    return self.curriculum.start(index, self.settings)

  def record(self, index: int, success: bool) -> None:
    self.curriculum.record(index, success, self.settings)

  def abandon(self) -> None:
    self.curriculum.abandon()

  def state(self) -> dict:
    return self.curriculum.state()


def make_train_env(args: DeepArgs, curriculum: MissionCurriculum | None = None, **options):
  """The SB3 vector environment the agent learns in (with episode statistics);
  ``options`` (`AdapterConfig` fields) replace the run's."""
  from stable_baselines3.common.vec_env import VecMonitor

  from mjsoccer.adapters.sb3_vec import SoccerSB3VecEnv
  config = dict(observation=args.observation, design=args.design, hold=args.hold,
                max_hold_steps=args.max_hold_steps, time_limit_steps=args.train_time_limit_steps,
                mission_distance=args.train_mission_distance, shaping=args.shaping,
                action_repeat=args.action_repeat, with_privileged=args.critic == "privileged")
  return VecMonitor(SoccerSB3VecEnv(args.task, args.num_envs, starts=curriculum,
                                    **(config | options)))


def _chunk_steps(args: DeepArgs) -> int:
  rollout = agents.rollout_steps(args)
  return max(rollout, args.checkpoint_steps // rollout * rollout)


class _Budget(BaseCallback):
  """Counts control steps and episode outcomes, and stops the learning at the
  first rollout boundary past ``until`` control steps."""

  def __init__(self, control_steps: int, until: int):
    super().__init__()
    self.control_steps, self.until = control_steps, until
    self.episodes = self.goals = 0
    self.stop = False

  def _on_rollout_start(self) -> None:
    self.stop = self.control_steps >= self.until

  def _on_step(self) -> bool:
    infos, dones = self.locals["infos"], self.locals["dones"]
    self.control_steps += sum(info["control_steps"] for info in infos)
    for info, done in zip(infos, dones):
      if done:
        self.episodes += 1
        self.goals += bool(info["goal"])
    return not self.stop


def _generator_states(model) -> dict:
  import torch
  return dict(python=random.getstate(), numpy=np.random.get_state(),
              torch=torch.get_rng_state(),
              action_space=model.action_space.np_random.bit_generator.state)


def _restore_generators(model, saved: dict) -> None:
  import torch
  random.setstate(saved["python"])
  np.random.set_state(saved["numpy"])
  torch.set_rng_state(saved["torch"])
  model.action_space.np_random.bit_generator.state = saved["action_space"]


def train_seed(args: DeepArgs, out, seed: int, *, max_chunks: int | None = None,
               progress=None) -> None:
  """Trains seed ``seed``'s agent into ``out``, resuming from its last
  checkpoint (``max_chunks``: stop after that many chunks this call, as an
  interruption would)."""
  import torch
  torch.set_num_threads(args.torch_threads)
  folder = seed_dir(out, seed)
  if (folder / "done.json").exists():
    return
  folder.mkdir(parents=True, exist_ok=True)
  started = time.monotonic()
  state_path = folder / "progress.json"
  state = files.read_json(state_path) if state_path.exists() else None
  curriculum = (MissionCurriculum(state and state.get("curriculum")) if args.curriculum
                else None)
  env = make_train_env(args, curriculum)
  if state is not None:
    model = agents.load_model(args, _piece(folder, "model.zip", state), env)
    if args.algo == "dqn":
      model.load_replay_buffer(_piece(folder, "replay.pkl", state))
    _restore_generators(model, pickle.loads(_piece(folder, "generators.pkl", state).read_bytes()))
    started -= state["wall_s"]
  else:
    state = dict(chunk=0, control_steps=0, curve=[], wall_s=0.0)
    model = agents.make_model(args, env, seed)
  chunk_steps = _chunk_steps(args)
  greedy_curve = evaluate.GreedyCurve(args, seed) if args.greedy_trials else None
  chunks_run = 0
  if args.teacher and "dagger" not in state:  # One piece: an interruption repeats it.
    state["dagger"] = _imitate(args, model, env, seed)
    state["control_steps"] = state["dagger"]["control_steps"]
    state["curve"].append(dict(control_steps=state["control_steps"], episodes=0,
                               shoot_rate=None, mission_distance=None, phase="dagger"))
    if greedy_curve is not None:
      state["curve"][-1] |= greedy_curve.point(model)
    state["wall_s"] = time.monotonic() - started
    _save(model, args, folder, state)
    chunks_run += 1
  imitated = state.get("dagger", {}).get("control_steps", 0)
  while state["control_steps"] < args.steps:
    if max_chunks is not None and chunks_run >= max_chunks:
      env.close()
      if greedy_curve is not None:
        greedy_curve.close()
      return
    until = min(args.steps, imitated + (state["chunk"] + 1) * chunk_steps)
    budget = _Budget(state["control_steps"], until)
    env.seed(int(np.random.SeedSequence([seed, state["chunk"]]).generate_state(1)[0]))
    model._last_obs = None  # Every chunk restarts its simulations, resumed or not.
    model.learn(total_timesteps=max(args.steps - model.num_timesteps, 1), callback=budget,
                reset_num_timesteps=False, progress_bar=False)
    state["chunk"] += 1
    state["control_steps"] = budget.control_steps
    state["curve"].append(dict(control_steps=budget.control_steps, episodes=budget.episodes,
                               shoot_rate=(100.0 * budget.goals / budget.episodes
                                           if budget.episodes else None),
                               mission_distance=(curriculum.curriculum.distance
                                                 if curriculum else args.train_mission_distance)))
    if greedy_curve is not None:
      testing = time.monotonic()
      state["curve"][-1] |= greedy_curve.point(model)
      state["greedy_s"] = state.get("greedy_s", 0.0) + time.monotonic() - testing
    if curriculum is not None:
      state["curriculum"] = curriculum.state()
    state["wall_s"] = time.monotonic() - started
    _save(model, args, folder, state)
    chunks_run += 1
    if progress is not None:
      progress(seed, state)
  files.write_json_atomic(folder / "done.json", dict(
      control_steps=state["control_steps"], decisions=int(model.num_timesteps),
      wall_s=round(time.monotonic() - started, 1),
      greedy_curve_s=round(state.get("greedy_s", 0.0), 1)))
  env.close()
  if greedy_curve is not None:
    greedy_curve.close()


def _imitate(args: DeepArgs, model, env, seed: int) -> dict:
  """DAgger from ``args.teacher`` (`mjsoccer.deeprl.dagger`) on ``env``'s simulations."""
  from mjsoccer.adapters.gym_vector import PRIVILEGED_FIELDS
  from mjsoccer.deeprl import dagger
  return dagger.train(args, model, env, seed, agents.actor_inputs(args), PRIVILEGED_FIELDS)


_PIECES = ("model.zip", "replay.pkl", "generators.pkl")
"""A checkpoint's files beside progress.json, which names them by its control steps."""


def _own_piece(folder: pathlib.Path, name: str, checkpoint: int) -> pathlib.Path:
  """Piece ``name`` of checkpoint ``checkpoint`` in its own file (``model.<steps>.zip``)."""
  return folder / name.replace(".", f".{checkpoint}.", 1)


def _piece(folder: pathlib.Path, name: str, state: dict) -> pathlib.Path:
  """Where checkpoint ``state``'s piece ``name`` lies: its own file, named by
  the checkpoint's control steps, until the next save puts it in place."""
  if "checkpoint" in state and _own_piece(folder, name, state["checkpoint"]).exists():
    return _own_piece(folder, name, state["checkpoint"])
  return folder / name


def _save(model, args: DeepArgs, folder: pathlib.Path, state: dict) -> None:
  """The checkpoint: agent, replay (DQN) and generators in files of its own,
  then the progress that names them, then the files put in place. A kill
  at any point leaves the previous checkpoint whole or this one: the
  previous pieces are replaced only once this progress is written."""
  state["checkpoint"] = state["control_steps"]
  own = {name: _own_piece(folder, name, state["checkpoint"]) for name in _PIECES}
  model.save(folder / "model.partial.zip")
  (folder / "model.partial.zip").replace(own["model.zip"])
  if args.algo == "dqn":
    model.save_replay_buffer(folder / "replay.partial.pkl")
    (folder / "replay.partial.pkl").replace(own["replay.pkl"])
  atomic.write_bytes(own["generators.pkl"], pickle.dumps(_generator_states(model)))
  files.write_json_atomic(folder / "progress.json", state)
  for name, path in own.items():
    if path.exists():
      path.replace(folder / name)
