"""The students' curve figure (`mjsoccer.studies.student_curves`)."""

import pytest

from mjsoccer import files
from mjsoccer.deeprl import learn
from mjsoccer.deeprl.config import DeepArgs
from mjsoccer.studies import student_curves

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def _run(folder, seeds, points, observation="features"):
  args = DeepArgs(out=str(folder), observation=observation, seeds=seeds)
  folder.mkdir()
  files.write_json_atomic(folder / "args.json", args.to_json())
  for seed in seeds:
    learn.seed_dir(folder, seed).mkdir(parents=True)
    files.write_json_atomic(learn.seed_dir(folder, seed) / "progress.json", dict(curve=[
        dict(control_steps=steps, greedy_shoot_rate=rate) for steps, rate in points]))
  return str(folder)


def test_the_figure_draws_each_students_seeds_and_the_lines(tmp_path):
  student = _run(tmp_path / "student", (0, 1), [(500_000, None), (750_000, 10.0), (1e6, 30.0)])
  teacher = _run(tmp_path / "teacher", (0,), [(1e6, 40.0), (2e6, 60.0)], "privileged")
  assert student_curves.curves(student) == {0: [(750_000, 10.0), (1e6, 30.0)],
                                            1: [(750_000, 10.0), (1e6, 30.0)]}
  out = tmp_path / "curves.png"
  assert student_curves.main(["--students", student, "--teachers", teacher, "--reference",
                              "hand-written orbit=53", "--out", str(out),
                              "--with-teacher-steps"]) == 0
  assert out.read_bytes().startswith(PNG_SIGNATURE)


def test_a_run_without_a_curve_or_a_bad_reference_is_refused(tmp_path, capsys):
  empty = _run(tmp_path / "empty", (0,), [(1e6, None)])
  with pytest.raises(SystemExit) as stop:
    student_curves.main(["--students", empty, "--out", str(tmp_path / "x.png")])
  assert stop.value.code == 2 and "has no greedy curve yet" in capsys.readouterr().err
  with pytest.raises(SystemExit):
    student_curves.main(["--students", empty, "--reference", "orbit", "--out", "x.png"])
  assert "is not NAME=RATE" in capsys.readouterr().err
  assert not (tmp_path / "x.png").exists()
