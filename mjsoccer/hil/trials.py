"""The same trials twice: directly in the simulator (`episodes.run_trial`, as
`evaluation.evaluate` runs them) and through the robot's own loop
(`realrobot.run`) against the emulator, over a pty and a camera, in lock-step
or in real time."""

from __future__ import annotations

import dataclasses
import threading
import time

import numpy as np

from mjsoccer import tasks
from mjsoccer.hil import emulator as emulator_lib
from mjsoccer.learners import decisions
from mjsoccer.perception import Perception
from mjsoccer.realrobot import link as link_lib
from mjsoccer.realrobot import policy as policy_lib
from mjsoccer.realrobot import run as run_lib
from mjsoccer.realrobot import video
from mjsoccer.rollout import episodes
from mjsoccer.training import evaluation
from mjsoccer.training.config import TrainArgs

POLL_S = 0.002  # Resolution of the stop-time measurements.
ZERO_TIMEOUT_S = 3.0  # Give up waiting for zero motors after this.
# The emulated robot shares the host's CPU: on a loaded machine its ACKs come
# late, and pyserial reports a write that merely waited for the CPU as timed
# out, so the HIL links tolerate slower answers than a real robot needs. The
# stop test keeps the default 200 ms watchdog: a vanished port is seen as a
# read error, whatever these timeouts.
HIL_LINK_TOLERANCE = dict(ack_timeout_s=1.0, max_missed_acks=10,
                          write_timeout_s=5.0)


# In lock-step no wall-clock time matters, only that every frame arrives:
# the link gives up only after a minute of silence (a vanished port is still
# seen at once, as a read error).
LOCKSTEP_LINK_TOLERANCE = dict(ack_timeout_s=2.0, max_missed_acks=1000,
                               write_timeout_s=10.0)


# A real-time emulator that shares a loaded CPU can stall for a second; its
# camera is lost only after this long without a frame.
HIL_CAMERA_TIMEOUT_S = 5.0


@dataclasses.dataclass(frozen=True)
class TrialSetup:
  """The evaluation both runs share."""

  task: str = "shoot_avoid"
  trials: int = 20
  time_limit_steps: int = 1000
  enemy_mode: str = "paper"
  mission_distance: float | None = None
  """Easy missions (`TaskOptions.mission_distance`); None: anywhere."""
  eval_seed: int = TrainArgs.eval_seed
  table_seed: int = 0
  """Seed of the tables (evaluation.evaluate's tie-breaking stream uses it)."""

  def task_seed(self, trial: int):
    return evaluation.trial_seed(self.eval_seed, trial)

  def tie_rng(self, trial: int) -> np.random.Generator:
    return evaluation.tie_breaking_rng(self.eval_seed, trial, self.table_seed)


def image_size(loaded: policy_lib.LoadedPolicy) -> tuple[int, int]:
  return loaded.image_size or run_lib.DEFAULT_IMAGE_SIZE


def simulate_trials(loaded: policy_lib.LoadedPolicy,
                    setup: TrialSetup) -> list[episodes.TrialOutcome]:
  """The trials run directly in the simulator, as `evaluation.evaluate` does."""
  width, height = image_size(loaded)
  env = tasks.load(setup.task, seed=0, image_width=width, image_height=height,
                   time_limit_steps=setup.time_limit_steps,
                   enemy_mode=setup.enemy_mode,
                   mission_distance=setup.mission_distance)
  outcomes = []
  for trial in range(setup.trials):
    env.task.reseed(setup.task_seed(trial))
    outcomes.append(episodes.run_trial(
        env, key=decisions.decision_space(loaded.method),
        choose=evaluation.decide(loaded.policy, setup.tie_rng(trial)),
        max_hold_steps=loaded.max_hold_steps, design=loaded.design))
  env.physics.close_renderers()
  return outcomes


@dataclasses.dataclass(frozen=True)
class HilResult:
  reports: list[emulator_lib.TrialReport]
  added_latency_s: list[float]
  """Per frame: frame handed over -> command written, minus perception."""
  perception_s: list[float]
  stop_reasons: list[str]
  """Per trial: "stopped" (the trial ended), or why the host loop ended it
  early (real time only: e.g. a stalled emulator lost the camera)."""
  motors_after_run: tuple[int, int]


def hil_trials(loaded: policy_lib.LoadedPolicy, setup: TrialSetup, *,
               realtime: bool = False) -> HilResult:
  """The trials run through the host loop, the pty and the emulator."""
  width, height = image_size(loaded)
  config = emulator_lib.EmulatorConfig(
      task=setup.task, image_width=width, image_height=height,
      time_limit_steps=setup.time_limit_steps, enemy_mode=setup.enemy_mode,
      mission_distance=setup.mission_distance, lockstep=not realtime)
  latencies: list[float] = []
  perceiving: list[float] = []
  reasons = []
  with emulator_lib.RobotEmulator(config) as emulator:
    link_config = link_lib.LinkConfig(
        port=emulator.port, action_speed=config.motor_full_scale,
        **(HIL_LINK_TOLERANCE if realtime else LOCKSTEP_LINK_TOLERANCE))
    perception = Perception()
    motors = None
    try:
      for trial in range(setup.trials):
        if motors is None or motors.error is not None:
          if motors is not None:  # Real time on a starved CPU: reconnect.
            motors.close()
          lost = threading.Event()
          motors = link_lib.MotorLink(
              link_config, on_lost=lambda error, lost=lost: lost.set()).open()
          camera = video.Camera(emulator.camera, video.CameraConfig(
              width=width, height=height, lost_timeout_s=HIL_CAMERA_TIMEOUT_S),
                                cancel=lost.is_set)
        perception.reset(emulator.reset_trial(setup.task_seed(trial), trial))
        held = policy_lib.HeldPolicy(loaded, setup.tie_rng(trial))
        report = run_lib.run_loop(
            camera, perception, held, motors, status=None,
            should_stop=lambda: emulator.trial_over, latency_log=latencies,
            perception_log=perceiving)
        reasons.append(report.stop_reason)
        if report.stop_reason != "stopped":
          if not realtime:  # Lock-step cannot lose frames: a real fault.
            raise RuntimeError(f"HIL trial {trial} ended early: {report.message}")
          emulator.end_trial()  # Counted as a failure, and reported.
    finally:
      if motors is not None:
        motors.close()
    wait_until(lambda: emulator.motor_values == (0, 0), ZERO_TIMEOUT_S)
    motors_after = emulator.motor_values
    reports = list(emulator.reports)
  return HilResult(reports, latencies, perceiving, reasons, motors_after)


def wait_until(condition, timeout_s: float) -> float | None:
  """Clock time at which ``condition()`` held, or None after ``timeout_s``."""
  start = time.monotonic()
  while not condition():
    if time.monotonic() - start > timeout_s:
      return None
    time.sleep(POLL_S)
  return time.monotonic()
