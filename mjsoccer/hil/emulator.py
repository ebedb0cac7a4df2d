"""A simulated robot behind the real robot's interfaces: serial port and camera.

  python -m mjsoccer.hil.emulator [--task shoot|shoot_avoid] [--seed N]

`RobotEmulator` runs the firmware (`fake_robot.RobotFirmware`) on a
pseudo-terminal and a MuJoCo soccer task behind it. The motor values the
firmware applies drive the simulated robot's wheels (value / `motor_full_scale`
-> `set_motors`, so ``--action-speed 100`` gives the simulator's own speed);
when the firmware's watchdog zeroes them, the simulated robot stops. The
robot's camera is served as a `video.FrameSource` (`camera`, in-process) and,
from the command line, as an MJPEG stream over HTTP that
``run --camera http://...`` reads like an IP camera (JPEG: not bit-exact).

Time runs one of two ways:

* real time (default): a thread steps the physics every 1/30 s of wall time
  with the motor values in force, and the camera returns the newest frame.
  A trial's physics starts with the host's first motor command after its
  reset; before that, and after the trial ends, the camera keeps sending the
  current frame, as a real camera would;
* lock-step (``lockstep=True``, for tests and `bench_hil`): the physics makes
  one control step per camera frame read, after the firmware has handled
  every byte the host wrote before the read. The host reads frame k, sends
  its command, reads frame k+1: the step between them uses that command, as
  `episodes.run_trial` does in simulation, whatever the host's speed. The
  firmware's clock is then the simulated time, so its watchdog stops a robot
  left without commands for 200 simulated ms, and a slow host never trips
  it. All simulation runs in the thread that reads the camera.

Trials. `reset_trial(seed)` places the objects as the simulator's evaluation
does for that seed (``env.task.reseed``, `evaluation.trial_seed`); a trial ends
with a goal or at the time limit, and its `TrialReport` (goal, steps,
collision steps) goes to ``on_trial_end``.
"""

from __future__ import annotations

import argparse
import dataclasses
import pathlib
import sys
import threading
import time
from collections.abc import Callable
from collections.abc import Sequence
from typing import Any

import numpy as np
from dm_control.rl import control

from mjsoccer import cli
from mjsoccer import paper
from mjsoccer.checks import check_choice
from mjsoccer.hil.camera_stream import FRAME_TIMEOUT_S
from mjsoccer.hil.camera_stream import CameraStream
from mjsoccer.hil.sim_thread import FrameSlot
from mjsoccer.hil.sim_thread import SimulationThread
from mjsoccer.perception import pipeline
from mjsoccer.perception import states
from mjsoccer.realrobot import protocol
from mjsoccer.realrobot.fake_robot import FirmwareConfig
from mjsoccer.realrobot.fake_robot import RobotFirmware
from mjsoccer.tasks import model as names
from mjsoccer.tasks import soccer
from mjsoccer.training import evaluation
from mjsoccer.training.config import TrainArgs

DEFAULT_EVAL_SEED = TrainArgs.eval_seed  # The simulator's test placements.
DRAIN_FEEDS = 2  # Firmware polls that must finish after a lock-step read.
DRAIN_TIMEOUT_S = 2.0  # Only a starved firmware thread takes this long.
CLOSE_PORT_TIMEOUT_S = 10.0  # A starved firmware thread may take a while.
END_QUIET_S = 0.5  # After END: the host has hung up once its commands pause this long,
END_GRACE_S = 5.0  # or at the latest after this.
STOP = np.int32(paper.STOP_ACTION)


