"""A sweep's results: per enemy, grid point and method, 95% CIs across seeds."""

from __future__ import annotations

import dataclasses
import io
import json
import re
from collections.abc import Sequence

import numpy as np

from mjsoccer import atomic
from mjsoccer import files
from mjsoccer import run_folder
from mjsoccer import stats as train_stats
from mjsoccer.stats import seed_interval
from mjsoccer.sweep.grid import RunSpec
from mjsoccer.training import evaluation
from mjsoccer.training import results_json
from mjsoccer.training import results_md

TESTS = evaluation.TESTS  # A run's tests, in the order tables list them.
METRICS = train_stats.METRICS


RANGES = {train_stats.SHOOT_RATE: (0.0, 100.0), train_stats.COLLISIONS_PER_STEP: (0.0, None),
          train_stats.STEPS_TO_SHOOT: (0.0, None)}
"""Where each metric can lie: an interval is clipped to it."""


def _per_seed(results: dict, test: str, method: str, seed: int) -> dict | None:
  entry = results_json.method_entry(results, test, method)
  return None if entry is None else entry["per_seed"].get(str(seed))


def _distribution(results: dict, test: str) -> str | None:
  if test == "main":
    from mjsoccer.training import results as run_results
    return run_results.distribution_text(results["args"].get("eval_mission_distance"))
  return results["extra"]["tables"].get(test, {}).get("distribution")


@dataclasses.dataclass(frozen=True)
class Row:
  """One method at one enemy and grid point, pooled over the seeds that ran."""
  test: str
  enemy: str
  point: tuple
  method: str
  metrics: dict  # metric -> seed_interval
  training_steps: float | None  # Mean over seeds.
  training_wall_s: float | None

  def to_json(self) -> dict:
    return dict(test=self.test, enemy=self.enemy, point=dict(self.point), method=self.method,
                metrics=self.metrics, training_steps=self.training_steps,
                training_wall_s=self.training_wall_s)


def rows(specs: Sequence[RunSpec], methods: Sequence[str]) -> tuple[list[Row], dict]:
  """The table's rows from the finished runs among ``specs``, and each test's
  start distribution."""
  finished = {}
  for spec in specs:
    path = run_folder.results_path(spec.args.out)
    if path.exists():
      finished[spec] = files.read_json(path)
  groups: dict = {}
  for spec in finished:
    groups.setdefault(spec.group, []).append(spec)
  out, distributions = [], {}
  for test in TESTS:
    for (enemy, point), members in groups.items():
      for method in methods:
        per_seed = [(s, _per_seed(finished[s], test, method, s.seed)) for s in members]
        per_seed = [(s, v) for s, v in per_seed if v is not None]
        if not per_seed:
          continue
        distributions.setdefault(test, _distribution(finished[per_seed[0][0]], test))
        costs = [finished[s]["extra"].get("training_cost", {}).get(method, {}).get(str(s.seed))
                 for s, _ in per_seed]
        steps = [c["steps"] for c in costs if c]
        walls = [c["wall_s"] for c in costs if c and c.get("wall_s") is not None]
        out.append(Row(test, enemy, point, method,
                       {m: seed_interval([v[m] for _, v in per_seed], RANGES[m])
                        for m in METRICS},
                       float(np.mean(steps)) if steps else None,
                       float(np.mean(walls)) if walls else None))
  return out, distributions


def _cell(interval: dict, metric: str) -> str:
  """Mean [interval], written as Table 1's reports write them."""
  return (f"{results_md.format_value(metric, interval['mean'])} "
          f"{results_md.format_interval(metric, interval['ci95'])}").strip()


def _point_text(point: tuple) -> str:
  return ", ".join(f"{k}={v}" for k, v in point) or "—"


def _smoke_banner(sweep_json: dict) -> list[str]:
  """The banner of a sweep whose runs are smoke runs (the quick preset, or
  fewer test trials than a verdict needs, in its grid)."""
  counts = [int(n) for key in ("eval_trials", "test_trials")
            for values in re.findall(rf"\b{key}=([\d,]+)", sweep_json.get("grid", ""))
            for n in values.split(",") if n]
  trials = min(counts) if counts else None
  if sweep_json.get("kind") == "deeprl" and trials is None:
    return []
  return results_md.smoke_banner(dict(
      preset=sweep_json.get("run_preset"), eval_trials=trials, seeds=sweep_json.get("seeds", ())))


