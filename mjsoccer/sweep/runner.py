"""Runs a sweep: the pending runs through an executor, then its tables."""

from __future__ import annotations

import dataclasses
import pathlib
import sys
import time

from mjsoccer import atomic
from mjsoccer import files
from mjsoccer import run_folder
from mjsoccer.sweep import executors
from mjsoccer.sweep import grid
from mjsoccer.sweep import table
from mjsoccer.sweep.config import RESUMABLE_DIFFERENCES
from mjsoccer.sweep.config import SweepArgs

SWEEP_FILE = "sweep.json"
# Arguments that may differ between a sweep and its resumption: where and how
# many at once, never what a run computes.


def finished(spec: grid.RunSpec) -> bool:
  """Whether the run has its results (its own folder's args.json guards the rest)."""
  return run_folder.results_path(spec.args.out).exists()


def started(spec: grid.RunSpec) -> bool:
  """Whether the run was begun before: its folder holds its arguments."""
  return (pathlib.Path(spec.args.out) / "args.json").exists()


def _check_resumable(sweep: SweepArgs) -> None:
  files.check_resumable(pathlib.Path(sweep.out) / SWEEP_FILE, sweep.to_json(),
                        RESUMABLE_DIFFERENCES, "a sweep",
                        defaults=SweepArgs().to_json())


def write_tables(sweep: SweepArgs, specs) -> dict:
  """results.md, results.json and the shoot-vs-collisions plots of the finished runs."""
  out = pathlib.Path(sweep.out)
  methods = (sweep.methods if sweep.kind == "train"
             else tuple(dict.fromkeys(s.args.row for s in specs)))  # A deeprl sweep: its agents.
  rows, distributions = table.rows(specs, methods)
  n_finished = sum(finished(s) for s in specs)
  plots = [f"shoot_vs_collisions_{test}.png" for test in table.TESTS
           if table.plot(out / f"shoot_vs_collisions_{test}.png", rows, test)]
  summary = dict(sweep=sweep.to_json(), runs=len(specs), finished=n_finished,
                 distributions=distributions, rows=[r.to_json() for r in rows], plots=plots,
                 run_folders={s.run_id: str(pathlib.Path(s.args.out).relative_to(out))
                              for s in specs})
  files.write_json_atomic(run_folder.results_path(out), summary)
  atomic.write_bytes(out / "results.md", table.markdown(
      sweep.to_json(), rows, distributions, len(specs), n_finished).encode("utf-8"))
  return summary


def with_default_out(sweep: SweepArgs) -> SweepArgs:
  """``sweep`` with its folder: ``--out``, or sweeps/<the arguments' own name>,
  which the same command finds again."""
  if sweep.out is not None:
    return sweep
  return dataclasses.replace(sweep, out=str(pathlib.Path("sweeps") / sweep.sweep_name()))


def run(sweep: SweepArgs, echo=sys.stderr) -> dict:
  """Runs (or resumes) the sweep; returns its summary."""
  sweep = with_default_out(sweep)
  # Absolute, so that a run finds its folder from any worker's directory (Ray's).
  sweep = dataclasses.replace(sweep, out=str(pathlib.Path(sweep.out).resolve()))
  out = pathlib.Path(sweep.out)
  start = time.monotonic()
  with files.RunLock(out):
    _check_resumable(sweep)
    specs = grid.expand(sweep)
    pending = [s for s in specs if not finished(s)]
    begun = sum(started(s) for s in pending)
    print(f"mjsoccer.sweep: {len(specs)} runs in {grid.runs_dir(out)}, {len(specs) - len(pending)} "
          f"finished before; {len(pending)} to run with the {sweep.executor} executor, "
          f"{sweep.workers} at once" + (f" ({begun} of them resume where they stopped)"
                                        if begun else ""), file=echo)
    count = [len(specs) - len(pending)]

    def on_done(spec, result):
      count[0] += 1
      print(f"done: {spec.run_id} ({count[0]}/{len(specs)}, "
            f"{time.monotonic() - start:.0f} s)", file=echo, flush=True)
      write_tables(sweep, specs)

    if sweep.executor == "ray":
      executors.run_ray(pending, sweep.workers, on_done, address=sweep.address)
    else:
      executors.run_local(pending, sweep.workers, on_done)
    summary = write_tables(sweep, specs)
  print(f"mjsoccer.sweep: results in {out / 'results.md'} ({time.monotonic() - start:.0f} s "
        "this invocation)", file=echo)
  return summary