@dataclasses.dataclass(frozen=True)
class EmulatorConfig:
  """What is simulated and how time runs."""

  task: str = "shoot_avoid"
  """Soccer task: shoot, shoot_avoid (or avoid, without a ball)."""
  image_width: int = pipeline.DEFAULT_IMAGE_WIDTH
  """Robot camera width; the perception's width."""
  image_height: int = pipeline.DEFAULT_IMAGE_HEIGHT
  time_limit_steps: int = soccer.DEFAULT_TIME_LIMIT_STEPS
  """A trial without a goal ends after this many control steps."""
  enemy_mode: str = "paper"
  mission_distance: float | None = None
  """Easy missions: the ball within this distance (m) of the goal, the robot
  behind it (`TaskOptions.mission_distance`); None: anywhere."""
  lockstep: bool = False
  """One control step per camera frame read (see the module doc)."""
  motor_full_scale: int = protocol.MOTOR_VALUE_MAX
  """Motor value that means the simulator's full wheel speed."""
  start_on_command: bool = True
  """Real time: a trial's physics starts with the first MOTOR command after
  its reset, so no trial runs away before the host drives."""
  firmware: FirmwareConfig = FirmwareConfig()

  def __post_init__(self):
    check_choice("task", self.task, soccer.TASK_KINDS)
    if not 0 < self.motor_full_scale <= protocol.MOTOR_VALUE_MAX:
      raise ValueError(f"motor_full_scale={self.motor_full_scale} must be in "
                       f"1..{protocol.MOTOR_VALUE_MAX}")


@dataclasses.dataclass(frozen=True)
class TrialReport:
  """How one emulated trial ended (the fields of `episodes.TrialOutcome`)."""

  trial: int
  seed: Any
  success: bool
  """The ball entered the goal."""
  steps: int
  collisions: int
  """Control steps with robot-enemy contact."""
  aborted: bool = False
  """Ended by `RobotEmulator.end_trial`, not by a goal or the time limit."""

  def text(self) -> str:
    end = "GOAL" if self.success else "aborted" if self.aborted else "time limit"
    return (f"trial {self.trial} (seed {self.seed}): {end} after {self.steps} "
            f"steps ({self.steps * soccer.CONTROL_TIMESTEP:.1f} s), "
            f"{self.collisions} collision steps")


class _MotorDrivenTask(soccer.SoccerTask):
  """The soccer task with the robot's wheels set by `wheel_command`."""

  wheel_command: tuple[float, float] = (0.0, 0.0)

  def before_step(self, action, physics):
    # The enemy moves (and draws from the task's generator) as in simulation.
    super().before_step(STOP, physics)
    physics.set_motors(names.ROBOT, *self.wheel_command)


def task_options(config: EmulatorConfig) -> soccer.TaskOptions:
  """The task's options (checked: a ValueError names the bad one)."""
  return soccer.TaskOptions(
      image_width=config.image_width, image_height=config.image_height,
      time_limit_steps=config.time_limit_steps, enemy_mode=config.enemy_mode,
      mission_distance=config.mission_distance)


def make_env(config: EmulatorConfig) -> control.Environment:
  """The task as `mjsoccer.tasks.load` builds it, with motor-driven wheels."""
  kind = soccer.TASK_KINDS[config.task]
  task = _MotorDrivenTask(kind, task_options(config), seed=0)
  return soccer.environment(soccer.make_physics(kind), task)


class _CountingFirmware(RobotFirmware):
  """The firmware, counting finished polls so a reader can wait for them."""

  def __init__(self, *args, **kwargs):
    super().__init__(*args, **kwargs)
    self.polls = 0
    self.poll_done = threading.Condition()

  def feed(self, data: bytes) -> bytes:
    out = super().feed(data)
    with self.poll_done:
      self.polls += 1
      self.poll_done.notify_all()
    return out


def initial_side(percept) -> int:
  """The side the perception's memory started on, read from a first percept.

  An object not seen in the first frame is lost to that side; if all three
  are seen the side is irrelevant (every memory is overwritten) and
  `states.SIDE_LEFT` is returned.
  """
  lost = ((percept.ball_code, states.BALL_LOST_LEFT, states.BALL_LOST_RIGHT),
          (percept.goal_code, states.GOAL_LOST_LEFT, states.GOAL_LOST_RIGHT),
          (percept.enemy_code, states.ENEMY_LOST_LEFT, states.ENEMY_LOST_RIGHT))
  for code, left, right in lost:
    if code in (left, right):
      return states.SIDE_LEFT if code == left else states.SIDE_RIGHT
  return states.SIDE_LEFT


