"""The paper's five claims about Table 1, checked on one of our tables.

From the paper's Table 1 and section 7:

1. ``learn`` is best or tied: on every metric no method is better than it
   (paired 95 % intervals of ``learn`` minus each);
2. ``learn`` is better than ``scratch``: better on at least one metric and
   worse on none (the same intervals);
3. ``only_qg`` collides most (point estimates, among the paper's methods);
4. ``sum`` shoots least;
5. ``switch`` is slowest to shoot.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from mjsoccer import stats

LEARN, SCRATCH, ONLY_QG, SUM, SWITCH = "learn", "scratch", "only_qg", "sum", "switch"
PAPER_METHODS = (ONLY_QG, SUM, SWITCH, LEARN)
CLAIMS = ("learn_best_or_tied", "learn_beats_scratch", "only_qg_collides_most",
          "sum_shoots_least", "switch_slowest")


def _outcome(entry: Mapping[str, Any], metric: str) -> str:
  return stats.PairedDifference.from_dict(metric, entry).outcome


def _extreme(summary, metric: str, method: str, highest: bool) -> bool | None:
  """Whether ``method``'s point estimate is the (tied) highest or lowest of
  the paper's methods; None where one is missing or undefined."""
  values = {m: summary.get(m, {}).get(metric, {}).get("mean") for m in PAPER_METHODS}
  if any(v is None for v in values.values()):
    return None
  target = max(values.values()) if highest else min(values.values())
  return values[method] == target


def claims(summary: Mapping[str, Any], comparisons: Mapping[str, Any] | None) -> dict:
  """``{claim: True, False or None}`` (None: not decidable on this table,
  e.g. a method missing or no goal to time), and ``held``: how many hold."""
  versus = (comparisons or {}).get("versus", {}) if (
      (comparisons or {}).get("reference") == LEARN) else {}
  result: dict[str, Any] = dict.fromkeys(CLAIMS)
  if versus:
    outcomes = [_outcome(by_metric[metric], metric)
                for by_metric in versus.values() for metric in stats.METRICS]
    result["learn_best_or_tied"] = None if "undefined" in outcomes else "worse" not in outcomes
  if SCRATCH in versus:
    against = [_outcome(versus[SCRATCH][metric], metric) for metric in stats.METRICS]
    defined = [o for o in against if o != "undefined"]
    result["learn_beats_scratch"] = (None if not defined else
                                     "better" in defined and "worse" not in defined)
  result["only_qg_collides_most"] = _extreme(summary, stats.COLLISIONS_PER_STEP, ONLY_QG, True)
  result["sum_shoots_least"] = _extreme(summary, stats.SHOOT_RATE, SUM, False)
  result["switch_slowest"] = _extreme(summary, stats.STEPS_TO_SHOOT, SWITCH, True)
  result["held"] = sum(result[c] is True for c in CLAIMS)
  return result
