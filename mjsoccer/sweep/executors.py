"""Where a sweep's runs execute: local worker processes, or Ray tasks.

Both call `execute_run` on a run's `TrainArgs` (as JSON) in a fresh process
that builds its own simulators; the run writes only into its own folder, so
executors differ in where and how many at once, never in what a run computes.
"""

from __future__ import annotations

import concurrent.futures
import pathlib
from collections.abc import Callable
from collections.abc import Sequence

from mjsoccer.sweep.grid import RunSpec
from mjsoccer.training import config as train_config

RUN_LOG = "run.log"

OnDone = Callable[[RunSpec, dict], None]


def execute_run(args_json: dict, kind: str = "train") -> dict:
  """Runs (or resumes) one run of a sweep (a training run, or with ``kind``
  "deeprl" a deep-RL agent's); returns what the sweep records of it.

  Its progress goes to ``<out>/run.log``. A pure function of ``args_json``:
  everything it writes is under ``args_json["out"]``.
  """
  out = pathlib.Path(args_json["out"])
  out.mkdir(parents=True, exist_ok=True)
  with open(out / RUN_LOG, "a", encoding="utf-8") as log:
    if kind == "deeprl":
      from mjsoccer.deeprl import __main__ as deeprl
      from mjsoccer.deeprl.config import DeepArgs
      deeprl.run(DeepArgs.from_json(args_json), echo=log)
    else:
      from mjsoccer.deeprl.config import taught_runner
      from mjsoccer.training import pipeline  # In the worker: MuJoCo loads there.
      train_args = train_config.TrainArgs.from_json(args_json)
      pipeline.run(train_args, echo=log, taught_runner=taught_runner(train_args))
  return dict(out=str(out))


class _Failures:
  """The runs that failed, reported together once the others have ended."""

  def __init__(self):
    self.lines: list[str] = []

  def done(self, spec: RunSpec, result_of: Callable[[], dict], on_done: OnDone) -> None:
    """``on_done`` with the run's result, or the run noted as failed."""
    try:
      on_done(spec, result_of())
    except Exception as error:  # Report it with its run; let the rest finish.
      self.lines.append(
          f"{spec.run_id}: {error} (its log: {pathlib.Path(spec.args.out) / RUN_LOG})")

  def raise_any(self) -> None:
    if self.lines:
      raise RuntimeError("runs failed:\n  " + "\n  ".join(self.lines))


def run_local(specs: Sequence[RunSpec], workers: int, on_done: OnDone) -> None:
  """Runs ``specs`` in ``workers`` spawned processes; ``on_done`` as each ends.

  A failed run raises here after the others already running have ended; an
  interruption stops them all (each resumes from its last checkpoint).
  """
  if not specs:
    return
  from mjsoccer.training import scheduler
  pool = scheduler.worker_pool(workers)
  futures = {pool.submit(execute_run, spec.args.to_json(), spec.kind): spec for spec in specs}
  try:
    failures = _Failures()
    for future in concurrent.futures.as_completed(futures):
      failures.done(futures[future], future.result, on_done)
    failures.raise_any()
  except BaseException:
    scheduler.stop_workers(pool)  # Each run resumes from its last checkpoint.
    raise
  finally:
    pool.shutdown(wait=True, cancel_futures=True)


def import_ray():
  """Ray, or an error that says how to install it."""
  try:
    import ray
  except ImportError as error:
    raise RuntimeError("--executor ray needs Ray, an optional extra: pip install -e "
                       "'.[ray]' (or run with --executor local)") from error
  return ray


def run_ray(specs: Sequence[RunSpec], workers: int, on_done: OnDone,
            address: str | None = None) -> None:
  """Runs ``specs`` as Ray tasks of one CPU each, on the cluster at
  ``address`` or on a local Ray with ``workers`` CPUs.

  On a cluster the sweep folder must be one every node writes to (a shared
  filesystem): each task writes its run's folder where it runs.
  """
  if not specs:
    return
  ray = import_ray()
  started_here = not ray.is_initialized()
  if started_here:
    if address:
      ray.init(address=address, log_to_driver=False)
    else:
      ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False)
  pending: dict = {}
  try:
    remote = ray.remote(num_cpus=1, max_retries=0)(execute_run)
    pending = {remote.remote(spec.args.to_json(), spec.kind): spec for spec in specs}
    failures = _Failures()
    while pending:
      (ready,), _ = ray.wait(list(pending), num_returns=1)
      failures.done(pending.pop(ready), lambda ref=ready: ray.get(ref), on_done)
    failures.raise_any()
  except BaseException:
    for ref in pending:  # Each run resumes from its last checkpoint.
      ray.cancel(ref, force=True)
    raise
  finally:
    if started_here:
      ray.shutdown()
