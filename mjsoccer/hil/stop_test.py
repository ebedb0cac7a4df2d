"""The stop test: how long the robot's motors take to read zero after its
host goes silent and after its port vanishes, measured against the emulator."""

from __future__ import annotations

import contextlib
import dataclasses
import logging
import threading
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from mjsoccer import paper
from mjsoccer.hil import emulator as emulator_lib
from mjsoccer.hil.trials import HIL_CAMERA_TIMEOUT_S
from mjsoccer.hil.trials import HIL_LINK_TOLERANCE
from mjsoccer.hil.trials import ZERO_TIMEOUT_S
from mjsoccer.hil.trials import wait_until
from mjsoccer.learners import coordination
from mjsoccer.learners import decisions
from mjsoccer.perception import Perception
from mjsoccer.perception import pipeline
from mjsoccer.perception import states
from mjsoccer.realrobot import link as link_lib
from mjsoccer.realrobot import policy as policy_lib
from mjsoccer.realrobot import run as run_lib
from mjsoccer.realrobot import video
from mjsoccer.training import evaluation
from mjsoccer.training.config import TrainArgs

RUNNING_TIMEOUT_S = 15.0  # Stop test: wait this long for the motors to run.




FRAMES_BEFORE_PULL = 10  # Stop test: frames run before the port vanishes.


def forward_policy(width: int, height: int) -> policy_lib.LoadedPolicy:
  """A policy that always drives forward (for the stop-time test)."""
  q_g = np.zeros((states.N_STATES_G, paper.NUM_ACTIONS))
  q_g[:, paper.FORWARD_ACTION] = 1.0
  return policy_lib.LoadedPolicy(
      method="only_qg", policy=coordination.OnlyQgPolicy(q_g),
      decision_key=decisions.DECISION_KEYS["only_qg"], record_space="g",
      max_hold_steps=1, image_size=(width, height), tables=("always-forward",))


@dataclasses.dataclass(frozen=True)
class StopTimes:
  """One pulled cable: seconds from the request to close the port to each
  event (an upper bound: the firmware thread closes it a moment later)."""

  run_stopped_s: float | None
  """The run loop returned (None: not within the timeout)."""
  motors_zero_s: float | None
  """The emulator's firmware motor values read (0, 0)."""
  stop_reason: str


@contextlib.contextmanager
def _quiet_link_errors():
  """The pulled port is expected: keep the link's error log off the output."""
  logger = logging.getLogger(link_lib.__name__)
  level = logger.level
  logger.setLevel(logging.CRITICAL)
  try:
    yield
  finally:
    logger.setLevel(level)


def measure_stop(width: int = pipeline.DEFAULT_IMAGE_WIDTH,
                 height: int = pipeline.DEFAULT_IMAGE_HEIGHT, task: str = "shoot") -> StopTimes:
  """Drives forward in real time, pulls the port, times the stop."""
  with _quiet_link_errors():
    return _measure_stop(width, height, task)


def _measure_stop(width: int, height: int, task: str) -> StopTimes:
  config = emulator_lib.EmulatorConfig(task=task, image_width=width,
                                       image_height=height)
  loaded = forward_policy(width, height)
  with emulator_lib.RobotEmulator(config) as emulator:
    emulator.reset_trial(evaluation.trial_seed(TrainArgs.eval_seed, 0), 0)
    lost = threading.Event()
    motors = link_lib.MotorLink(
        link_lib.LinkConfig(port=emulator.port,
                            action_speed=config.motor_full_scale,
                            **HIL_LINK_TOLERANCE),
        on_lost=lambda error: lost.set()).open()
    camera = video.Camera(emulator.camera, video.CameraConfig(
        width=width, height=height, lost_timeout_s=HIL_CAMERA_TIMEOUT_S),
                          cancel=lost.is_set)
    outcome: dict[str, Any] = {}

    def drive():
      report = run_lib.run_loop(
          camera, Perception(), policy_lib.HeldPolicy(
              loaded, np.random.default_rng(0)), motors, status=None)
      outcome["ended"] = time.monotonic()
      outcome["reason"] = report.stop_reason

    thread = threading.Thread(target=drive, name="bench-hil-drive", daemon=True)
    thread.start()
    try:
      running = wait_until(lambda: emulator.motor_values != (0, 0)
                          and camera.stats.good >= FRAMES_BEFORE_PULL,
                          RUNNING_TIMEOUT_S)
      if running is None:
        raise RuntimeError(
            f"the motors never ran within {RUNNING_TIMEOUT_S:g} s (motors "
            f"{emulator.motor_values}, {camera.stats.good} frames, run "
            f"{outcome.get('reason', 'still running')}); the HIL loop is "
            "broken or the machine starved it")
      pulled = time.monotonic()
      emulator.close_port()
      zero = wait_until(lambda: emulator.motor_values == (0, 0),
                         ZERO_TIMEOUT_S)
      thread.join(ZERO_TIMEOUT_S)
    finally:
      motors.close()
    ended = outcome.get("ended")
    return StopTimes(
        run_stopped_s=None if ended is None else ended - pulled,
        motors_zero_s=None if zero is None else zero - pulled,
        stop_reason=outcome.get("reason", "still running"))


def summary_ms(seconds: Sequence[float]) -> dict[str, float | None]:
  summary = run_lib.LatencySummary.of(list(seconds))
  return dict(median_ms=summary.median_ms, p95_ms=summary.p95_ms,
              max_ms=summary.max_ms, count=summary.count)
