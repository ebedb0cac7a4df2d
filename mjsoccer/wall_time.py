"""A run folder's wall time, over every invocation that worked on it.

`InvocationClock` keeps ``<out>/wall_time.json`` up to date while a command
runs (every ``interval_s`` and at its end, whether it finished, was
interrupted or failed), so a run resumed after Ctrl-C or kill -9 lists each
invocation and their total::

  {"invocations": [{"started": "...", "seconds": 812.4, "outcome": "interrupted"},
                   {"started": "...", "seconds": 1190.0, "outcome": "finished"}],
   "total_s": 2002.4}

A killed invocation keeps what its last update wrote, at most
``UPDATE_INTERVAL_S`` short of its time; the next invocation lists it as
"killed".
"""

from __future__ import annotations

import pathlib
import threading
import time

from mjsoccer import files
from mjsoccer import run_folder

UPDATE_INTERVAL_S = 5.0
KILLED = "killed (counted to its last update)"


def read(out) -> dict:
  """The folder's wall_time.json in the listed layout (empty if none yet).

  The older layout ({"seconds", "invocations": count}) becomes one entry."""
  path = run_folder.wall_time_path(out)
  if not path.exists():
    return dict(invocations=[], total_s=0.0)
  saved = files.read_json(path)
  if isinstance(saved.get("invocations"), int):
    saved = dict(invocations=[dict(started=None, seconds=round(saved["seconds"], 1),
                                   outcome=f"{saved['invocations']} invocation(s), "
                                           "recorded before invocations were listed")])
  saved["total_s"] = round(sum(i["seconds"] for i in saved["invocations"]), 1)
  return saved


class InvocationClock:
  """Counts this invocation into ``<out>/wall_time.json`` (a context manager)."""

  def __init__(self, out, interval_s: float = UPDATE_INTERVAL_S, clock=time.monotonic):
    self.out = pathlib.Path(out)
    self.interval_s, self.clock = interval_s, clock
    self._lock = threading.Lock()
    self._stop = threading.Event()
    self._thread: threading.Thread | None = None

  def __enter__(self) -> InvocationClock:
    self.out.mkdir(parents=True, exist_ok=True)
    self._saved = read(self.out)
    for invocation in self._saved["invocations"]:  # Still "running": it never ended.
      if invocation["outcome"] == "running":
        invocation["outcome"] = KILLED
    self._earlier_s = self._saved["total_s"]
    self._entry = dict(started=time.strftime("%Y-%m-%dT%H:%M:%S"), seconds=0.0,
                       outcome="running")
    self._saved["invocations"].append(self._entry)
    self._started = self.clock()
    self._write()
    self._thread = threading.Thread(target=self._keep_up, name="wall-time", daemon=True)
    self._thread.start()
    return self

  def __exit__(self, kind, error, traceback) -> None:
    self._stop.set()
    if self._thread is not None:
      self._thread.join()
    outcome = ("finished" if kind is None else
               "interrupted" if issubclass(kind, KeyboardInterrupt) else "failed")
    self._write(outcome)

  @property
  def seconds(self) -> float:
    """This invocation's seconds so far."""
    return self.clock() - self._started

  @property
  def total_s(self) -> float:
    """Every invocation's seconds, this one's so far included."""
    return self._earlier_s + self.seconds

  @property
  def invocations(self) -> int:
    return len(self._saved["invocations"])

  def summary(self, outcome: str | None = None) -> dict:
    """wall_time.json's content as of now (``outcome``: this invocation's, in
    the copy returned, for a report written as its last step)."""
    with self._lock:
      self._entry["seconds"] = round(self.seconds, 1)
      self._saved["total_s"] = round(sum(i["seconds"] for i in self._saved["invocations"]), 1)
      listed = [dict(i) for i in self._saved["invocations"]]
    if outcome is not None:
      listed[-1]["outcome"] = outcome
    return dict(self._saved, invocations=listed)

  def _keep_up(self) -> None:
    while not self._stop.wait(self.interval_s):
      self._write()

  def _write(self, outcome: str | None = None) -> None:
    with self._lock:
      if outcome is not None:
        self._entry["outcome"] = outcome
    files.write_json_atomic(run_folder.wall_time_path(self.out), self.summary())


def text(wall: dict) -> str:
  """'33.2 min' or '41.0 min over 3 invocations (the run was resumed)'."""
  count = len(wall["invocations"])
  total = f"{wall['total_s'] / 60:.1f} min"
  return total if count == 1 else f"{total} over {count} invocations (the run was resumed)"
