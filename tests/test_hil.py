"""Hardware-in-the-loop: the real-robot loop against the MuJoCo emulator."""

from __future__ import annotations

import json
import subprocess
import sys
import time

import numpy as np
import pytest

from mjsoccer import paper
from mjsoccer import stats
from mjsoccer.hil import bench_hil
from mjsoccer.hil import emulator as emulator_lib
from mjsoccer.hil import trials as hil_trials_lib
from mjsoccer.learners import qtable_io
from mjsoccer.perception import states
from mjsoccer.realrobot import policy as policy_lib
from mjsoccer.realrobot import protocol
from mjsoccer.realrobot import run as run_lib

SIZE = (80, 60)
N_TRIALS = 3
TRIAL_STEPS = 60
PORT_LOST_DEADLINE_S = 0.5
WATCHDOG_S = 0.2  # The link configures the firmware's 200 ms watchdog.
# The watchdog runs from the last frame received, up to a frame period (and
# a poll) before the port goes.
WATCHDOG_EARLY_S = 1 / 30 + 0.01
MOTORS_ZERO_S = 3.0  # bench_hil's own give-up time; ~0.2 s on an idle machine.
WATCHDOG_STEPS = 6  # Control steps of 1/30 s before 200 ms have passed.
EMULATOR_START_TIMEOUT_S = 60.0  # Imports on a loaded machine.


@pytest.fixture(scope="module")
def loaded(tmp_path_factory):
  """An arbitrary but fixed Q^g policy (random values): the loop, not skill."""
  path = tmp_path_factory.mktemp("hil") / "qg.npz"
  values = np.random.default_rng(5).normal(
      size=(states.N_STATES_G, paper.NUM_ACTIONS))
  qtable_io.save_qtable(path, values, space="g", seed=0, hyperparameters=dict(
      image_size=list(SIZE), max_hold_steps=10))
  return policy_lib.load_policy(policy=path)


@pytest.mark.slow
def test_hil_trials_match_the_simulator_trial_for_trial(loaded):
  setup = hil_trials_lib.TrialSetup(task="shoot_avoid", trials=N_TRIALS,
                               time_limit_steps=TRIAL_STEPS)
  simulated = hil_trials_lib.simulate_trials(loaded, setup)
  hil = hil_trials_lib.hil_trials(loaded, setup)
  assert hil.stop_reasons == ["stopped"] * N_TRIALS
  assert [(r.success, r.steps, r.collisions) for r in hil.reports] == [
      (o.success, o.steps, o.collisions) for o in simulated]
  assert len(hil.added_latency_s) == sum(o.steps for o in simulated)
  assert hil.motors_after_run == (0, 0)
  comparison = bench_hil.compare(simulated, hil.reports)
  assert comparison["identical_trials"] == N_TRIALS
  assert comparison["indistinguishable"]


def result_line(printed, name):
  """What follows "<name> success:" in the bench's output."""
  line = next(row for row in printed.splitlines() if f"{name} success:" in row)
  return line.split("success:")[1].strip()


@pytest.mark.slow
def test_the_bench_reports_rates_latency_and_stop_times(loaded, tmp_path,
                                                        capsys):
  out = tmp_path / "bench.json"
  assert bench_hil.main([
      "--policy", loaded.tables[0], "--trials", "2", "--time-limit-steps",
      str(TRIAL_STEPS), "--stop-repeats", "1", "--json", str(out)]) == 0
  printed = capsys.readouterr().out
  sim, hil = (result_line(printed, name) for name in ("simulator", "HIL"))
  assert sim == hil and sim.startswith(("0/2", "1/2", "2/2"))
  assert "statistically indistinguishable: McNemar exact p = 1" in printed
  assert "host latency beyond perception: median" in printed
  result = json.loads(out.read_text())
  assert result["comparison"]["identical_trials"] == 2
  assert result["motors_after_run"] == [0, 0]
  stop, = result["stop_times"]
  assert stop["stop_reason"] == "link_lost"
  assert stop["run_stopped_s"] < PORT_LOST_DEADLINE_S
  # The firmware's watchdog stopped them: the host could send no STOP.
  assert WATCHDOG_S - WATCHDOG_EARLY_S <= stop["motors_zero_s"] < MOTORS_ZERO_S
  assert result["added_latency"]["count"] == 2 * TRIAL_STEPS - sum(
      TRIAL_STEPS - t["hil_steps"] for t in result["trials"])


def test_emulated_motors_follow_the_firmware_and_its_watchdog():
  """Lock-step: the watchdog counts simulated time (200 ms = 6 steps)."""
  config = emulator_lib.EmulatorConfig(task="shoot", lockstep=True)
  with emulator_lib.RobotEmulator(config) as emulator:
    emulator.reset_trial([0, 0])
    emulator.firmware.feed(protocol.encode_motor(0, 50, -100))
    emulator.camera.read()  # The start frame: no step.
    wheels = []
    for _ in range(WATCHDOG_STEPS + 2):
      emulator.camera.read()  # One step with the firmware's values.
      wheels.append(emulator.wheel_command)
    assert wheels[:WATCHDOG_STEPS] == [(0.5, -1.0)] * WATCHDOG_STEPS
    assert wheels[-1] == (0.0, 0.0) and emulator.motor_values == (0, 0)
    assert emulator.firmware.watchdog_trips == 1


