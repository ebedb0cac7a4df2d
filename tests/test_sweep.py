"""Sweeps: the grid, the table across seeds, and tiny sweeps that run, resume and refuse."""

import json
import os
import pathlib
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from mjsoccer import stats
from mjsoccer.learners import coordination
from mjsoccer.sweep import config
from mjsoccer.sweep import grid
from mjsoccer.sweep import table

pytestmark = pytest.mark.slow  # Real commands and tiny runs, each seconds to a minute.

TINY = ["--preset", "tiny"]


def _sweep(out, *extra, timeout=600):
  env = dict(os.environ, MUJOCO_GL="egl")
  return subprocess.run([sys.executable, "-m", "mjsoccer.sweep", *TINY, "--out", str(out), *extra],
                        capture_output=True, text=True, timeout=timeout, env=env)


def _tiny(**overrides):
  return config.SweepArgs(**(config.PRESETS["tiny"] | dict(preset="tiny") | overrides))


def test_a_grid_entry_with_one_value_is_fixed_and_with_several_is_swept():
  parsed = config.parse_grid("qg_alpha=0.05,0.1; coord_steps=1000 ;greedy_tables=qg,learn")
  assert parsed == {"qg_alpha": (0.05, 0.1), "coord_steps": (1000,),
                    "greedy_tables": (("qg", "learn"),)}
  assert config.parse_grid("") == {}


@pytest.mark.parametrize("text,message", [
    ("qg_alpha", "is not FIELD=VALUE"),
    ("seeds=1,2", "set by the sweep itself; use --seeds"),
    ("enemy_mode=goalkeeper", "use --enemies"),
    ("no_such_field=1", "'no_such_field' is not an argument of python -m mjsoccer.train"),
    ("qg_alpha=0.1;qg_alpha=0.2", "names 'qg_alpha' twice"),
    ("qg_steps=many", "invalid literal"),
])
def test_a_bad_grid_is_refused_with_what_to_write(text, message):
  with pytest.raises(ValueError, match=message):
    config.SweepArgs(grid=text)


def test_a_deeprl_sweep_grids_the_agents_arguments_against_the_papers_enemy(tmp_path):
  sweep = config.SweepArgs(kind="deeprl", seeds=(0, 1), grid="algo=ppo,dqn;steps=1000",
                           out=str(tmp_path))
  specs = grid.expand(sweep)
  assert [(s.args.algo, s.args.seeds) for s in specs] == [
      ("ppo", (0,)), ("ppo", (1,)), ("dqn", (0,)), ("dqn", (1,))]
  assert {s.kind for s in specs} == {"deeprl"} and specs[0].args.steps == 1000
  with pytest.raises(ValueError, match="'qg_alpha' is not an argument of python -m mjsoccer.deeprl"):
    config.SweepArgs(kind="deeprl", grid="qg_alpha=0.1")
  with pytest.raises(ValueError, match="paper's enemy only"):
    config.SweepArgs(kind="deeprl", enemies=("goalkeeper",))
  deep = config.SweepArgs(**config.PRESETS["deep"], out=str(tmp_path))
  assert len(grid.expand(deep)) == 3 * 2 * 2 * 2 * 3  # Agents, views, tasks, budgets, seeds.


def test_a_deeprl_sweep_runs_and_tabulates_its_agents(tmp_path):
  sweep = config.SweepArgs(kind="deeprl", seeds=(0,), workers=1, out=str(tmp_path), grid=(
      "algo=ppo,dqn;observation=state;steps=1024;num_envs=8;checkpoint_steps=1024;"
      "test_trials=1;time_limit_steps=40;train_time_limit_steps=40;n_bootstrap=20"))
  from mjsoccer.sweep import runner
  summary = runner.run(sweep)
  assert summary["finished"] == 2
  assert {row["method"] for row in summary["rows"]} == {"ppo_state", "dqn_state"}
  assert all(row["training_steps"] >= 1024 for row in summary["rows"])


def test_the_runs_are_every_enemy_grid_point_and_seed_each_in_its_own_folder(tmp_path):
  sweep = config.SweepArgs(out=str(tmp_path), enemies=("paper", "goalkeeper"), seeds=(0, 3),
                           methods=("only_qg", "top_q"),
                           grid="qg_alpha=0.05,0.1;coord_steps=1000", run_preset="quick")
  specs = grid.expand(sweep)
  assert len(specs) == 2 * 2 * 2
  assert len({s.run_id for s in specs}) == len(specs)
  assert len({s.args.out for s in specs}) == len(specs)
  for spec in specs:
    assert spec.args.seeds == (spec.seed,) and spec.args.enemy_mode == spec.enemy
    assert spec.args.methods == ("only_qg", "top_q") and spec.args.workers == 1
    assert spec.args.coord_steps == 1000 and spec.args.qg_alpha == dict(spec.point)["qg_alpha"]
    assert spec.args.qg_steps == 6_000  # the quick preset's, not overridden
    assert os.path.dirname(spec.args.out) == str(tmp_path / "runs")
  assert specs[0].run_id == "enemy=paper,qg_alpha=0.05,seed=0"
  assert {s.group for s in specs} == {(e, (("qg_alpha", a),)) for e in ("paper", "goalkeeper")
                                      for a in (0.05, 0.1)}


