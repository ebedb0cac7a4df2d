"""The benchmark's comparisons: two models interleaved, the rendered env
against its bare limit. Figures are timings, so only their shape and sense
are checked here; speed targets live in `python -m mjsoccer.bench`."""

import json
import os
import pathlib
import shutil
import subprocess
import sys

import numpy as np
import pytest

from mjsoccer.bench import batched as batched_bench
from mjsoccer.bench import speed as bench
from mjsoccer.tasks import model as names

REPO = pathlib.Path(__file__).resolve().parents[1]


def _models_at_300_hz(folder: pathlib.Path) -> pathlib.Path:
  """A copy of the package's models at 1/300 s (ten substeps a control step)."""
  for filename in ("field.xml", "robot.xml"):
    shutil.copy(pathlib.Path(str(names.models_dir())) / filename, folder / filename)
  field = folder / "field.xml"
  text = field.read_text()
  assert 'timestep="0.006666666666666667"' in text
  field.write_text(text.replace('timestep="0.006666666666666667"',
                                'timestep="0.0033333333333333335"'))
  return folder


def test_two_models_are_timed_in_alternation_at_their_own_substeps(tmp_path):
  report = batched_bench.compare_models(str(_models_at_300_hz(tmp_path)), None, steps=10,
                                        rounds=2, num_envs=2, nthread=1)
  assert report["substeps"] == {"reference": 10, "candidate": 5}
  for kind in ("single", "batch"):
    figures = report[kind]
    assert figures["reference_steps_per_s"] > 0 and figures["candidate_steps_per_s"] > 0
    low, high = figures["ratio_range"]
    assert 0 < low <= figures["candidate_over_reference"] <= high


def _bench_against_head(capsys, *flags) -> dict:
  """The bench's report of a comparison with this checkout's HEAD commit."""
  if subprocess.run(["git", "-C", str(REPO), "rev-parse", "HEAD"],
                    capture_output=True).returncode:
    pytest.skip("not a git checkout")
  assert bench.main([*flags, "--rounds", "1", "--threads", "1"]) == 0
  return json.loads(capsys.readouterr().out)


def test_the_bench_compares_against_a_commit(capsys):
  report = _bench_against_head(capsys, "--compare-models", "HEAD", "--steps", "10",
                               "--num-envs", "2")
  assert report["reference"] == "HEAD" and report["single"]["candidate_over_reference"] > 0


def test_the_bench_refuses_a_reference_that_is_neither_folder_nor_commit(capsys, tmp_path):
  with pytest.raises(SystemExit) as stopped:
    bench.main(["--compare-models", "no-such-commit-or-folder"])
  assert stopped.value.code == 2
  error = capsys.readouterr().err
  assert "no-such-commit-or-folder" in error and "field.xml and robot.xml" in error
  (tmp_path / "field.xml").write_text("<mujoco/>")
  with pytest.raises(SystemExit):
    bench.main(["--compare-models", str(tmp_path)])
  assert "lacks robot.xml" in capsys.readouterr().err


def test_the_rendered_env_and_its_bare_limit_alternate():
  env_s, bare_s, ratios = bench._time_rendered_against_bare("shoot_avoid", 20, 80, 60, 0,
                                                            rounds=2)
  assert env_s > 0 and bare_s > 0 and len(ratios) == 2 and all(r > 0 for r in ratios)


def test_both_timed_batches_start_from_the_placements():
  runner = batched_bench._ModelRunner(batched_bench.scene_model("shoot_avoid"), "shoot_avoid",
                                      3, 1, 0)
  qpos = runner.batch.bind("qpos")
  np.testing.assert_array_equal(qpos[0], runner.data.qpos)  # The single MjData's trial.
  assert len({tuple(row[:2]) for row in qpos}) == 3  # Each simulation its own start.


def test_the_trainers_stages_add_up_to_its_measured_step_time():
  """Each stage counts its own time less its timed callees': the stages add up to
  the loop's iterations, which are all of the run but its return."""
  from mjsoccer.bench import stages
  result = stages.measure("shoot_avoid", steps=1024, num_envs=8, threads=1)
  assert set(result["us_per_step"]) == set(stages.STAGES)
  assert 0.9 <= result["stages_over_measured"] <= 1.0
  for stage in ("physics", "projection", "q_update", "loop"):
    assert result["us_per_step"][stage] > 0, stage
  assert result["control_steps"] >= 1024


def test_the_bench_times_the_trainer_of_a_commit_against_this_checkout(capsys):
  report = _bench_against_head(capsys, "--compare-trainer", "HEAD", "--batched-steps", "80",
                               "--num-envs", "8")
  assert report["reference"] == "HEAD"
  assert report["trainer_steps_per_s"][0] > 0 and report["reference_trainer_steps_per_s"][0] > 0
  assert report["ratio"] == pytest.approx(report["ratio_per_round"][0])


def test_the_bench_refuses_a_trainer_commit_git_cannot_archive(capsys):
  with pytest.raises(SystemExit) as stopped:
    bench.main(["--compare-trainer", "no-such-commit"])
  assert stopped.value.code == 2
  assert "no-such-commit" in capsys.readouterr().err


def test_the_numpy_twins_run_when_the_kernels_are_switched_off():
  """MJSOCCER_COMPILED=0 runs the numpy code, which gives the same features."""
  script = ("from mjsoccer import compiled; from mjsoccer.bench import stages; "
            "stages.measure('shoot_avoid', steps=256, num_envs=4, threads=1); "
            "print(compiled.AVAILABLE)")
  done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                        cwd=REPO, env={**os.environ, "MJSOCCER_COMPILED": "0"})
  assert done.returncode == 0, done.stderr
  assert done.stdout.strip().splitlines()[-1] == "False"


def test_the_trainer_and_the_bare_batch_alternate_round_by_round():
  report = bench.trainer_against_bare("shoot", steps=768, num_envs=8, threads=1, seed=0,
                                      rounds=3)
  ratios = report["trainer_over_bare_per_round"]
  assert len(ratios) == 3 and all(r > 0 for r in ratios)
  assert min(ratios) <= report["trainer_over_bare"] <= max(ratios)
  assert report["trainer_steps_per_s"] > 0 and report["bare_steps_per_s"] > 0


def test_alternating_rounds_reverse_the_order_every_other_round():
  from mjsoccer.bench import rounds
  calls = []
  def timer(name):
    return lambda round_index: calls.append((round_index, name)) or float(round_index)
  figures = rounds.alternate(3, {"a": timer("a"), "b": timer("b")})
  assert calls == [(0, "a"), (0, "b"), (1, "b"), (1, "a"), (2, "a"), (2, "b")]
  assert figures == {"a": [0.0, 1.0, 2.0], "b": [0.0, 1.0, 2.0]}
