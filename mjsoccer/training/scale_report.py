"""The run's scale report: on what scale its Q^g and Q^r stand, and which of
them eq. 10's ``sum`` and ``learn``'s Q^c follow (`mjsoccer.learners.scales`).

Per state design and training seed:

* each learned table's value range over the states it visited while it
  learned (the visits saved with it);
* ``sum``: over the (s^g, s^r) pairs it decided in during each test where the
  enemy is seen and Q^r's values differ, how often its greedy action is one
  of Q^r's best and how often one of Q^g's (its values as the run combined
  them: Q^r times ``qr_factor``, 1 unless ``--coord-scale``);
* ``learn``: the same over the product states its Q^c visited while it
  learned, for its initial table (eq. 12) and its learned one; ``scratch``'s
  learned table beside it.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from mjsoccer import run_folder
from mjsoccer.learners import coordination
from mjsoccer.learners import qtable_io
from mjsoccer.learners import scales
from mjsoccer.learners.decisions import with_design
from mjsoccer.perception import states
from mjsoccer.training import evaluation
from mjsoccer.training.config import TrainArgs

SUM_METHOD = "sum"
LEARN_METHOD = "learn"
SCRATCH_METHOD = "scratch"


def _load(args: TrainArgs, name: str, seed: int) -> qtable_io.LoadedQTable | None:
  path = run_folder.qtable_path(args.out, name, seed)
  return qtable_io.load_qtable(path) if path.exists() else None


def _sum_shares(args: TrainArgs, design: str, seed: int, q_g: np.ndarray,
                q_r: np.ndarray, q_r_used: np.ndarray) -> dict:
  """``sum``'s shares over the pairs it decided in, per test set (its values
  Q^g + ``q_r_used``, Q^r as the run combined it)."""
  shares = {}
  for test in evaluation.tests_run(args):
    path = evaluation.decisions_path(
        run_folder.eval_path(args.out, with_design(SUM_METHOD, design), seed, test))
    if not path.exists():
      continue
    with np.load(path) as saved:
      g, r = np.nonzero(saved["pairs"])
    shares[test] = scales.pair_shares(lambda g, r: q_g[g] + q_r_used[r], q_g, q_r, g, r)  # eq. 10
  return shares


def _table_shares(q_c: np.ndarray, q_g: np.ndarray, q_r: np.ndarray, visits: np.ndarray,
                  size: int) -> dict:
  """A Q^c table's shares over the informative product states it visited."""
  index, g, r = scales.combined_pairs(visits, size)
  keep = scales.informative_pairs(q_r, r)
  return scales.greedy_shares(q_c[index[keep]], q_g[g[keep]], q_r[r[keep]])


def _seed_entry(args: TrainArgs, design: str, seed: int) -> dict | None:
  loaded_g = _load(args, with_design("qg", design), seed)
  loaded_r = _load(args, "qr", seed)
  if loaded_g is None or loaded_r is None:
    return None
  q_g, q_r = loaded_g.values, loaded_r.values
  entry: dict[str, Any] = dict(qg=scales.value_range(q_g, loaded_g.visits),
                               qr=scales.value_range(q_r, loaded_r.visits))
  # Q^r as eq. 10 and eq. 12 combined it (on Q^g's scale under --coord-scale).
  factor = scales.goal_scale_factor(q_g, loaded_g.visits, q_r, loaded_r.visits, args.coord_scale)
  q_r_used = q_r * factor
  entry["qr_factor"] = factor
  if SUM_METHOD in args.methods:
    entry["sum"] = _sum_shares(args, design, seed, q_g, q_r, q_r_used)
  size = len(q_g) // states.N_STATES_G
  for method in (LEARN_METHOD, SCRATCH_METHOD):
    loaded = _load(args, with_design(method, design), seed) if method in args.methods else None
    if loaded is None:
      continue
    visits = loaded.visits
    learned = dict(range=scales.value_range(loaded.values, visits))
    if visits is not None:
      learned["shares"] = _table_shares(loaded.values, q_g, q_r, visits, size)
    if method == LEARN_METHOD:
      start = coordination.learn_initial_table(q_g, q_r_used)  # Eq. 12: where it began.
      learned["start"] = dict(range=scales.value_range(start, visits))
      if visits is not None:
        learned["start"]["shares"] = _table_shares(start, q_g, q_r, visits, size)
    entry[method] = learned
  return entry


