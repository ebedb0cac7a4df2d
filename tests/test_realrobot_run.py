"""Tests of the real-robot policy loading and run loop (no hardware)."""

from __future__ import annotations

import json
import pathlib
import threading
import time

import numpy as np
import pytest

from mjsoccer import paper
from mjsoccer import tasks
from mjsoccer.hil.trials import wait_until
from mjsoccer.learners import coordination
from mjsoccer.learners import decisions
from mjsoccer.learners import qtable_io
from mjsoccer.perception import Perception
from mjsoccer.perception import states
from mjsoccer.perception.synthetic_frame import representative_frame
from mjsoccer.realrobot import policy as policy_lib
from mjsoccer.realrobot import run as run_lib
from mjsoccer.realrobot import video
from mjsoccer.realrobot.fake_robot import RobotFirmware
from mjsoccer.realrobot.link import LinkConfig
from mjsoccer.realrobot.link import MotorLink
from mjsoccer.recording import read_rrd_summary
from mjsoccer.rollout import episodes
from mjsoccer.training import evaluation

SIZE = (80, 60)
HYPER = {"image_size": list(SIZE), "max_hold_steps": 30}
PORT_LOST_DEADLINE_S = 0.5  # The run must stop this soon after the port goes.
WATCHDOG_S = 0.2  # LinkConfig's default watchdog, which the host configures.
ZERO_WITHIN_S = 2.0  # The 200 ms watchdog, with room for a loaded machine.
LIVE_FPS = 30.0
STOP_DEADLINE_S = 0.5  # STOP reaches the firmware (its watchdog is 2 s).
# The fake robot shares the test's CPU; on a loaded machine its answers (and
# pyserial's write timeout check) lag, which is not what these tests test.
TOLERANT = dict(ack_timeout_s=0.5, max_missed_acks=10, write_timeout_s=1.0)


def _save(path, space, seed=0, hyper=HYPER, fill=None):
  rng = np.random.default_rng(seed)
  values = rng.normal(size=(states.STATE_SPACE_SIZES[space], paper.NUM_ACTIONS))
  if fill is not None:
    values[:] = 0.0
    values[:, fill] = 1.0
  qtable_io.save_qtable(path, values, space=space, hyperparameters=hyper,
                        seed=seed)
  return str(path)


@pytest.fixture(scope="module")
def tables(tmp_path_factory):
  folder = tmp_path_factory.mktemp("tables")
  paths = dict(
      qg=_save(folder / "qg.npz", "g"), qr=_save(folder / "qr.npz", "r"),
      qc=_save(folder / "qc.npz", "c"),
      forward=_save(folder / "forward.npz", "g", fill=paper.FORWARD_ACTION),
      qg_160=_save(folder / "qg_160.npz", "g",
                   hyper={"image_size": [160, 120], "max_hold_steps": 30}))
  # A Q^g table whose metadata claims another state count or layout.
  values = np.zeros((states.N_STATES_G, paper.NUM_ACTIONS))
  for name, space in (("bad_states", {"n_states": 320}),
                      ("bad_layout", {"layout": "mjsoccer-states-v0"})):
    metadata = {"format": qtable_io.FORMAT_NAME,
                "format_version": qtable_io.FORMAT_VERSION,
                "state_space": {"name": "g", "n_states": states.N_STATES_G,
                                "n_actions": 9,
                                "layout": qtable_io.STATE_LAYOUT_VERSION} | space,
                "hyperparameters": HYPER, "seed": 0, "package_version": "x",
                "extra": {}}
    np.savez(folder / f"{name}.npz", values=values,
             metadata=np.array(json.dumps(metadata)))
    paths[name] = str(folder / f"{name}.npz")
  run = folder / "run"
  (run / "qtables").mkdir(parents=True)
  _save(run / "qtables" / "qg_seed3.npz", "g", seed=3)
  _save(run / "qtables" / "qr_seed3.npz", "r", seed=3)
  _save(run / "qtables" / "gm_sarsa_qg_seed3.npz", "g", seed=3)
  _save(run / "qtables" / "gm_sarsa_qr_seed3.npz", "r", seed=3)
  for name, space in (("w_learning_wg", "g"), ("w_learning_wr", "r")):
    qtable_io.save_qtable(run / "qtables" / f"{name}_seed3.npz",
                          np.full((states.STATE_SPACE_SIZES[space], 1), 0.5 if space == "r" else 0.2),
                          space=space, kind="w", hyperparameters=HYPER, seed=3)
  paths["run"] = str(run)
  return paths


