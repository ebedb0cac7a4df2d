"""Drives the real robot with a trained policy: camera -> perception -> motors.

  python -m mjsoccer.realrobot.run --camera 0 --port /dev/ttyUSB0 \\
      --policy runs/X/qtables/qg_seed0.npz [--method only_qg] [--dry-run] \\
      [--record run.rrd] [--thresholds thresholds.json] [--wait-for-camera]

Every frame: `Camera.read` (RGB at the perception's size) -> `Perception` ->
`HeldPolicy` (actions held as in simulation) -> `MotorLink.send_action` (or a
printout with ``--dry-run``). A live camera sets the pace; a video file is
played at its frame rate. A status line (state, action, latency) is printed
twice a second.

Latency. For each frame the loop measures the time from the source handing
over the frame to the motor command being written, minus the perception
call: what the host adds beyond perception (frame conversion, policy, link).

Stopping. The motors are stopped (the link's STOP) whenever the loop ends:
``--max-frames``/``--duration`` reached, Ctrl-C or SIGTERM, an exception, a
lost camera (`CameraLostError`), a lost link (`LinkLostError`: the port
vanished or the robot stopped answering; noticed within one frame), or the
robot's END (`SessionEnded`: it ended the session, as the emulator does
when its ``--trials`` are done; a normal end). Exit
codes: 0 done, 2 bad setup (arguments, policy, camera, port), 3 camera lost,
4 link lost, 130 interrupted.
"""

from __future__ import annotations

import dataclasses
import json
import queue
import signal
import sys
import threading
import time
import typing
from collections.abc import Callable
from collections.abc import Sequence
from typing import Any
from typing import Protocol

import numpy as np

from mjsoccer import cli
from mjsoccer.learners import coordination
from mjsoccer.paper import action_label
from mjsoccer.perception import Perception
from mjsoccer.perception import PerceptionConfig
from mjsoccer.perception import load_thresholds
from mjsoccer.perception.pipeline import DEFAULT_HORIZONTAL_FOV_DEG
from mjsoccer.perception.pipeline import DEFAULT_IMAGE_HEIGHT
from mjsoccer.perception.pipeline import DEFAULT_IMAGE_WIDTH
from mjsoccer.perception.synthetic_frame import representative_frame
from mjsoccer.realrobot import link as link_lib
from mjsoccer.realrobot import policy as policy_lib
from mjsoccer.realrobot import video
from mjsoccer.recording import StepRecord
from mjsoccer.recording import record_episode

MS_PER_S = 1000.0
DEFAULT_IMAGE_SIZE = (DEFAULT_IMAGE_WIDTH, DEFAULT_IMAGE_HEIGHT)
DEFAULT_STATUS_HZ = 2.0
SYNTHETIC_CAMERA = "synthetic"
SYNTHETIC_FPS = 30.0
P95 = 95
RECORD_QUEUE_FRAMES = 900  # 30 s at 30 fps waiting to be written; then dropped.
EXIT_OK, EXIT_SETUP, EXIT_CAMERA_LOST, EXIT_LINK_LOST = 0, 2, 3, 4
EXIT_INTERRUPTED = 130
STOP_REASONS = {  # reason -> exit code
    "stopped": EXIT_OK, "max_frames": EXIT_OK, "duration": EXIT_OK, "robot_ended": EXIT_OK,
    "camera_lost": EXIT_CAMERA_LOST, "link_lost": EXIT_LINK_LOST,
    "interrupted": EXIT_INTERRUPTED,
}


class MotorSink(Protocol):
  """Where actions go: a `link.MotorLink`, or `DryRunMotors`."""

  def send_action(self, action: int) -> tuple[int, int]:
    ...

  def stop(self) -> bool:
    ...

  def check(self) -> None:
    ...


