"""Framed binary codec for the host <-> robot serial link.

Pure functions and a pure incremental decoder: no I/O, no clocks. The wire
format is specified byte by byte in ``docs/protocol.md``; in short::

  AA 55 | LEN | TYPE | SEQ | PAYLOAD (LEN bytes) | CRC16 (big-endian)

The CRC is CRC-16/CCITT-FALSE (polynomial 0x1021, initial value 0xFFFF, no
reflection, no final XOR) over LEN, TYPE, SEQ and PAYLOAD. Multi-byte fields
are big-endian.

=======  ======  ==============  ============================================
type     value   direction       payload
=======  ======  ==============  ============================================
MOTOR    0x01    host -> robot   int8 left, int8 right (percent, -100..100)
STOP     0x02    host -> robot   (none)
CONFIG   0x03    host -> robot   uint16 watchdog_ms
ACK      0x81    robot -> host   (none), or 7 bytes of `Telemetry`
=======  ======  ==============  ============================================
"""

from __future__ import annotations

import dataclasses
import enum
import math
import struct

SOF = b"\xaa\x55"  # Start-of-frame marker.
HEADER_SIZE = 5  # SOF (2) + LEN + TYPE + SEQ.
CRC_SIZE = 2
FRAME_OVERHEAD = HEADER_SIZE + CRC_SIZE  # 7 bytes around the payload.
MAX_PAYLOAD_SIZE = 16  # A larger LEN byte is rejected at once.

CRC16_POLY = 0x1021
CRC16_INIT = 0xFFFF

SEQ_MODULO = 256  # Sequence numbers are uint8 and wrap 255 -> 0.

MOTOR_VALUE_MAX = 100  # Motor values are percent of full speed.

WATCHDOG_MS_DEFAULT = 200
WATCHDOG_MS_MIN = 50
WATCHDOG_MS_MAX = 2000

INT16_MIN, INT16_MAX = -(1 << 15), (1 << 15) - 1
UINT16_MAX = (1 << 16) - 1

# ACK telemetry flags (bit masks).
# The watchdog stopped running motors since the last ACK.
FLAG_WATCHDOG_TRIPPED = 0x01
# The acknowledged MOTOR frame held a value beyond +-100.
FLAG_VALUE_CLAMPED = 0x02

_TELEMETRY_FORMAT = ">BhhH"  # flags, left mrad/s, right mrad/s, battery mV.
TELEMETRY_SIZE = struct.calcsize(_TELEMETRY_FORMAT)  # 7


class MessageType(enum.IntEnum):
  """The TYPE byte."""
  MOTOR = 0x01
  STOP = 0x02
  CONFIG = 0x03
  ACK = 0x81
  END = 0x82  # Robot -> host: the session is over (a normal end, not a fault).


# Valid payload sizes per type; a frame of a known type with another LEN is
# rejected before its CRC is even read.
PAYLOAD_SIZES = {
    MessageType.MOTOR: (2,),
    MessageType.STOP: (0,),
    MessageType.CONFIG: (2,),
    MessageType.ACK: (0, TELEMETRY_SIZE),
    MessageType.END: (0,),
}


def crc16_ccitt(data: bytes, crc: int = CRC16_INIT) -> int:
  """CRC-16/CCITT-FALSE; ``crc16_ccitt(b"123456789") == 0x29B1``."""
  for byte in data:
    crc ^= byte << 8
    for _ in range(8):
      crc = ((crc << 1) ^ CRC16_POLY) if crc & 0x8000 else (crc << 1)
      crc &= 0xFFFF
  return crc


def next_seq(seq: int) -> int:
  """The sequence number after `seq`, wrapping 255 -> 0."""
  return (seq + 1) % SEQ_MODULO


def clamp_motor_value(value: float, limit: int = MOTOR_VALUE_MAX) -> int:
  """Rounds to the nearest integer (halves away from zero), then saturates.

  The result lies in ``[-limit, limit]``; `limit` itself is capped at
  `MOTOR_VALUE_MAX`. NaN and infinities are rejected rather than guessed.
  """
  if isinstance(value, bool) or not isinstance(value, (int, float)):
    raise TypeError(
        f"motor value must be an int or float, got {type(value).__name__} "
        f"{value!r}")
  if not math.isfinite(value):
    raise ValueError(
        f"motor value must be finite, got {value!r}; send 0 (or call stop()) "
        "to halt the motor")
  limit = min(int(limit), MOTOR_VALUE_MAX)
  rounded = int(math.copysign(math.floor(abs(value) + 0.5), value))
  return max(-limit, min(limit, rounded))


