"""Tests of the host driver (link.py) against the firmware (fake_robot.py)."""

import dataclasses
import struct
import subprocess
import sys
import time

import pytest
import serial

from mjsoccer.realrobot import fake_robot
from mjsoccer.realrobot import protocol
from mjsoccer.realrobot.fake_robot import RobotFirmware
from mjsoccer.realrobot.link import AckTracker
from mjsoccer.realrobot.link import LinkConfig
from mjsoccer.realrobot.link import LinkLostError
from mjsoccer.realrobot.link import MotorLink
from mjsoccer.realrobot.link import PortOpenError
from mjsoccer.realrobot.link import RobotNotRespondingError
from mjsoccer.realrobot.link import action_to_motor_values
from mjsoccer.realrobot.protocol import FrameDecoder
from mjsoccer.realrobot.protocol import MessageType

POLL_S = 0.002
WAIT_S = 2.0  # Upper bound for conditions expected within milliseconds.
LOST_PORT_DEADLINE_S = 0.5  # Required detection time of a vanished port.
WATCHDOG_TOLERANCE_S = 0.05  # Firmware tick, pty latency and test polling.


def wait_for(condition, timeout_s=WAIT_S):
  """Polls `condition` until true; returns the seconds it took."""
  start = time.monotonic()
  while not condition():
    if time.monotonic() - start > timeout_s:
      raise AssertionError(f"condition not met within {timeout_s} s")
    time.sleep(POLL_S)
  return time.monotonic() - start


class FakeClock:

  def __init__(self):
    self.now = 0.0

  def __call__(self):
    return self.now


@dataclasses.dataclass
class Robot:
  firmware: RobotFirmware
  port: str
  commands: list  # (frame, motor_values) per command, in order.

  def last_command_type(self):
    return self.commands[-1][0].msg_type

  def stops_since_last_motor(self):
    types = [frame.msg_type for frame, _ in self.commands]
    motor = max(i for i, t in enumerate(types) if t == MessageType.MOTOR)
    return types[motor + 1:].count(MessageType.STOP)


@pytest.fixture
def robot():
  commands = []
  firmware = RobotFirmware(
      on_command=lambda frame, values: commands.append((frame, values)))
  port = firmware.serve_on_pty()
  yield Robot(firmware, port, commands)
  firmware.close()


def acks_after(link, count):
  """Waits until `count` more ACKs than now have arrived."""
  target = link.stats.acks_received + count
  wait_for(lambda: link.stats.acks_received >= target)


# --- Configuration and actions ------------------------------------------------


def test_config_rejects_a_heartbeat_slower_than_the_watchdog_allows():
  with pytest.raises(ValueError,
                     match=r"heartbeat_hz >= 10 or raise watchdog_ms"):
    LinkConfig(port="x", heartbeat_hz=5, watchdog_ms=200)
  LinkConfig(port="x", heartbeat_hz=5, watchdog_ms=400)  # 2 per period: fine.


@pytest.mark.parametrize("overrides, message", [
    ({"max_motor_value": 120}, r"max_motor_value=120 must be in 1..100"),
    ({"action_speed": 80, "max_motor_value": 50}, r"action_speed=80"),
    ({"watchdog_ms": 10}, r"watchdog_ms=10 is out of range 50..2000"),
    ({"ack_timeout_s": 0}, r"ack_timeout_s must be > 0"),
])
def test_config_errors_name_the_field(overrides, message):
  with pytest.raises(ValueError, match=message):
    LinkConfig(port="x", **overrides)


@pytest.mark.parametrize("action, expected", [
    (0, (-60, -60)), (1, (-60, 0)), (2, (-60, 60)),
    (3, (0, -60)), (4, (0, 0)), (5, (0, 60)),
    (6, (60, -60)), (7, (60, 0)), (8, (60, 60)),
])
def test_actions_map_left_times_three_plus_right(action, expected):
  assert action_to_motor_values(action, 60) == expected


def test_out_of_range_action_explains_the_encoding():
  with pytest.raises(ValueError, match=r"action 9 is out of range 0..8; .*"
                     "left \\* 3 \\+ right"):
    action_to_motor_values(9, 60)


# --- ACK tracking (pure) ------------------------------------------------------