# --- Policy loading ---------------------------------------------------------------


def test_the_method_is_inferred_from_the_tables(tables):
  assert policy_lib.load_policy(policy=tables["qg"]).method == "only_qg"
  loaded = policy_lib.load_policy(policy=tables["qg"], reflexive=tables["qr"])
  assert loaded.method == "sum" and loaded.record_space == "c"
  learned = policy_lib.load_policy(policy=tables["qc"])
  assert learned.method == "learn"
  assert learned.max_hold_steps == 30 and learned.image_size == SIZE


def test_a_run_folder_gives_the_tables_of_a_seed(tables):
  loaded = policy_lib.load_policy(run_dir=tables["run"], method="switch", seed=3)
  assert loaded.tables[0].endswith("qg_seed3.npz")
  assert loaded.tables[1].endswith("qr_seed3.npz")
  assert loaded.switch_rule == "only_enemy_large"
  with pytest.raises(policy_lib.PolicyMismatchError,
                     match=r"has no learn_seed3\.npz.*--seed"):
    policy_lib.load_policy(run_dir=tables["run"], method="learn", seed=3)
  with pytest.raises(policy_lib.PolicyMismatchError, match="--run needs --method"):
    policy_lib.load_policy(run_dir=tables["run"])


@pytest.mark.parametrize("method", ["top_q", "min_worst", "soft_sum"])
def test_methods_beyond_the_paper_load_both_modules_like_sum(tables, method):
  loaded = policy_lib.load_policy(run_dir=tables["run"], method=method, seed=3)
  assert [pathlib.Path(t).name for t in loaded.tables] == ["qg_seed3.npz", "qr_seed3.npz"]
  assert loaded.record_space == "c"
  with pytest.raises(policy_lib.PolicyMismatchError,
                     match=f"--method {method} combines Q\\^g with Q\\^r"):
    policy_lib.load_policy(method=method, policy=tables["qg"])


def test_learned_modular_methods_load_their_own_tables(tables):
  gm = policy_lib.load_policy(run_dir=tables["run"], method="gm_sarsa", seed=3)
  assert [pathlib.Path(t).name for t in gm.tables] == ["gm_sarsa_qg_seed3.npz",
                                                       "gm_sarsa_qr_seed3.npz"]
  assert isinstance(gm.policy, coordination.SumPolicy)
  from_files = policy_lib.load_policy(method="gm_sarsa", policy=tables["qg"],
                                      reflexive=tables["qr"])
  assert from_files.method == "gm_sarsa"
  w = policy_lib.load_policy(run_dir=tables["run"], method="w_learning", seed=3)
  assert [pathlib.Path(t).name for t in w.tables] == [
      "qg_seed3.npz", "qr_seed3.npz", "w_learning_wg_seed3.npz", "w_learning_wr_seed3.npz"]
  assert w.policy.chooser(0, 0) == "r"  # W^r = 0.5 > W^g = 0.2 everywhere.
  with pytest.raises(policy_lib.PolicyMismatchError, match="from its training run: --run"):
    policy_lib.load_policy(method="w_learning", policy=tables["qg"], reflexive=tables["qr"])


