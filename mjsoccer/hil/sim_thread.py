"""The emulator's clockwork: the newest camera frame, and the real-time thread.

`FrameSlot` holds the newest frame and its sequence number for readers that
wait for a newer one. `SimulationThread` is real time: a thread that calls
``tick`` every control period of wall time, skipping ahead when it falls
more than `MAX_LAG_STEPS` behind, and runs the calls handed to it (`call`) in
its own thread, where the renderer's GL context lives.
"""

from __future__ import annotations

import queue
import threading
import time
from collections.abc import Callable
from typing import Any

import numpy as np

MAX_LAG_STEPS = 3  # Further behind than this, skip ahead.
SIM_CALL_TIMEOUT_S = 10.0


class FrameSlot:
  """The newest frame and its sequence number (0: none yet)."""

  def __init__(self):
    self._ready = threading.Condition()
    self.frame: np.ndarray | None = None
    self.seq = 0

  def publish(self, pixels: np.ndarray) -> None:
    with self._ready:
      self.frame = pixels
      self.seq += 1
      self._ready.notify_all()

  def newest(self, after_seq: int, timeout_s: float):
    """(frame, seq) newer than ``after_seq``, or (None, after_seq) after ``timeout_s``."""
    with self._ready:
      self._ready.wait_for(lambda: self.seq > after_seq, timeout_s)
      if self.seq > after_seq:
        return self.frame, self.seq
      return None, after_seq


class SimulationThread:
  """Calls ``tick`` every ``period_s`` of wall time until `stop`; ``on_exit``
  runs last, in the thread (to close what it made there)."""

  def __init__(self, tick: Callable[[], None], period_s: float, *,
               on_exit: Callable[[], None], name: str = "RobotEmulator-physics"):
    self._tick, self._period, self._on_exit = tick, period_s, on_exit
    self._calls: queue.Queue = queue.Queue()
    self._stop = threading.Event()
    self._thread = threading.Thread(target=self._main, name=name, daemon=True)

  def start(self) -> None:
    self._thread.start()

  def stop(self) -> None:
    """Stops the thread and waits for it (``on_exit`` has run when this returns)."""
    self._stop.set()
    self._thread.join()

  def call(self, function: Callable[[], Any]) -> Any:
    """``function()``'s value, run in the thread; its exception is raised here."""
    done: queue.Queue = queue.Queue()
    self._calls.put((function, done))
    ok, value = done.get(timeout=SIM_CALL_TIMEOUT_S)
    if not ok:
      raise value
    return value

  def _main(self) -> None:
    try:
      self._run()
    finally:
      self._on_exit()

  def _run(self) -> None:
    period = self._period
    next_step = time.monotonic()
    while not self._stop.is_set():
      while not self._calls.empty():
        function, done = self._calls.get()
        try:
          done.put((True, function()))
        except Exception as error:  # pylint: disable=broad-except
          done.put((False, error))
      now = time.monotonic()
      if now < next_step:
        self._stop.wait(min(next_step - now, period))
        continue
      next_step = max(next_step + period, now - MAX_LAG_STEPS * period)
      self._tick()