class DryRunMotors:
  """Prints motor commands instead of sending them (``--dry-run``)."""

  def __init__(self, action_speed: int = link_lib.LinkConfig.action_speed,
               printer: Callable[[str], None] = print):
    self._speed = action_speed
    self._print = printer
    self.command: tuple[int, int] | None = None  # None: stopped.
    self.sent = 0

  def send_action(self, action: int) -> tuple[int, int]:
    values = link_lib.action_to_motor_values(action, self._speed)
    if values != self.command:
      self._print(f"dry run: motors L{values[0]:+d} R{values[1]:+d} "
                  f"(action {action}, {action_label(action)})")
    self.command = values
    self.sent += 1
    return values

  def stop(self) -> bool:
    if self.command is not None:
      self._print("dry run: STOP")
    self.command = None
    return True

  def check(self) -> None:
    pass


class RrdRecorder:
  """Writes the run to a Rerun .rrd (`record_episode`) from a thread.

  `add` never blocks the control loop: a record that does not fit the queue
  is dropped and counted. `close` finishes the file and returns the steps
  written. Poses are unknown on a real robot, so records carry none.
  """

  def __init__(self, path: str, *, recording_name: str,
               metadata: dict[str, Any], jpeg_quality: int | None = None,
               max_queue: int = RECORD_QUEUE_FRAMES):
    self._path = path
    self._kwargs = dict(recording_name=recording_name, metadata=metadata,
                        image_jpeg_quality=jpeg_quality)
    self._queue: queue.Queue = queue.Queue(max_queue)
    self._thread: threading.Thread | None = None
    self._error: BaseException | None = None
    self._written = 0
    self.dropped = 0

  def add(self, record: StepRecord) -> None:
    if self._thread is None:
      self._thread = threading.Thread(target=self._write, name="RrdRecorder",
                                      daemon=True)
      self._thread.start()
    try:
      self._queue.put_nowait(record)
    except queue.Full:
      self.dropped += 1

  def _records(self):
    while (record := self._queue.get()) is not None:
      yield record

  def _write(self) -> None:
    try:
      self._written = record_episode(self._path, self._records(), **self._kwargs)
    except BaseException as error:  # pylint: disable=broad-except
      self._error = error
      while self._queue.get() is not None:  # Let close() finish.
        pass

  def close(self) -> int:
    """Finishes the file; returns the steps written (0: no file)."""
    if self._thread is None:
      return 0
    self._queue.put(None)
    self._thread.join()
    self._thread = None
    if self._error is not None:
      raise RuntimeError(f"recording to {self._path} failed: "
                         f"{self._error}") from self._error
    return self._written


@dataclasses.dataclass(frozen=True)
class LatencySummary:
  """Milliseconds per frame."""

  median_ms: float | None
  p95_ms: float | None
  max_ms: float | None
  count: int

  @classmethod
  def of(cls, seconds: Sequence[float]) -> LatencySummary:
    if not seconds:
      return cls(None, None, None, 0)
    values = np.asarray(seconds) * MS_PER_S
    return cls(float(np.median(values)), float(np.percentile(values, P95)),
               float(values.max()), len(values))

  def text(self) -> str:
    if not self.count:
      return "no frames"
    return (f"median {self.median_ms:.3f} ms, p95 {self.p95_ms:.3f} ms, "
            f"max {self.max_ms:.3f} ms over {self.count} frames")


@dataclasses.dataclass(frozen=True)
class LoopConfig:
  """When the loop ends and how it paces and reports."""

  max_frames: int | None = None
  """End after this many frames (None: no limit)."""
  duration_s: float | None = None
  """End after this many seconds (None: no limit)."""
  pace: bool = True
  """Play an unpaced source (a video file) at its frame rate."""
  status_interval_s: float | None = 1.0 / DEFAULT_STATUS_HZ
  """Seconds between status lines (None: none)."""


