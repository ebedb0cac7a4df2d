"""A command's bad input ends in one clear line: no usage dump, no traceback."""

import ast
import os
import pathlib
import re
import subprocess
import sys

import pytest

from mjsoccer.training import config

PACKAGE = pathlib.Path(__file__).resolve().parents[1] / "mjsoccer"


def _command(args, cwd=None, **env):
  return subprocess.run([sys.executable, "-m", *args], capture_output=True, text=True,
                        env=dict(os.environ, **env), cwd=cwd, timeout=120)


def test_an_argument_error_is_one_line_and_a_hint_not_the_usage(capsys):
  with pytest.raises(SystemExit) as exit_:
    config.parse_args(["--qg-steps", "many"])
  err = capsys.readouterr().err
  assert exit_.value.code == 2 and "usage:" not in err
  assert err.splitlines() == ["python -m mjsoccer.train: error: --qg-steps 'many': 'many' is not "
                              "a whole number",
                              "python -m mjsoccer.train --help lists the options."]


@pytest.mark.parametrize("argv,says", [
    (["--workers", "0"], "error: --workers 0 must be a positive integer"),
    (["--states", "nope"], "error: --states nope: give distinct state designs from: paper, "),
    (["--seeds", "abc"], "error: --seeds 'abc': 'abc' is not a whole number"),
    (["--mission-start", "far"], "error: --mission-start 'far': 'far' is not a number"),
])
def test_a_refused_value_is_named_by_its_flag_in_plain_words(capsys, argv, says):
  with pytest.raises(SystemExit):
    config.parse_args(argv)
  err = capsys.readouterr().err
  assert says in err and "int()" not in err and "=" not in err.splitlines()[0].split(":")[1]


def test_help_lists_only_the_designs_a_run_accepts_and_states_each_default_once(capsys):
  with pytest.raises(SystemExit):
    config.parse_args(["--help"])
  text = " ".join(capsys.readouterr().out.split())
  assert "clocks, turn (the paper's" in text and ", bit" not in text
  assert not re.search(r"\(default[^)]*\) \(default:", text) and "%%" not in text
  assert "(default: the paper's)" in text  # --methods states its own default.


def test_a_refused_seed_count_names_the_value(capsys):
  with pytest.raises(SystemExit):
    config.parse_args(["--seeds", "-2"])
  assert "--seeds '-2': a count of seeds must be at least 1" in capsys.readouterr().err


def test_seeds_are_a_count_or_a_comma_list_and_a_trailing_comma_picks_one_seed():
  assert config.parse_args(["--seeds", "2"]).seeds == (0, 1)
  assert config.parse_args(["--seeds", "2,"]).seeds == (2,)
  assert config.parse_args(["--seeds", "0,3"]).seeds == (0, 3)


@pytest.mark.slow
def test_a_bad_mujoco_gl_ends_a_command_with_its_message_alone_and_help_still_works():
  refused = _command(["mjsoccer.train", "--qg-steps", "10"], MUJOCO_GL="nonsense")
  assert refused.returncode == 2 and "Traceback" not in refused.stderr
  assert refused.stderr.startswith("python -m mjsoccer.train: error: MUJOCO_GL='nonsense' is not a ")
  helped = _command(["mjsoccer.train", "--help"], MUJOCO_GL="nonsense")
  assert helped.returncode == 0 and "--qg-steps" in helped.stdout
  replayed = _command(["mjsoccer.replay", "missing.rrd"], MUJOCO_GL="nonsense")  # Renders nothing.
  assert "MUJOCO_GL" not in replayed.stderr and "missing.rrd" in replayed.stderr


@pytest.mark.slow
def test_from_the_clones_parent_folder_the_package_is_found_not_the_clone(tmp_path):
  # A folder named like the package in the current folder once shadowed an
  # editable install (AttributeError: module 'mjsoccer' has no attribute ...).
  (tmp_path / "mjsoccer").symlink_to(PACKAGE.parent, target_is_directory=True)
  imported = subprocess.run(
      [sys.executable, "-c", "import mjsoccer, mjsoccer.tasks.model as m; "
                             "print(mjsoccer.__file__); print(m.models_dir())"],
      capture_output=True, text=True, cwd=tmp_path, timeout=120)
  assert imported.returncode == 0, imported.stderr
  package_file, models = imported.stdout.splitlines()
  assert package_file.endswith("__init__.py") and (pathlib.Path(models) / "field.xml").exists()
  assert _command(["mjsoccer.train", "--help"], cwd=tmp_path).returncode == 0


def _calls_without(method: str, keyword: str) -> list[str]:
  """Where the package calls ``.<method>(...)`` without ``keyword=``."""
  found = []
  for path in sorted(PACKAGE.rglob("*.py")):
    for node in ast.walk(ast.parse(path.read_text())):
      if (isinstance(node, ast.Call) and getattr(node.func, "attr", None) == method
          and not any(given.arg == keyword for given in node.keywords)):
        found.append(f"{path.relative_to(PACKAGE.parent)}:{node.lineno}")
  return found


def test_every_command_line_option_has_help_text():
  missing = _calls_without("add_argument", "help")
  assert not missing, missing


def test_every_parser_is_the_one_line_error_parser_and_names_its_command():
  plain = [str(path.relative_to(PACKAGE.parent)) for path in sorted(PACKAGE.rglob("*.py"))
           if "argparse.ArgumentParser(" in path.read_text() and path.name != "cli.py"]
  assert not plain, plain
  nameless = _calls_without("Parser", "prog")  # A hint must name a runnable command.
  assert not nameless, nameless