def test_seed_interval_is_the_student_t_interval_clipped_to_the_metrics_range():
  interval = table.seed_interval([1.0, 2.0, 3.0])
  half = 4.302652729911275 / np.sqrt(3)  # t(0.975, 2) * sd 1 / sqrt(3)
  assert interval["mean"] == 2.0 and interval["n"] == 3
  np.testing.assert_allclose(interval["ci95"], [2.0 - half, 2.0 + half])
  clipped = table.seed_interval([0.0, 10.0], table.RANGES[stats.SHOOT_RATE])
  assert clipped["ci95"][0] == 0.0 and clipped["ci95"][1] > 10.0
  assert table.seed_interval([5.0])["ci95"] == [None, None]
  assert table.seed_interval([None, None]) == dict(mean=None, ci95=[None, None], n=0)


@pytest.fixture(scope="module")
def tiny_sweep(tmp_path_factory):
  out = tmp_path_factory.mktemp("sweep")
  result = _sweep(out)
  assert result.returncode == 0, result.stderr[-3000:]
  return out


def test_a_tiny_sweep_tabulates_every_method_across_its_seeds(tiny_sweep):
  summary = json.loads((tiny_sweep / "results.json").read_text())
  assert summary["runs"] == summary["finished"] == 2
  rows = {(r["test"], r["method"]): r for r in summary["rows"]}
  assert set(rows) == {(t, m) for t in ("main", "easy") for m in ("only_qg", "sum")}
  for row in rows.values():
    assert row["metrics"]["shoot_rate"]["n"] == 2 and row["enemy"] == "paper"
    assert row["training_steps"] > 0 and row["training_wall_s"] > 0  # Measured, not left at 0.
  # sum is built from Q^g and Q^r, so it costs both tables' steps; only_qg only Q^g's.
  assert rows["main", "sum"]["training_steps"] > rows["main", "only_qg"]["training_steps"]
  text = (tiny_sweep / "results.md").read_text()
  assert "The easy-mission test" in text and "`sum`" in text and "training steps" in text
  assert "> **A smoke run** (the quick preset: 2 test trials per seed and 2 seeds)" in text
  for test in ("main", "easy"):
    assert (tiny_sweep / f"shoot_vs_collisions_{test}.png").read_bytes()[:4] == b"\x89PNG"
  for folder in summary["run_folders"].values():
    run = json.loads((tiny_sweep / folder / "results.json").read_text())
    assert len(run["args"]["seeds"]) == 1 and run["args"]["out"] == str(tiny_sweep / folder)


def test_a_rerun_of_a_finished_sweep_redoes_no_run(tiny_sweep):
  run_results = sorted(tiny_sweep.glob("runs/*/results.json"))
  before = [p.stat().st_mtime_ns for p in run_results]
  result = _sweep(tiny_sweep)
  assert result.returncode == 0, result.stderr[-2000:]
  assert "2 finished before; 0 to run" in result.stderr
  assert [p.stat().st_mtime_ns for p in run_results] == before


def test_a_sweep_with_other_arguments_is_refused_for_an_existing_folder(tiny_sweep):
  result = _sweep(tiny_sweep, "--seeds", "0,1,2")
  assert result.returncode == 2
  assert "holds a sweep with other arguments" in result.stderr and "seeds" in result.stderr


