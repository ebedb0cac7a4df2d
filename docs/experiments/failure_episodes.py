"""Recorded episodes of the situations where `sum` and `switch` fail.

    python docs/experiments/failure_episodes.py RUN_DIR OUT_DIR [--per-method 2]

RUN_DIR is a finished `python -m mjsoccer.train` run with `sum`, `switch`
and `only_qg` among its methods (and the easy-mission test). From its easy
test trials (the batched simulator), a method's candidates are the trials it
failed while `only_qg` with the same seed's Q^g shot from the same placement,
longest contact first. Each candidate is replayed from the same placement in
the rendered env (the camera, as `mjsoccer.training.samples` records); the
first ``--per-method`` whose rendered replay also fails are written, with
`only_qg`'s replay of the same trial beside them, as
``OUT_DIR/<method>_seed<k>_trial<i>.rrd`` and ``.mp4`` (view a .rrd with
``python -m mjsoccer.replay FILE``), and ``OUT_DIR/episodes.json`` says what
happened in each: steps, goal, collision steps, the longest contact, and the
batched test's outcome.
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib

os.environ.setdefault("MUJOCO_GL", "egl")

from mjsoccer.recording import record_episode, write_episode_video  # noqa: E402
from mjsoccer.tasks import CONTROL_TIMESTEP  # noqa: E402
from mjsoccer.training import files, phases, samples  # noqa: E402
from mjsoccer.training.config import TrainArgs  # noqa: E402

TEST = "easy"
METHODS = ("sum", "switch")
CONTRAST = "only_qg"
MAX_CANDIDATES = 8  # Rendered replays tried per method.


def _longest_contact(trial: dict) -> int:
  return max(trial.get("contact_lengths") or [0])


def candidates(args: TrainArgs, method: str) -> list[tuple[int, int, dict]]:
  """(seed, trial, record) the method failed and only_qg shot, longest contact first."""
  found = []
  for seed in args.seeds:
    mine = files.read_json(phases.eval_path(args.out, method, seed, TEST))
    contrast = files.read_json(phases.eval_path(args.out, CONTRAST, seed, TEST))
    for index, (a, b) in enumerate(zip(mine, contrast)):
      if not a["success"] and b["success"]:
        found.append((seed, index, a))
  return sorted(found, key=lambda c: (-_longest_contact(c[2]), c[0], c[1]))


def _write(out: pathlib.Path, name: str, method: str, seed: int, trial: int):
  records, outcome = samples.trial_records(ARGS, method, seed, trial, test=TEST)
  summary = dict(method=method, seed=seed, trial=trial, success=outcome.success,
                 steps=outcome.steps, collisions=outcome.collisions,
                 longest_contact=max(outcome.contact_lengths or (0,)))
  record_episode(out / f"{name}.rrd", records, recording_name=f"mjsoccer {name}",
                 metadata=summary)
  write_episode_video(out / f"{name}.mp4", records, fps=round(1 / CONTROL_TIMESTEP))
  return summary


def main(argv=None) -> None:
  global ARGS
  parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  parser.add_argument("run_dir")
  parser.add_argument("out_dir")
  parser.add_argument("--per-method", type=int, default=2)
  options = parser.parse_args(argv)
  ARGS = TrainArgs.from_json(json.loads((pathlib.Path(options.run_dir) / "args.json").read_text()))
  ARGS = TrainArgs.from_json(ARGS.to_json() | dict(out=options.run_dir))
  missing = [m for m in METHODS + (CONTRAST,) if m not in ARGS.methods]
  if missing or TEST not in phases.tests_run(ARGS):
    raise SystemExit(f"{options.run_dir} lacks methods {missing} or the easy test; train it "
                     "with --method only_qg,sum,switch,...")
  out = pathlib.Path(options.out_dir)
  out.mkdir(parents=True, exist_ok=True)
  episodes = []
  for method in METHODS:
    kept = 0
    for seed, trial, batched in candidates(ARGS, method)[:MAX_CANDIDATES]:
      name = f"{method}_seed{seed}_trial{trial}"
      summary = _write(out, name, method, seed, trial)
      if summary["success"]:  # The rendered replay shot: not this failure.
        for suffix in (".rrd", ".mp4"):
          (out / f"{name}{suffix}").unlink()
        continue
      contrast = _write(out, f"{CONTRAST}_seed{seed}_trial{trial}", CONTRAST, seed, trial)
      episodes.append(dict(summary, batched=dict(
          success=batched["success"], steps=batched["steps"],
          collisions=batched["collisions"], longest_contact=_longest_contact(batched)),
          contrast=contrast))
      print(json.dumps(episodes[-1]), flush=True)
      kept += 1
      if kept == options.per_method:
        break
  (out / "episodes.json").write_text(json.dumps(episodes, indent=1) + "\n")


if __name__ == "__main__":
  main()