def measure(args: TrainArgs) -> dict:
  """``{design: {seed: entry}}`` of the run's tables (seeds whose Q^g or Q^r
  is missing are left out); entries as the module says."""
  report = {}
  for design in args.states:
    seeds = {seed: _seed_entry(args, design, seed) for seed in args.seeds}
    report[design] = {str(seed): entry for seed, entry in seeds.items() if entry is not None}
  return report


def _span(values: list) -> str:
  values = [v for v in values if v is not None]
  if not values:
    return "n/a"
  low, high = min(values), max(values)
  return f"{low:.3g}" if low == high else f"{low:.3g} to {high:.3g}"


def _percent_span(values: list) -> str:
  values = [v for v in values if v is not None]
  if not values:
    return "n/a"
  low, high = 100 * min(values), 100 * max(values)
  return f"{low:.0f}" if round(low) == round(high) else f"{low:.0f}-{high:.0f}"


def _figure(entry: Mapping[str, Any], path: tuple[str, ...]):
  """``entry[path[0]][path[1]]...``, None where a key is missing."""
  value: Any = entry
  for key in path:
    value = value.get(key) if isinstance(value, Mapping) else None
  return value


def markdown(report: Mapping[str, Mapping[str, Any]]) -> list[str]:
  """results.md's section: per design, each figure's range over the seeds."""
  if not any(report.values()):
    return []
  lines = ["## The tables' scales: which table eq. 10 and learn follow", "",
           "Each table over the states it visited while it learned (counts saved with it): "
           "the median over those states of max_a |Q(s, a)|, and its least and greatest "
           "value. Then, over the (s^g, s^r) pairs where the enemy is seen and Q^r's values "
           "differ, how often a policy's greedy action is one of Q^r's best and how often "
           "one of Q^g's (ties shared out): `sum` over the pairs it decided in during each "
           "test, `learn` over the product states it visited, as eq. 12 started it and as "
           "it ended. Ranges over the training seeds.", ""]
  for design, seeds in report.items():
    entries = list(seeds.values())
    if not entries:
      continue

    def figures(path, entries=entries):
      return [_figure(entry, path) for entry in entries]

    ranges = [(label, [_span(figures(path + (key,)))
                       for key in ("states", "median_largest", "min", "max")])
              for label, path in (("Q^g", ("qg",)), ("Q^r", ("qr",)),
                                  ("learn, eq. 12's start", ("learn", "start", "range")),
                                  ("learn, learned", ("learn", "range")),
                                  ("scratch, learned", ("scratch", "range")))]
    tests = sorted({t for e in entries for t in (e.get("sum") or {})})
    paths = [(f"sum, {test} test", ("sum", test)) for test in tests]
    paths += [("learn, eq. 12's start", ("learn", "start", "shares")),
              ("learn, learned", ("learn", "shares")),
              ("scratch, learned", ("scratch", "shares"))]
    shares = [(label, [_span(figures(path + ("states",))), _percent_span(figures(path + ("qr",))),
                       _percent_span(figures(path + ("qg",)))]) for label, path in paths]
    ranges = [(label, cells) for label, cells in ranges if set(cells) != {"n/a"}]
    shares = [(label, cells) for label, cells in shares if set(cells) != {"n/a"}]
    lines.append(f"State design `{design}`, {len(entries)} seed{'s' if len(entries) != 1 else ''}:")
    lines.append("")
    if not ranges and not shares:
      lines += ["Its tables were saved without visit counts (a run of an older version): "
                "nothing to report.", ""]
      continue
    if ranges:
      lines += ["| table | states visited | median max abs Q | least | greatest |",
                "|---|---|---|---|---|"]
      lines += [f"| {label} | {' | '.join(cells)} |" for label, cells in ranges]
      lines.append("")
    if shares:
      lines += ["| policy | informative pairs | greedy is Q^r's best (%) | "
                "greedy is Q^g's best (%) |", "|---|---|---|---|"]
      lines += [f"| {label} | {' | '.join(cells)} |" for label, cells in shares]
      lines.append("")
  return lines
