"""The readings the paper leaves open, side by side, for the coordination.

Each reading is the ``paper`` reading (the default run as it was before these
readings chose its collision cost: -1 per contact step; the paper's states,
the five Table 1 methods, 5 seeds x 100 common trials from easy missions and
from random starts) with one choice changed:

* the discounting of each table: Q^g's (and so learn's and scratch's) gamma
  0.8 once per held action instead of per control step; Q^r's gamma 0.1 per
  control step instead of once per held action;
* what a collision costs: -1 per contact onset, or once per held action that
  touched, instead of per contact step;
* and, beyond the paper, Q^r brought onto Q^g's scale before eq. 10 and
  eq. 12 add them (`mjsoccer.learners.scales`): by each table's value range,
  or by its mean spread between actions;
* two readings at once: the onset cost with Q^r's per-step discounting, and
  with the range scale;
* and the world's one choice the paper leaves open that changes the
  collisions most: the onset cost against the calibrated enemy
  (`mjsoccer.tasks.enemy.CalibratedEnemy`), Q^g shared (it learns without one).

A reading's tables that its change cannot touch are copied from the reading it
builds on (the default's, or the onset cost's): Q^g for a collision cost, Q^g,
Q^r and scratch for a scale: the same tables, learned once. Per reading and
test: each method's shoot rate, contact steps and onsets per step, steps to
shoot, how many of the paper's five claims hold
(`mjsoccer.training.orderings`), and how often ``sum``'s greedy action is
Q^r's best (`mjsoccer.training.scale_report`).

  python -m mjsoccer.studies.coordination_readings --work runs/coordination_readings
"""

from __future__ import annotations

import dataclasses
import pathlib
import shutil
import sys

from mjsoccer import atomic
from mjsoccer import cli
from mjsoccer import files
from mjsoccer import run_folder
from mjsoccer import stats
from mjsoccer.learners import rewards
from mjsoccer.studies import output
from mjsoccer.training import config
from mjsoccer.training import jobs
from mjsoccer.training import orderings
from mjsoccer.training import pipeline

_arg = cli.arg


@dataclasses.dataclass(frozen=True)
class Reading:
  """One reading: the choice it makes, its `TrainArgs` fields, and the
  learning jobs whose tables it shares with reading ``base`` (which must run
  first and differ from it only where those tables cannot feel)."""
  choice: str
  setting: str
  overrides: dict
  shares: tuple[str, ...] = ()
  base: str = "paper"


DEFAULT_READING = "paper"
PAPER_SETTINGS = dict(collision_cost=rewards.COST_PER_STEP)
"""The ``paper`` reading's choices where the run's defaults now differ: every
reading's overrides apply on top of them (the run's default is ``cost_onset``'s)."""
READINGS = {
    DEFAULT_READING: Reading("none: the default run's before the readings",
                             "Q^g, Q^c gamma 0.8 per control step; "
                             "Q^r gamma 0.1 per held action; -1 per contact step; tables "
                             "summed as learned", {}),
    "qg_per_decision": Reading("discounting of Q^g (and Q^c)", "gamma 0.8 once per held action",
                               dict(qg_discounting="decision"), ("qr",)),
    "qr_per_step": Reading("discounting of Q^r", "gamma 0.1 per control step",
                           dict(qr_discounting="smdp"), ("qg", "scratch")),
    "cost_onset": Reading("what a collision costs", "-1 per contact onset",
                          dict(collision_cost="onset"), ("qg",)),
    "cost_hold": Reading("what a collision costs", "-1 once per held action that touched",
                         dict(collision_cost="hold"), ("qg",)),
    "scale_range": Reading("one scale (beyond the paper)", "Q^r times range(Q^g) / range(Q^r)",
                           dict(coord_scale="range"), ("qg", "qr", "scratch")),
    "scale_spread": Reading("one scale (beyond the paper)",
                            "Q^r times spread(Q^g) / spread(Q^r)",
                            dict(coord_scale="spread"), ("qg", "qr", "scratch")),
    # Two readings at once, the collision cost's onset with each other choice.
    "onset_qr_per_step": Reading("collision cost and Q^r's discounting",
                                 "-1 per contact onset; Q^r gamma 0.1 per control step",
                                 dict(collision_cost="onset", qr_discounting="smdp"), ("qg",)),
    "onset_scale_range": Reading("collision cost and one scale",
                                 "-1 per contact onset; Q^r times range(Q^g) / range(Q^r)",
                                 dict(collision_cost="onset", coord_scale="range"),
                                 ("qg", "qr", "scratch"), base="cost_onset"),
    # The world, not a reading of the paper's text: its enemy's speed is left open.
    "calibrated_enemy": Reading("the enemy's speed (the calibrated world)",
                                "-1 per contact onset; the enemy at "
                                "enemy.CALIBRATED_SPEED of the robot's wheel speed",
                                dict(collision_cost="onset", enemy_mode="calibrated"), ("qg",),
                                base="cost_onset"),
}


