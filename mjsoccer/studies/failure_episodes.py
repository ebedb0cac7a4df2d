"""Recorded episodes of the situations where `sum` and `switch` fail.

  python -m mjsoccer.studies.failure_episodes --run RUN_DIR [--out OUT_DIR] \
      [--per-method 2] [--methods sum,switch] [--contrast only_qg] [--seeds 0] \
      [--trials 60] [--test easy]

``--run`` is a finished `python -m mjsoccer.train` run with `sum`, `switch`
and `only_qg` among its methods, and the test screened (``--test``: "easy",
the easy-mission test, or "main", which the compare sweep's runs start from
easy missions). Its test
trials ran on the batched simulator, whose enemy moves by another random
stream than the rendered env's, so a trial replayed with the camera is
another episode. Trials are therefore screened in the dm_control env with
projected states, which shares the rendered env's placements, enemy stream
and ties (as the transfer-gap check does): a method's candidates are the
easy trials it fails while the contrast (`--contrast`, default `only_qg`)
shoots, longest contact first. Each candidate is then replayed with the camera; the first
``--per-method`` whose rendered replays agree (the method fails, the
contrast shoots) are written with the contrast's replay beside them, as
``<out>/<method>_seed<k>_trial<i>.rrd``, ``.mp4`` and ``_strip.png`` (15 s from shortly
before the longest contact, or from the start; view a .rrd with
``python -m mjsoccer.replay FILE``), and ``<out>/episodes.json`` says what
happened in each: steps, goal, collision steps, the longest contact, and the
projected screening's outcome.
"""

from __future__ import annotations

import dataclasses
import json
import pathlib

from mjsoccer import atomic
from mjsoccer import cli
from mjsoccer import paper
from mjsoccer.learners import decisions
from mjsoccer.recording import record_episode
from mjsoccer.recording import write_episode_video
from mjsoccer.rollout import episodes
from mjsoccer.studies import output
from mjsoccer.training import evaluation
from mjsoccer.training import factories
from mjsoccer.training import samples
from mjsoccer.training.config import TrainArgs

MAX_CANDIDATES = 8  # Rendered replays tried per method.
WINDOW_STEPS = 450  # Recorded: 15 s around the longest contact (the whole trial if shorter).
LEAD_STEPS = 150  # ... starting this long before it.


def _longest_contact(trial: dict) -> int:
  return max(trial.get("contact_lengths") or [0])


def _projected_trial(args: TrainArgs, test: str, method: str, seed: int, trial: int) -> dict:
  """Test trial ``trial`` in the dm_control env with projected states."""
  env = factories.make_env(args, "shoot_avoid", seed=0, training=False, state_source="projected")
  env.task.mission_distance = evaluation.test_distance(args, test)
  env.task.reseed(evaluation.trial_seed(args.eval_seed, trial))
  outcome = episodes.run_trial(
      env, key=decisions.DECISION_SPACES[method],
      choose=evaluation.decide(evaluation.build_policy(args, method, seed),
                           evaluation.tie_breaking_rng(args.eval_seed, trial, seed)),
      max_hold_steps=args.max_hold_steps)
  return dataclasses.asdict(outcome)


def candidates(args: TrainArgs, test: str, method: str, contrast: str, seeds,
               trials: int) -> list[tuple[int, int, dict]]:
  """(seed, trial, projected record): ``method`` failed and ``contrast`` shot,
  longest contact first."""
  found = []
  for seed in seeds:
    for trial in range(trials):
      mine = _projected_trial(args, test, method, seed, trial)
      if not mine["success"] and _projected_trial(args, test, contrast, seed, trial)["success"]:
        found.append((seed, trial, mine))
  return sorted(found, key=lambda c: (-_longest_contact(c[2]), c[0], c[1]))


def _window(records) -> tuple[int, int]:
  """The recorded steps [start, end): WINDOW_STEPS from LEAD_STEPS before the
  longest contact begins (the trial's start if that is sooner)."""
  contact = [r.events["collision"] for r in records]
  best, best_start, run_start = 0, 0, None
  for index, touching in enumerate(contact + [False]):
    if touching and run_start is None:
      run_start = index
    elif not touching and run_start is not None:
      if index - run_start > best:
        best, best_start = index - run_start, run_start
      run_start = None
  start = max(0, best_start - LEAD_STEPS) if best else 0
  return start, min(len(records), start + WINDOW_STEPS)


