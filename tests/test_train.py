"""The training command end to end: a tiny real run, its outputs, resume after kill -9."""

import json
import os
import pathlib
import shutil
import signal
import subprocess
import sys
import time

import av
import numpy as np
import pytest

from mjsoccer import cli
from mjsoccer import run_folder
from mjsoccer import wall_time
from mjsoccer.learners import coordination
from mjsoccer.learners import qtable_io
from mjsoccer.recording import read_rrd_summary
from mjsoccer.training import config
from mjsoccer.training import factories
from mjsoccer.training import jobs
from mjsoccer.training import pipeline
from mjsoccer.training import scheduler
from mjsoccer.training import tables

pytestmark = pytest.mark.slow  # Real commands and tiny runs, each seconds to a minute.

TINY = ["--preset", "quick", "--qg-steps", "1200", "--qr-steps", "600", "--coord-steps", "800",
        "--eval-trials", "2", "--time-limit-steps", "80", "--train-time-limit-steps", "80",
        "--curve-interval", "400", "--checkpoint-interval", "400", "--n-bootstrap", "200"]
METRICS = ("shoot_rate", "collisions_per_step", "steps_to_shoot")
EVERY_METHOD = ("--method", ",".join(config.ALL_METHODS))  # The tiny run tests them all.


def _train(out, *extra, timeout=300):
  env = dict(os.environ, MUJOCO_GL="egl")
  return subprocess.run([sys.executable, "-m", "mjsoccer.train", *TINY, "--out", str(out),
                         *extra], capture_output=True, text=True, timeout=timeout, env=env)


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
  out = tmp_path_factory.mktemp("run")
  result = _train(out, *EVERY_METHOD)
  assert result.returncode == 0, result.stderr[-3000:]
  return out


def test_the_default_run_compares_the_papers_methods():
  assert config.TrainArgs().methods == coordination.PAPER_METHODS
  assert set(coordination.PAPER_METHODS) < set(config.ALL_METHODS)


def test_results_json_has_every_method_with_intervals(tiny_run):
  results = json.loads((tiny_run / "results.json").read_text())
  assert set(results["methods"]) == set(config.ALL_METHODS)
  for method, entry in results["methods"].items():
    assert entry["n_trials"] == 2 and entry["n_seeds"] == 1
    for metric in METRICS:
      mean, (low, high) = entry[metric]["mean"], entry[metric]["ci95"]
      if mean is not None:
        assert low <= mean <= high, (method, metric)
    # The rate is the method's own test trials', as recorded beside the table.
    trials = json.loads(run_folder.eval_path(tiny_run, method, 0).read_text())
    rate = 100.0 * sum(trial["success"] for trial in trials) / len(trials)
    assert entry["shoot_rate"]["mean"] == entry["per_seed"]["0"]["shoot_rate"] == rate, method
  assert results["args"]["qg_steps"] == 1200
  assert results["versions"]["mujoco"]


def test_each_methods_training_cost_counts_the_tables_it_is_built_or_started_from(tiny_run):
  def cost_tables(method):
    return coordination.get_coordination(method).cost_tables
  assert cost_tables("only_qg") == ("qg",)
  for method in ("sum", "switch", "top_q", "min_worst"):
    assert cost_tables(method) == ("qg", "qr")
  assert cost_tables("learn") == ("qg", "qr", "learn")  # eq. 12 starts from both
  assert cost_tables("scratch") == ("scratch",)  # from zeros
  for method in ("w_learning", "gm_sarsa"):  # learned in shoot_avoid over Q^g and Q^r
    assert cost_tables(method) == ("qg", "qr", method)
  cost = json.loads((tiny_run / "results.json").read_text())["extra"]["training_cost"]
  done = {name: json.loads(run_folder.done_path(tiny_run, name, 0).read_text())
          for name in ("qg", "qr", "learn", "scratch", "w_learning")}
  assert cost["learn"]["0"]["steps"] == sum(done[n]["steps"] for n in ("qg", "qr", "learn"))
  assert cost["w_learning"]["0"]["steps"] == sum(
      done[n]["steps"] for n in ("qg", "qr", "w_learning"))
  assert cost["only_qg"]["0"]["steps"] == done["qg"]["steps"] == 1200
  assert cost["learn"]["0"]["wall_s"] == pytest.approx(
      sum(done[n]["wall_s"] for n in ("qg", "qr", "learn")), abs=0.15)