@dataclasses.dataclass(frozen=True)
class ReadingsArgs:
  """What the study runs."""
  work: str = _arg("runs/coordination_readings", "working folder, one run per reading "
                                                 "(rerun to resume)")
  out: str = _arg(output.report_dir("coordination_readings"),
                  "folder for the summary results.json and readings.md")
  readings: tuple[str, ...] = _arg(tuple(READINGS), "readings to run, comma list of: "
                                   + ", ".join(READINGS) + f" ({DEFAULT_READING} always runs)")
  seeds: tuple[int, ...] = _arg((0, 1, 2, 3, 4), "training seeds")
  scale_steps: float = _arg(1.0, "every learning budget times this (below 1: a smoke run)")

  def __post_init__(self):
    unknown = [r for r in self.readings if r not in READINGS]
    if unknown or not self.readings:
      raise ValueError(f"unknown reading(s) {unknown}; choose from: {', '.join(READINGS)}")
    if not 0 < self.scale_steps <= 1:
      raise ValueError(f"scale_steps={self.scale_steps} must be in (0, 1]")


def train_args(args: ReadingsArgs, name: str) -> config.TrainArgs:
  """The run of reading ``name``: the default run on the paper's states, its
  five methods, no reference rows, recordings or transfer gap."""
  budgets = {}
  if args.scale_steps < 1:
    defaults = config.TrainArgs()
    budgets = {key: max(1000, int(getattr(defaults, key) * args.scale_steps))
               for key in ("qg_steps", "qr_steps", "coord_steps")}
  return config.TrainArgs(out=str(pathlib.Path(args.work) / name), seeds=args.seeds, states=("paper",),
                   reference_policies=(), gap_trials=0, sample_trials=0,
                   **budgets, **{**PAPER_SETTINGS, **READINGS[name].overrides})


def share_tables(source: config.TrainArgs, target: config.TrainArgs, job_names: tuple[str, ...]) -> None:
  """Copies the finished learning jobs ``job_names`` of ``source``'s run into
  ``target``'s (tables, curves and done marks), which then does not learn them."""
  for name in job_names:
    for seed in target.seeds:
      if jobs.table_job_done(target.out, name, seed):
        continue
      if not jobs.table_job_done(source.out, name, seed):
        raise RuntimeError(f"{name} of seed {seed} is not finished in {source.out}")
      for table in jobs.job_tables(name):
        destination = run_folder.qtable_path(target.out, table, seed)
        destination.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(run_folder.qtable_path(source.out, table, seed), destination)
      phase = run_folder.phase_dir(target.out, name, seed)
      phase.mkdir(parents=True, exist_ok=True)
      for path in (run_folder.curve_path, run_folder.done_path):  # The done mark last.
        if path(source.out, name, seed).exists():
          shutil.copy2(path(source.out, name, seed), path(target.out, name, seed))


