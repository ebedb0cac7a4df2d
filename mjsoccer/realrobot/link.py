"""Host-side driver of the serial motor link (``docs/protocol.md``).

Usage::

  config = LinkConfig(port="/dev/ttyUSB0")
  with MotorLink(config) as link:
    while running:
      link.send_action(policy(state))  # or link.send(left, right)
      if camera_lost:
        link.stop()

`MotorLink` owns two daemon threads while open: a reader that matches ACKs
and keeps the latest telemetry, and a heartbeat that retransmits the current
command whenever nothing was sent for ``1 / heartbeat_hz`` s and expires
unanswered frames. Any failure (port error, write timeout, `max_missed_acks`
frames in a row without ACK) becomes a `LinkLostError`, raised by the next
`send`/`check` call and passed to the optional ``on_lost`` callback. Leaving
the ``with`` block for any reason (normal exit, exception, KeyboardInterrupt),
`close()` and interpreter exit all send STOP before the port is closed.

Policy actions (`send_action`): ``action = left * 3 + right`` with each motor
direction 0 = backward, 1 = stop, 2 = forward, at ``LinkConfig.action_speed``.
"""

from __future__ import annotations

import atexit
import collections
import dataclasses
import logging
import threading
import time
from typing import Any
from typing import Callable

import serial
import serial.tools.list_ports

from mjsoccer import paper
from mjsoccer.realrobot import protocol

_log = logging.getLogger(__name__)

MS_PER_S = 1000.0
N_ACTIONS = paper.NUM_ACTIONS
BACKWARD, HOLD, FORWARD = 0, 1, 2  # Per-motor direction codes of an action.
DIRECTION_SIGNS = (-1, 0, 1)  # Indexed by direction code.
READ_CHUNK_MAX = 256
MIN_WAIT_S = 0.001  # Shortest heartbeat-thread sleep, so it never spins.
MIN_HEARTBEATS_PER_WATCHDOG = 2  # One lost heartbeat must not trip the robot.
THREAD_JOIN_SLACK_S = 0.5
LIST_PORTS_HINT = "python -m serial.tools.list_ports"


class LinkError(RuntimeError):
  """Base class of the motor link's errors."""


class PortOpenError(LinkError):
  """The serial port could not be opened."""


class RobotNotRespondingError(LinkError):
  """The port opened, but no robot acknowledged the opening CONFIG frame."""


class LinkLostError(LinkError):
  """The link failed while running; the motors were sent STOP (best effort)."""


class SessionEnded(LinkError):
  """The robot sent END: it ended the session, a normal end (not a fault)."""