@dataclasses.dataclass
class _TrialRecord:
  """The running trial's figures, and whether it is over."""

  trial: int = -1
  seed: Any = None
  steps: int = 0
  collisions: int = 0
  success: bool = False
  over: bool = True
  first_percept: Any = None

  def begin(self, trial: int, seed: Any, first_percept) -> None:
    self.trial, self.seed, self.first_percept = trial, seed, first_percept
    self.steps = self.collisions = 0
    self.success, self.over = False, False

  def add_step(self, collision: bool, goal: bool) -> None:
    self.steps += 1
    self.collisions += int(collision)
    self.success = self.success or goal

  def end(self, aborted: bool) -> TrialReport:
    self.over = True
    return TrialReport(self.trial, self.seed, self.success, self.steps, self.collisions,
                       aborted)


class RobotEmulator:
  """The simulated robot behind a pty and a camera (module doc).

  Args:
    config: task, image size and time mode.
    on_trial_end: called with each finished trial's `TrialReport` (from the
      simulation thread in real time).
  """

  def __init__(self, config: EmulatorConfig = EmulatorConfig(), *,
               on_trial_end: Callable[[TrialReport], None] | None = None):
    self.config = config
    self._on_trial_end = on_trial_end
    self._total_steps = 0
    self._motor_commands = 0
    self._commands_at_reset = 0
    clock = self.emulated_time if config.lockstep else time.monotonic
    self.firmware = _CountingFirmware(config.firmware, clock=clock,
                                      on_command=self._count_command)
    self.port: str | None = None
    self._env: control.Environment | None = None
    self._lock = threading.RLock()
    self._frames = FrameSlot()
    self._serve_first_frame = False
    self._record = _TrialRecord()
    self.reports: list[TrialReport] = []
    self._port_closed = False
    self._closed = threading.Event()
    self._thread: SimulationThread | None = None
    self.camera = EmulatorCamera(self)

  # --- Lifecycle --------------------------------------------------------------

  def start(self) -> str:
    """Opens the pty (and, in real time, starts the physics); returns its path."""
    if self.port is not None:
      raise RuntimeError("the emulator is already started")
    self.port = self.firmware.serve_on_pty()
    if not self.config.lockstep:
      self._thread = SimulationThread(self._tick, soccer.CONTROL_TIMESTEP,
                                      on_exit=self._close_renderers)
      self._thread.start()
    return self.port

  def close(self) -> None:
    """Stops the physics, closes the pty and the renderers."""
    self._closed.set()
    if self._thread is not None:
      self._thread.stop()  # The thread closes the renderers it made.
      self._thread = None
    self.firmware.close()
    self._close_renderers()

  def _close_renderers(self) -> None:
    with self._lock:
      if self._env is not None:
        self._env.physics.close_renderers()
        self._env = None

  def __enter__(self) -> RobotEmulator:
    if self.port is None:
      self.start()
    return self

  def __exit__(self, *exc_info) -> None:
    self.close()

  def end_session(self, quiet_s: float = END_QUIET_S, grace_s: float = END_GRACE_S) -> None:
    """Tells the host the session is over (the firmware's END) and waits until
    it has stopped and hung up (its commands pause ``quiet_s``), at most
    ``grace_s``: a host that ends on END sees a normal end, not a lost link."""
    self.firmware.end_session()
    deadline = time.monotonic() + grace_s
    seen, since = self.firmware.commands_received, time.monotonic()
    while time.monotonic() < deadline:
      time.sleep(0.05)
      now_seen = self.firmware.commands_received
      if now_seen != seen:
        seen, since = now_seen, time.monotonic()
      elif time.monotonic() - since >= quiet_s:
        return

  def close_port(self, timeout_s: float = CLOSE_PORT_TIMEOUT_S) -> None:
    """Closes the pty as if the cable were pulled; the watchdog still runs."""
    self._port_closed = True
    self.firmware.close_port(timeout_s)

  # --- State ------------------------------------------------------------------

  @property
  def motor_values(self) -> tuple[int, int]:
    """(left, right) motor values the firmware applies now."""
    return self.firmware.motor_values

  @property
  def wheel_command(self) -> tuple[float, float]:
    """(left, right) wheel commands in [-1, 1] the physics last used."""
    env = self._env
    return (0.0, 0.0) if env is None else env.task.wheel_command

  @property
  def trial_over(self) -> bool:
    return self._record.over

  def _count_command(self, frame: protocol.Frame, values) -> None:
    if frame.msg_type == protocol.MessageType.MOTOR:
      with self._lock:
        self._motor_commands += 1

  def emulated_time(self) -> float:
    """Seconds of simulated time over all trials (lock-step's clock)."""
    return self._total_steps * soccer.CONTROL_TIMESTEP

  @property
  def closed(self) -> bool:
    """Whether `close` was called."""
    return self._closed.is_set()

  @property
  def steps(self) -> int:
    """Control steps of the current trial."""
    return self._record.steps

  @property
  def first_percept(self):
    """The simulator's percept of the trial's first frame."""
    return self._record.first_percept

  def poses(self) -> dict[str, tuple[float, float, float]]:
    """Ground-truth (x, y, yaw) of the objects (not known to the host)."""
    return self._in_sim(lambda: {name: self._env.physics.pose(name)
                                 for name in self._env.physics.objects})

  # --- Trials -----------------------------------------------------------------

  def reset_trial(self, seed: Any, trial: int | None = None) -> int:
    """Starts a trial from the placement of task seed ``seed``.

    Returns the side the perception's memory starts on (`initial_side`), to
    pass to the host's `Perception.reset` so that it remembers like the
    simulator's. The first frame read is the start position.
    """
    def reset():
      env = self._ensure_env()
      env.task.reseed(seed)
      timestep = env.reset()
      with self._lock:
        number = self._record.trial + 1 if trial is None else trial
        self._record.begin(number, seed, env.task.last_percept)
        self._commands_at_reset = self._motor_commands
        self._frames.publish(timestep.observation["pixels"])
        self._serve_first_frame = True
      return initial_side(self._record.first_percept)
    return self._in_sim(reset)

  def _ensure_env(self) -> control.Environment:
    if self._env is None:
      self._env = make_env(self.config)
    return self._env

  def _step(self) -> None:
    """One control step with the firmware's motor values."""
    env = self._env
    left, right = self.firmware.motor_values
    scale = self.config.motor_full_scale
    env.task.wheel_command = (left / scale, right / scale)
    timestep = env.step(STOP)
    observation = timestep.observation
    with self._lock:
      self._total_steps += 1
      self._record.add_step(bool(observation.get("collision", 0)),
                            bool(observation.get("goal_scored", 0)))
      self._frames.publish(observation["pixels"])
      if timestep.last():
        self._finish(aborted=False)

  def end_trial(self) -> TrialReport | None:
    """Ends the running trial now (marked aborted); None if none runs."""
    with self._lock:
      if self._record.over:
        return None
      return self._finish(aborted=True)

  def _finish(self, aborted: bool) -> TrialReport:
    with self._lock:
      report = self._record.end(aborted)
      self.reports.append(report)
    if self._on_trial_end is not None:
      self._on_trial_end(report)
    return report

  # --- Time -------------------------------------------------------------------

  def _in_sim(self, call: Callable[[], Any]) -> Any:
    """Runs ``call`` where the simulation runs (its renderer's thread)."""
    if self.config.lockstep or self._thread is None:
      with self._lock:
        return call()
    return self._thread.call(call)

  def _tick(self) -> None:
    """Real time, every control period: a step if a trial runs (after the
    host's first command, with ``start_on_command``), else the same frame
    again, as a camera keeps sending."""
    with self._lock:
      if self._env is None:
        return
      running = not self._record.over and (
          not self.config.start_on_command
          or self._motor_commands > self._commands_at_reset)
      if not running:
        self._frames.publish(self._frames.frame)
    if running:
      self._step()

  def lockstep_frame(self) -> np.ndarray | None:
    """Lock-step: the next frame, stepping the physics after the host's
    command has been handled; None when no trial runs."""
    with self._lock:
      if self._record.over and not self._serve_first_frame:
        return None
      if self._serve_first_frame:
        self._serve_first_frame = False
        return self._frames.frame
    self._drain_port()
    with self._lock:
      self._step()
      return self._frames.frame

  def _drain_port(self) -> None:
    """Waits until the firmware has handled every byte written so far."""
    firmware = self.firmware
    deadline = time.monotonic() + DRAIN_TIMEOUT_S
    with firmware.poll_done:
      target = firmware.polls + DRAIN_FEEDS
      while (firmware.polls < target and not self._port_closed
             and time.monotonic() < deadline):
        firmware.poll_done.wait(deadline - time.monotonic())

  def newest_frame(self, after_seq: int, timeout_s: float):
    """Real time: (frame, seq) newer than ``after_seq``, or (None, seq)."""
    return self._frames.newest(after_seq, timeout_s)