@pytest.mark.parametrize("kwargs,message", [
    (dict(method="only_qg", policy="qc"),
     r"--method only_qg needs a Q\^g table .* holds space 'c', a Q\^c .*"
     r"--method learn"),
    (dict(method="learn", policy="qg"), r"needs a Q\^c table .* space 'g'"),
    (dict(policy="qr"), "cannot shoot alone"),
    (dict(method="sum", policy="qg"), "give the Q\\^r table as --reflexive"),
    (dict(method="only_qg", policy="qg", reflexive="qr"),
     "takes no --reflexive"),
    (dict(method="sum", policy="qg", reflexive="qg"),
     r"needs a Q\^r table .* as --reflexive"),
    (dict(policy="qg", reflexive="qr", method="switch", run_dir="run"),
     "not both"),
])
def test_mismatched_tables_are_refused(tables, kwargs, message):
  kwargs = {key: tables.get(value, value) if key != "method" else value
            for key, value in kwargs.items()}
  with pytest.raises(policy_lib.PolicyMismatchError, match=message):
    policy_lib.load_policy(**kwargs)


def test_a_table_of_another_state_count_or_layout_is_refused(tables):
  with pytest.raises(qtable_io.QTableSpaceError, match="declares 320 states"):
    policy_lib.load_policy(policy=tables["bad_states"])
  with pytest.raises(qtable_io.QTableSpaceError, match="state layout"):
    policy_lib.load_policy(policy=tables["bad_layout"])


def test_a_table_trained_at_another_image_size_is_refused(tables):
  loaded = policy_lib.load_policy(policy=tables["qg_160"])
  loaded.check_image_size(160, 120)
  with pytest.raises(policy_lib.PolicyMismatchError,
                     match=r"trained on 160x120 .* runs at 80x60.*"
                           r"--width 160 --height 120"):
    loaded.check_image_size(80, 60)
  with pytest.raises(policy_lib.PolicyMismatchError, match="disagree on image_size"):
    policy_lib.load_policy(policy=tables["qg_160"], reflexive=tables["qr"])


def test_held_policy_acts_exactly_like_the_simulator_trial(tables):
  """Fed the simulator's percepts, it chooses the simulator's actions."""
  loaded = policy_lib.load_policy(policy=tables["qg"], reflexive=tables["qr"],
                                  method="sum", max_hold_steps=5)
  env = tasks.load("shoot_avoid", seed=0, time_limit_steps=60)
  env.task.reseed([1, 2])
  percepts, sim_actions = [], []
  choose = evaluation.decide(loaded.policy, np.random.default_rng(7))

  def choose_and_note(observation, state):
    if not percepts:  # The trial's first percept; on_step notes the others.
      percepts.append(env.task.last_percept)
    return choose(observation, state)

  def note(info):
    sim_actions.append(info.action)
    percepts.append(env.task.last_percept)

  episodes.run_trial(env, key=decisions.DECISION_SPACES["sum"], choose=choose_and_note,
                     max_hold_steps=loaded.max_hold_steps, on_step=note)
  env.physics.close_renderers()
  held = policy_lib.HeldPolicy(loaded, np.random.default_rng(7))
  host_actions = [held(p).action for p in percepts[:len(sim_actions)]]
  assert host_actions == sim_actions
  assert len(set(sim_actions)) > 1  # The test saw decisions change.


def test_held_policy_holds_until_the_state_changes_or_the_cap():
  perception = Perception()
  scene = perception(representative_frame(*SIZE))
  empty = perception(np.zeros((SIZE[1], SIZE[0], 3), np.uint8))
  q_g = np.zeros((states.N_STATES_G, paper.NUM_ACTIONS))
  loaded = policy_lib.LoadedPolicy(
      method="only_qg", policy=policy_lib.coordination.OnlyQgPolicy(q_g),
      decision_key=decisions.DECISION_KEYS["only_qg"], record_space="g",
      max_hold_steps=3, image_size=SIZE, tables=("zeros",))
  held = policy_lib.HeldPolicy(loaded, np.random.default_rng(0))
  decided = [held(p).decided for p in [scene] * 7 + [empty]]
  assert decided == [True, False, False, True, False, False, True, True]


# --- Run loop -----------------------------------------------------------------------