@dataclasses.dataclass(frozen=True)
class RunReport:
  """How a run went."""

  frames: int
  decisions: int
  duration_s: float
  stop_reason: str
  """One of `STOP_REASONS`."""
  message: str
  added_latency: LatencySummary
  """Frame handed over -> motor command written, minus perception."""
  loop_overhead: LatencySummary
  """Frame handed over -> iteration done (status, recording), minus
  perception."""
  perception: LatencySummary
  camera: video.CameraStats
  motors_stopped: bool
  """Whether the final STOP could be written."""

  @property
  def exit_code(self) -> int:
    return STOP_REASONS.get(self.stop_reason, EXIT_SETUP)

  def to_dict(self) -> dict[str, Any]:
    return dataclasses.asdict(self)

  def text(self) -> str:
    fps = self.frames / self.duration_s if self.duration_s > 0 else 0.0
    camera = self.camera
    return "\n".join([
        f"run ended ({self.stop_reason}): {self.message}",
        f"  frames {self.frames} in {self.duration_s:.1f} s ({fps:.1f} fps), "
        f"{self.decisions} decisions; camera: {camera.dropped} dropped, "
        f"{camera.black} black, {camera.losses} losses",
        f"  latency beyond perception: {self.added_latency.text()}",
        f"  loop overhead beyond perception: {self.loop_overhead.text()}",
        f"  perception: {self.perception.text()}",
        f"  motors stopped: {'yes' if self.motors_stopped else 'NO (check the robot)'}",
    ])


class _StatusLine:
  """Prints a status line at most every ``interval_s``, with the frame rate."""

  def __init__(self, printer: Callable[[str], None] | None,
               interval_s: float | None, now: float):
    self._print = printer if interval_s is not None else None
    self._interval_s = interval_s
    self._next = self._since = now
    self._frames = 0

  def frame(self, now: float, frame: video.Frame, decision, loaded,
            values: tuple[int, int], added_s: float, perception_s: float):
    self._frames += 1
    if self._print is None or now < self._next:
      return
    fps = self._frames / max(now - self._since, 1e-9)
    self._print(
        f"frame {frame.index:6d} {fps:5.1f} fps | "
        f"S^{loaded.record_space_name} {policy_lib.state_label(decision, loaded)} | "
        f"a{decision.action} {action_label(decision.action)} -> "
        f"L{values[0]:+d} R{values[1]:+d} | +{added_s * MS_PER_S:.2f} ms "
        f"beyond perception ({perception_s * MS_PER_S:.2f} ms)")
    self._next = now + self._interval_s
    self._frames, self._since = 0, now