class EmulatorCamera:
  """The simulated robot camera as a `video.FrameSource` (RGB, paced)."""

  def __init__(self, emulator: RobotEmulator):
    self._emulator = emulator
    self._seq = 0
    config = emulator.config
    self.description = (f"emulated camera ({config.image_width}x"
                        f"{config.image_height}, "
                        f"{'lock-step' if config.lockstep else 'real time'})")
    self.fps = 1.0 / soccer.CONTROL_TIMESTEP
    self.paced = True

  @property
  def ended(self) -> bool:
    return False

  def read(self) -> np.ndarray | None:
    if self._emulator.config.lockstep:
      return self._emulator.lockstep_frame()
    frame, self._seq = self._emulator.newest_frame(self._seq, FRAME_TIMEOUT_S)
    return frame

  def reopen(self) -> bool:
    return True

  def close(self) -> None:
    pass


# --- Camera stream for another process -----------------------------------------


# --- Command line --------------------------------------------------------------


def parse_args(argv: Sequence[str] | None = None) -> argparse.Namespace:
  parser = cli.Parser(
      prog="python -m mjsoccer.hil.emulator",
      description="A simulated robot on a pseudo-terminal, with its camera as "
                  "an MJPEG stream: drive it with mjsoccer.realrobot.run.")
  parser.add_argument("--task", default="shoot_avoid",
                      choices=sorted(soccer.TASK_KINDS), help="soccer task")
  parser.add_argument("--seed", type=int, default=DEFAULT_EVAL_SEED,
                      help="placement seed: trial i starts like the "
                           "simulator's test trial [seed, i] (default: the "
                           "evaluation's, %(default)s)")
  parser.add_argument("--trials", type=int, default=None,
                      help="stop after this many trials, ending the client's run normally "
                           "(the protocol's END) (default: run on)")
  parser.add_argument("--enemy-mode", default="paper",
                      help="paper, static or goalkeeper")
  parser.add_argument("--time-limit-steps", type=int,
                      default=soccer.DEFAULT_TIME_LIMIT_STEPS,
                      help="steps before a trial without a goal ends")
  parser.add_argument("--mission-distance", type=float, default=None,
                      help="easy missions: ball within this distance (m) of "
                           "the goal, robot behind it (default: anywhere)")
  parser.add_argument("--width", type=int, default=pipeline.DEFAULT_IMAGE_WIDTH,
                      help="camera width")
  parser.add_argument("--height", type=int, default=pipeline.DEFAULT_IMAGE_HEIGHT,
                      help="camera height")
  parser.add_argument("--camera-port", type=int, default=0,
                      help="HTTP port of the camera stream (0: any free one)")
  parser.add_argument("--pause", type=float, default=1.0,
                      help="seconds between trials")
  args = parser.parse_args(argv)
  if args.trials is not None and args.trials < 1:
    parser.error(f"--trials {args.trials} must be a positive number of trials "
                 "(leave it out to run on)")
  if not args.pause >= 0:
    parser.error(f"--pause {args.pause} must be zero or more seconds")
  if not 0 <= args.camera_port <= 65535:
    parser.error(f"--camera-port {args.camera_port} is no TCP port; use 1-65535, or 0 for "
                 "any free one")
  args.config = _config(args)
  try:
    task_options(args.config)
  except ValueError as error:
    parser.error(as_flags(str(error)))
  return args