@pytest.mark.slow
@pytest.mark.parametrize("command", [["mjsoccer.train", "--preset", "quick"],
                                     ["mjsoccer.sweep", "--preset", "tiny"],
                                     ["mjsoccer.deeprl", "--steps", "100"]])
def test_an_out_that_is_a_file_or_under_one_is_one_line_naming_it(tmp_path, command):
  a_file = tmp_path / "results.txt"
  a_file.write_text("not a folder")
  for out, says in ((a_file, "is a file"), (a_file / "run", "lies under")):
    result = _command([*command, "--out", str(out)])
    assert result.returncode == 2 and "Traceback" not in result.stderr, result.stderr[-1500:]
    assert says in result.stderr and str(out) in result.stderr
  assert a_file.read_text() == "not a folder"


@pytest.mark.slow
def test_a_backend_that_cannot_start_is_refused_before_any_work_in_one_line(tmp_path):
  env = {k: v for k, v in os.environ.items() if k != "PYOPENGL_PLATFORM"}  # A user's shell.
  probe = subprocess.run([sys.executable, "-c", "import mujoco; c = mujoco.GLContext(1, 1); "
                          "c.make_current(); c.free()"], capture_output=True, text=True,
                         env=dict(env, MUJOCO_GL="osmesa"), timeout=120)
  if probe.returncode == 0:
    pytest.skip("OSMesa works on this machine")
  for command in (["mjsoccer.bench", "--steps", "1"],
                  ["mjsoccer.train", "--preset", "quick", "--out", str(tmp_path / "run")]):
    result = subprocess.run([sys.executable, "-m", *command], capture_output=True, text=True,
                            env=dict(env, MUJOCO_GL="osmesa"), timeout=120)
    assert result.returncode == 2 and "Traceback" not in result.stderr, result.stderr[-1500:]
    assert "cannot start off-screen rendering with MUJOCO_GL=osmesa" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 2  # The error and the --help hint.
  assert not (tmp_path / "run").exists()  # Refused before any work.


@pytest.mark.parametrize("argv,says", [
    (["--trials", "-2"], "error: --trials -2 must be a positive number of trials"),
    (["--width", "0"], "error: --width 0 is invalid; use an integer in [16, 640]"),
    (["--time-limit-steps", "0"], "error: --time-limit-steps 0 is invalid"),
    (["--enemy-mode", "nope"], "error: unknown --enemy-mode 'nope'"),
    (["--mission-distance", "-1"], "error: --mission-distance -1.0 is invalid"),
    (["--pause", "-1"], "error: --pause -1.0 must be zero or more seconds"),
    (["--camera-port", "99999"], "error: --camera-port 99999 is no TCP port"),
])
def test_the_emulator_refuses_a_bad_option_before_it_starts(capsys, argv, says):
  """Each used to start the emulator and fail in its simulation thread with a
  traceback, or to wait for motor commands that would never come."""
  from mjsoccer.hil import emulator
  with pytest.raises(SystemExit) as exit_:
    emulator.main(argv)
  assert exit_.value.code == 2
  assert says in capsys.readouterr().err


@pytest.mark.parametrize("argv,says", [
    (["--trials", "0", "--run", "x"], "error: --trials 0 must be a positive number"),
    (["--stop-repeats", "-1", "--run", "x"], "error: --stop-repeats -1 must be zero or more"),
    (["--time-limit-steps", "0", "--run", "x"], "error: --time-limit-steps 0 is invalid"),
    (["--enemy-mode", "nope", "--run", "x"], "error: unknown --enemy-mode 'nope'"),
])
def test_the_hil_bench_refuses_a_bad_option_in_one_line(capsys, argv, says):
  from mjsoccer.hil import bench_hil
  with pytest.raises(SystemExit) as exit_:
    bench_hil.main(argv)
  assert exit_.value.code == 2
  assert says in capsys.readouterr().err


def test_the_hil_bench_names_a_run_folder_without_tables_in_one_line(capsys, tmp_path):
  from mjsoccer.hil import bench_hil
  assert bench_hil.main(["--run", str(tmp_path / "none"), "--method", "sum"]) == 2
  err = capsys.readouterr().err
  assert err.startswith("error: run folder") and "qg_seed0.npz" in err
  assert len(err.strip().splitlines()) == 1


@pytest.mark.parametrize("argv,says", [
    (["--collision-cost", "contact"], "--collision-cost contact: unknown collision_cost"),
    (["--coord-scale", "log"], "--coord-scale log: unknown coord_scale"),
])
def test_the_coordination_readings_are_refused_by_flag(capsys, argv, says):
  with pytest.raises(SystemExit):
    config.parse_args(argv)
  err = capsys.readouterr().err
  assert says.split(": ")[1] in err and "Traceback" not in err


def test_the_readings_and_avoidance_studies_refuse_bad_lists(capsys):
  from mjsoccer.studies import avoidance
  from mjsoccer.studies import coordination_readings
  with pytest.raises(SystemExit) as exit_:
    avoidance.main(["--policies", "dance"])
  assert exit_.value.code == 2 and "unknown policy 'dance'" in capsys.readouterr().err
  with pytest.raises(SystemExit) as exit_:
    coordination_readings.main(["--readings", "sarsa"])
  assert exit_.value.code == 2 and "unknown reading(s) ['sarsa']" in capsys.readouterr().err