def _check_seq(seq: int) -> None:
  if not 0 <= seq < SEQ_MODULO:
    raise ValueError(
        f"sequence number {seq} is out of range 0..{SEQ_MODULO - 1}; wrap it "
        "with next_seq()")


def encode_frame(msg_type: int, seq: int, payload: bytes = b"") -> bytes:
  """Frames one message: SOF, LEN, TYPE, SEQ, payload and CRC."""
  _check_seq(seq)
  if len(payload) > MAX_PAYLOAD_SIZE:
    raise ValueError(
        f"payload of {len(payload)} bytes exceeds the {MAX_PAYLOAD_SIZE}-byte "
        "limit")
  body = bytes((len(payload), int(msg_type), seq)) + bytes(payload)
  return SOF + body + crc16_ccitt(body).to_bytes(CRC_SIZE, "big")


def encode_motor(seq: int, left: float, right: float) -> bytes:
  """A MOTOR frame; values are clamped with `clamp_motor_value`."""
  payload = struct.pack(">bb", clamp_motor_value(left),
                        clamp_motor_value(right))
  return encode_frame(MessageType.MOTOR, seq, payload)


def encode_stop(seq: int) -> bytes:
  """A STOP frame: both motors to zero at once."""
  return encode_frame(MessageType.STOP, seq)


def encode_end(seq: int = 0) -> bytes:
  """An END frame: the robot ends the session (its operator, or an emulator
  whose trials are done); the host stops its motors and exits normally."""
  return encode_frame(MessageType.END, seq)


def encode_config(seq: int, watchdog_ms: int) -> bytes:
  """A CONFIG frame setting the firmware watchdog period."""
  if not WATCHDOG_MS_MIN <= watchdog_ms <= WATCHDOG_MS_MAX:
    raise ValueError(
        f"watchdog_ms={watchdog_ms} is out of range "
        f"{WATCHDOG_MS_MIN}..{WATCHDOG_MS_MAX}")
  return encode_frame(MessageType.CONFIG, seq,
                      struct.pack(">H", int(watchdog_ms)))


@dataclasses.dataclass(frozen=True)
class Telemetry:
  """Robot state carried by an ACK."""
  flags: int = 0
  """Bit set of ``FLAG_*``."""
  left_wheel_mrad_s: int = 0
  """Measured left wheel speed, milliradians per second (signed)."""
  right_wheel_mrad_s: int = 0
  """Measured right wheel speed, milliradians per second (signed)."""
  battery_mv: int = 0
  """Battery voltage, millivolts."""

  @property
  def watchdog_tripped(self) -> bool:
    return bool(self.flags & FLAG_WATCHDOG_TRIPPED)

  @property
  def value_clamped(self) -> bool:
    return bool(self.flags & FLAG_VALUE_CLAMPED)


def _saturate(value: int, low: int, high: int) -> int:
  return max(low, min(high, int(value)))


def encode_ack(seq: int, telemetry: Telemetry | None = None) -> bytes:
  """An ACK echoing `seq`; wheel speeds and battery saturate to their fields."""
  if telemetry is None:
    return encode_frame(MessageType.ACK, seq)
  if not 0 <= telemetry.flags <= 0xFF:
    raise ValueError(f"telemetry flags {telemetry.flags:#x} do not fit a byte")
  payload = struct.pack(
      _TELEMETRY_FORMAT, telemetry.flags,
      _saturate(telemetry.left_wheel_mrad_s, INT16_MIN, INT16_MAX),
      _saturate(telemetry.right_wheel_mrad_s, INT16_MIN, INT16_MAX),
      _saturate(telemetry.battery_mv, 0, UINT16_MAX))
  return encode_frame(MessageType.ACK, seq, payload)