def _synthetic(n_frames=None, paced=True, fail_at=None):
  frame = representative_frame(*SIZE)

  def make(index):
    if fail_at is not None and index == fail_at[0]:
      raise fail_at[1]
    return frame.copy()

  return video.SyntheticSource(make, n_frames=n_frames, paced=paced)


def _held(tables, name="qg"):
  return policy_lib.HeldPolicy(policy_lib.load_policy(policy=tables[name]),
                               np.random.default_rng(0))


def test_dry_run_loop_drives_printed_motors_and_reports_latency(tables):
  printed, status = [], []
  motors = run_lib.DryRunMotors(60, printer=printed.append)
  report = run_lib.run_loop(
      video.Camera(_synthetic()), Perception(), _held(tables, "forward"), motors,
      config=run_lib.LoopConfig(max_frames=20, status_interval_s=0.0),
      status=status.append)
  assert report.stop_reason == "max_frames" and report.exit_code == 0
  assert report.frames == 20 and report.added_latency.count == 20
  assert 0 < report.added_latency.median_ms < report.loop_overhead.max_ms
  assert printed == ["dry run: motors L+60 R+60 (action 8, L:forward R:forward)",
                     "dry run: STOP"]
  assert motors.command is None and report.motors_stopped
  assert len(status) == 20 and "a8 L:forward R:forward -> L+60 R+60" in status[0]
  assert "beyond perception" in status[0]


def test_an_unpaced_file_is_played_at_its_frame_rate(tables):
  now, slept = [0.0], []

  def sleep(seconds):
    slept.append(seconds)
    now[0] += seconds

  source = video.SyntheticSource(lambda i: representative_frame(*SIZE),
                                 fps=10.0, paced=False)
  report = run_lib.run_loop(
      video.Camera(source, clock=lambda: now[0]), Perception(), _held(tables),
      run_lib.DryRunMotors(printer=lambda s: None),
      config=run_lib.LoopConfig(max_frames=5), status=None,
      clock=lambda: now[0], sleep=sleep)
  assert report.frames == 5
  assert slept == pytest.approx([0.1] * 4)


def test_ctrl_c_and_errors_stop_the_motors(tables):
  motors = run_lib.DryRunMotors(printer=lambda s: None)
  report = run_lib.run_loop(
      video.Camera(_synthetic(fail_at=(5, KeyboardInterrupt()))), Perception(),
      _held(tables, "forward"), motors, status=None)
  assert report.stop_reason == "interrupted" and report.exit_code == 130
  assert report.frames == 5 and motors.command is None
  motors.send_action(8)
  with pytest.raises(RuntimeError, match="boom"):
    run_lib.run_loop(video.Camera(_synthetic(fail_at=(2, RuntimeError("boom")))),
                     Perception(), _held(tables, "forward"), motors, status=None)
  assert motors.command is None


def test_the_command_runs_dry_and_records_without_poses(tables, tmp_path, capsys):
  rrd, report = tmp_path / "run.rrd", tmp_path / "report.json"
  code = run_lib.main(["--camera", "synthetic", "--dry-run", "--policy",
                       tables["forward"], "--max-frames", "15", "--status-hz",
                       "1000", "--record", str(rrd), "--report", str(report)])
  out = capsys.readouterr().out
  assert code == 0, out
  assert "dry run: motors L+60 R+60" in out and "dry run: STOP" in out
  assert "latency beyond perception: median" in out
  assert "recorded 15 frames" in out
  assert json.loads(report.read_text())["frames"] == 15
  summary = read_rrd_summary(rrd)
  assert summary["has_footer"]
  assert summary["entity_rows"]["/camera/image"] == 15
  for path in ("/camera/segmentation", "/state/label", "/action/index", "/q/bar"):
    assert path in summary["entity_paths"]
  assert not any(p.startswith("/field/robot") for p in summary["entity_paths"])