@dataclasses.dataclass(frozen=True)
class LinkConfig:
  """Settings of the host side of the link."""
  port: str
  """Serial port or pyserial URL: ``/dev/ttyUSB0``, ``COM3``, ``loop://``."""
  baudrate: int = 115200
  """Line speed; must match the firmware (8N1, no flow control)."""
  read_timeout_s: float = 0.05
  """Serial read timeout; bounds how long the reader waits per read."""
  write_timeout_s: float = 0.25
  """Serial write timeout; a write that blocks longer loses the link. pyserial
  checks it after the write returns, so on a busy host a write that only
  waited for the CPU can exceed a tight value; 0.25 s still stops a run on a
  vanished port well within 0.5 s."""
  heartbeat_hz: float = 20.0
  """The current command is retransmitted at least this often."""
  ack_timeout_s: float = 0.1
  """A frame unacknowledged after this long counts as a missed ACK."""
  max_missed_acks: int = 3
  """This many frames in a row without ACK lose the link."""
  watchdog_ms: int = protocol.WATCHDOG_MS_DEFAULT
  """Firmware watchdog period, sent to the robot in a CONFIG frame on open."""
  max_motor_value: int = protocol.MOTOR_VALUE_MAX
  """`send` saturates motor values to +-this (percent of full speed)."""
  action_speed: int = 60
  """Motor value of 'forward' (and minus that of 'backward') in actions."""
  connect_timeout_s: float = 1.0
  """How long `open` waits for the robot's first ACK."""
  expect_acks: bool = True
  """False for a one-way link: no handshake and no ACK tracking."""
  stop_repeats: int = 3
  """STOP frames sent back to back by `stop` and `close`."""

  def __post_init__(self):
    positive = ("baudrate", "read_timeout_s", "write_timeout_s", "heartbeat_hz",
                "ack_timeout_s", "connect_timeout_s", "max_missed_acks",
                "stop_repeats")
    for name in positive:
      if not getattr(self, name) > 0:
        raise ValueError(f"LinkConfig.{name} must be > 0, got "
                         f"{getattr(self, name)!r}")
    if not (protocol.WATCHDOG_MS_MIN <= self.watchdog_ms
            <= protocol.WATCHDOG_MS_MAX):
      raise ValueError(
          f"LinkConfig.watchdog_ms={self.watchdog_ms} is out of range "
          f"{protocol.WATCHDOG_MS_MIN}..{protocol.WATCHDOG_MS_MAX}")
    min_hz = MIN_HEARTBEATS_PER_WATCHDOG * MS_PER_S / self.watchdog_ms
    if self.heartbeat_hz < min_hz:
      raise ValueError(
          f"LinkConfig.heartbeat_hz={self.heartbeat_hz} is too slow for "
          f"watchdog_ms={self.watchdog_ms}: the robot would stop between "
          f"heartbeats; use heartbeat_hz >= {min_hz:g} or raise watchdog_ms")
    if not 0 < self.max_motor_value <= protocol.MOTOR_VALUE_MAX:
      raise ValueError(
          f"LinkConfig.max_motor_value={self.max_motor_value} must be in "
          f"1..{protocol.MOTOR_VALUE_MAX} (percent of full speed)")
    if not 0 <= self.action_speed <= self.max_motor_value:
      raise ValueError(
          f"LinkConfig.action_speed={self.action_speed} must be in "
          f"0..max_motor_value={self.max_motor_value}")


def action_to_motor_values(action: int, speed: int) -> tuple[int, int]:
  """Maps a policy action (``left * 3 + right``) to (left, right) values."""
  if not 0 <= action < N_ACTIONS:
    raise ValueError(
        f"action {action} is out of range 0..{N_ACTIONS - 1}; an action is "
        "left * 3 + right with 0=backward, 1=stop, 2=forward")
  left, right = divmod(int(action), len(DIRECTION_SIGNS))
  return DIRECTION_SIGNS[left] * speed, DIRECTION_SIGNS[right] * speed


class AckTracker:
  """Matches ACKs to sent frames; pure, times are passed in.

  ACKs arrive in order over a serial line, so an ACK for a frame also settles
  every older pending frame as missed. Only frames that expire with no later
  ACK count towards `consecutive_missed`: an ACK proves the link alive.
  """

  def __init__(self, ack_timeout_s: float):
    self._ack_timeout_s = ack_timeout_s
    # SEQ -> time sent, oldest first.
    self._pending: collections.OrderedDict[int, float] = (
        collections.OrderedDict())
    self.reset()

  def reset(self) -> None:
    """Forgets pending frames and zeroes the counters."""
    self._pending.clear()
    self.acked = 0
    self.missed = 0
    self.consecutive_missed = 0
    self.unexpected = 0
    self.last_rtt_s: float | None = None

  def sent(self, seq: int, now: float) -> None:
    if self._pending.pop(seq, None) is not None:
      self.missed += 1  # The seq wrapped round while still pending.
    self._pending[seq] = now

  def acked_seq(self, seq: int, now: float) -> bool:
    """Records an ACK; False if it matches no pending frame."""
    if seq not in self._pending:
      self.unexpected += 1
      return False
    while True:
      pending_seq, sent_time = self._pending.popitem(last=False)
      if pending_seq == seq:
        break
      self.missed += 1
    self.acked += 1
    self.consecutive_missed = 0
    self.last_rtt_s = now - sent_time
    return True

  def expire(self, now: float) -> int:
    """Counts frames older than the ACK timeout as missed; returns how many."""
    expired = 0
    while self._pending:
      seq, sent_time = next(iter(self._pending.items()))
      if now - sent_time < self._ack_timeout_s:
        break
      del self._pending[seq]
      expired += 1
    self.missed += expired
    self.consecutive_missed += expired
    return expired

  def next_deadline(self) -> float | None:
    """When the oldest pending frame expires, or None."""
    if not self._pending:
      return None
    return next(iter(self._pending.values())) + self._ack_timeout_s


