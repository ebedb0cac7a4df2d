"""A Python model of the robot firmware: the robot-side protocol peer.

`RobotFirmware` is the reference behaviour of ``docs/protocol.md`` in Python.
Its core is pure: `feed` takes received bytes and returns the bytes to send
back, `tick` runs the watchdog, and time comes from an injected clock. For
end-to-end tests (and, later, a MuJoCo-backed emulator) `serve_on_pty` runs it
in a thread on the master side of a pseudo-terminal and returns the slave path
for the host to open as a serial port.

Faults for tests: `inject_garbage`, `inject_partial_frame`, `drop_next_acks`,
`go_silent` and `close_port`.
"""

from __future__ import annotations

import dataclasses
import errno
import fcntl
import logging
import os
import select
import threading
import time
import tty
from typing import Callable

from mjsoccer.realrobot import protocol

_log = logging.getLogger(__name__)

MS_PER_S = 1000.0
MRAD_PER_RAD = 1000.0
PTY_POLL_S = 0.002  # Watchdog resolution of the pty server loop.
PTY_READ_SIZE = 1024
GARBAGE_DEFAULT = b"\x00\xff\xaa\x13\x55\xaa\xaa\x7e"  # Includes false starts.
PARTIAL_FRAME_BYTES_DEFAULT = 6  # Header plus one payload byte of an ACK.

CommandHook = Callable[[protocol.Frame, tuple[int, int]], None]
WheelSpeedsFn = Callable[[], tuple[float, float]]


@dataclasses.dataclass(frozen=True)
class FirmwareConfig:
  """Robot-side settings."""
  watchdog_ms: int = protocol.WATCHDOG_MS_DEFAULT
  """Watchdog period at boot; a CONFIG frame changes it."""
  battery_mv: int = 7400
  """Battery voltage reported in every ACK."""
  full_speed_rad_s: float = 10.0
  """Wheel speed at motor value 100 for the default ideal-wheel telemetry."""
  send_telemetry: bool = True
  """Send 7-byte telemetry ACKs (True) or bare ACKs (False)."""