def run_loop(camera: video.Camera, perception: Perception,
             policy: policy_lib.HeldPolicy, motors: MotorSink, *,
             config: LoopConfig = LoopConfig(),
             clock: Callable[[], float] = time.monotonic,
             sleep: Callable[[float], None] = time.sleep,
             status: Callable[[str], None] | None = print,
             recorder: RrdRecorder | None = None,
             should_stop: Callable[[], bool] | None = None,
             latency_log: list[float] | None = None,
             perception_log: list[float] | None = None) -> RunReport:
  """Runs frames through perception and the policy to the motors (module doc).

  ``camera`` must use the same ``clock``. ``should_stop`` is polled before
  and after each frame is read. The per-frame latencies beyond perception
  and the perception times (seconds) are appended to ``latency_log`` and
  ``perception_log`` when given. The motors are stopped on every exit;
  exceptions other than a lost camera, a lost link and Ctrl-C propagate
  after that.
  """
  should_stop = should_stop or (lambda: False)
  source = camera.source
  pace_hz = source.fps if (config.pace and not source.paced) else None
  start = clock()
  next_due = start
  status_line = _StatusLine(status, config.status_interval_s, start)
  added = [] if latency_log is None else latency_log
  perceiving = [] if perception_log is None else perception_log
  first_added, first_perceiving = len(added), len(perceiving)
  overhead = []
  frames = decisions = 0
  reason, message = "stopped", "stopped by the caller"
  try:
    while True:
      now = clock()
      if should_stop():
        break
      if config.max_frames is not None and frames >= config.max_frames:
        reason, message = "max_frames", f"{frames} frames done"
        break
      if config.duration_s is not None and now - start >= config.duration_s:
        reason, message = "duration", f"{config.duration_s:g} s done"
        break
      if pace_hz:
        if next_due > now:
          sleep(next_due - now)
        next_due = max(next_due, now) + 1.0 / pace_hz
      frame = camera.read()
      motors.check()  # A link lost while reading ends the run here.
      if should_stop():
        break
      perceive_start = clock()
      percept = perception(frame.image)
      perceive_end = clock()
      decision = policy(percept)
      values = motors.send_action(decision.action)
      sent = clock()
      perception_s = perceive_end - perceive_start
      added.append(sent - frame.received_s - perception_s)
      perceiving.append(perception_s)
      frames += 1
      decisions += decision.decided
      if recorder is not None:
        recorder.add(_record(frame, percept, decision, policy.loaded,
                             frame.received_s - start))
      status_line.frame(sent, frame, decision, policy.loaded, values,
                        added[-1], perception_s)
      overhead.append(clock() - frame.received_s - perception_s)
  except video.CameraLostError as error:
    reason, message = "camera_lost", str(error)
  except video.ReadCancelled as error:  # The link lost, or the robot's END, while waiting.
    try:
      motors.check()
      reason, message = "link_lost", f"{error}: the motor link was lost"
    except link_lib.SessionEnded as ended:
      reason, message = "robot_ended", f"{ended} (a normal end)"
    except link_lib.LinkError as lost_link:
      reason, message = "link_lost", f"{error}: {lost_link}"
  except link_lib.LinkLostError as error:
    reason, message = "link_lost", str(error)
  except link_lib.SessionEnded as error:
    reason, message = "robot_ended", f"{error} (a normal end)"
  except KeyboardInterrupt:
    reason, message = "interrupted", "interrupted (Ctrl-C or SIGTERM)"
  finally:
    stopped = motors.stop()
  return RunReport(
      frames=frames, decisions=decisions, duration_s=clock() - start,
      stop_reason=reason, message=message,
      added_latency=LatencySummary.of(added[first_added:]),
      loop_overhead=LatencySummary.of(overhead),
      perception=LatencySummary.of(perceiving[first_perceiving:]),
      camera=dataclasses.replace(camera.stats), motors_stopped=stopped)


def _record(frame: video.Frame, percept, decision, loaded,
            elapsed_s: float) -> StepRecord:
  masks = percept.masks
  return StepRecord(
      step=frame.index, sim_time=elapsed_s, image=frame.image,
      masks={"ball": masks.ball, "goal": masks.goal, "enemy": masks.enemy},
      overhead=None, state_space=loaded.record_space_name,
      state=decision.record_state,
      state_label=policy_lib.state_label(decision, loaded),
      action=decision.action, action_label=action_label(decision.action),
      q_values=decision.q_values, reward=0.0, events={}, poses={})


# --- Command line --------------------------------------------------------------


_arg = cli.arg


