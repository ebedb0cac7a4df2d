"""Tests of the serial frame codec (mjsoccer.realrobot.protocol)."""

import binascii
import math
import pathlib
import random

import pytest
import serial

from mjsoccer.realrobot import protocol
from mjsoccer.realrobot.protocol import FrameDecoder
from mjsoccer.realrobot.protocol import MessageType
from mjsoccer.realrobot.protocol import Telemetry

DOC = pathlib.Path(__file__).resolve().parents[1] / "docs" / "protocol.md"

MOTOR_EXAMPLE_HEX = "aa 55 02 01 05 3c c4 11 fb"
ACK_EXAMPLE_HEX = "aa 55 07 81 05 01 17 70 e8 90 1c e8 d5 e6"
STOP_EXAMPLE_HEX = "aa 55 00 02 06 ca 38"
CONFIG_EXAMPLE_HEX = "aa 55 02 03 00 00 c8 96 17"
ACK_EXAMPLE_TELEMETRY = Telemetry(
    flags=protocol.FLAG_WATCHDOG_TRIPPED, left_wheel_mrad_s=6000,
    right_wheel_mrad_s=-6000, battery_mv=7400)


def test_crc_matches_the_standard_check_value_and_binascii():
  assert protocol.crc16_ccitt(b"123456789") == 0x29B1
  rng = random.Random(0)
  for _ in range(50):
    data = bytes(rng.randrange(256) for _ in range(rng.randrange(1, 30)))
    assert protocol.crc16_ccitt(data) == binascii.crc_hqx(data, 0xFFFF)


@pytest.mark.parametrize("frame, expected_hex", [
    (protocol.encode_motor(5, 60, -60), MOTOR_EXAMPLE_HEX),
    (protocol.encode_ack(5, ACK_EXAMPLE_TELEMETRY), ACK_EXAMPLE_HEX),
    (protocol.encode_stop(6), STOP_EXAMPLE_HEX),
    (protocol.encode_config(0, 200), CONFIG_EXAMPLE_HEX),
])
def test_worked_examples_match_the_document(frame, expected_hex):
  assert frame == bytes.fromhex(expected_hex)
  assert expected_hex in DOC.read_text()


def test_worked_motor_example_decodes():
  (frame,) = FrameDecoder().feed(bytes.fromhex(MOTOR_EXAMPLE_HEX))
  assert frame.msg_type == MessageType.MOTOR
  assert frame.seq == 5
  assert frame.motor_values() == (60, -60)


def test_round_trip_of_every_message_type():
  telemetry = Telemetry(flags=protocol.FLAG_VALUE_CLAMPED,
                        left_wheel_mrad_s=-123, right_wheel_mrad_s=4567,
                        battery_mv=7012)
  data = (protocol.encode_motor(1, -100, 100) + protocol.encode_stop(2) +
          protocol.encode_config(3, 750) + protocol.encode_ack(4) +
          protocol.encode_ack(5, telemetry))
  decoder = FrameDecoder()
  frames = decoder.feed(data)
  assert [f.msg_type for f in frames] == [
      MessageType.MOTOR, MessageType.STOP, MessageType.CONFIG, MessageType.ACK,
      MessageType.ACK]
  assert [f.seq for f in frames] == [1, 2, 3, 4, 5]
  assert frames[0].motor_values() == (-100, 100)
  assert frames[2].watchdog_ms() == 750
  assert frames[3].telemetry() is None
  assert frames[4].telemetry() == telemetry
  assert frames[4].telemetry().value_clamped
  assert not frames[4].telemetry().watchdog_tripped
  assert decoder.stats == protocol.DecoderStats(frames=5)
  assert decoder.pending_bytes == 0


def test_accessor_of_the_wrong_type_names_both_types():
  (frame,) = FrameDecoder().feed(protocol.encode_stop(0))
  with pytest.raises(ValueError, match="frame is STOP, not MOTOR"):
    frame.motor_values()


def test_garbage_before_and_between_frames_is_skipped_and_counted():
  garbage_a = b"\x00\x01\x02"
  garbage_b = b"\xff\x55\x13\x37"
  data = (garbage_a + protocol.encode_motor(1, 10, 20) + garbage_b +
          protocol.encode_motor(2, 30, 40))
  decoder = FrameDecoder()
  frames = decoder.feed(data)
  assert [f.motor_values() for f in frames] == [(10, 20), (30, 40)]
  assert decoder.stats.garbage_bytes == len(garbage_a) + len(garbage_b)


def test_false_start_in_garbage_does_not_hide_the_next_frame():
  # "AA 55 05" looks like a header with LEN 5 and swallows the real frame's
  # first bytes; the one-byte resync still finds it.
  decoder = FrameDecoder()
  false_start = b"\xaa\x55\x05\x99\x00"
  frames = decoder.feed(false_start + protocol.encode_motor(7, 1, 2))
  assert [(f.seq, f.motor_values()) for f in frames] == [(7, (1, 2))]
  assert decoder.stats.bad_crc + decoder.stats.bad_length >= 1