def test_tracker_counts_one_lost_ack_without_losing_the_link():
  tracker = AckTracker(ack_timeout_s=0.1)
  tracker.sent(1, now=0.00)
  tracker.sent(2, now=0.05)
  assert tracker.acked_seq(2, now=0.06)  # ACK 1 never came.
  assert tracker.missed == 1
  assert tracker.consecutive_missed == 0
  assert tracker.acked == 1
  assert tracker.last_rtt_s == pytest.approx(0.01)
  assert not tracker.acked_seq(1, now=0.07)  # Late: no longer pending.
  assert tracker.unexpected == 1


def test_tracker_counts_consecutive_expiries_until_an_ack_arrives():
  tracker = AckTracker(ack_timeout_s=0.1)
  for seq in range(4):
    tracker.sent(seq, now=0.05 * seq)
  assert tracker.next_deadline() == pytest.approx(0.1)
  assert tracker.expire(now=0.099) == 0
  assert tracker.expire(now=0.2) == 3  # Frames sent at 0, 0.05 and 0.1.
  assert tracker.consecutive_missed == 3
  assert tracker.acked_seq(3, now=0.21)
  assert tracker.consecutive_missed == 0
  assert tracker.missed == 3


# --- Firmware (pure, fake clock) ----------------------------------------------


def decode_acks(data):
  frames = FrameDecoder().feed(data)
  assert all(f.msg_type == MessageType.ACK for f in frames)
  return frames


def test_firmware_applies_motor_and_acks_with_telemetry():
  commands = []
  firmware = RobotFirmware(clock=FakeClock(),
                           on_command=lambda f, v: commands.append((f.seq, v)))
  (ack,) = decode_acks(firmware.feed(protocol.encode_motor(7, 50, -25)))
  assert firmware.motor_values == (50, -25)
  assert ack.seq == 7
  assert ack.telemetry() == protocol.Telemetry(
      flags=0, left_wheel_mrad_s=5000, right_wheel_mrad_s=-2500,
      battery_mv=7400)
  (ack,) = decode_acks(firmware.feed(protocol.encode_stop(8)))
  assert firmware.motor_values == (0, 0)
  assert commands == [(7, (50, -25)), (8, (0, 0))]


def test_firmware_saturates_raw_wire_values_and_flags_it():
  firmware = RobotFirmware(clock=FakeClock())
  frame = protocol.encode_frame(MessageType.MOTOR, 0,
                                struct.pack(">bb", 127, -128))
  (ack,) = decode_acks(firmware.feed(frame))
  assert firmware.motor_values == (100, -100)
  assert ack.telemetry().value_clamped


@pytest.mark.parametrize("config_ms, expected_ms", [(None, 200), (100, 100)])
def test_firmware_watchdog_trips_exactly_after_its_period(config_ms,
                                                          expected_ms):
  clock = FakeClock()
  firmware = RobotFirmware(clock=clock)
  if config_ms is not None:
    firmware.feed(protocol.encode_config(0, config_ms))
  firmware.feed(protocol.encode_motor(1, 40, 40))
  clock.now = expected_ms / 1000 - 0.001
  firmware.tick()
  assert firmware.motor_values == (40, 40)
  clock.now = expected_ms / 1000
  firmware.tick()
  assert firmware.motor_values == (0, 0)
  assert firmware.watchdog_trips == 1
  # The next ACK reports the trip once; a MOTOR frame drives again.
  (ack,) = decode_acks(firmware.feed(protocol.encode_motor(2, 30, 30)))
  assert ack.telemetry().watchdog_tripped
  assert firmware.motor_values == (30, 30)
  (ack,) = decode_acks(firmware.feed(protocol.encode_motor(3, 30, 30)))
  assert not ack.telemetry().watchdog_tripped


def test_firmware_watchdog_is_not_fed_by_corrupt_frames_or_acks():
  clock = FakeClock()
  firmware = RobotFirmware(clock=clock)
  firmware.feed(protocol.encode_motor(1, 40, 40))
  clock.now = 0.15
  corrupt = bytearray(protocol.encode_motor(2, 40, 40))
  corrupt[-1] ^= 0xFF
  assert firmware.feed(bytes(corrupt) + protocol.encode_ack(3)) == b""
  clock.now = 0.2
  firmware.tick()
  assert firmware.motor_values == (0, 0)
  assert firmware.decoder_stats.bad_crc == 1
  assert firmware.ignored_frames == 1