@dataclasses.dataclass(frozen=True)
class LinkStats:
  """A snapshot of the link's counters."""
  frames_sent: int
  acks_received: int
  missed_acks: int
  consecutive_missed_acks: int
  unexpected_acks: int
  """ACKs matching no pending frame (late, or duplicated)."""
  ignored_frames: int
  """Valid frames that are not ACKs (e.g. our own frames on ``loop://``)."""
  watchdog_trips: int
  """ACKs reporting that the firmware watchdog stopped the motors."""
  last_rtt_s: float | None
  decoder: protocol.DecoderStats


def open_serial_port(config: LinkConfig) -> Any:
  """Opens `config.port` with pyserial; errors name the port and a fix."""
  try:
    return serial.serial_for_url(
        config.port, baudrate=config.baudrate, timeout=config.read_timeout_s,
        write_timeout=config.write_timeout_s, exclusive=True)
  except (serial.SerialException, OSError, ValueError) as exc:
    raise PortOpenError(
        f"could not open serial port '{config.port}': {exc}. Available "
        f"ports: {_available_ports()}. List them with `{LIST_PORTS_HINT}`; "
        "on Linux you may need to be in the 'dialout' group, and no other "
        "program may hold the port.") from exc


def _available_ports() -> str:
  try:
    names = sorted(info.device for info in serial.tools.list_ports.comports())
  except Exception:  # pylint: disable=broad-except
    return "(could not be listed)"
  return ", ".join(names) if names else "none found"