@dataclasses.dataclass(frozen=True)
class RunArgs:
  """Arguments of ``python -m mjsoccer.realrobot.run``."""

  camera: str = _arg(None, "camera index (0), video file, stream URL, or "
                           f"'{SYNTHETIC_CAMERA}' (a still test scene)")
  port: str | None = _arg(None, "serial port of the robot (/dev/ttyUSB0, COM3, "
                                "an emulator's /dev/pts/N); not needed with "
                                "--dry-run")
  policy: str | None = _arg(None, "Q-table .npz: Q^g (only_qg, "
                                  f"{', '.join(policy_lib.COMBINING_METHODS)}) or "
                                  "Q^c (learn, scratch)")
  reflexive: str | None = _arg(None, "Q^r table .npz for --method "
                                     + " or ".join(policy_lib.COMBINING_METHODS))
  run: str | None = _arg(None, "training run folder instead of table files "
                               "(needs --method; reads qtables/<name>_seed<k>.npz)")
  seed: int = _arg(0, "training seed of the tables in --run")
  method: str | None = _arg(None, ", ".join(coordination.COORDINATIONS)
                                  + " (default: from the table's state space)")
  switch_rule: str | None = _arg(None, "rule of --method switch (default: the "
                                       "run's, else only_enemy_large)")
  max_hold_steps: int | None = _arg(None, "cap on a held action in frames "
                                          "(default: as trained)")
  thresholds: str | None = _arg(None, "colour threshold JSON (from "
                                      "mjsoccer.realrobot.calibrate)")
  width: int | None = _arg(None, "perception width (default: the table's "
                                 f"training size, else {DEFAULT_IMAGE_WIDTH})")
  height: int | None = _arg(None, "perception height (default: as trained, "
                                  f"else {DEFAULT_IMAGE_HEIGHT})")
  fov_deg: float = _arg(DEFAULT_HORIZONTAL_FOV_DEG,
                        "camera's horizontal field of view in degrees")
  dry_run: bool = _arg(False, "print motor commands instead of sending them")
  record: str | None = _arg(None, "write the run to this Rerun .rrd file")
  wait_for_camera: bool = _arg(False, "on camera loss stop the motors and wait "
                                      "for it instead of exiting")
  action_speed: int = _arg(link_lib.LinkConfig.action_speed,
                           "motor value of 'forward' (percent; 100 matches "
                           "the emulator's full simulated speed)")
  baudrate: int = _arg(link_lib.LinkConfig.baudrate, "serial line speed")
  no_acks: bool = _arg(False, "a one-way link: the robot sends no ACKs, so none "
                              "are waited for (nor a lost link noticed from them)")
  ack_timeout: float = _arg(link_lib.LinkConfig.ack_timeout_s,
                            "seconds an ACK may take; raise it for a slow "
                            "radio link or a loaded host")
  write_timeout: float = _arg(link_lib.LinkConfig.write_timeout_s,
                              "seconds a serial write may take")
  max_frames: int | None = _arg(None, "stop after this many frames")
  duration: float | None = _arg(None, "stop after this many seconds")
  no_pace: bool = _arg(False, "read a video file as fast as possible instead "
                              "of at its frame rate")
  status_hz: float = _arg(DEFAULT_STATUS_HZ, "status lines per second (0: none)")
  report: str | None = _arg(None, "write the run's report to this JSON file")
  rng_seed: int = _arg(0, "seed of the policy's tie breaking")


def parse_args(argv: Sequence[str] | None = None) -> RunArgs:
  parser = cli.Parser(
      prog="python -m mjsoccer.realrobot.run", renders=False,
      description="Drive the robot with a trained policy: camera -> "
                  "perception -> policy -> motors (docs/realrobot.md).")
  hints = typing.get_type_hints(RunArgs)
  for field in dataclasses.fields(RunArgs):
    flag = "--" + field.name.replace("_", "-")
    if field.default is False:
      parser.add_argument(flag, action="store_true",
                          help=field.metadata["help"].replace("%", "%%"))
      continue
    kind = hints[field.name]
    kind = next((t for t in typing.get_args(kind) if t is not type(None)), kind)
    parser.add_argument(flag, type=kind, default=field.default,
                        required=field.name == "camera",
                        help=cli.help_text(field, field.default))
  args = RunArgs(**vars(parser.parse_args(argv)))
  if args.port is None and not args.dry_run:
    parser.error("--port is required unless --dry-run (list ports with "
                 f"`{link_lib.LIST_PORTS_HINT}`)")
  return args


def open_source(spec: str, width: int, height: int) -> video.FrameSource:
  """A camera, file or stream (`video.OpenCVSource`), or the synthetic scene."""
  if spec == SYNTHETIC_CAMERA:
    frame = representative_frame(width, height)
    return video.SyntheticSource(lambda index: frame.copy(), fps=SYNTHETIC_FPS,
                                 paced=False, description="synthetic scene")
  return video.OpenCVSource(spec)


