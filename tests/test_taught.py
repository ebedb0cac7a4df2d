"""Taught designs in the main command: ``--states <design>+teacher`` rows
(`mjsoccer.deeprl.taught`), a privileged teacher's camera-only student as Q^g."""

import io

import pytest

from mjsoccer import files
from mjsoccer import run_folder
from mjsoccer.learners import decisions
from mjsoccer.perception import memory
from mjsoccer.training import config
from mjsoccer.training import scheduler


def test_a_taught_design_is_its_designs_states_under_its_own_name():
  assert decisions.split_job("only_qg@clock_near+teacher") == ("only_qg", "clock_near+teacher")
  assert decisions.split_job("qg@paper+teacher") == ("qg", "paper+teacher")
  assert memory.get_design("clock_near+teacher") is memory.get_design("clock_near")
  assert memory.space_name("g", "clock_near+teacher") == "g@clock_near"
  assert decisions.is_taught("clock_near+teacher") and not decisions.is_taught("clock_near")
  with pytest.raises(ValueError, match="must be one of: teacher"):
    decisions.split_job("only_qg@clock_near+oracle")


def test_a_bad_taught_design_is_one_line_naming_the_flag(capsys):
  with pytest.raises(SystemExit):
    config.parse_args(["--states", "clock_near+oracle"])
  err = capsys.readouterr().err
  assert "error: --states clock_near+oracle: " in err and "must be one of: teacher" in err
  assert len(err.splitlines()) == 2


def test_the_plan_teaches_each_seed_then_reads_its_student_into_each_taught_design():
  args = config.TrainArgs(out="unused", seeds=(0, 1), states=("paper", "clock_near+teacher"))
  jobs = {job.id: job for job in scheduler.plan(args)}
  assert jobs["teacher/seed1"].kind == jobs["student/seed1"].kind == "taught"
  assert jobs["student/seed1"].needs == (("teacher", 1),)
  assert jobs["qg@clock_near+teacher/seed1"].needs == (("student", 1),)
  assert jobs["learn@clock_near+teacher/seed1"].needs == (
      ("qg@clock_near+teacher", 1), ("qr", 1))
  assert jobs["eval/main/teacher/seed1"].needs == (("teacher", 1),)
  assert "eval/main/sum@clock_near+teacher/seed0" in jobs
  assert "samples/only_qg@clock_near+teacher" in jobs  # A goal and a failure recorded.
  assert "state@clock_near+teacher" not in args.reference_rows  # The orbit's is clock_near's.
  first = next(iter(jobs.values()))
  assert first.id == "teacher/seed0"  # The longest job starts first.


def test_without_a_taught_runner_the_deep_jobs_are_refused_before_any_work(tmp_path):
  args = config.TrainArgs(out=str(tmp_path / "run"), states=("clock_near+teacher",))
  with pytest.raises(ValueError, match="use python -m mjsoccer.train"):
    scheduler.run_jobs(args, scheduler.plan(args), io.StringIO())
  assert not (tmp_path / "run").exists()


TINY_TAUGHT = ["--preset", "quick", "--states", "clock_near+teacher", "--teacher-steps", "2048",
               "--student-steps", "8192", "--student-dagger-steps", "8192",
               "--student-table-trials", "3", "--student-table-rounds", "1",
               "--reference-policies", "", "--easy-eval-distance", "none", "--gap-trials", "0",
               "--sample-trials", "0", "--coord-steps", "1000", "--qr-steps", "1000"]


@pytest.mark.slow
def test_the_main_command_makes_taught_rows_the_robot_loads(tmp_path):
  pytest.importorskip("stable_baselines3")
  from mjsoccer import train
  from mjsoccer.hil import trials as hil_trials
  from mjsoccer.realrobot import policy as policy_lib
  out = tmp_path / "run"
  assert train.main(TINY_TAUGHT + ["--out", str(out)]) == 0
  results = files.read_json(out / "results.json")
  rows = ["only_qg@clock_near+teacher", "sum@clock_near+teacher", "switch@clock_near+teacher",
          "learn@clock_near+teacher", "scratch@clock_near+teacher"]
  assert list(results["methods"]) == rows
  assert set(results["extra"]["collision_measures"]["main"]) >= set(rows)
  assert "teacher" in results["extra"]["references"]["main"]
  text = (out / "results.md").read_text()
  assert "`teacher`, learned, one per seed, reads the true poses" in text
  record = files.read_json(run_folder.done_path(out, "qg@clock_near+teacher", 0))
  parts = record["parts"]
  assert record["steps"] == (parts["teacher"]["steps"] + parts["student"]["steps"]
                             + parts["table"]["steps"])  # Its cost counts the teacher's.
  assert parts["teacher"]["steps"] >= 2048 and parts["student"]["steps"] >= 8192
  teacher_args = files.read_json(run_folder.taught_run_dir(out, "teacher") / "args.json")
  student_args = files.read_json(run_folder.taught_run_dir(out, "student") / "args.json")
  assert teacher_args["observation"] == "privileged"
  assert student_args["observation"] == "features" and student_args["critic"] == "privileged"
  loaded = policy_lib.load_policy(run_dir=out, method="only_qg@clock_near+teacher")
  assert loaded.record_space_name == "g@clock_near"  # It acts on the camera's states alone.
  setup = hil_trials.TrialSetup(task="shoot_avoid", trials=1, time_limit_steps=60)
  simulated = hil_trials.simulate_trials(loaded, setup)
  assert [r.steps for r in hil_trials.hil_trials(loaded, setup).reports] == [
      o.steps for o in simulated]  # It drives the emulator as in the simulator.
  # The same teacher, made imitable by the table it teaches (one short round).
  from mjsoccer.studies import imitable_teacher
  work = tmp_path / "imitable"
  assert imitable_teacher.main([
      "--teacher", str(run_folder.taught_run_dir(out, "teacher")), "--seed", "0",
      "--rounds", "1", "--round-steps", "2048", "--fit-trials", "2", "--trials", "2",
      "--work", str(work)]) == 0
  rounds = files.read_json(work / "results.json")["rounds"]
  assert [r["round"] for r in rounds] == [0, 1] and (work / "round0" / "teacher.zip").exists()
  assert policy_lib.load_policy(run_dir=work / "round1", method="only_qg@clock_near").design == (
      "clock_near")  # Each round's table is a robot's Q^g.
  with pytest.raises(ValueError, match="give a new --work"):
    imitable_teacher.main(["--teacher", str(run_folder.taught_run_dir(out, "teacher")),
                           "--seed", "0", "--work", str(work)])