class MotorLink:
  """Drives the robot's two motors over a serial port.

  Args:
    config: link settings.
    serial_port: an open pyserial-like object (``read``, ``write``, ``close``;
      optionally ``in_waiting`` and ``cancel_read``) to use instead of opening
      ``config.port``; the link closes it.
    on_lost: called (from a link thread) with the `LinkLostError` when the
      link fails, e.g. to stop the control loop.
    on_end: called (from the reader thread) with `SessionEnded` when the robot
      sends END; from then on the heartbeat sends STOP and missed ACKs are
      not a lost link.
  """

  def __init__(self, config: LinkConfig, serial_port: Any = None,
               on_lost: Callable[[LinkLostError], None] | None = None,
               on_end: Callable[[SessionEnded], None] | None = None):
    self._config = config
    self._port = serial_port
    self._on_lost = on_lost
    self._on_end = on_end
    self._period_s = 1.0 / config.heartbeat_hz
    self._lock = threading.RLock()
    self._tracker = AckTracker(config.ack_timeout_s)
    self._decoder = protocol.FrameDecoder()
    self._seq = 0
    self._command: tuple[int, int] | None = None  # None means STOP.
    self._last_tx = float("-inf")
    self._frames_sent = 0
    self._ignored_frames = 0
    self._watchdog_trips = 0
    self._telemetry: protocol.Telemetry | None = None
    self._error: LinkLostError | None = None
    self._ended: SessionEnded | None = None  # The robot's END, once received.
    self._lost = threading.Event()
    self._acked = threading.Event()
    self._stop_seqs: set[int] = set()  # STOP frames sent by stop()/close().
    self._stop_acked = threading.Event()
    self._stop_threads = threading.Event()
    self._threads: list[threading.Thread] = []
    self._is_open = False
    self._closed = False

  # --- Properties -------------------------------------------------------------

  @property
  def config(self) -> LinkConfig:
    return self._config

  @property
  def is_open(self) -> bool:
    return self._is_open

  @property
  def error(self) -> LinkLostError | None:
    """The error that lost the link, or None while it is healthy."""
    return self._error

  @property
  def command(self) -> tuple[int, int]:
    """The (left, right) motor values being sent; (0, 0) after `stop`."""
    with self._lock:
      return self._command or (0, 0)

  @property
  def telemetry(self) -> protocol.Telemetry | None:
    """Telemetry of the latest ACK, or None before the first one."""
    with self._lock:
      return self._telemetry

  @property
  def stats(self) -> LinkStats:
    with self._lock:
      tracker = self._tracker
      return LinkStats(
          frames_sent=self._frames_sent, acks_received=tracker.acked,
          missed_acks=tracker.missed,
          consecutive_missed_acks=tracker.consecutive_missed,
          unexpected_acks=tracker.unexpected,
          ignored_frames=self._ignored_frames,
          watchdog_trips=self._watchdog_trips, last_rtt_s=tracker.last_rtt_s,
          decoder=dataclasses.replace(self._decoder.stats))

  # --- Lifecycle --------------------------------------------------------------

  def open(self) -> MotorLink:
    """Opens the port, checks the robot answers, starts the threads."""
    if self._is_open or self._closed:
      raise LinkError("a MotorLink opens once; create a new one to reconnect")
    if self._port is None:
      self._port = open_serial_port(self._config)
    reset_input = getattr(self._port, "reset_input_buffer", None)
    if reset_input is not None:
      reset_input()
    self._is_open = True
    self._start_thread(self._read_loop, "reader")
    try:
      self._handshake()
    except BaseException:
      self._closed = True
      self._shutdown()
      raise
    self._start_thread(self._heartbeat_loop, "heartbeat")
    atexit.register(self.close)
    return self

  def _handshake(self) -> None:
    """Sends CONFIG until the robot ACKs one (if ACKs are expected)."""
    config = self._config
    start = time.monotonic()
    attempts = 0
    while True:
      self._transmit(config_frame=True)
      attempts += 1
      if not config.expect_acks:
        return
      if self._acked.wait(config.ack_timeout_s):
        with self._lock:
          self._tracker.reset()  # Misses while connecting do not count.
        return
      if self._error is not None:
        raise self._error
      if time.monotonic() - start >= config.connect_timeout_s:
        raise RobotNotRespondingError(
            f"no acknowledgement from the robot on '{config.port}' within "
            f"{config.connect_timeout_s:g} s ({attempts} CONFIG frames sent "
            f"at {config.baudrate} baud). Check that the robot is powered and "
            "runs the mjsoccer firmware (docs/protocol.md), that the baudrate "
            "matches and no other program holds the port; for a one-way link "
            "(a robot that sends no ACKs) pass --no-acks to "
            "python -m mjsoccer.realrobot.run, or LinkConfig(expect_acks=False) "
            "from Python.")

  def close(self) -> None:
    """Sends STOP (best effort, a few times), then closes the port."""
    if self._closed:
      return
    self._closed = True
    atexit.unregister(self.close)
    if self._is_open:
      with self._lock:
        self._command = None  # The heartbeat must not resume the motors.
      self._send_stops()
      if self._config.expect_acks and self._error is None:
        if not self._stop_acked.wait(self._config.ack_timeout_s):
          _log.warning("robot on '%s' did not acknowledge STOP on close",
                       self._config.port)
    self._shutdown()

  def _shutdown(self) -> None:
    self._stop_threads.set()
    cancel_read = getattr(self._port, "cancel_read", None)
    if cancel_read is not None:
      try:
        cancel_read()
      except Exception:  # pylint: disable=broad-except
        pass
    for thread in self._threads:
      if thread is not threading.current_thread():
        thread.join(self._config.read_timeout_s + THREAD_JOIN_SLACK_S)
    try:
      self._port.close()
    except Exception:  # pylint: disable=broad-except
      pass
    self._is_open = False

  def __enter__(self) -> MotorLink:
    if not self._is_open:
      self.open()
    return self

  def __exit__(self, *exc_info) -> None:
    self.close()

  # --- Commands ---------------------------------------------------------------

  def check(self) -> None:
    """Raises the `LinkLostError` if the link failed, `SessionEnded` if the
    robot ended the session, or `LinkError` if it is not open."""
    if self._ended is not None:  # The robot's END first: what follows it is no fault.
      raise self._ended
    if self._error is not None:
      raise self._error
    if not self._is_open:
      raise LinkError(
          "the link is not open; call open() or use `with MotorLink(...)`")

  def send(self, left: float, right: float) -> tuple[int, int]:
    """Sets and transmits the motor values; returns them after clamping.

    Values are rounded and saturated to ``+-config.max_motor_value``
    (`protocol.clamp_motor_value`). The heartbeat repeats them until changed.
    """
    self.check()
    limit = self._config.max_motor_value
    values = (protocol.clamp_motor_value(left, limit),
              protocol.clamp_motor_value(right, limit))
    with self._lock:
      self._command = values
      self._transmit()
    return values

  def send_action(self, action: int) -> tuple[int, int]:
    """Sends a policy action at ``config.action_speed``; see the module doc."""
    return self.send(*action_to_motor_values(action, self._config.action_speed))

  def stop(self) -> bool:
    """Stops the motors now; the heartbeat repeats STOP until the next send.

    Never raises (it is the safety path); returns False if no STOP frame
    could be written.
    """
    with self._lock:
      self._command = None
    return self._send_stops()

  def _send_stops(self) -> bool:
    with self._lock:
      self._stop_seqs.clear()
      self._stop_acked.clear()
    written = False
    for _ in range(self._config.stop_repeats):
      try:
        with self._lock:
          self._stop_seqs.add(self._transmit(force_stop=True))
        written = True
      except Exception:  # pylint: disable=broad-except
        break
    return written

  # --- Transmission -----------------------------------------------------------

  def _transmit(self, config_frame: bool = False,
                force_stop: bool = False) -> int:
    """Writes one frame (CONFIG, or the current command); returns its SEQ."""
    with self._lock:
      seq = self._seq
      self._seq = protocol.next_seq(seq)
      if config_frame:
        frame = protocol.encode_config(seq, self._config.watchdog_ms)
      elif force_stop or self._command is None:
        frame = protocol.encode_stop(seq)
      else:
        frame = protocol.encode_motor(seq, *self._command)
      try:
        self._port.write(frame)
      except serial.SerialTimeoutException as exc:
        error = LinkLostError(
            f"write to serial port '{self._config.port}' timed out after "
            f"{self._config.write_timeout_s:g} s ({exc}); the port is not "
            "draining: check the cable, flow control and that the robot reads "
            "its input.")
      except (serial.SerialException, OSError) as exc:
        error = self._port_error("writing to", exc)
      else:
        now = time.monotonic()
        self._last_tx = now
        self._frames_sent += 1
        if self._config.expect_acks:
          self._tracker.sent(seq, now)
        return seq
    self._fail(error)
    raise error

  def _port_error(self, action: str, exc: BaseException) -> LinkLostError:
    return LinkLostError(
        f"serial port '{self._config.port}' failed while {action} it: {exc}. "
        "The USB cable or adapter may be unplugged or the robot powered off: "
        "check the cable and power, check the port still exists with "
        f"`{LIST_PORTS_HINT}`, then open a new MotorLink.")

  def _fail(self, error: LinkLostError) -> None:
    """Records the first failure, stops the threads, tries to stop the robot."""
    with self._lock:
      if self._error is not None:
        return
      self._error = error
      self._command = None
    self._stop_threads.set()
    _log.error("%s", error)
    self._send_stops()
    if self._on_lost is not None:
      try:
        self._on_lost(error)
      except Exception:  # pylint: disable=broad-except
        _log.exception("on_lost callback failed")
    self._lost.set()  # Last: wait_lost() returns after STOP and on_lost.

  def wait_lost(self, timeout_s: float | None = None) -> bool:
    """Blocks until the link is lost and handled, or `timeout_s` passes.

    Returns True if lost; by then STOP was attempted and `on_lost` called.
    """
    return self._lost.wait(timeout_s)

  # --- Threads ----------------------------------------------------------------

  def _start_thread(self, target: Callable[[], None], role: str) -> None:
    thread = threading.Thread(
        target=target, name=f"MotorLink-{role}({self._config.port})",
        daemon=True)
    self._threads.append(thread)
    thread.start()

  def _read_loop(self) -> None:
    port = self._port
    while not self._stop_threads.is_set():
      try:
        waiting = getattr(port, "in_waiting", 0)
        data = port.read(max(1, min(waiting, READ_CHUNK_MAX)))
      except Exception as exc:  # pylint: disable=broad-except
        if not self._stop_threads.is_set():
          self._fail(self._port_error("reading from", exc))
        return
      if data:
        self._handle_bytes(data)

  def _handle_bytes(self, data: bytes) -> None:
    now = time.monotonic()
    with self._lock:
      for frame in self._decoder.feed(data):
        if frame.msg_type == protocol.MessageType.END:
          if self._ended is None:
            self._ended = SessionEnded(f"the robot on '{self._config.port}' ended the session")
            self._command = None  # The heartbeat sends STOP from now on.
            if self._on_end is not None:
              try:
                self._on_end(self._ended)
              except Exception:  # pylint: disable=broad-except
                _log.exception("on_end callback failed")
          continue
        if frame.msg_type != protocol.MessageType.ACK:
          self._ignored_frames += 1
          continue
        if not self._tracker.acked_seq(frame.seq, now):
          continue
        if frame.seq in self._stop_seqs:
          self._stop_acked.set()
        telemetry = frame.telemetry()
        if telemetry is not None:
          self._telemetry = telemetry
          if telemetry.watchdog_tripped:
            self._watchdog_trips += 1
            _log.warning("robot on '%s' reports its watchdog stopped the "
                         "motors", self._config.port)
        self._acked.set()

  def _heartbeat_loop(self) -> None:
    config = self._config
    while not self._stop_threads.is_set():
      now = time.monotonic()
      lost = None
      with self._lock:
        if config.expect_acks and self._ended is None:  # After END, silence is no loss.
          self._tracker.expire(now)
          if self._tracker.consecutive_missed >= config.max_missed_acks:
            lost = self._missed_acks_error()
        due = now - self._last_tx >= self._period_s
      if lost is not None:
        self._fail(lost)
        return
      if due:
        try:
          self._transmit()
        except LinkLostError:
          return
      with self._lock:
        wake = self._last_tx + self._period_s
        deadline = self._tracker.next_deadline()
      if deadline is not None:
        wake = min(wake, deadline)
      self._stop_threads.wait(max(MIN_WAIT_S, wake - time.monotonic()))

  def _missed_acks_error(self) -> LinkLostError:
    config = self._config
    return LinkLostError(
        f"robot on '{config.port}' stopped answering: "
        f"{self._tracker.consecutive_missed} frames in a row got no ACK within "
        f"{config.ack_timeout_s * MS_PER_S:.0f} ms. Check the robot's power "
        f"and battery, the cable or radio, and the baudrate ({config.baudrate}"
        f"); STOP was sent, and the firmware watchdog stops the motors after "
        f"{config.watchdog_ms} ms without frames.")
