"""Recorded test trials of each method, a goal and a failure: an MP4, a Rerun
.rrd and a frame strip each, labelled with start distribution, outcome and steps."""

from __future__ import annotations

import pathlib

import numpy as np

from mjsoccer import atomic
from mjsoccer import files
from mjsoccer import run_folder
from mjsoccer.learners import coordination
from mjsoccer.learners import decisions
from mjsoccer.perception import memory
from mjsoccer.recording import StepRecord
from mjsoccer.recording import record_episode
from mjsoccer.recording import write_episode_video
from mjsoccer.recording.frames import video_frame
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
  base, design = decisions.split_job(method)  # ``method@design``: the design's states.
  space = coordination.get_coordination(base).record_space
  space_name = memory.space_name(space, design)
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
        state_space=space_name, state=state,
        state_label=memory.state_label(space_name, state),
        action=info.action, action_label=action_label(info.action), q_values=q_values,
        reward=float(info.reward), events={"goal": bool(obs["goal_scored"]),
                                           "collision": bool(obs["collision"])},
        poses={name: physics.pose(name) for name in physics.objects}))

  outcome = episodes.run_trial(env, key=decisions.decision_space(method),
                               choose=evaluation.decide(policy, rng),
                               max_hold_steps=args.max_hold_steps, on_step=on_step,
                               design=design)
  env.physics.close_renderers()
  return records, outcome


OUTCOMES = ("goal", "fail")
"""What each method's recordings show: its first goal in its tests, and a failure."""
MAX_ATTEMPTS = 3
"""Trials rendered per outcome at most: the test's trials ran on the batched
simulator, whose states agree with the camera's on about 98 % of steps, so a
rendered trial may end otherwise; it is then not shown under that outcome."""
STRIP_FRAMES = 6
STRIP_COLUMNS = 2
"""A strip is a grid of its frames at full size, two across: a page shows it
about as wide as it is, so the captions stay legible (a row of five at half
size had 7-pixel text before a page shrank it further)."""
TEST_WORDS = {"main": "random starts", "easy": "easy missions"}


def manifest_path(args: TrainArgs, method: str) -> pathlib.Path:
  """``episodes/<method>.json``: the method's recordings, written last."""
  return pathlib.Path(args.out) / "episodes" / f"{method}.json"


def manifest(args: TrainArgs, method: str) -> list[dict]:
  """The method's recordings, one entry per outcome: its test, trial, steps,
  caption and files (``video``, ``rrd``, ``strip``, relative to the run
  folder), or ``missing`` saying why there is none."""
  path = manifest_path(args, method)
  return files.read_json(path) if path.exists() else []


def sample_paths(args: TrainArgs, method: str) -> list[str]:
  """The recordings of `method`, relative to the run folder."""
  return [entry[key] for entry in manifest(args, method) for key in ("rrd", "video", "strip")
          if key in entry]


def recorded(args: TrainArgs, method: str) -> bool:
  """Whether `method`'s recordings are done (trivially so with none asked for)."""
  return not args.sample_trials or manifest_path(args, method).exists()


def candidates(args: TrainArgs, method: str, seed: int, outcome: str) -> list[tuple[str, int]]:
  """(test, trial) whose batched outcome was ``outcome``, in the order they are
  tried: from random starts first, then from easy missions; at most
  `MAX_ATTEMPTS` per wanted recording from each test."""
  found = []
  for test in evaluation.tests_run(args):
    trials = files.read_json(run_folder.eval_path(args.out, method, seed, test))
    found += [(test, k) for k, t in enumerate(trials)
              if t["success"] == (outcome == "goal")][:MAX_ATTEMPTS * args.sample_trials]
  return found


def caption(method: str, test: str, trial: int, success: bool, steps: int) -> str:
  end = f"goal in {steps} steps" if success else f"no goal in {steps} steps"
  return f"{method}, {TEST_WORDS[test]}, trial {trial}: {end}"


def record_samples(args: TrainArgs, method: str, seed: int) -> list[str]:
  """Records ``sample_trials`` goals and failures of ``method`` (seed
  ``seed``'s tables) in the rendered env: per trial an MP4, an .rrd and a
  frame strip named ``<method>_<test>_<goal|fail>_trial<k>``; then the
  manifest. Returns the recordings' paths."""
  out = pathlib.Path(args.out)
  if recorded(args, method):
    return sample_paths(args, method)
  (out / "videos").mkdir(parents=True, exist_ok=True)
  (out / "episodes").mkdir(parents=True, exist_ok=True)
  entries = []
  for wanted in OUTCOMES:
    found = 0
    tried = candidates(args, method, seed, wanted)
    for test, trial in tried:
      if found == args.sample_trials:
        break
      records, outcome = trial_records(args, method, seed, trial, test=test)
      if outcome.success != (wanted == "goal"):
        continue
      found += 1
      name = f"{method}_{test}_{wanted}_trial{trial}"
      entry = dict(outcome=wanted, test=test, trial=trial, seed=seed, steps=outcome.steps,
                   collisions=outcome.collisions,
                   caption=caption(method, test, trial, outcome.success, outcome.steps),
                   rrd=f"episodes/{name}.rrd", video=f"videos/{name}.mp4",
                   strip=f"videos/{name}_strip.png")
      record_episode(out / entry["rrd"], records, recording_name=f"mjsoccer {entry['caption']}",
                     metadata=dict(method=method, seed=seed, trial=trial, test=test,
                                   success=outcome.success, steps=outcome.steps,
                                   collisions=outcome.collisions))
      write_episode_video(out / entry["video"], records, fps=round(1 / CONTROL_TIMESTEP))
      atomic.write_bytes(out / entry["strip"], frame_strip(records))
      entries.append(entry)
    if found < args.sample_trials:
      what = "goal" if wanted == "goal" else "failure"
      shown = f"{found} of the {args.sample_trials} {what}s asked for" if found else f"no {what}"
      entries.append(dict(outcome=wanted, missing=(
          f"{shown} to show: "
          + (f"of the {len(tried)} test trials tried, {len(tried) - found} ended otherwise with "
             "the rendered camera" if tried else f"no test trial of seed {seed} ended so"))))
  files.write_json_atomic(manifest_path(args, method), entries)
  return sample_paths(args, method)


def frame_strip(records) -> bytes:
  """A PNG of `STRIP_FRAMES` video frames spread over the trial, in reading
  order, `STRIP_COLUMNS` to a row (a short trial's blank cells are black)."""
  import cv2
  picks = np.unique(np.linspace(0, len(records) - 1, STRIP_FRAMES).round().astype(int))
  tiles = [video_frame(records[i]) for i in picks]
  height = min(tile.shape[0] for tile in tiles)
  tiles = [tile[:height] for tile in tiles]
  tiles += [np.zeros_like(tiles[0])] * (-len(tiles) % STRIP_COLUMNS)
  rows = [np.concatenate(tiles[k:k + STRIP_COLUMNS], axis=1)
          for k in range(0, len(tiles), STRIP_COLUMNS)]
  ok, png = cv2.imencode(".png", cv2.cvtColor(np.concatenate(rows, axis=0), cv2.COLOR_RGB2BGR))
  if not ok:
    raise RuntimeError("could not encode a frame strip as PNG")
  return png.tobytes()