def test_firmware_saturates_config_to_its_range():
  firmware = RobotFirmware(clock=FakeClock())
  firmware.feed(protocol.encode_frame(MessageType.CONFIG, 0,
                                      struct.pack(">H", 5)))
  assert firmware.watchdog_ms == protocol.WATCHDOG_MS_MIN


def test_firmware_faults_drop_acks_and_silence():
  firmware = RobotFirmware(clock=FakeClock())
  firmware.drop_next_acks(1)
  assert firmware.feed(protocol.encode_motor(1, 10, 10)) == b""
  assert firmware.motor_values == (10, 10)  # Applied, just not acknowledged.
  assert len(decode_acks(firmware.feed(protocol.encode_motor(2, 10, 10)))) == 1
  firmware.go_silent()
  assert firmware.feed(protocol.encode_motor(3, 90, 90)) == b""
  assert firmware.motor_values == (10, 10)  # Input ignored too.
  with pytest.raises(ValueError, match="n_bytes=14 must be in 1..13"):
    firmware.inject_partial_frame(14)


# --- Opening ------------------------------------------------------------------


def test_missing_port_error_names_it_and_how_to_list_ports():
  link = MotorLink(LinkConfig(port="/dev/mjsoccer-no-such-port"))
  with pytest.raises(PortOpenError) as info:
    link.open()
  message = str(info.value)
  assert "'/dev/mjsoccer-no-such-port'" in message
  assert "python -m serial.tools.list_ports" in message


def test_robot_that_never_answers_fails_the_open(robot):
  robot.firmware.go_silent()
  config = LinkConfig(port=robot.port, connect_timeout_s=0.2)
  start = time.monotonic()
  with pytest.raises(RobotNotRespondingError) as info:
    MotorLink(config).open()
  assert time.monotonic() - start < 0.2 + 2 * config.ack_timeout_s
  assert f"'{robot.port}'" in str(info.value)
  assert "expect_acks=False" in str(info.value)
  assert "--no-acks" in str(info.value)  # The command line's way, for its users.


def test_the_robots_end_ends_the_session_as_a_normal_end(robot):
  from mjsoccer.realrobot.link import SessionEnded
  ends = []
  with MotorLink(LinkConfig(port=robot.port), on_end=ends.append) as link:
    link.send(10, 10)
    robot.firmware.end_session()
    deadline = time.monotonic() + 2.0
    with pytest.raises(SessionEnded, match="ended the session"):
      while time.monotonic() < deadline:
        link.check()
        time.sleep(0.01)
    assert link.error is None and len(ends) == 1  # Not a lost link; the run loop is told.
    wait_for(lambda: robot.firmware.motor_values == (0, 0))  # The heartbeat stops the motors.
    robot.firmware.go_silent()  # A robot that stops answering after END ...
    time.sleep(10 * link.config.ack_timeout_s)
    assert link.error is None  # ... has not lost the link.
    with pytest.raises(SessionEnded):
      link.check()


def test_one_way_link_on_a_loop_url_opens_and_sends():
  with MotorLink(LinkConfig(port="loop://", expect_acks=False)) as link:
    link.send(10, -10)
    # loop:// echoes our own CONFIG and MOTOR frames back: valid, not ACKs.
    wait_for(lambda: link.stats.ignored_frames >= 2)
    assert link.error is None


# --- Driving the robot over a pty ---------------------------------------------


def test_send_clamps_drives_the_robot_and_exposes_telemetry(robot):
  config = LinkConfig(port=robot.port, max_motor_value=80)
  with MotorLink(config) as link:
    assert robot.firmware.watchdog_ms == config.watchdog_ms  # CONFIG on open.
    assert link.send(120, -33.4) == (80, -33)
    wait_for(lambda: robot.firmware.motor_values == (80, -33))
    wait_for(lambda: link.telemetry is not None and
             link.telemetry.left_wheel_mrad_s == 8000)
    assert link.telemetry.right_wheel_mrad_s == -3300
    assert link.telemetry.battery_mv == 7400
    assert link.send_action(7) == (config.action_speed, 0)
    wait_for(lambda: robot.firmware.motor_values == (config.action_speed, 0))


