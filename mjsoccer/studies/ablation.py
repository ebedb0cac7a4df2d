"""The learning devices, one at a time: Q^g with each switched on or off.

Every variant is the default `TrainArgs` with a few fields changed. Each
learns Q^g in the shoot task on the batched simulator (one run per seed),
then its greedy policy is tested on held-out placements, from random starts
and from easy missions. The table says, per device, what it changes, the
training steps, and the greedy shoot rates with Wilson 95 % intervals.

  python -m mjsoccer.studies.ablation --work runs/ablation
"""

from __future__ import annotations

import argparse
import concurrent.futures
import dataclasses
import json
import multiprocessing
import pathlib
import sys

from mjsoccer import atomic
from mjsoccer import cli
from mjsoccer import files
from mjsoccer.rollout import greedy
from mjsoccer.stats import wilson_interval
from mjsoccer.studies import output
from mjsoccer.training import factories
from mjsoccer.training import tables
from mjsoccer.training.config import TrainArgs

_arg = cli.arg


@dataclasses.dataclass(frozen=True)
class Variant:
  """One row of the ablation: a device and the `TrainArgs` fields it sets."""
  device: str
  setting: str
  overrides: dict


OLD_ALPHA = dict(qg_alpha=0.25)
"""The learning rate of the default run before this ablation; the first rows ran on it."""

VARIANTS = {
    "default": Variant("none (the default run's Q^g)", "as `python -m mjsoccer.train`: "
                       "alpha 0.05, 16 replays per update, smdp gamma 0.8, Boltzmann "
                       "0.1 -> 0.02, easy missions from 0.35 m", {}),
    "alpha_0.25": Variant("learning rate", "alpha 0.25 (the default before this ablation)",
                          OLD_ALPHA),
    "online": Variant("experience replay", "off: one update per real transition (the "
                      "paper's online Q-learning)", dict(replay_updates=0)),
    "online_alpha_0.25": Variant("experience replay", "off, alpha 0.25",
                                 dict(OLD_ALPHA, replay_updates=0)),
    "decision_discount": Variant("discount semantics", "gamma 0.8 per held action "
                                 "(not per control step)",
                                 dict(qg_discounting="decision", qg_gamma=0.8)),
    "smdp_0.99": Variant("discount semantics", "gamma 0.99 per control step",
                         dict(qg_gamma=0.99)),
    "hot_exploration": Variant("exploration schedule", "temperature 0.5 -> 0.05",
                               dict(qg_temperature_start=0.5, qg_temperature_end=0.05)),
    "optimistic": Variant("optimistic initial values", "Q^g starts at 3 (the goal reward)",
                          dict(qg_initial_value=3.0)),
    "q_lambda": Variant("eligibility traces", "Watkins' Q(lambda), lambda 0.9",
                        dict(qg_lambda=0.9)),
    "q_lambda_alpha_0.25": Variant("eligibility traces", "Watkins' Q(lambda 0.9), alpha 0.25",
                                   dict(OLD_ALPHA, qg_lambda=0.9)),
    "q_lambda_decision_alpha_0.25": Variant(
        "eligibility traces", "Watkins' Q(lambda 0.9), gamma 0.8 per held action, alpha 0.25",
        dict(OLD_ALPHA, qg_lambda=0.9, qg_discounting="decision")),
    "naive_q_lambda_alpha_0.25": Variant(
        "eligibility traces", "naive Q(lambda 0.95), traces kept through exploratory "
        "actions, gamma 0.8 per held action, alpha 0.25",
        dict(OLD_ALPHA, qg_lambda=0.95, trace_cut=False, qg_discounting="decision")),
    "naive_q_lambda_smdp_alpha_0.25": Variant(
        "eligibility traces", "naive Q(lambda 0.95), gamma 0.8 per control step, alpha 0.25",
        dict(OLD_ALPHA, qg_lambda=0.95, trace_cut=False)),
    "dyna": Variant("Dyna-Q", "30 expected sweeps every 5,000 decisions",
                    dict(planning_sweeps=30, planning_interval=5000)),
    "no_curriculum": Variant("curriculum (LEM)", "off: every training trial from a random start",
                             dict(mission_start=None)),
    "slow_curriculum": Variant("curriculum (LEM)", "promote at 80 % success, 0.15 m a step",
                               dict(mission_threshold=0.8, mission_step=0.15)),
    "3x_steps": Variant("more training steps", "900k steps instead of 300k",
                        dict(qg_steps=900_000)),
}


@dataclasses.dataclass(frozen=True)
class AblationArgs:
  """What the ablation runs."""
  work: str = _arg("runs/ablation", "working folder, a training run per variant and seed (rerun to "
                                   "resume: finished variants are kept)")
  out: str = _arg(output.report_dir("ablation"), "folder for the summary results.json and "
                                                    "ablation.md (the runs stay in --work)")
  variants: tuple[str, ...] = _arg(tuple(VARIANTS), "variants to run, comma list of: "
                                                   + ", ".join(VARIANTS))
  seeds: tuple[int, ...] = _arg((0,), "training seeds to run for every variant (the table "
                                     "pools every seed finished in --work)")
  test_trials: int = _arg(200, "greedy test trials per seed and start distribution")
  easy_distance: float = _arg(0.6, "the easy-mission test's ball-to-goal distance (m)")
  workers: int = _arg(2, "variants trained at once")
  qg_steps: int = _arg(0, "training steps of every variant (0: each its own, 300k unless the "
                          "variant says; a smaller figure makes a smoke run)")

  def __post_init__(self):
    unknown = [v for v in self.variants if v not in VARIANTS]
    if unknown or not self.variants:
      raise ValueError(f"unknown variant(s) {unknown}; choose from: {', '.join(VARIANTS)}")


