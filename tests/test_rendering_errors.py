"""Rendering that cannot start fails with an error naming MUJOCO_GL and the options."""

import os
import subprocess
import sys


def _run(code, mujoco_gl):
  env = dict(os.environ, MUJOCO_GL=mujoco_gl)
  return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                        env=env, timeout=120)


def test_an_unknown_backend_names_mujoco_gl_and_the_choices_at_the_first_frame():
  imported = _run("import mjsoccer, mjsoccer.tasks", "bogus")  # Importing never exits.
  assert imported.returncode == 0, imported.stderr
  result = _run("import mjsoccer.tasks; mjsoccer.tasks.load('shoot', seed=0).reset()", "bogus")
  assert result.returncode != 0
  assert "MUJOCO_GL='bogus'" in result.stderr
  assert "egl" in result.stderr and "osmesa" in result.stderr


def test_a_backend_that_cannot_start_names_mujoco_gl(monkeypatch):
  import mujoco

  from mjsoccer import tasks

  def broken(*args, **kwargs):
    raise RuntimeError("no OpenGL context")
  env = tasks.load("shoot", seed=0)
  monkeypatch.setattr(mujoco, "Renderer", broken)
  try:
    env.reset()
  except RuntimeError as error:
    message = str(error)
  else:
    raise AssertionError("rendering did not fail")
  assert "MUJOCO_GL=" in message and "osmesa" in message and "no OpenGL context" in message