def _interrupt_on_sigterm() -> None:
  def handler(signum, frame):
    raise KeyboardInterrupt
  if threading.current_thread() is threading.main_thread():
    signal.signal(signal.SIGTERM, handler)


def main(argv: Sequence[str] | None = None) -> int:
  args = parse_args(argv)
  _interrupt_on_sigterm()
  try:
    loaded = policy_lib.load_policy(
        method=args.method, policy=args.policy, reflexive=args.reflexive,
        run_dir=args.run, seed=args.seed, switch_rule=args.switch_rule,
        max_hold_steps=args.max_hold_steps)
    default = loaded.image_size or DEFAULT_IMAGE_SIZE
    width, height = args.width or default[0], args.height or default[1]
    loaded.check_image_size(width, height)
    config = PerceptionConfig(horizontal_fov_deg=args.fov_deg)
    if args.thresholds is not None:
      config = PerceptionConfig(thresholds=load_thresholds(args.thresholds),
                                horizontal_fov_deg=args.fov_deg)
    source = open_source(args.camera, width, height)
  except (ValueError, FileNotFoundError, video.CameraError) as error:
    print(f"error: {error}", file=sys.stderr)
    return EXIT_SETUP
  print(f"policy: {loaded.describe()}")
  print(f"camera: {source.description} -> perception {width}x{height}")
  lost = threading.Event()
  if args.dry_run:
    motors: Any = DryRunMotors(args.action_speed)
  else:
    try:
      motors = link_lib.MotorLink(
          link_lib.LinkConfig(port=args.port, baudrate=args.baudrate,
                              action_speed=args.action_speed,
                              ack_timeout_s=args.ack_timeout,
                              write_timeout_s=args.write_timeout,
                              expect_acks=not args.no_acks),
          on_lost=lambda error: lost.set(), on_end=lambda ended: lost.set()).open()
    except (link_lib.LinkError, ValueError) as error:
      source.close()
      print(f"error: {error}", file=sys.stderr)
      return EXIT_SETUP
    print(f"robot: {args.port} answers")

  def camera_report(message: str) -> None:
    motors.stop()
    print(message)

  camera = video.Camera(
      source, video.CameraConfig(width=width, height=height,
                                 wait_for_camera=args.wait_for_camera),
      report=camera_report, cancel=lost.is_set)
  recorder = None
  if args.record is not None:
    recorder = RrdRecorder(args.record, recording_name=f"mjsoccer real robot "
                           f"{loaded.method}", metadata=dict(
                               method=loaded.method, tables=", ".join(loaded.tables),
                               camera=source.description, port=args.port or "dry run",
                               started=time.strftime("%Y-%m-%d %H:%M:%S")))
  perception = Perception(config)
  held = policy_lib.HeldPolicy(loaded, np.random.default_rng(args.rng_seed))
  try:
    report = run_loop(
        camera, perception, held, motors,
        config=LoopConfig(max_frames=args.max_frames, duration_s=args.duration,
                          pace=not args.no_pace,
                          status_interval_s=(1.0 / args.status_hz
                                             if args.status_hz > 0 else None)),
        recorder=recorder)
  finally:
    if not args.dry_run:
      motors.close()  # STOP again, then the port is closed.
    camera.close()
    written = recorder.close() if recorder is not None else 0
  print(report.text())
  if recorder is not None:
    print(f"recorded {written} frames to {args.record}"
          + (f" ({recorder.dropped} dropped)" if recorder.dropped else ""))
  if args.report is not None:
    with open(args.report, "w", encoding="utf-8") as file:
      json.dump(report.to_dict(), file, indent=2)
  return report.exit_code


if __name__ == "__main__":
  sys.exit(main())