TEST_SEED_OFFSET = 7
"""Ablation tests use placements seeded eval_seed + this: held out from Table 1's."""


def train_args(args: AblationArgs, name: str, seed: int) -> TrainArgs:
  overrides = VARIANTS[name].overrides | ({"qg_steps": args.qg_steps} if args.qg_steps else {})
  return TrainArgs(out=str(pathlib.Path(args.work) / name), seeds=(seed,), sim_threads=1,
                   **overrides)


def run_variant(args: AblationArgs, name: str, seed: int) -> dict:
  """Learns Q^g for one variant and seed; returns its greedy test figures."""
  from mjsoccer.tasks.batched_env import BatchedVectorEnv
  path = pathlib.Path(args.work) / name / f"test_seed{seed}.json"
  if path.exists():
    return files.read_json(path)
  targs = train_args(args, name, seed)
  tables.train_table(targs, "qg", seed)
  q = factories.load_table(targs, "qg", seed)
  result = dict(variant=name, seed=seed, steps=targs.qg_steps)
  for label, distance in (("random", None), ("easy", args.easy_distance)):
    env = BatchedVectorEnv("shoot", min(128, args.test_trials), seed=[targs.eval_seed, seed, 5])
    outcome = greedy.run_greedy(env, q, key="g", trials=args.test_trials,
                                seed=targs.eval_seed + TEST_SEED_OFFSET,
                                max_hold_steps=targs.max_hold_steps,
                                time_limit_steps=targs.time_limit_steps,
                                mission_distance=distance)
    result[label] = outcome.summary()
  files.write_json_atomic(path, result)
  return result


def _pooled(results: list[dict], label: str) -> str:
  goals = sum(r[label]["goals"] for r in results)
  trials = sum(r[label]["trials"] for r in results)
  interval = wilson_interval(goals, trials)
  return f"{100 * interval.rate:.1f} [{100 * interval.low:.1f}, {100 * interval.high:.1f}]"


def render_table(args: AblationArgs, results: dict[str, list[dict]]) -> str:
  lines = ["| variant | device | setting | training steps | greedy, random starts (%) | "
           f"greedy, easy missions <= {args.easy_distance} m (%) |",
           "|---|---|---|---|---|---|"]
  for name, rows in results.items():
    variant = VARIANTS[name]
    lines.append(f"| `{name}` | {variant.device} | {variant.setting} | "
                 f"{rows[0]['steps']:,} x {len(rows)} seed{'s' if len(rows) > 1 else ''} | "
                 f"{_pooled(rows, 'random')} | {_pooled(rows, 'easy')} |")
  return "\n".join(lines) + "\n"


def run(args: AblationArgs, echo=sys.stderr) -> dict:
  out = pathlib.Path(args.work)
  out.mkdir(parents=True, exist_ok=True)
  jobs = [(name, seed) for name in args.variants for seed in args.seeds]
  results: dict[str, list[dict]] = {name: [] for name in args.variants}
  context = multiprocessing.get_context("spawn")
  with concurrent.futures.ProcessPoolExecutor(args.workers, mp_context=context) as pool:
    futures = {pool.submit(run_variant, args, name, seed): (name, seed) for name, seed in jobs}
    for future in concurrent.futures.as_completed(futures):
      result = future.result()
      print(json.dumps(result), file=echo, flush=True)
      results[futures[future][0]].append(result)
  for name in results:  # Every finished seed of a variant counts, also earlier runs'.
    results[name] = [files.read_json(path) for path in
                     sorted((out / name).glob("test_seed*.json"),
                            key=lambda p: int(p.stem[len("test_seed"):]))]
  files.write_json_atomic(out / "ablation.json", dict(args=dataclasses.asdict(args),
                                                       results=results))
  table = render_table(args, results)
  for folder in (out, pathlib.Path(args.out)):
    atomic.write_bytes(folder / "ablation.md", table.encode())
  output.write(args.out, dict(args=dataclasses.asdict(args), results=results))
  print(table, file=echo)
  return results


def _parse(text: str, field: dataclasses.Field):
  if isinstance(field.default, tuple):
    parts = [p.strip() for p in text.split(",") if p.strip()]
    return tuple(int(p) for p in parts) if field.name == "seeds" else tuple(parts)
  return type(field.default)(text)


def main(argv=None) -> int:
  parser = cli.Parser(prog="python -m mjsoccer.studies.ablation",
                      description=__doc__,
                      formatter_class=argparse.RawDescriptionHelpFormatter)
  fields = {f.name: f for f in dataclasses.fields(AblationArgs)}
  for field in fields.values():
    parser.add_argument("--" + field.name.replace("_", "-"), dest=field.name,
                        default=argparse.SUPPRESS, help=cli.help_text(field, field.default))
  given = vars(parser.parse_args(argv))
  try:
    args = AblationArgs(**{k: _parse(v, fields[k]) for k, v in given.items()})
  except ValueError as error:
    parser.error(str(error))
  run(args)
  return 0


if __name__ == "__main__":
  raise SystemExit(main())