def test_heartbeat_keeps_the_robot_running_without_new_commands(robot):
  with MotorLink(LinkConfig(port=robot.port)) as link:
    link.send(50, 50)
    start = len(robot.commands)
    time.sleep(0.5)  # 2.5 watchdog periods without send().
    repeats = len(robot.commands) - start
    assert robot.firmware.motor_values == (50, 50)
    assert robot.firmware.watchdog_trips == 0
    assert 7 <= repeats <= 11  # 20 Hz for 0.5 s.
    assert link.stats.missed_acks == 0


def test_sequence_numbers_wrap_without_losing_acks(robot):
  with MotorLink(LinkConfig(port=robot.port)) as link:
    for _ in range(3):  # Batches of 100 keep < 256 frames in flight.
      done = robot.firmware.commands_received + 100
      for i in range(100):
        link.send(i, -i)
      wait_for(lambda done=done: robot.firmware.commands_received >= done)
    wait_for(lambda: link.stats.acks_received >= 300)
    stats = link.stats
  seqs = [frame.seq for frame, _ in robot.commands]
  wrap = seqs.index(255)
  assert seqs[wrap + 1] == 0
  assert stats.missed_acks == 0 and stats.unexpected_acks == 0


# --- Faults -------------------------------------------------------------------


def test_garbage_from_the_robot_is_skipped(robot):
  with MotorLink(LinkConfig(port=robot.port)) as link:
    link.send(20, 20)
    robot.firmware.inject_garbage()
    wait_for(lambda: link.stats.decoder.garbage_bytes > 0)
    acks_after(link, 3)
    stats = link.stats
    assert stats.decoder.garbage_bytes == len(fake_robot.GARBAGE_DEFAULT)
    assert stats.missed_acks == 0
    assert link.error is None


def test_partial_frame_from_the_robot_is_rejected_and_acks_recovered(robot):
  with MotorLink(LinkConfig(port=robot.port)) as link:
    link.send(20, 20)
    robot.firmware.inject_partial_frame()
    wait_for(lambda: link.stats.decoder.bad_crc == 1)
    acks_after(link, 3)
    assert link.stats.missed_acks == 0
    assert link.error is None


def test_one_lost_ack_is_counted_and_the_link_survives(robot):
  with MotorLink(LinkConfig(port=robot.port)) as link:
    link.send(20, 20)
    robot.firmware.drop_next_acks(1)
    wait_for(lambda: link.stats.missed_acks == 1)
    acks_after(link, 3)
    stats = link.stats
    assert stats.missed_acks == 1
    assert stats.consecutive_missed_acks == 0
    assert link.error is None
    link.send(30, 30)  # Still usable.


def test_robot_going_silent_loses_the_link_and_its_watchdog_stops_it(robot):
  lost = []
  config = LinkConfig(port=robot.port)
  with MotorLink(config, on_lost=lost.append) as link:
    link.send(20, 20)
    wait_for(lambda: robot.firmware.motor_values == (20, 20))
    start = time.monotonic()
    robot.firmware.go_silent()
    assert link.wait_lost(WAIT_S)
    elapsed = time.monotonic() - start
    # At least one ACK timeout, at most the last of 3 misses plus one period.
    assert config.ack_timeout_s <= elapsed < 0.5
    assert lost == [link.error]
    message = str(link.error)
    assert f"'{robot.port}'" in message and "3 frames in a row" in message
    with pytest.raises(LinkLostError):
      link.send(20, 20)
  wait_for(lambda: robot.firmware.motor_values == (0, 0))


def test_port_closed_mid_run_is_reported_within_half_a_second(robot):
  with MotorLink(LinkConfig(port=robot.port)) as link:
    link.send(30, 30)
    wait_for(lambda: robot.firmware.motor_values == (30, 30))
    start = time.monotonic()
    robot.firmware.close_port()
    assert link.wait_lost(WAIT_S)
    assert time.monotonic() - start < LOST_PORT_DEADLINE_S
    with pytest.raises(LinkLostError) as info:
      link.send(30, 30)
  message = str(info.value)
  assert f"'{robot.port}'" in message
  assert "python -m serial.tools.list_ports" in message
  assert "cable" in message


class _WriteFailsPort:
  """A pyserial-like port whose writes fail once `unplugged` is set."""

  def __init__(self):
    self.unplugged = False

  def read(self, size=1):
    time.sleep(0.01)
    return b""

  def write(self, data):
    if self.unplugged:
      raise serial.SerialException("write failed: [Errno 5] Input/output error")
    return len(data)

  def close(self):
    pass