def test_the_command_refuses_a_mismatched_policy(tables, capsys):
  code = run_lib.main(["--camera", "synthetic", "--dry-run", "--policy",
                       tables["qc"], "--method", "only_qg"])
  assert code == run_lib.EXIT_SETUP
  assert "needs a Q^g table" in capsys.readouterr().err
  code = run_lib.main(["--camera", "synthetic", "--dry-run", "--policy",
                       tables["qg_160"], "--width", "80", "--height", "60"])
  assert code == run_lib.EXIT_SETUP
  assert "trained on 160x120" in capsys.readouterr().err
  with pytest.raises(SystemExit):
    run_lib.parse_args(["--camera", "0", "--policy", tables["qg"]])
  assert "--port is required" in capsys.readouterr().err




@pytest.fixture
def robot():
  commands = []
  firmware = RobotFirmware(on_command=lambda frame, values: commands.append(values))
  port = firmware.serve_on_pty()
  yield firmware, port, commands
  firmware.close()


def test_a_lost_camera_stops_the_robot_at_once(tables, robot):
  firmware, port, commands = robot
  # A long watchdog: zero motors must come from the STOP, not the watchdog.
  config = LinkConfig(port=port, watchdog_ms=2000, **TOLERANT)
  with MotorLink(config) as link:
    report = run_lib.run_loop(video.Camera(_synthetic(n_frames=10)), Perception(),
                              _held(tables, "forward"), link, status=None)
    assert report.stop_reason == "camera_lost", report.message
    assert report.exit_code == 3
    assert "ended after 10 good frames" in report.message
    # It was driving (the firmware thread may still be reading the pty).
    assert wait_until(lambda: (60, 60) in commands, STOP_DEADLINE_S) is not None, commands
    # Well before the 2 s watchdog: the STOP did it.
    assert wait_until(lambda: firmware.motor_values == (0, 0),
                       STOP_DEADLINE_S) is not None, firmware.motor_values
    assert link.is_open and link.command == (0, 0)


def test_a_vanished_port_stops_the_run_within_half_a_second(tables, robot):
  firmware, port, _ = robot
  frame = representative_frame(*SIZE)

  def live(index):  # A live camera: a frame every 1/30 s.
    time.sleep(1.0 / LIVE_FPS)
    return frame

  lost = threading.Event()
  link = MotorLink(LinkConfig(port=port, **TOLERANT),
                   on_lost=lambda e: lost.set()).open()
  camera = video.Camera(video.SyntheticSource(live), cancel=lost.is_set)
  result = {}

  def drive():
    result["report"] = run_lib.run_loop(camera, Perception(),
                                        _held(tables, "forward"), link, status=None)
    result["ended"] = time.monotonic()

  thread = threading.Thread(target=drive, daemon=True)
  thread.start()
  try:
    assert wait_until(lambda: firmware.motor_values == (60, 60), 2.0)
    pulled = time.monotonic()
    firmware.close_port()
    zero = wait_until(lambda: firmware.motor_values == (0, 0), ZERO_WITHIN_S)
    thread.join(2.0)
  finally:
    link.close()
  assert result["report"].stop_reason == "link_lost", result["report"].message
  assert result["report"].exit_code == 4
  assert result["ended"] - pulled < PORT_LOST_DEADLINE_S
  assert zero is not None  # The firmware's watchdog stopped the motors.
  # Not a STOP (the port was gone): the watchdog, counted from the last
  # command, at most a frame before the pull.
  assert zero - pulled >= WATCHDOG_S - 1 / LIVE_FPS - 0.01


def test_soft_sum_takes_the_runs_temperature(tables):
  args_path = pathlib.Path(tables["run"]) / "args.json"
  saved = args_path.read_text() if args_path.exists() else None
  try:
    args_path.write_text(json.dumps({"soft_sum_temperature": 0.25}))
    loaded = policy_lib.load_policy(run_dir=tables["run"], method="soft_sum", seed=3)
    assert loaded.policy.config.temperature == 0.25
  finally:
    if saved is None:
      args_path.unlink()
    else:
      args_path.write_text(saved)
  loaded = policy_lib.load_policy(method="soft_sum", policy=tables["qg"], reflexive=tables["qr"])
  assert loaded.policy.config.temperature == 0.1