def test_outputs_are_readable(tiny_run):
  for name in ("qg", "qr", "learn", "scratch"):
    table = qtable_io.load_qtable(tiny_run / "qtables" / f"{name}_seed0.npz")
    assert np.all(np.isfinite(table.values))
  assert (tiny_run / "results.md").read_text().count("46.7") >= 2
  for png in ("learning_curves.png", "behaviour_curves.png"):
    assert (tiny_run / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
  assert not list(tiny_run.rglob("*.tmp"))


def test_each_method_records_a_labelled_goal_and_failure_shown_in_results_md(tiny_run):
  results = json.loads((tiny_run / "results.json").read_text())
  text = (tiny_run / "results.md").read_text()
  for method in results["args"]["methods"]:
    entries = json.loads((tiny_run / "episodes" / f"{method}.json").read_text())
    assert [entry["outcome"] for entry in entries] == ["goal", "fail"]
    assert "missing" not in entries[1]  # 80-step trials: every method has a failure to show.
    tests = {test: json.loads(run_folder.eval_path(tiny_run, method, 0, test).read_text())
             for test in ("main", "easy")}
    for entry in entries:
      if "missing" in entry:  # Only when no test trial ended that way.
        wanted = entry["outcome"] == "goal"
        assert entry["missing"] in text
        assert not any(t["success"] == wanted for trials in tests.values() for t in trials) \
            or "with the rendered camera" in entry["missing"]
        continue
      name = f"{method}_{entry['test']}_{entry['outcome']}_trial{entry['trial']}"
      assert entry["video"] == f"videos/{name}.mp4" and entry["rrd"] == f"episodes/{name}.rrd"
      word = "goal in" if entry["outcome"] == "goal" else "no goal in"
      assert f"{word} {entry['steps']} steps" in entry["caption"]
      assert f"![{entry['caption']}]({entry['strip']})" in text
      assert (tiny_run / entry["strip"]).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
      assert "/camera/image" in read_rrd_summary(tiny_run / entry["rrd"])["entity_paths"]
      with av.open(str(tiny_run / entry["video"])) as video:
        assert sum(1 for _ in video.decode(video=0)) == entry["steps"]


def test_a_rerun_of_a_finished_run_redoes_nothing(tiny_run):
  before = (tiny_run / "qtables" / "qg_seed0.npz").stat().st_mtime_ns
  result = _train(tiny_run, *EVERY_METHOD)
  assert result.returncode == 0, result.stderr[-2000:]
  assert (tiny_run / "qtables" / "qg_seed0.npz").stat().st_mtime_ns == before


def test_changed_arguments_are_refused_for_an_existing_run(tiny_run):
  result = _train(tiny_run, *EVERY_METHOD, "--qg-alpha", "0.5")
  assert result.returncode == 2
  assert "holds a run with other arguments" in result.stderr and "qg_alpha" in result.stderr


@pytest.mark.parametrize("flag,value,message", [
    ("--method", "magic", "unknown method"),
    ("--seeds", "x", "--seeds 'x'"),
    ("--preset", "slow", "unknown preset 'slow'"),
])
def test_bad_options_exit_with_a_clear_message(tmp_path, flag, value, message):
  result = subprocess.run([sys.executable, "-m", "mjsoccer.train", "--out", str(tmp_path / "r"),
                           flag, value], capture_output=True, text=True, timeout=60)
  assert result.returncode == 2 and message in result.stderr
  assert not (tmp_path / "r").exists()


def test_help_lists_every_argument():
  result = subprocess.run([sys.executable, "-m", "mjsoccer.train", "--help"],
                          capture_output=True, text=True, timeout=60)
  assert result.returncode == 0, result.stderr[-2000:]
  for field in ("--qg-steps", "--seeds", "--method", "--out", "--preset", "--replay-updates"):
    assert field in result.stdout


def _args(out, **overrides):
  values = dict(config.QUICK_OVERRIDES, qg_steps=3000, train_time_limit_steps=150,
                checkpoint_interval=500, curve_interval=500, out=str(out))
  values.update(overrides)
  return config.TrainArgs(preset="quick", **values)


# Budgets that take a few seconds on each simulator, with several checkpoints.
SIM_BUDGETS = {
    "rendered": dict(sim="rendered", qg_steps=3000, checkpoint_interval=500, greedy_trials=0),
    "batched": dict(sim="batched", num_envs=32, qg_steps=40_000, checkpoint_interval=4_000,
                    greedy_interval=10_000, greedy_trials=4),
}


# Three short runs show it as well as long ones: each learns a table, and the
# batched ones pass checkpoints and two greedy tests on the way.
SAME_SEED_BUDGETS = {
    "rendered": dict(SIM_BUDGETS["rendered"], qg_steps=1500),
    "batched": dict(SIM_BUDGETS["batched"], qg_steps=5_000, checkpoint_interval=1_000,
                    greedy_interval=2_500),
}


@pytest.mark.parametrize("sim", list(SAME_SEED_BUDGETS))
def test_same_seed_gives_the_same_table_bit_for_bit(tmp_path, sim):
  budget = SAME_SEED_BUDGETS[sim]
  learned = []
  for name in ("a", "b"):
    args = _args(tmp_path / name, **budget)
    tables.train_table(args, "qg", 0)
    learned.append(qtable_io.load_qtable(run_folder.qtable_path(args.out, "qg", 0)).values)
  np.testing.assert_array_equal(learned[0], learned[1])
  assert np.abs(learned[0]).sum() > 0  # It learned something.
  other = _args(tmp_path / "c", **budget)
  tables.train_table(other, "qg", 1)
  assert not np.array_equal(learned[0], qtable_io.load_qtable(
      run_folder.qtable_path(other.out, "qg", 1)).values)


KILLABLE = """
import json, sys
from mjsoccer.training import config, tables
values = dict(config.QUICK_OVERRIDES, train_time_limit_steps=150, curve_interval=500,
              out=sys.argv[1], **json.loads(sys.argv[2]))
tables.train_table(config.TrainArgs(preset="quick", **values), sys.argv[3], 0)
"""
# A modular learner's job (its held actions wait on the next decision) resumes as well.
MODULAR_BUDGET = dict(sim="batched", num_envs=32, qg_steps=3_000, qr_steps=1_000,
                      coord_steps=16_000, checkpoint_interval=2_000, greedy_trials=0)


def _kill_at_a_checkpoint(args, name: str, budget: dict, total: int) -> None:
  checkpoint = pathlib.Path(args.out) / "phases" / name / "seed0" / "checkpoint.json"
  process = subprocess.Popen([sys.executable, "-c", KILLABLE, args.out, json.dumps(budget), name],
                             env=dict(os.environ, MUJOCO_GL="egl"))
  deadline = time.monotonic() + 120
  while not checkpoint.exists() and process.poll() is None and time.monotonic() < deadline:
    time.sleep(0.05)
  assert process.poll() is None, "finished before a checkpoint could be interrupted"
  time.sleep(0.3)
  process.send_signal(signal.SIGKILL)
  process.wait()
  assert not jobs.table_job_done(args.out, name, 0)
  steps_at_kill = json.loads(checkpoint.read_text())["steps"]
  assert 0 < steps_at_kill < total


@pytest.mark.parametrize("sim", list(SIM_BUDGETS))
def test_resume_after_kill_9_reaches_the_same_table(tmp_path, sim):
  budget = SIM_BUDGETS[sim]
  reference = _args(tmp_path / "reference", **budget)
  tables.train_table(reference, "qg", 0)
  expected = qtable_io.load_qtable(run_folder.qtable_path(reference.out, "qg", 0)).values

  killed = _args(tmp_path / "killed", **budget)
  _kill_at_a_checkpoint(killed, "qg", budget, budget["qg_steps"])
  tables.train_table(killed, "qg", 0)  # Resumes from the checkpoint.
  resumed = qtable_io.load_qtable(run_folder.qtable_path(killed.out, "qg", 0)).values
  np.testing.assert_array_equal(resumed, expected)


def test_a_kill_between_a_checkpoints_two_files_resumes_the_same_table(tmp_path):
  # A checkpoint is its npz, then checkpoint.json for people; a kill between the
  # two writes leaves the previous checkpoint's JSON beside the new arrays.
  budget = SIM_BUDGETS["batched"]
  reference = _args(tmp_path / "reference", **budget)
  tables.train_table(reference, "qg", 0)
  expected = qtable_io.load_qtable(run_folder.qtable_path(reference.out, "qg", 0)).values
  killed = _args(tmp_path / "killed", **budget)
  _kill_at_a_checkpoint(killed, "qg", budget, budget["qg_steps"])
  stale = pathlib.Path(killed.out) / "phases" / "qg" / "seed0" / "checkpoint.json"
  stale.write_text(json.dumps(dict(json.loads(stale.read_text()), steps=0, trials=0,
                                   agent_rng=None, curves=[])))
  tables.train_table(killed, "qg", 0)
  resumed = qtable_io.load_qtable(run_folder.qtable_path(killed.out, "qg", 0)).values
  np.testing.assert_array_equal(resumed, expected)


def test_a_modular_learner_resumes_after_kill_9_to_the_same_tables(tmp_path):
  reference = _args(tmp_path / "reference", **MODULAR_BUDGET)
  for name in ("qg", "qr", "gm_sarsa"):
    tables.train_table(reference, name, 0)
  killed = _args(tmp_path / "killed", **MODULAR_BUDGET)
  shutil.copytree(pathlib.Path(reference.out) / "qtables", pathlib.Path(killed.out) / "qtables",
                  ignore=shutil.ignore_patterns("gm_sarsa*"))
  _kill_at_a_checkpoint(killed, "gm_sarsa", MODULAR_BUDGET, MODULAR_BUDGET["coord_steps"])
  tables.train_table(killed, "gm_sarsa", 0)
  for table in ("gm_sarsa_qg", "gm_sarsa_qr"):
    expected, resumed = (qtable_io.load_qtable(run_folder.qtable_path(a.out, table, 0)).values
                         for a in (reference, killed))
    np.testing.assert_array_equal(resumed, expected)
  learned = qtable_io.load_qtable(run_folder.qtable_path(killed.out, "gm_sarsa_qr", 0)).values
  assert not np.array_equal(learned, factories.load_table(killed, "qr", 0))  # It relearned Q^r.


def test_unknown_simulator_is_refused():
  with pytest.raises(ValueError, match="unknown sim 'fast'; choose one of: batched, rendered"):
    config.TrainArgs(sim="fast")


def test_killed_command_resumes_to_completion(tmp_path):
  out = tmp_path / "run"
  env = dict(os.environ, MUJOCO_GL="egl")
  process = subprocess.Popen([sys.executable, "-m", "mjsoccer.train", *TINY, "--out", str(out),
                              "--qg-steps", "4000"], env=env, stdout=subprocess.DEVNULL,
                             stderr=subprocess.DEVNULL, start_new_session=True)
  checkpoint = out / "phases" / "qg" / "seed0" / "checkpoint.json"
  deadline = time.monotonic() + 120
  while not checkpoint.exists() and time.monotonic() < deadline:
    time.sleep(0.1)
  os.killpg(process.pid, signal.SIGKILL)
  process.wait()
  assert not (out / "results.json").exists()
  result = _train(out, "--qg-steps", "4000")
  assert result.returncode == 0, result.stderr[-3000:]
  assert json.loads((out / "results.json").read_text())["args"]["qg_steps"] == 4000
  wall = json.loads((out / "wall_time.json").read_text())  # Both invocations, the killed one too.
  assert [i["outcome"] for i in wall["invocations"]] == [wall_time.KILLED, "finished"]
  assert "over 2 invocations" in (out / "results.md").read_text()


def test_the_plan_records_samples_in_workers_after_their_tests():
  args = config.TrainArgs(seeds=(3, 4))
  jobs = scheduler.plan(args)
  recorded = [job for job in jobs if job.kind == "samples"]
  assert [job.name for job in recorded] == list(args.methods)
  assert {job.seed for job in recorded} == {3}
  tests = {(scheduler.eval_need(job.test, job.name), job.seed) for job in jobs
           if job.kind == "eval"}
  for job in recorded:  # After the method's tests, whose trials it picks from.
    assert set(job.needs) == {(scheduler.eval_need(test, job.name), 3)
                              for test in ("main", "easy")} and set(job.needs) <= tests
  none = scheduler.plan(config.TrainArgs(seeds=(3,), sample_trials=0))
  assert not [job for job in none if job.kind == "samples"]


def test_greedy_curves_test_the_chosen_tables_every_interval(tiny_run):
  qg = json.loads((tiny_run / "phases" / "qg" / "seed0" / "curve.json").read_text())
  tests = [point["step"] for point in qg if "greedy_shoot_rate" in point]
  assert tests == [1200]  # Every interval (3000: none within the 1200 steps), and at the end.
  easy = [dict(step=point["step"], shoot_rate=point["greedy_easy_shoot_rate"])
          for point in qg if "greedy_shoot_rate" in point]
  curves = json.loads((tiny_run / "results.json").read_text())["extra"]["curves"]
  assert curves["qg greedy, easy missions"] == {"0": easy}  # Easy missions too, reported.
  assert [point["step"] for point in curves["qg greedy"]["0"]] == tests
  learn = json.loads((tiny_run / "phases" / "learn" / "seed0" / "curve.json").read_text())
  assert not [point for point in learn if "greedy_shoot_rate" in point]  # Not by default.


def test_a_table_without_greedy_tests_trains_past_the_greedy_interval(tmp_path):
  # A stale greedy deadline once made the training loop spin without stepping.
  args = config.TrainArgs(out=str(tmp_path), seeds=(0,), qg_steps=1_000, greedy_interval=300,
                          greedy_tables=(), num_envs=8, curve_interval=400,
                          checkpoint_interval=400, train_time_limit_steps=100)

  def give_up(signum, frame):
    raise TimeoutError("train_table made no progress")
  previous = signal.signal(signal.SIGALRM, give_up)
  signal.alarm(60)
  try:
    tables.train_table(args, "qg", 0)
  finally:
    signal.alarm(0)
    signal.signal(signal.SIGALRM, previous)
  assert run_folder.qtable_path(args.out, "qg", 0).exists()


ORPHAN = """
import os, sys
from mjsoccer.training import scheduler
scheduler.die_with_parent(parent_pid=int(sys.argv[1]))
print("working")
"""


def test_a_worker_whose_parent_died_before_it_started_exits():
  # A spawned worker imports mjsoccer before its initialiser can tie it to its
  # parent; one started for a parent that is already gone must not stay.
  parent = os.getpid()
  alive = subprocess.run([sys.executable, "-c", ORPHAN, str(parent)], capture_output=True,
                         text=True, timeout=120)
  assert alive.returncode == 0 and alive.stdout.strip() == "working"
  orphan = subprocess.run([sys.executable, "-c", ORPHAN, str(parent + 1_000_000)],
                          capture_output=True, text=True, timeout=120)
  assert orphan.returncode == scheduler.ORPHANED_EXIT and "working" not in orphan.stdout


def test_an_interrupted_or_refused_command_says_how_to_go_on(capsys):
  def interrupted():
    raise KeyboardInterrupt

  def refused():
    raise ValueError("unknown enemy_mode 'hunter'; choose one of: paper")

  assert cli.run_resumable("mjsoccer.sweep", interrupted, "; finished runs are kept",
                           out="sweeps/sweep-default-1a2b3c4d") == 130
  assert capsys.readouterr().err == (
      "mjsoccer.sweep: interrupted; rerun the same command to resume in "
      "sweeps/sweep-default-1a2b3c4d (or pass --out sweeps/sweep-default-1a2b3c4d); "
      "finished runs are kept\n")
  assert cli.run_resumable("mjsoccer", refused) == 2
  assert capsys.readouterr().err == "mjsoccer: error: unknown enemy_mode 'hunter'; choose one of: paper\n"
  assert cli.run_resumable("mjsoccer", lambda: None) == 0


def test_the_plan_learns_and_tests_each_state_design():
  args = config.TrainArgs(seeds=(0,), states=("paper", "clock_near"), sample_trials=0)
  jobs = scheduler.plan(args)
  tables = {job.name: job for job in jobs if job.kind == "table"}
  assert set(tables) == {"qg", "qr", "learn", "scratch", "qg@clock_near", "learn@clock_near",
                         "scratch@clock_near"}  # Q^r is shared.
  assert set(tables["learn@clock_near"].needs) == {("qg@clock_near", 0), ("qr", 0)}
  evaluated = {job.name for job in jobs if job.kind == "eval"}
  assert evaluated == set(args.methods) | {f"{m}@clock_near" for m in args.methods}
  sum_job = next(job for job in jobs if job.kind == "eval" and job.name == "sum@clock_near")
  assert set(sum_job.needs) == {("qg@clock_near", 0), ("qr", 0)}
  references = {job.name for job in jobs if job.kind == "reference"}
  assert references == set(config.REFERENCE_POLICIES) | {"state@clock_near"}
  only_memoryless = config.TrainArgs(states=("paper", "clock_near"),
                                     reference_policies=("state_memoryless",))
  assert only_memoryless.reference_rows == ("state_memoryless",)  # state@ follows state.
  with pytest.raises(ValueError, match="give distinct state designs from: paper, clock"):
    config.TrainArgs(states=("paper", "nope"))


def test_a_run_with_a_memory_design_names_its_rows_and_shows_a_table_per_design(tmp_path):
  result = _train(tmp_path, "--states", "paper,clock", "--method", "only_qg,learn,w_learning",
                  "--sample-trials", "0", "--gap-trials", "0", "--reference-policies", "state",
                  "--reference-fit-trials", "12")
  assert result.returncode == 0, result.stderr[-3000:]
  results = json.loads((tmp_path / "results.json").read_text())
  rows = ["only_qg", "learn", "w_learning", "only_qg@clock", "learn@clock", "w_learning@clock"]
  assert list(results["methods"]) == rows
  assert list(results["extra"]["tables"]["easy"]["summary"]) == rows
  assert list(results["extra"]["collision_measures"]["main"]) == rows
  assert set(results["extra"]["design_comparisons"]) == {"clock"}
  loaded = qtable_io.load_qtable(run_folder.qtable_path(tmp_path, "learn@clock", 0))
  assert loaded.space == "c@clock" and loaded.values.shape == (7540, 9)
  assert not run_folder.qtable_path(tmp_path, "qr@clock", 0).exists()  # Q^r is shared.
  # The orbit read through the design stands among the reference rows, its table kept.
  for test in ("main", "easy"):
    assert list(results["extra"]["references"][test]) == ["state", "state@clock"]
  proxy = qtable_io.load_qtable(run_folder.reference_table_path(tmp_path, "state@clock"))
  assert proxy.space == "g@clock" and proxy.values.shape == (638, 9)
  assert (proxy.values.sum(axis=1) == 1).all() and proxy.metadata["extra"]["fit_trials"] == 12
  text = (tmp_path / "results.md").read_text()
  headings = [line for line in text.splitlines() if line.startswith("## Table 1")]
  assert len(headings) == 4  # Two designs x two start distributions.
  assert sum("state design clock" in h for h in headings) == 2
  assert "`state@clock` (the orbit policy as a deterministic table on clock's states" in text
  assert "Table 1, ours beside the paper's" in headings[0]


FAULT_SLOT, FAULT_TIME = 3, 1.0  # Simulation 3 fails whenever a trial there passes 1 s.


def _inject_faults(monkeypatch):
  """A NaN velocity in one simulation of the batch, a function of its state
  alone (so an interrupted run meets the same faults when it resumes)."""
  from mjsoccer.tasks.batched import BatchedSoccerPhysics
  original = BatchedSoccerPhysics.step

  def step(self, robot_actions, enemy_motors=None, active=None):
    if self.num_envs > FAULT_SLOT and self.batch.bind("time")[FAULT_SLOT] >= FAULT_TIME:
      self.batch.bind("qvel")[FAULT_SLOT, 0] = np.nan
    return original(self, robot_actions, enemy_motors, active)

  monkeypatch.setattr(BatchedSoccerPhysics, "step", step)


def test_a_physics_fault_ends_its_trial_alone_and_the_job_resumes_bit_for_bit(tmp_path, monkeypatch):
  _inject_faults(monkeypatch)
  budget = dict(sim="batched", num_envs=8, qr_steps=6_000, checkpoint_interval=1_000,
                greedy_trials=0)
  whole = _args(tmp_path / "whole", **budget)
  tables.train_table(whole, "qr", 0)
  done = json.loads(run_folder.done_path(whole.out, "qr", 0).read_text())
  assert done["steps"] >= 6_000 and 1 <= done["faults"] < done["trials"]

  cut = _args(tmp_path / "cut", **budget)
  calls = []

  def interrupt(steps, figures):
    calls.append(figures)
    if len(calls) == 3:
      raise KeyboardInterrupt
  with pytest.raises(KeyboardInterrupt):
    tables.train_table(cut, "qr", 0, progress=interrupt)
  tables.train_table(cut, "qr", 0)
  np.testing.assert_array_equal(
      qtable_io.load_qtable(run_folder.qtable_path(cut.out, "qr", 0)).values,
      qtable_io.load_qtable(run_folder.qtable_path(whole.out, "qr", 0)).values)
  resumed = json.loads(run_folder.done_path(cut.out, "qr", 0).read_text())
  assert (resumed["trials"], resumed["faults"]) == (done["trials"], done["faults"])


def test_the_same_arguments_name_the_same_default_folder_and_others_another():
  same = [pipeline.with_default_out(config.parse_args(argv)).out
          for argv in (["--preset", "quick"], ["--preset", "quick", "--workers", "1"])]
  assert same[0] == same[1] and same[0].startswith("runs/table1-quick-seeds1-")
  other = pipeline.with_default_out(config.parse_args(["--preset", "quick", "--qg-steps", "7"]))
  assert other.out != same[0]
  given = pipeline.with_default_out(config.parse_args(["--out", "elsewhere"]))
  assert given.out == "elsewhere"


def test_the_same_command_resumes_its_run_and_says_so(tmp_path, monkeypatch):
  monkeypatch.chdir(tmp_path)
  argv = [*TINY, "--method", "only_qg", "--seeds", "1", "--eval-trials", "2"]
  env = dict(os.environ, MUJOCO_GL="egl", PYTHONPATH=str(pathlib.Path(__file__).parents[1]))
  first = subprocess.run([sys.executable, "-m", "mjsoccer.train", *argv], capture_output=True,
                         text=True, timeout=300, env=env, cwd=tmp_path)
  assert first.returncode == 0, first.stderr[-2000:]
  again = subprocess.run([sys.executable, "-m", "mjsoccer.train", *argv], capture_output=True,
                         text=True, timeout=300, env=env, cwd=tmp_path)
  assert again.returncode == 0, again.stderr[-2000:]
  folders = list((tmp_path / "runs").iterdir())
  assert len(folders) == 1 and f"resuming the run in runs/{folders[0].name}" in again.stderr
  assert "writing to" in first.stderr


def test_the_bar_under_a_finished_jobs_line_shows_only_the_running_ones():
  """A job's "done" line, then the bar tqdm redraws: it must not show that job
  with figures older than its line's."""
  import io

  from tqdm import tqdm

  from mjsoccer.training import scheduler
  echo = io.StringIO()
  bar = tqdm(total=100, file=echo, mininterval=0, bar_format="{desc} {postfix}")
  finished = scheduler.Job("table", "qg", 0, 10)
  other = scheduler.Job("table", "qr", 0, 10)
  bar.set_postfix_str(f"{finished.id} {{'shoot%': 0.0}}")  # Its figures a moment ago.
  scheduler.show_progress(bar, [finished], [other],
                          {finished.id: {"shoot%": 100.0}, other.id: {"coll/step": 0.1}}, echo)
  bar.refresh()
  screen = echo.getvalue().replace("\r", "\n").splitlines()
  done_line = next(i for i, line in enumerate(screen) if line.startswith("done: qg/seed0"))
  assert "'shoot%': 100.0" in screen[done_line]
  assert all("qg/seed0" not in line for line in screen[done_line + 1:] if line.strip())
  assert any("qr/seed0" in line for line in screen[done_line + 1:])
  bar.close()