def _row(results: dict, test: str, summary: dict, method: str) -> dict:
  entry = summary[method]
  measures = results["extra"]["collision_measures"][test].get(method, {})
  return dict(shoot_rate=entry[stats.SHOOT_RATE]["mean"],
              shoot_ci95=entry[stats.SHOOT_RATE]["ci95"],
              contact_steps_per_step=entry[stats.COLLISIONS_PER_STEP]["mean"],
              onsets_per_step=measures.get("onsets_per_step"),
              steps_to_shoot=entry[stats.STEPS_TO_SHOOT]["mean"])


def summarise(args: ReadingsArgs, name: str) -> dict:
  """A finished reading's figures from its results.json."""
  results = files.read_json(run_folder.results_path(train_args(args, name).out))
  tests = {}
  for test in ("easy", "main"):
    if test == "main":
      summary, comparisons = results["methods"], results["extra"]["comparisons"]
    elif test in results["extra"]["tables"]:
      table = results["extra"]["tables"][test]
      summary, comparisons = table["summary"], table["comparisons"]
    else:
      continue
    tests[test] = dict(methods={m: _row(results, test, summary, m) for m in summary},
                       claims=orderings.claims(summary, comparisons))
  scales = results["extra"].get("scales", {}).get("paper", {})
  return dict(reading=name, **dataclasses.asdict(READINGS[name]), tests=tests, scales=scales,
              wall_time_s=results["extra"]["wall_time_s"])


def _percent(value) -> str:
  return "n/a" if value is None else f"{value:.1f}"


def render(summaries: list[dict]) -> str:
  """readings.md: per test, a row per reading and method."""
  lines = []
  for test, title in (("easy", "From easy missions"), ("main", "From random starts")):
    lines += [f"## {title}", "",
              "| reading | setting | claims held | method | shoot % | contact steps / step | "
              "onsets / step | steps to shoot |", "|---|---|---|---|---|---|---|---|"]
    for summary in summaries:
      figures = summary["tests"].get(test)
      if figures is None:
        continue
      held = figures["claims"]["held"]
      for k, (method, row) in enumerate(figures["methods"].items()):
        lead = (f"| `{summary['reading']}` | {summary['setting']} | {held} of 5 |" if k == 0
                else "| | | |")
        steps = row.get("steps_to_shoot")
        lines.append(f"{lead} {method} | {_percent(row.get('shoot_rate'))} | "
                     f"{row.get('contact_steps_per_step', 0):.4f} | "
                     f"{(row.get('onsets_per_step') or 0):.4f} | "
                     f"{'n/a' if steps is None else f'{steps:.0f}'} |")
    lines.append("")
  return "\n".join(lines)


def _in_order(names) -> list[str]:
  """``names`` with each reading's base before it (the default first)."""
  ordered: list[str] = []

  def add(name):
    if name in ordered:
      return
    if name != DEFAULT_READING:
      add(READINGS[name].base)
    ordered.append(name)
  for name in (DEFAULT_READING, *names):
    add(name)
  return ordered


def run(args: ReadingsArgs, echo=sys.stderr) -> list[dict]:
  summaries = []
  for name in _in_order(args.readings):
    targs = train_args(args, name)
    if name != DEFAULT_READING:
      share_tables(train_args(args, READINGS[name].base), targs, READINGS[name].shares)
    print(f"coordination_readings: {name} in {targs.out}", file=echo, flush=True)
    pipeline.run(targs, echo=echo)
    summaries.append(summarise(args, name))
  text = render(summaries)
  work = pathlib.Path(args.work)
  work.mkdir(parents=True, exist_ok=True)
  for folder in (work, pathlib.Path(args.out)):
    folder.mkdir(parents=True, exist_ok=True)
    atomic.write_bytes(folder / "readings.md", text.encode())
  output.write(args.out, dict(args=dataclasses.asdict(args), readings=summaries))
  return summaries


def main(argv=None) -> int:
  args = cli.parse_preset_args(ReadingsArgs, None, config.parse_value,
                               prog="python -m mjsoccer.studies.coordination_readings",
                               description=__doc__, argv=argv)
  return cli.run_resumable("coordination_readings", lambda: run(args), out=args.work)


if __name__ == "__main__":
  raise SystemExit(main())