_FLAGS = {"image_width": "--width", "image_height": "--height",
          "time_limit_steps": "--time-limit-steps", "enemy_mode": "--enemy-mode",
          "mission_distance": "--mission-distance", "task": "--task"}
"""The emulator configuration's fields, by the flags that set them."""


def _config(args: argparse.Namespace) -> EmulatorConfig:
  return EmulatorConfig(task=args.task, image_width=args.width,
                        image_height=args.height, enemy_mode=args.enemy_mode,
                        time_limit_steps=args.time_limit_steps,
                        mission_distance=args.mission_distance)


def as_flags(message: str) -> str:
  """A task-options error in the words of the command line (its fields as
  the flags that set them, here and in `mjsoccer.hil.bench_hil`)."""
  for field, flag in _FLAGS.items():
    message = message.replace(f"{field}=", f"{flag} ").replace(f"{field} ", f"{flag} ")
  return message


def _newest_run(runs: pathlib.Path = pathlib.Path("runs")) -> tuple[str, str]:
  """The newest training run folder here with a Q^g table, for the printed
  command; else a placeholder and how to make one."""
  found = sorted((p.parent.parent for p in runs.glob("*/qtables/qg_seed0.npz")),
                 key=lambda folder: folder.stat().st_mtime)
  if found:
    return str(found[-1]), ""
  return "runs/<name>", "  (no run here yet: python -m mjsoccer.train --preset quick makes one)"


