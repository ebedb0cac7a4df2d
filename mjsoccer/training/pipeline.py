"""The whole reproduction: learn, coordinate, evaluate, report.

Jobs run in worker processes as soon as what they need exists:

  qg/seed, qr/seed -> learn/seed, scratch/seed -> eval/method/seed -> report
                                                  -> samples/method -^

Each state design of ``--states`` beyond the paper's adds its own jobs
(``qg@design`` -> ``learn@design``, ... -> ``eval/<method>@design``); Q^r is
shared. Every job is a resumable function of (args, seed) that writes only
under `args.out`; a finished job leaves a marker and is skipped on a rerun.
"""

from __future__ import annotations

import dataclasses
import pathlib
import sys
import time

from mjsoccer import files
from mjsoccer import wall_time
from mjsoccer.training.config import TrainArgs
from mjsoccer.training.results import write_report
from mjsoccer.training.scheduler import check_resumable
from mjsoccer.training.scheduler import plan
from mjsoccer.training.scheduler import run_jobs


def with_default_out(args: TrainArgs) -> TrainArgs:
  """``args`` with its folder: ``--out``, or runs/<the arguments' own name>,
  which the same command finds again."""
  if args.out is not None:
    return args
  return dataclasses.replace(args, out=str(pathlib.Path("runs") / args.run_name()))


def run(args: TrainArgs, echo=sys.stderr, taught_runner=None) -> dict:
  """Runs (or resumes) the whole reproduction; returns the summary.
  ``taught_runner``: the deep agents' jobs of taught designs
  (`scheduler.run_jobs`), where ``--states`` has one."""
  args = with_default_out(args)
  out = pathlib.Path(args.out)
  start = time.monotonic()
  with files.RunLock(out):
    resumed = (out / "args.json").exists()
    check_resumable(args)
    with wall_time.InvocationClock(out) as clock:  # Every invocation, resumes included.
      print(f"mjsoccer: resuming the run in {out} (what is done is kept)" if resumed
            else f"mjsoccer: writing to {out}", file=echo)
      run_jobs(args, plan(args), echo, taught_runner)
      summary = write_report(args, clock.summary(outcome="finished"), echo)  # Its last step.
  print(f"mjsoccer: results in {out / 'results.md'} ({time.monotonic() - start:.0f} s "
        "this invocation)", file=echo)
  return summary