def test_an_interrupted_sweep_resumes_without_redoing_finished_runs(tmp_path):
  out = tmp_path / "sweep"
  env = dict(os.environ, MUJOCO_GL="egl")
  command = [sys.executable, "-m", "mjsoccer.sweep", *TINY, "--out", str(out), "--seeds", "3",
             "--workers", "1"]
  process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env)
  deadline = time.monotonic() + 300
  while not list(out.glob("runs/*/results.json")):
    assert process.poll() is None, process.stderr.read().decode()[-2000:]
    assert time.monotonic() < deadline, "no run finished in 300 s"
    time.sleep(0.2)
  process.send_signal(signal.SIGKILL)  # Mid-sweep: one run done, the next under way.
  process.wait()
  first = list(out.glob("runs/*/results.json"))
  assert len(first) < 3
  stamps = {p: p.stat().st_mtime_ns for p in first}
  begun = [d for d in out.glob("runs/*") if (d / "args.json").exists()
           and not (d / "results.json").exists()]
  result = subprocess.run(command, capture_output=True, text=True, timeout=600, env=env)
  assert result.returncode == 0, result.stderr[-2000:]
  assert f"{len(first)} finished before" in result.stderr
  # A run the kill cut short is said to resume, and only then.
  assert (f"({len(begun)} of them resume where they stopped)" in result.stderr) == bool(begun)
  assert {p: p.stat().st_mtime_ns for p in first} == stamps
  assert len(list(out.glob("runs/*/results.json"))) == 3


@pytest.mark.parametrize("argv,message", [
    (["--preset", "huge"], "unknown preset 'huge'"),
    (["--enemies", "dragon"], "unknown enemies ['dragon']"),
    (["--executor", "slurm"], "unknown executor 'slurm'"),
    (["--grid", "seeds=3"], "set by the sweep itself"),
    (["--address", "10.0.0.1:6379"], "add --executor ray"),
])
def test_bad_options_exit_with_a_clear_message(tmp_path, argv, message):
  result = subprocess.run([sys.executable, "-m", "mjsoccer.sweep", "--out", str(tmp_path / "s"),
                           *argv], capture_output=True, text=True, timeout=60)
  assert result.returncode == 2 and message in result.stderr
  assert not (tmp_path / "s").exists()


def test_the_ray_executor_runs_a_tiny_sweep_on_a_local_ray(tmp_path):
  pytest.importorskip("ray", reason="the ray extra is not installed (pip install -e '.[ray]')")
  out = tmp_path / "ray_sweep"
  result = _sweep(out, "--executor", "ray", "--workers", "2")
  assert result.returncode == 0, result.stderr[-3000:]
  summary = json.loads((out / "results.json").read_text())
  assert summary["finished"] == 2 and summary["sweep"]["executor"] == "ray"
  local = _tiny(out=str(tmp_path / "unused"))
  assert {s.run_id for s in grid.expand(local)} == set(summary["run_folders"])


def test_the_ray_executor_without_ray_says_how_to_install_it(monkeypatch):
  monkeypatch.setitem(sys.modules, "ray", None)  # import ray now raises ImportError
  from mjsoccer.sweep import executors
  with pytest.raises(RuntimeError, match=r"needs Ray, an optional extra: pip install -e '\.\[ray\]'"):
    executors.import_ray()


def test_the_compare_preset_plays_every_method_against_three_enemies_over_five_seeds(tmp_path):
  sweep = config.SweepArgs(**(config.PRESETS["compare"] | dict(preset="compare",
                                                               out=str(tmp_path))))
  assert sweep.methods == tuple(coordination.COORDINATIONS)
  assert sweep.enemies == ("paper", "goalkeeper", "learned") and len(sweep.seeds) >= 5
  specs = grid.expand(sweep)
  assert len(specs) == 3 * len(sweep.seeds)
  learned = [s for s in specs if s.enemy == "learned"]
  # The learned enemy's camera is projected: its runs render nothing.
  assert all(s.args.gap_trials == 0 and s.args.sample_trials == 0 for s in learned)
  assert all(s.args.sample_trials == 1 for s in specs if s.enemy != "learned")
  # It tests where the learned methods shoot: easy missions, one test set.
  assert all(s.args.eval_mission_distance == 0.4 and s.args.easy_eval_distance is None
             and s.args.gap_trials == 0 for s in specs)


@pytest.mark.slow
def test_the_usage_recipe_rebuilds_the_comparison_from_the_committed_runs(tmp_path):
  """docs/usage.md: a sweep folder written before a field of SweepArgs existed resumes."""
  docs = pathlib.Path(__file__).resolve().parents[1] / "docs" / "results" / "compare"
  shutil.copytree(docs, tmp_path / "sweeps" / "compare")
  result = subprocess.run([sys.executable, "-m", "mjsoccer.sweep", "--preset", "compare", "--out",
                           "sweeps/compare"], capture_output=True, text=True, timeout=300,
                          cwd=tmp_path, env=dict(os.environ, MUJOCO_GL="egl"))
  assert result.returncode == 0, result.stderr[-2000:]
  assert "0 to run" in result.stderr
  def tables(path):  # The tables and their text, not the arguments' block after them.
    text = path.read_text()
    return text[:text.index("## Sweep arguments")].splitlines()[3:]
  assert tables(tmp_path / "sweeps" / "compare" / "results.md") == tables(docs / "results.md")