class RobotFirmware:
  """Robot-side peer: applies MOTOR/STOP/CONFIG, runs the watchdog, ACKs.

  Args:
    config: robot-side settings.
    clock: seconds, monotonic; inject a fake one to test the watchdog.
    on_command: called as ``on_command(frame, motor_values)`` after every
      valid host command is applied (the emulator's hook).
    wheel_speeds: returns measured (left, right) wheel speeds in rad/s for
      telemetry; by default ideal wheels following the motor values.
  """

  def __init__(self, config: FirmwareConfig = FirmwareConfig(),
               clock: Callable[[], float] = time.monotonic,
               on_command: CommandHook | None = None,
               wheel_speeds: WheelSpeedsFn | None = None):
    self._config = config
    self._clock = clock
    self._on_command = on_command
    self._wheel_speeds = wheel_speeds or self._ideal_wheel_speeds
    self._lock = threading.RLock()
    self._decoder = protocol.FrameDecoder()
    self._outbox = bytearray()
    self._motor_values = (0, 0)
    self._watchdog_ms = config.watchdog_ms
    self._last_valid_time = clock()
    self._watchdog_latched = False
    self._acks_to_drop = 0
    self._silent = False
    self.watchdog_trips = 0
    self.commands_received = 0
    self.ignored_frames = 0
    self.acks_sent = 0
    # pty server state.
    self._master_fd: int | None = None
    self._slave_fd: int | None = None
    self._thread: threading.Thread | None = None
    self._stop_requested = threading.Event()
    self._close_port_requested = threading.Event()
    self._port_closed = threading.Event()

  # --- State -----------------------------------------------------------------

  @property
  def motor_values(self) -> tuple[int, int]:
    """(left, right) motor values now applied, percent of full speed."""
    with self._lock:
      return self._motor_values

  @property
  def watchdog_ms(self) -> int:
    with self._lock:
      return self._watchdog_ms

  @property
  def decoder_stats(self) -> protocol.DecoderStats:
    with self._lock:
      return dataclasses.replace(self._decoder.stats)

  def _ideal_wheel_speeds(self) -> tuple[float, float]:
    scale = self._config.full_speed_rad_s / protocol.MOTOR_VALUE_MAX
    left, right = self._motor_values
    return left * scale, right * scale

  # --- Pure core --------------------------------------------------------------

  def feed(self, data: bytes) -> bytes:
    """Consumes received bytes; returns the bytes to transmit (ACKs, faults)."""
    with self._lock:
      self.tick()
      if self._silent:
        return b""
      for frame in self._decoder.feed(data):
        self._handle(frame)
      return self.take_output()

  def tick(self) -> None:
    """Runs the watchdog: motors to zero after `watchdog_ms` of silence."""
    with self._lock:
      silence_ms = (self._clock() - self._last_valid_time) * MS_PER_S
      if self._motor_values != (0, 0) and silence_ms >= self._watchdog_ms:
        self._motor_values = (0, 0)
        self._watchdog_latched = True
        self.watchdog_trips += 1

  def take_output(self) -> bytes:
    """Returns and clears the bytes waiting to be transmitted."""
    with self._lock:
      out = b"" if self._silent else bytes(self._outbox)
      self._outbox.clear()
      return out

  def _handle(self, frame: protocol.Frame) -> None:
    clamped = False
    if frame.msg_type == protocol.MessageType.MOTOR:
      raw = frame.motor_values()
      values = tuple(protocol.clamp_motor_value(v) for v in raw)
      clamped = values != raw
      self._motor_values = values
    elif frame.msg_type == protocol.MessageType.STOP:
      self._motor_values = (0, 0)
    elif frame.msg_type == protocol.MessageType.CONFIG:
      self._watchdog_ms = min(
          protocol.WATCHDOG_MS_MAX,
          max(protocol.WATCHDOG_MS_MIN, frame.watchdog_ms()))
    else:  # An ACK is not a command and does not feed the watchdog.
      self.ignored_frames += 1
      return
    self._last_valid_time = self._clock()
    self.commands_received += 1
    self._send_ack(frame.seq, clamped)
    if self._on_command is not None:
      self._on_command(frame, self._motor_values)

  def _send_ack(self, seq: int, clamped: bool) -> None:
    if self._acks_to_drop:
      self._acks_to_drop -= 1
      return
    telemetry = None
    if self._config.send_telemetry:
      flags = protocol.FLAG_VALUE_CLAMPED if clamped else 0
      if self._watchdog_latched:
        flags |= protocol.FLAG_WATCHDOG_TRIPPED
      left, right = self._wheel_speeds()
      telemetry = protocol.Telemetry(
          flags=flags,
          left_wheel_mrad_s=round(left * MRAD_PER_RAD),
          right_wheel_mrad_s=round(right * MRAD_PER_RAD),
          battery_mv=self._config.battery_mv)
    self._watchdog_latched = False
    self._outbox += protocol.encode_ack(seq, telemetry)
    self.acks_sent += 1

  # --- Fault injection --------------------------------------------------------

  def inject_garbage(self, data: bytes = GARBAGE_DEFAULT) -> None:
    """Queues raw bytes that are no frame (line noise)."""
    with self._lock:
      self._outbox += data

  def inject_partial_frame(
      self, n_bytes: int = PARTIAL_FRAME_BYTES_DEFAULT) -> None:
    """Queues the first `n_bytes` of a valid telemetry ACK, never finished."""
    frame = protocol.encode_ack(0, protocol.Telemetry())
    if not 0 < n_bytes < len(frame):
      raise ValueError(
          f"n_bytes={n_bytes} must be in 1..{len(frame) - 1} to cut the "
          f"{len(frame)}-byte ACK frame short")
    with self._lock:
      self._outbox += frame[:n_bytes]

  def end_session(self) -> None:
    """Queues an END frame: the session is over (protocol.md, section 3)."""
    with self._lock:
      self._outbox += protocol.encode_end()

  def drop_next_acks(self, count: int = 1) -> None:
    """Applies the next `count` commands but sends no ACK for them."""
    with self._lock:
      self._acks_to_drop += count

  def go_silent(self, silent: bool = True) -> None:
    """Ignores all input and sends nothing; the watchdog keeps running."""
    with self._lock:
      self._silent = silent

  def close_port(self, timeout_s: float = 1.0) -> None:
    """Closes the pty (the cable is pulled); returns once it is closed."""
    if self._thread is None:
      raise RuntimeError("close_port() needs a port: call serve_on_pty() first")
    self._close_port_requested.set()
    if not self._port_closed.wait(timeout_s):
      raise RuntimeError(f"pty server did not close the port in {timeout_s} s")

  # --- pty server -------------------------------------------------------------

  def serve_on_pty(self) -> str:
    """Starts serving on a new pty; returns the path for the host to open."""
    if self._thread is not None:
      raise RuntimeError("this firmware is already serving; create another")
    master_fd, slave_fd = os.openpty()
    tty.setraw(slave_fd)  # No echo or line editing before the host opens it.
    flags = fcntl.fcntl(master_fd, fcntl.F_GETFL)
    fcntl.fcntl(master_fd, fcntl.F_SETFL, flags | os.O_NONBLOCK)
    self._master_fd, self._slave_fd = master_fd, slave_fd
    path = os.ttyname(slave_fd)
    self._thread = threading.Thread(
        target=self._serve, name=f"RobotFirmware({path})", daemon=True)
    self._thread.start()
    return path

  def close(self) -> None:
    """Stops the server thread and closes the pty."""
    self._stop_requested.set()
    if self._thread is not None:
      self._thread.join()
    self._close_fds()

  def __enter__(self) -> RobotFirmware:
    return self

  def __exit__(self, *exc_info) -> None:
    self.close()

  def _serve(self) -> None:
    try:
      while not self._stop_requested.is_set():
        if (self._close_port_requested.is_set()
            and not self._port_closed.is_set()):
          self._close_fds()
          self._port_closed.set()
        if self._port_closed.is_set():
          # Cable pulled: the firmware still runs its watchdog.
          self.tick()
          time.sleep(PTY_POLL_S)
          continue
        ready, _, _ = select.select([self._master_fd], [], [], PTY_POLL_S)
        data = self._read() if ready else b""
        out = self.feed(data)
        if out:
          self._write(out)
    except Exception:  # pylint: disable=broad-except
      _log.exception("fake robot pty server crashed")

  def _read(self) -> bytes:
    try:
      return os.read(self._master_fd, PTY_READ_SIZE)
    except BlockingIOError:
      return b""

  def _write(self, data: bytes) -> None:
    try:
      os.write(self._master_fd, data)
    except OSError as exc:  # A full buffer drops bytes, like a UART overrun.
      if exc.errno not in (errno.EAGAIN, errno.EWOULDBLOCK):
        raise

  def _close_fds(self) -> None:
    for fd in (self._master_fd, self._slave_fd):
      if fd is not None:
        try:
          os.close(fd)
        except OSError:
          pass
    self._master_fd = self._slave_fd = None
