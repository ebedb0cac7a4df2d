"""Hardware-in-the-loop: the real-robot loop against the MuJoCo emulator."""

from __future__ import annotations

import subprocess
import sys
import time

import numpy as np
import pytest

from mjsoccer.learners import qtable_io
from mjsoccer.perception import states
from mjsoccer.realrobot import bench_hil
from mjsoccer.realrobot import emulator as emulator_lib
from mjsoccer.realrobot import policy as policy_lib
from mjsoccer.realrobot import protocol
from mjsoccer.realrobot import run as run_lib
from mjsoccer.tasks import actions

SIZE = (80, 60)
N_TRIALS = 3
TRIAL_STEPS = 60
PORT_LOST_DEADLINE_S = 0.5
WATCHDOG_S = 0.2  # The link configures the firmware's 200 ms watchdog.
WATCHDOG_SLACK_S = 0.15
EMULATOR_START_TIMEOUT_S = 60.0  # Imports on a loaded machine.


@pytest.fixture(scope="module")
def loaded(tmp_path_factory):
  """An arbitrary but fixed Q^g policy (random values): the loop, not skill."""
  path = tmp_path_factory.mktemp("hil") / "qg.npz"
  values = np.random.default_rng(5).normal(
      size=(states.N_STATES_G, actions.NUM_ACTIONS))
  qtable_io.save_qtable(path, values, space="g", seed=0, hyperparameters=dict(
      image_size=list(SIZE), max_hold_steps=10))
  return policy_lib.load_policy(policy=path)


def test_hil_trials_match_the_simulator_trial_for_trial(loaded):
  setup = bench_hil.TrialSetup(task="shoot_avoid", trials=N_TRIALS,
                               time_limit_steps=TRIAL_STEPS)
  simulated = bench_hil.simulate_trials(loaded, setup)
  hil = bench_hil.hil_trials(loaded, setup)
  assert hil.stop_reasons == ["stopped"] * N_TRIALS
  assert [(r.success, r.steps, r.collisions) for r in hil.reports] == [
      (o.success, o.steps, o.collisions) for o in simulated]
  assert len(hil.added_latency_s) == sum(o.steps for o in simulated)
  assert hil.motors_after_run == (0, 0)
  comparison = bench_hil.compare(simulated, hil.reports)
  assert comparison["identical_trials"] == N_TRIALS
  assert comparison["indistinguishable"]


def test_a_vanished_port_stops_the_run_and_the_emulated_motors():
  stop = bench_hil.measure_stop(*SIZE)
  assert stop.stop_reason == "link_lost"
  assert stop.run_stopped_s is not None
  assert stop.run_stopped_s < PORT_LOST_DEADLINE_S
  assert stop.motors_zero_s is not None
  assert stop.motors_zero_s < WATCHDOG_S + WATCHDOG_SLACK_S


def test_emulated_motors_follow_the_firmware_and_its_watchdog():
  config = emulator_lib.EmulatorConfig(task="shoot", lockstep=True)
  with emulator_lib.RobotEmulator(config) as emulator:
    emulator.reset_trial([0, 0])
    emulator.firmware.feed(protocol.encode_motor(0, 50, -100))
    emulator.camera.read()  # The start frame: no step.
    emulator.camera.read()  # One step with the firmware's values.
    assert emulator.wheel_command == (0.5, -1.0)
    time.sleep(WATCHDOG_S + WATCHDOG_SLACK_S)
    emulator.firmware.tick()
    emulator.camera.read()
    assert emulator.motor_values == (0, 0)
    assert emulator.wheel_command == (0.0, 0.0)
    assert emulator.steps == 2


def test_wilson_and_mcnemar_figures():
  interval = bench_hil.wilson_interval(5, 10)
  assert (interval.low, interval.high) == pytest.approx((0.2366, 0.7634), abs=1e-4)
  assert bench_hil.wilson_interval(0, 4).high == pytest.approx(0.4899, abs=1e-4)
  assert bench_hil.mcnemar_exact_p(0, 0) == 1.0
  assert bench_hil.mcnemar_exact_p(0, 6) == pytest.approx(2 / 64)
  assert bench_hil.two_proportion_p(5, 10, 5, 10) == 1.0


def test_the_emulator_command_serves_a_port_and_a_camera_stream(loaded, tmp_path):
  """Two processes: the emulator, and the run command reading its stream."""
  process = subprocess.Popen(
      [sys.executable, "-m", "mjsoccer.realrobot.emulator", "--task", "shoot",
       "--trials", "1", "--time-limit-steps", "900"],
      stdout=subprocess.PIPE, text=True)
  try:
    lines = {}
    deadline = time.monotonic() + EMULATOR_START_TIMEOUT_S
    while len(lines) < 2 and time.monotonic() < deadline:
      line = process.stdout.readline()
      if not line:
        break
      key, _, value = line.partition(": ")
      if key in ("serial port", "camera"):
        lines[key] = value.strip()
    assert set(lines) == {"serial port", "camera"}, lines
    assert lines["camera"].startswith("http://127.0.0.1:")
    code = run_lib.main([
        "--camera", lines["camera"], "--port", lines["serial port"],
        "--policy", loaded.tables[0], "--action-speed", "100",
        "--max-frames", "20", "--status-hz", "0", "--ack-timeout", "2",
        "--write-timeout", "1"])
    assert code == run_lib.EXIT_OK
  finally:
    process.terminate()
    process.wait(10)