def test_wilson_and_mcnemar_figures():
  interval = stats.wilson_interval(5, 10)
  assert (interval.low, interval.high) == pytest.approx((0.2366, 0.7634), abs=1e-4)
  assert stats.wilson_interval(0, 4).high == pytest.approx(0.4899, abs=1e-4)
  assert stats.mcnemar_exact_p(0, 0) == 1.0
  assert stats.mcnemar_exact_p(0, 6) == pytest.approx(2 / 64)
  assert stats.two_proportion_p(5, 10, 5, 10) == 1.0


def _start_emulator(*options):
  """The emulator command (one shoot trial) and its printed serial port and camera URL."""
  process = subprocess.Popen(
      [sys.executable, "-m", "mjsoccer.hil.emulator", "--task", "shoot", "--trials", "1",
       *options], stdout=subprocess.PIPE, text=True)
  lines = {}
  deadline = time.monotonic() + EMULATOR_START_TIMEOUT_S
  while len(lines) < 2 and time.monotonic() < deadline:
    line = process.stdout.readline()
    if not line:
      break
    key, _, value = line.partition(": ")
    if key in ("serial port", "camera"):
      lines[key] = value.strip()
  return process, lines


@pytest.mark.slow
def test_the_emulator_command_serves_a_port_and_a_camera_stream(loaded, capsys):
  """Two processes: the emulator, and the run command reading its stream."""
  process, lines = _start_emulator("--time-limit-steps", "900")
  try:
    assert set(lines) == {"serial port", "camera"}, lines
    assert lines["camera"].startswith("http://127.0.0.1:")
    code = run_lib.main([
        "--camera", lines["camera"], "--port", lines["serial port"],
        "--policy", loaded.tables[0], "--action-speed", "100",
        "--max-frames", "20", "--status-hz", "0", "--ack-timeout", "2",
        "--write-timeout", "1"])
    assert code == run_lib.EXIT_OK, capsys.readouterr().err
  finally:
    process.terminate()
    process.wait(10)


@pytest.mark.slow
def test_the_emulators_last_trial_ends_the_clients_run_normally(loaded, capsys):
  """With --trials the emulator sends END when done: the client stops its
  motors and exits 0 (not 'link lost', not 'camera lost')."""
  process, lines = _start_emulator("--time-limit-steps", "20")
  try:
    code = run_lib.main([
        "--camera", lines["camera"], "--port", lines["serial port"],
        "--policy", loaded.tables[0], "--action-speed", "100", "--duration", "60",
        "--status-hz", "0", "--ack-timeout", "2", "--write-timeout", "1"])
    out = capsys.readouterr().out
    assert code == run_lib.EXIT_OK, out
    assert "run ended (robot_ended)" in out and "motors stopped: yes" in out
    assert "camera lost" not in out
    assert process.wait(30) == 0
  finally:
    process.terminate()
    process.wait(10)


@pytest.mark.slow
def test_a_memory_designs_tables_drive_the_emulator_as_in_the_simulator(tmp_path):
  """The host keeps the design's memory from its frames and actions as the simulator does."""
  path = tmp_path / "qg@clock_near.npz"
  values = np.random.default_rng(6).normal(size=(2 * states.N_STATES_G, paper.NUM_ACTIONS))
  qtable_io.save_qtable(path, values, space="g@clock_near", seed=0, hyperparameters=dict(
      image_size=list(SIZE), max_hold_steps=10))
  loaded = policy_lib.load_policy(policy=path)
  assert loaded.method == "only_qg@clock_near" and loaded.design == "clock_near"
  assert loaded.record_space_name == "g@clock_near"
  setup = hil_trials_lib.TrialSetup(task="shoot_avoid", trials=2, time_limit_steps=90)
  simulated = hil_trials_lib.simulate_trials(loaded, setup)
  hil = hil_trials_lib.hil_trials(loaded, setup)
  assert [(r.success, r.steps, r.collisions) for r in hil.reports] == [
      (o.success, o.steps, o.collisions) for o in simulated]
  paper_policy = policy_lib.load_policy(policy=_paper_table(tmp_path, values[::2]))
  assert [(o.steps, o.decisions) for o in hil_trials_lib.simulate_trials(paper_policy, setup)] != [
      (o.steps, o.decisions) for o in simulated]  # The memory changed what it did.


def _paper_table(folder, values):
  path = folder / "qg.npz"
  qtable_io.save_qtable(path, np.ascontiguousarray(values), space="g", seed=0,
                        hyperparameters=dict(image_size=list(SIZE), max_hold_steps=10))
  return path


def test_the_printed_command_names_the_newest_run_with_a_table(tmp_path):
  import os
  runs = tmp_path / "runs"
  assert emulator_lib._newest_run(runs)[0] == "runs/<name>"
  for age, name in ((200, "older"), (100, "newer"), (0, "no-table")):
    folder = runs / name / "qtables"
    folder.mkdir(parents=True)
    if name != "no-table":
      (folder / "qg_seed0.npz").write_bytes(b"")
      os.utime(runs / name, (1e9 - age, 1e9 - age))
  assert emulator_lib._newest_run(runs) == (str(runs / "newer"), "")