def test_frames_split_byte_by_byte_decode_once_complete():
  data = protocol.encode_motor(9, -5, 5) + protocol.encode_ack(
      9, ACK_EXAMPLE_TELEMETRY)
  decoder = FrameDecoder()
  frames = []
  for i in range(len(data)):
    new = decoder.feed(data[i:i + 1])
    frames += new
    if i < 8:  # The 9-byte MOTOR frame is not complete yet.
      assert not new
  assert [f.msg_type for f in frames] == [MessageType.MOTOR, MessageType.ACK]
  assert frames[1].telemetry() == ACK_EXAMPLE_TELEMETRY
  assert decoder.stats.garbage_bytes == 0


def test_partial_frame_waits_then_a_following_frame_is_recovered():
  decoder = FrameDecoder()
  partial = protocol.encode_ack(1, ACK_EXAMPLE_TELEMETRY)[:6]
  assert decoder.feed(partial) == []
  assert decoder.pending_bytes == len(partial)
  frames = decoder.feed(protocol.encode_ack(2, ACK_EXAMPLE_TELEMETRY))
  assert [f.seq for f in frames] == [2]
  assert decoder.stats.bad_crc == 1


def test_bad_checksum_is_rejected_counted_and_next_frame_decoded():
  corrupt = bytearray(protocol.encode_motor(1, 50, 50))
  corrupt[5] ^= 0x01  # Flip one payload bit.
  decoder = FrameDecoder()
  frames = decoder.feed(bytes(corrupt) + protocol.encode_motor(2, 60, 60))
  assert [f.seq for f in frames] == [2]
  assert decoder.stats.bad_crc == 1
  assert decoder.stats.frames == 1


def test_bad_lengths_are_rejected_and_counted():
  decoder = FrameDecoder()
  too_long = b"\xaa\x55\x11\x01\x00"  # LEN 17 > 16.
  wrong_for_type = protocol.encode_frame(MessageType.MOTOR, 3, b"\x01\x02\x03")
  frames = decoder.feed(too_long + wrong_for_type + protocol.encode_stop(4))
  assert [f.msg_type for f in frames] == [MessageType.STOP]
  assert decoder.stats.bad_length == 2


def test_unknown_type_with_valid_crc_is_skipped_and_counted():
  decoder = FrameDecoder()
  frames = decoder.feed(protocol.encode_frame(0x42, 1, b"xyz") +
                        protocol.encode_stop(2))
  assert [f.seq for f in frames] == [2]
  assert decoder.stats.unknown_type == 1


def test_sequence_numbers_wrap_from_255_to_0():
  assert protocol.next_seq(254) == 255
  assert protocol.next_seq(255) == 0
  frames = FrameDecoder().feed(protocol.encode_stop(255) +
                               protocol.encode_stop(protocol.next_seq(255)))
  assert [f.seq for f in frames] == [255, 0]
  with pytest.raises(ValueError, match="256 is out of range 0..255"):
    protocol.encode_stop(256)


@pytest.mark.parametrize("value, expected", [
    (0, 0), (100, 100), (-100, -100), (150, 100), (-150, -100), (1e9, 100),
    (2.5, 3), (-2.5, -3), (0.49, 0), (-0.5, -1), (42.4, 42),
])
def test_clamping_rounds_half_away_from_zero_then_saturates(value, expected):
  assert protocol.clamp_motor_value(value) == expected


def test_clamping_to_a_lower_limit_and_on_the_wire():
  assert protocol.clamp_motor_value(80, limit=50) == 50
  assert protocol.clamp_motor_value(-80, limit=50) == -50
  assert protocol.clamp_motor_value(80, limit=500) == 80
  (frame,) = FrameDecoder().feed(protocol.encode_motor(0, 300, -300))
  assert frame.motor_values() == (100, -100)


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_clamping_rejects_non_finite_values(value):
  with pytest.raises(ValueError, match="must be finite"):
    protocol.clamp_motor_value(value)


def test_clamping_rejects_non_numbers():
  with pytest.raises(TypeError, match="int or float, got str"):
    protocol.clamp_motor_value("50")
  with pytest.raises(TypeError, match="got bool"):
    protocol.clamp_motor_value(True)


def test_config_range_is_checked():
  with pytest.raises(ValueError,
                     match="watchdog_ms=10 is out of range 50..2000"):
    protocol.encode_config(0, 10)


def test_telemetry_saturates_to_its_fields():
  frame = protocol.encode_ack(0, Telemetry(left_wheel_mrad_s=10**6,
                                           right_wheel_mrad_s=-10**6,
                                           battery_mv=-5))
  telemetry = FrameDecoder().feed(frame)[0].telemetry()
  assert telemetry.left_wheel_mrad_s == 32767
  assert telemetry.right_wheel_mrad_s == -32768
  assert telemetry.battery_mv == 0


def test_codec_over_a_loop_url_with_noise():
  port = serial.serial_for_url("loop://", timeout=0.05)
  try:
    sent = [protocol.encode_motor(seq, seq - 200, 200 - seq)
            for seq in (250, 251, 252)]
    port.write(b"\x13\xaa" + sent[0] + b"\x00" + sent[1] + sent[2][:4])
    port.write(sent[2][4:])
    decoder = FrameDecoder()
    frames = []
    while len(frames) < 3:
      data = port.read(max(1, port.in_waiting))
      assert data, "loop:// returned nothing before all frames decoded"
      frames += decoder.feed(data)
  finally:
    port.close()
  assert [(f.seq, f.motor_values()) for f in frames] == [
      (250, (50, -50)), (251, (51, -51)), (252, (52, -52))]
  assert decoder.stats.garbage_bytes == 3