def main(argv: Sequence[str] | None = None) -> int:
  args = parse_args(argv)
  config = args.config
  ended = threading.Event()
  emulator = RobotEmulator(config, on_trial_end=lambda report: (
      print(report.text(), flush=True), ended.set()))
  port = emulator.start()
  emulator.reset_trial(evaluation.trial_seed(args.seed, 0), 0)  # Frames flow now.
  stream = CameraStream(emulator, args.camera_port)
  print(f"serial port: {port}")
  print(f"camera: {stream.url}")
  run, note = _newest_run()
  print(f"drive it with: python -m mjsoccer.realrobot.run --camera {stream.url} "
        f"--port {port} --action-speed {config.motor_full_scale} --run {run} "
        f"--method only_qg{note}", flush=True)
  print("a trial starts with the first motor command", flush=True)
  trial = 0
  try:
    while True:
      while not ended.wait(0.1):
        pass
      ended.clear()
      trial += 1
      if args.trials is not None and trial >= args.trials:
        emulator.end_session()  # The client ends normally, not on a lost link.
        break
      time.sleep(args.pause)
      emulator.reset_trial(evaluation.trial_seed(args.seed, trial), trial)
  except KeyboardInterrupt:
    print("emulator stopped")
  finally:
    stream.close()
    emulator.close()
  done = emulator.reports
  if done:
    goals = sum(report.success for report in done)
    print(f"{goals}/{len(done)} trials scored")
  return 0


if __name__ == "__main__":
  sys.exit(main())