@dataclasses.dataclass(frozen=True)
class Frame:
  """One decoded, CRC-checked frame."""
  msg_type: MessageType
  seq: int
  payload: bytes = b""

  def _expect(self, msg_type: MessageType) -> None:
    if self.msg_type != msg_type:
      raise ValueError(
          f"frame is {self.msg_type.name}, not {msg_type.name}")

  def motor_values(self) -> tuple[int, int]:
    """(left, right) of a MOTOR frame, raw int8 as sent (not clamped)."""
    self._expect(MessageType.MOTOR)
    return struct.unpack(">bb", self.payload)

  def watchdog_ms(self) -> int:
    """The watchdog period of a CONFIG frame."""
    self._expect(MessageType.CONFIG)
    return struct.unpack(">H", self.payload)[0]

  def telemetry(self) -> Telemetry | None:
    """The telemetry of an ACK frame, or None for a bare ACK."""
    self._expect(MessageType.ACK)
    if not self.payload:
      return None
    return Telemetry(*struct.unpack(_TELEMETRY_FORMAT, self.payload))


@dataclasses.dataclass
class DecoderStats:
  """Counters kept by `FrameDecoder`."""
  frames: int = 0
  """Valid frames returned."""
  garbage_bytes: int = 0
  """Bytes skipped while hunting for a start-of-frame marker."""
  bad_crc: int = 0
  """Candidate frames whose CRC did not match."""
  bad_length: int = 0
  """Candidate frames whose LEN is too big or wrong for their TYPE."""
  unknown_type: int = 0
  """CRC-valid frames of a TYPE this codec does not know (skipped)."""


class FrameDecoder:
  """Incremental decoder: feed it bytes as they arrive, get whole frames.

  Resynchronisation rule: bytes before ``AA 55`` are garbage and dropped. A
  candidate frame that fails its LEN or CRC check loses only its first byte;
  the rest is scanned again, so a real frame hidden behind a false start or a
  truncated frame is still found. A partial frame waits for more bytes.
  """

  def __init__(self):
    self._buffer = bytearray()
    self.stats = DecoderStats()

  @property
  def pending_bytes(self) -> int:
    """Bytes buffered while waiting for the rest of a frame."""
    return len(self._buffer)

  def reset(self) -> None:
    """Drops any partial frame (statistics are kept)."""
    self._buffer.clear()

  def feed(self, data: bytes) -> list[Frame]:
    """Consumes `data` and returns the frames it completes, in order."""
    self._buffer += data
    frames = []
    while True:
      frame, done = self._next()
      if frame is not None:
        frames.append(frame)
      if done:
        return frames

  def _next(self) -> tuple[Frame | None, bool]:
    """Decodes at most one frame; `done` is True when more bytes are needed."""
    buf = self._buffer
    start = buf.find(SOF)
    if start < 0:
      # Keep a trailing first SOF byte: it may start a frame.
      keep = 1 if buf[-1:] == SOF[:1] else 0
      self.stats.garbage_bytes += len(buf) - keep
      del buf[:len(buf) - keep]
      return None, True
    if start:
      self.stats.garbage_bytes += start
      del buf[:start]
    if len(buf) < HEADER_SIZE:
      return None, True
    length, type_byte, seq = buf[2], buf[3], buf[4]
    msg_type = _known_type(type_byte)
    if length > MAX_PAYLOAD_SIZE or (
        msg_type is not None and length not in PAYLOAD_SIZES[msg_type]):
      self.stats.bad_length += 1
      del buf[:1]
      return None, False
    size = FRAME_OVERHEAD + length
    if len(buf) < size:
      return None, True
    crc = int.from_bytes(buf[size - CRC_SIZE:size], "big")
    if crc != crc16_ccitt(buf[2:size - CRC_SIZE]):
      self.stats.bad_crc += 1
      del buf[:1]
      return None, False
    payload = bytes(buf[HEADER_SIZE:size - CRC_SIZE])
    del buf[:size]
    if msg_type is None:
      self.stats.unknown_type += 1
      return None, False
    self.stats.frames += 1
    return Frame(msg_type, seq, payload), False


def _known_type(type_byte: int) -> MessageType | None:
  try:
    return MessageType(type_byte)
  except ValueError:
    return None