def markdown(sweep_json: dict, table_rows: Sequence[Row], distributions: dict,
             n_runs: int, n_finished: int) -> str:
  """results.md of a sweep."""
  lines = ["# Sweep results", "", *_smoke_banner(sweep_json),
           f"{n_finished} of {n_runs} runs finished. Each run trains one seed and tests "
           "every method on the same placements; a cell is the mean over seeds with a "
           "Student-t 95% interval across seeds (none with one seed; clipped to the "
           "metric's range). Training cost: the "
           "control steps and wall seconds of learning the tables a method uses (its own, "
           "and Q^g and Q^r where it is built or started from them), mean per seed.", ""]
  swept = any(row.point for row in table_rows)
  for test in TESTS:
    mine = [r for r in table_rows if r.test == test]
    if not mine:
      continue
    lines += [f"## {'The main test' if test == 'main' else 'The easy-mission test'}", "",
              f"Trials: {distributions.get(test)}.", ""]
    header = ["enemy"] + (["grid point"] if swept else []) + [
        "method", "seeds", "shoot rate (%)", "collisions / step", "steps to shoot",
        "training steps", "training wall (s)"]
    lines += ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    order = {m: i for i, m in enumerate(results_md.METHOD_ORDER)}
    for row in sorted(mine, key=lambda r: (r.enemy, r.point, order.get(r.method, 99))):
      cells = [row.enemy] + ([_point_text(row.point)] if swept else []) + [
          f"`{row.method}`", str(row.metrics[train_stats.SHOOT_RATE]["n"])] + [
          _cell(row.metrics[m], m) for m in METRICS] + [
          "—" if row.training_steps is None else f"{row.training_steps:,.0f}",
          "—" if row.training_wall_s is None else f"{row.training_wall_s:,.0f}"]
      lines.append("| " + " | ".join(cells) + " |")
    lines.append("")
  lines += ["## Sweep arguments", "", "```json", json.dumps(sweep_json, indent=2), "```", ""]
  return "\n".join(lines)


def plot(path, table_rows: Sequence[Row], test: str) -> bool:
  """Shooting rate against collisions per step: one panel per (enemy, grid
  point), one point per method with the seeds' 95% intervals, the methods'
  legend outside the panels; False if nothing to plot."""
  from matplotlib.figure import Figure
  mine = [r for r in table_rows if r.test == test
          and r.metrics[train_stats.SHOOT_RATE]["mean"] is not None
          and r.metrics[train_stats.COLLISIONS_PER_STEP]["mean"] is not None]
  if not mine:
    return False
  groups = sorted({(r.enemy, r.point) for r in mine})
  methods = [m for m in results_md.METHOD_ORDER if any(r.method == m for r in mine)]
  markers = "osD^vP*Xph"
  figure = Figure(figsize=(3.6 * len(groups) + 1.8, 4.2))
  panels = figure.subplots(1, len(groups), sharey=True, squeeze=False)[0]
  for panel, group in zip(panels, groups):
    for k, method in enumerate(methods):
      row = next((r for r in mine if (r.enemy, r.point) == group and r.method == method), None)
      if row is None:
        continue
      shoot, coll = (row.metrics[m] for m in (train_stats.SHOOT_RATE,
                                             train_stats.COLLISIONS_PER_STEP))

      def error(interval):
        low, high = interval["ci95"]
        return None if low is None else [[interval["mean"] - low], [high - interval["mean"]]]
      panel.errorbar(coll["mean"], shoot["mean"], xerr=error(coll), yerr=error(shoot),
                     fmt=markers[k % len(markers)], color=f"C{k % 10}", capsize=3,
                     label=method)
    panel.set_title(f"enemy: {group[0]}" + (f"\n{_point_text(group[1])}" if group[1] else ""),
                    fontsize=9)
    panel.set_xlabel("collisions per step (contact steps)", fontsize=8)
    panel.grid(alpha=0.3)
  panels[0].set_ylabel("shoot rate (%)")
  handles: dict = {}
  for panel in panels:
    for handle, label in zip(*panel.get_legend_handles_labels()):
      handles.setdefault(label, handle)
  figure.legend([handles[m] for m in methods if m in handles],
                [m for m in methods if m in handles], loc="center right", fontsize=8,
                frameon=False)
  figure.suptitle("Shooting against collisions: " + ("the main test" if test == "main"
                                                      else "the easy-mission test"), fontsize=10)
  figure.tight_layout(rect=(0, 0, 1 - 1.4 / (3.6 * len(groups) + 1.8), 1))
  buffer = io.BytesIO()
  figure.savefig(buffer, format="png", dpi=120)
  atomic.write_bytes(path, buffer.getvalue())
  return True
