"""Recorded sample trials: an MP4 and a Rerun .rrd per method."""

from __future__ import annotations

import pathlib

import numpy as np

from mjsoccer.learners import coordination
from mjsoccer.learners import decisions
from mjsoccer.perception import states
from mjsoccer.recording import StepRecord
from mjsoccer.recording import record_episode
from mjsoccer.recording import write_episode_video
from mjsoccer.rollout import episodes
from mjsoccer.tasks import CONTROL_TIMESTEP
from mjsoccer.tasks import action_label
from mjsoccer.training import evaluation
from mjsoccer.training import factories
from mjsoccer.training.config import TrainArgs

OVERHEAD_SIZE = 256


def trial_records(args: TrainArgs, method: str, seed: int, trial: int, test: str = "main"):
  """Test trial ``trial`` of ``test`` by ``method`` with ``seed``'s tables, in the
  rendered env: its `StepRecord`s (camera, masks, overhead, state, Q-values)
  and its `TrialOutcome`."""
  policy = evaluation.build_policy(args, method, seed)
  env = factories.make_env(args, "shoot_avoid", seed=0, training=False)
  env.task.mission_distance = evaluation.test_distance(args, test)
  env.task.reseed(evaluation.trial_seed(args.eval_seed, trial))
  rng = evaluation.tie_breaking_rng(args.eval_seed, trial, seed)
  space = coordination.get_coordination(method).record_space
  records = []

  def on_step(info: episodes.StepInfo):
    obs = info.observation
    percept = env.task.last_percept
    physics = env.physics
    state = int(obs["state_c"]) if space == "c" else int(obs["state_g"])
    q_values = np.asarray(policy.action_values(obs["state_g"], obs["state_r"], obs["state_c"]),
                          dtype=float)
    records.append(StepRecord(
        step=info.step, sim_time=info.step * CONTROL_TIMESTEP, image=obs["pixels"],
        masks={"ball": percept.masks.ball, "goal": percept.masks.goal,
               "enemy": percept.masks.enemy},
        overhead=physics.render_overhead(OVERHEAD_SIZE, OVERHEAD_SIZE),
        state_space=space, state=state, state_label=states.state_label(space, state),
        action=info.action, action_label=action_label(info.action), q_values=q_values,
        reward=float(info.reward), events={"goal": bool(obs["goal_scored"]),
                                           "collision": bool(obs["collision"])},
        poses={name: physics.pose(name) for name in physics.objects}))

  outcome = episodes.run_trial(env, key=decisions.DECISION_SPACES[method],
                               choose=evaluation.decide(policy, rng),
                               max_hold_steps=args.max_hold_steps, on_step=on_step)
  env.physics.close_renderers()
  return records, outcome


def sample_paths(args: TrainArgs, method: str) -> list[str]:
  """The recordings of `method`, relative to the run folder: the .rrd files, then the video."""
  return ([f"episodes/{method}_trial{trial}.rrd" for trial in range(args.sample_trials)]
          + ([f"videos/{method}.mp4"] if args.sample_trials else []))


def recorded(args: TrainArgs, method: str) -> bool:
  """Whether every recording of `method` exists (trivially so with none asked for)."""
  return all((pathlib.Path(args.out) / path).exists() for path in sample_paths(args, method))


def record_samples(args: TrainArgs, method: str, seed: int) -> list[str]:
  """Writes videos/<method>.mp4 and episodes/<method>_trial<k>.rrd; returns their paths."""
  out = pathlib.Path(args.out)
  paths = sample_paths(args, method)
  if recorded(args, method):
    return paths  # Recorded before (or nothing to record).
  (out / "videos").mkdir(parents=True, exist_ok=True)
  (out / "episodes").mkdir(parents=True, exist_ok=True)
  all_records = []
  for trial, rrd in enumerate(out / path for path in paths[:-1]):
    records, outcome = trial_records(args, method, seed, trial)
    if not rrd.exists():
      record_episode(rrd, records, recording_name=f"mjsoccer {method} trial {trial}",
                     metadata=dict(method=method, seed=seed, trial=trial,
                                   success=outcome.success, steps=outcome.steps,
                                   collisions=outcome.collisions))
    all_records.extend(records)
  video = out / paths[-1]
  if not video.exists():
    write_episode_video(video, all_records, fps=round(1 / CONTROL_TIMESTEP))
  return paths
