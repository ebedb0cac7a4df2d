"""results.json: its format, the check of its method rows, and the paired
comparisons it carries (`stats.paired_differences`). Written atomically."""

from __future__ import annotations

import dataclasses
import json
import os
import pathlib
from collections.abc import Mapping
from collections.abc import Sequence
from typing import Any

import numpy as np

from mjsoccer import atomic
from mjsoccer import stats

# Table 1: (shoot rate %, collisions / step, steps to shoot).
PAPER_TABLE_1 = {"only_qg": (46.7, 0.0232, 286.9),
                 "sum": (33.2, 0.0129, 231.2),
                 "switch": (39.2, 0.0102, 414.4),
                 "learn": (46.7, 0.0042, 128.3)}
REFERENCE = "learn"
ABLATION = "scratch"
METRIC_DEFINITIONS = (
    "Each figure is pooled over all evaluation trials of all training seeds: "
    "shoot rate is the percentage of trials that ended with a goal, "
    "collisions per step is the total number of control steps in which robot "
    "and enemy touched divided by the total number of control steps (a ratio "
    "estimator), and steps to shoot is the mean length, in control steps, of "
    "the trials that ended with a goal.")
RESULTS_FORMAT = "mjsoccer-results"
RESULTS_FORMAT_VERSION = 1


def _json_default(value: Any) -> Any:
  if isinstance(value, np.generic):
    return value.item()
  if isinstance(value, np.ndarray):
    return value.tolist()
  if isinstance(value, os.PathLike):
    return os.fspath(value)
  if dataclasses.is_dataclass(value) and not isinstance(value, type):
    return dataclasses.asdict(value)
  raise TypeError(f"{type(value).__name__} {value!r} is not JSON; pass plain "
                  "numbers, strings, lists or dicts")


def method_entry(results: Mapping[str, Any], test: str, method: str) -> dict | None:
  """``method``'s summary entry for test ``test`` of a results.json: the main
  test's in ``methods``, another's in ``extra.tables[test].summary``; None if absent."""
  if test == "main":
    return results["methods"].get(method)
  return results["extra"]["tables"].get(test, {}).get("summary", {}).get(method)


def check_summary(summary: Mapping[str, Mapping[str, Any]]) -> None:
  required = (*stats.METRICS, "n_trials", "n_seeds")
  for method, entry in summary.items():
    missing = [key for key in required if key not in entry]
    if missing:
      raise ValueError(f"summary of {method!r} lacks {', '.join(missing)}; "
                       "build it with stats.summarise")


def write_results_json(path: str | os.PathLike,
                       summary: Mapping[str, Mapping[str, Any]], *,
                       args: Mapping[str, Any], versions: Mapping[str, Any],
                       extra: Mapping[str, Any]) -> pathlib.Path:
  """results.json: every method's metrics (mean, ci95), counts and context."""
  check_summary(summary)
  document = {
      "format": RESULTS_FORMAT,
      "format_version": RESULTS_FORMAT_VERSION,
      "methods": dict(summary),
      "metric_definitions": METRIC_DEFINITIONS,
      "intervals": stats.INTERVALS_PARAGRAPH,
      "paper_table_1": {method: dict(zip(stats.METRICS, row))
                        for method, row in PAPER_TABLE_1.items()},
      "args": dict(args),
      "versions": dict(versions),
      "extra": dict(extra),
  }
  text = json.dumps(document, indent=2, allow_nan=False, default=_json_default)
  return atomic.write_bytes(path, (text + "\n").encode())


# Paired comparisons.

def comparisons(trials_by_method: Mapping[str, stats.TrialsBySeed],
                reference: str = REFERENCE,
                others: Sequence[str] | None = None, *,
                n_bootstrap: int = stats.DEFAULT_N_BOOTSTRAP,
                seed: int = stats.DEFAULT_BOOTSTRAP_SEED) -> dict[str, Any]:
  """Paired differences reference - other for every metric (JSON types).

  Returns ``{"reference", "n_bootstrap", "seed", "versus": {other: {metric:
  {"difference", "ci95", "outcome"}}}}``; `others` defaults to every other
  method. "outcome" is the reference against the other: "better", "worse",
  "tied" (the CI includes 0) or "undefined".
  """
  if reference not in trials_by_method:
    raise ValueError(f"unknown reference method {reference!r}; choose one "
                     f"of: {', '.join(trials_by_method)}")
  if others is None:
    others = [m for m in trials_by_method if m != reference]
  unknown = [m for m in others if m not in trials_by_method]
  if unknown:
    raise ValueError(f"unknown methods {unknown}; choose from: "
                     f"{', '.join(trials_by_method)}")
  versus = {}
  for other in others:
    differences = stats.paired_differences(
        trials_by_method[reference], trials_by_method[other],
        n_bootstrap=n_bootstrap, seed=seed)
    versus[other] = {m: d.as_dict() for m, d in differences.items()}
  return {"reference": reference, "n_bootstrap": int(n_bootstrap),
          "seed": int(seed), "versus": versus}
