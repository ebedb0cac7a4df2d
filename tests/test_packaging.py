"""The wheel ships the MJCF models, and the tasks load them from the wheel."""

import os
import pathlib
import subprocess
import sys
import zipfile

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def wheel(tmp_path_factory):
  out = tmp_path_factory.mktemp("wheel")
  subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation",
                  "-q", "-w", str(out), str(ROOT)], check=True, timeout=300)
  (path,) = out.glob("mjsoccer-*.whl")
  return path


@pytest.mark.slow
def test_wheel_contains_the_models_and_default_thresholds(wheel):
  names = set(zipfile.ZipFile(wheel).namelist())
  assert "mjsoccer/models/field.xml" in names
  assert "mjsoccer/models/robot.xml" in names
  assert "mjsoccer/perception/default_thresholds.json" in names


@pytest.mark.slow
def test_tasks_load_their_models_from_the_unpacked_wheel(wheel, tmp_path):
  zipfile.ZipFile(wheel).extractall(tmp_path / "site")
  script = (
      "import mjsoccer, mjsoccer.tasks as t\n"
      "from mjsoccer.tasks import model\n"
      "print(mjsoccer.__file__)\n"
      "print(model.models_dir())\n"
      "env = t.load('shoot_avoid', seed=0)\n"
      "print(env.reset().observation['state_c'])\n")
  env = dict(os.environ, PYTHONPATH=str(tmp_path / "site"), MUJOCO_GL="egl")
  result = subprocess.run([sys.executable, "-c", script], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=120)
  assert result.returncode == 0, result.stderr
  package_file, models, _ = result.stdout.splitlines()
  assert package_file.startswith(str(tmp_path / "site"))
  assert models.startswith(str(tmp_path / "site"))


def test_every_subpackage_ships():
  """A new room must be listed in pyproject.toml's packages, or an installed
  (not editable) mjsoccer lacks it."""
  import tomllib
  root = pathlib.Path(__file__).resolve().parent.parent
  listed = set(tomllib.loads((root / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
  found = {".".join(p.parent.relative_to(root).parts) for p in (root / "mjsoccer").rglob("__init__.py")}
  assert found - listed == set()