def test_write_failure_on_an_injected_port_raises_link_lost():
  port = _WriteFailsPort()
  config = LinkConfig(port="fake0", expect_acks=False)
  with MotorLink(config, serial_port=port) as link:
    link.send(10, 10)
    port.unplugged = True
    with pytest.raises(LinkLostError, match=r"'fake0' failed while writing"):
      link.send(10, 10)


def test_silent_host_trips_the_firmware_watchdog(robot):
  port = serial.serial_for_url(robot.port, timeout=0.05)
  try:
    port.write(protocol.encode_motor(0, 50, 50))
    start = time.monotonic()
    wait_for(lambda: robot.firmware.motor_values == (50, 50))
    wait_for(lambda: robot.firmware.motor_values == (0, 0))
    elapsed = time.monotonic() - start
  finally:
    port.close()
  watchdog_s = protocol.WATCHDOG_MS_DEFAULT / 1000
  assert watchdog_s - 0.005 <= elapsed <= watchdog_s + WATCHDOG_TOLERANCE_S
  assert robot.firmware.watchdog_trips == 1


# --- Stopping -----------------------------------------------------------------


def test_stop_on_context_exit(robot):
  with MotorLink(LinkConfig(port=robot.port)) as link:
    link.send(40, 40)
    wait_for(lambda: robot.firmware.motor_values == (40, 40))
  # close() returns once the robot acknowledged a STOP: no waiting needed.
  assert robot.firmware.motor_values == (0, 0)
  assert robot.last_command_type() == MessageType.STOP
  # Every repeat was written before close() returned; the fake robot's reader
  # thread may still be decoding the last ones.
  wait_for(lambda: robot.stops_since_last_motor() >= LinkConfig.stop_repeats)
  assert robot.firmware.watchdog_trips == 0


@pytest.mark.parametrize("exception", [RuntimeError, KeyboardInterrupt])
def test_stop_on_exception_inside_the_block(robot, exception):
  with pytest.raises(exception):
    with MotorLink(LinkConfig(port=robot.port)) as link:
      link.send(40, 40)
      wait_for(lambda: robot.firmware.motor_values == (40, 40))
      raise exception("camera crashed")
  assert robot.firmware.motor_values == (0, 0)
  assert robot.last_command_type() == MessageType.STOP
  # The fake robot's reader thread may still be decoding the last repeats.
  wait_for(lambda: robot.stops_since_last_motor() >= LinkConfig.stop_repeats)
  assert robot.firmware.watchdog_trips == 0


def test_stop_keeps_the_link_open_and_send_resumes(robot):
  with MotorLink(LinkConfig(port=robot.port)) as link:
    link.send(40, 40)
    wait_for(lambda: robot.firmware.motor_values == (40, 40))
    assert link.stop()
    wait_for(lambda: robot.firmware.motor_values == (0, 0))
    start = len(robot.commands)
    time.sleep(0.15)  # Three heartbeats: they repeat STOP, not the old MOTOR.
    assert len(robot.commands) > start
    assert {f.msg_type for f, _ in robot.commands[start:]} == {MessageType.STOP}
    assert link.command == (0, 0)
    link.send(20, 20)
    wait_for(lambda: robot.firmware.motor_values == (20, 20))


FORGETFUL_SCRIPT = """
import sys
from mjsoccer.realrobot.link import LinkConfig, MotorLink
link = MotorLink(LinkConfig(port=sys.argv[1])).open()
link.send(40, 40)
print("sent", flush=True)
sys.stdin.readline()  # Exit, never calling close(), once the test says so.
"""


def test_stop_at_interpreter_exit_without_close(robot):
  process = subprocess.Popen(
      [sys.executable, "-c", FORGETFUL_SCRIPT, robot.port],
      stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
  try:
    assert process.stdout.readline() == "sent\n"
    wait_for(lambda: robot.firmware.motor_values == (40, 40))
    process.communicate("\n", timeout=5)
  finally:
    process.kill()
  assert process.returncode == 0
  assert robot.firmware.motor_values == (0, 0)
  assert robot.last_command_type() == MessageType.STOP
  # The fake robot's reader thread may still be decoding the last repeats.
  wait_for(lambda: robot.stops_since_last_motor() >= LinkConfig.stop_repeats)
  assert robot.firmware.watchdog_trips == 0