def _write(args: TrainArgs, test: str, out: pathlib.Path, name: str, method: str, seed: int,
           trial: int, window: tuple[int, int] | None = None):
  records, outcome = samples.trial_records(args, method, seed, trial, test=test)
  start, end = _window(records) if window is None else window
  summary = dict(method=method, seed=seed, trial=trial, success=outcome.success,
                 steps=outcome.steps, collisions=outcome.collisions,
                 longest_contact=max(outcome.contact_lengths or (0,)),
                 recorded_steps=[start, min(end, len(records))])
  record_episode(out / f"{name}.rrd", records[start:end], recording_name=f"mjsoccer {name}",
                 metadata=summary)
  write_episode_video(out / f"{name}.mp4", records[start:end], fps=round(1 / paper.CONTROL_TIMESTEP))
  atomic.write_bytes(out / f"{name}_strip.png", samples.frame_strip(records[start:end]))
  return summary


def main(argv=None) -> int:
  parser = output.parser("failure_episodes", __doc__)
  parser.add_argument("--run", required=True, help="a finished run folder (args.json, qtables/)")
  parser.add_argument("--per-method", type=int, default=2, help="episodes kept per method")
  parser.add_argument("--seeds", type=cli.int_list, default=(0,),
                      help="comma list of the run's seeds to screen")
  parser.add_argument("--trials", type=int, default=60, help="test trials screened per seed")
  parser.add_argument("--test", default="easy", choices=evaluation.TESTS, help="the test screened")
  parser.add_argument("--methods", type=cli.text_list,
                      default=("sum", "switch"), help="the methods whose failures to find")
  parser.add_argument("--contrast", default="only_qg",
                      help="the method that must shoot in the same trial")
  options = parser.parse_args(argv)
  args = TrainArgs.from_json(json.loads((pathlib.Path(options.run) / "args.json").read_text()))
  args = TrainArgs.from_json(args.to_json() | dict(out=options.run))
  methods, contrast_method, test = list(options.methods), options.contrast, options.test
  missing = [m for m in methods + [contrast_method] if m not in args.methods]
  seeds = list(options.seeds)
  if missing or test not in evaluation.tests_run(args) or not set(seeds) <= set(args.seeds):
    parser.error(f"{options.run} lacks methods {missing}, the {test} test or seeds "
                 f"{seeds}; train it with --method only_qg,sum,switch,...")
  out = pathlib.Path(options.out)
  out.mkdir(parents=True, exist_ok=True)
  recorded = []
  for method in methods:
    kept = 0
    found = candidates(args, test, method, contrast_method, seeds, options.trials)
    for seed, trial, projected in found[:MAX_CANDIDATES]:
      names = [f"{m}_seed{seed}_trial{trial}" for m in (method, contrast_method)]
      summary = _write(args, test, out, names[0], method, seed, trial)
      contrast = _write(args, test, out, names[1], contrast_method, seed, trial,
                        window=(0, WINDOW_STEPS))
      if summary["success"] or not contrast["success"]:  # The camera saw it otherwise.
        for name in names:
          for suffix in (".rrd", ".mp4", "_strip.png"):
            (out / f"{name}{suffix}").unlink()
        continue
      recorded.append(dict(summary, projected=dict(
          success=projected["success"], steps=projected["steps"],
          collisions=projected["collisions"], longest_contact=_longest_contact(projected)),
          contrast=contrast))
      print(json.dumps(recorded[-1]), flush=True)
      kept += 1
      if kept == options.per_method:
        break
  index = out / "episodes.json"  # Kept across invocations for other methods.
  earlier = json.loads(index.read_text()) if index.exists() else []
  keys = {(e["method"], e["seed"], e["trial"]) for e in recorded}
  recorded = [e for e in earlier if (e["method"], e["seed"], e["trial"]) not in keys] + recorded
  atomic.write_bytes(index, (json.dumps(recorded, indent=1) + "\n").encode())
  print(f"written: {index} ({len(recorded)} episodes)")
  return 0


if __name__ == "__main__":
  raise SystemExit(main())
