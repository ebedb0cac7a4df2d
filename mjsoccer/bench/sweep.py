"""Sweep throughput: the same small sweep on 1 and 2 local workers and on a
local Ray with 2 CPUs (``python -m mjsoccer.bench --sweep``)."""

from __future__ import annotations

import importlib.util
import io
import pathlib
import tempfile
import time

from mjsoccer.sweep import config
from mjsoccer.sweep import runner

# Runs of about half a minute on the 2-core machine: big enough that a
# process's start (imports, model compile) is a small part of one.
BENCH_GRID = dict(qg_steps=20_000, qr_steps=10_000, coord_steps=10_000, eval_trials=8,
                  time_limit_steps=200, train_time_limit_steps=200, curve_interval=5_000,
                  checkpoint_interval=5_000, n_bootstrap=200, greedy_trials=0, gap_trials=0,
                  sample_trials=0, reference_policies="", easy_eval_distance=0.4)
BENCH_METHODS = ("only_qg", "sum", "learn")
SETUPS = (("local_1_worker", "local", 1), ("local_2_workers", "local", 2),
          ("ray_2_cpus", "ray", 2))


def bench_sweep(runs: int = 4, folder: str | None = None, setups=SETUPS) -> dict:
  """Runs per minute of a ``runs``-seed sweep under each setup, and the
  ratios to one local worker. Ray setups are skipped without Ray."""
  grid = ";".join(f"{k}={v}" for k, v in BENCH_GRID.items())
  results: dict = {"runs": runs, "methods": list(BENCH_METHODS), "grid": grid}
  with tempfile.TemporaryDirectory(dir=folder) as scratch:
    for name, executor, workers in setups:
      if executor == "ray" and importlib.util.find_spec("ray") is None:
        results[name] = "skipped: Ray is not installed (pip install -e '.[ray]')"
        continue
      sweep = config.SweepArgs(preset="tiny", methods=BENCH_METHODS,
                               seeds=tuple(range(runs)), run_preset="quick", grid=grid,
                               executor=executor, workers=workers,
                               out=str(pathlib.Path(scratch) / name))
      start = time.monotonic()
      runner.run(sweep, echo=io.StringIO())
      seconds = time.monotonic() - start
      results[name] = dict(seconds=round(seconds, 1),
                           runs_per_min=round(60 * runs / seconds, 2))
  base = results.get("local_1_worker")
  if isinstance(base, dict):
    for name, _, _ in setups:
      if isinstance(results.get(name), dict):
        results[name]["speedup_over_1_worker"] = round(
            results[name]["runs_per_min"] / base["runs_per_min"], 2)
  return results
