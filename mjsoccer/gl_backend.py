"""The rendering backend: MUJOCO_GL, set before MuJoCo is first imported.

Imported first by the package. An unset MUJOCO_GL becomes "egl" (off-screen
rendering without a display); a user's own backend (glfw, osmesa) wins. A
value that names no backend is kept aside (`problem`) rather than left for
``import mujoco`` to refuse with a traceback: every command's parser
(`mjsoccer.cli.Parser`) and the first rendered frame refuse it with one line
that names the fix, and ``--help`` still works.
"""

import os

BACKENDS = ("egl", "osmesa", "glfw", "glx")

_USER_VALUE = os.environ.get("MUJOCO_GL", "").strip()
if _USER_VALUE.lower() not in BACKENDS:
  os.environ["MUJOCO_GL"] = "egl"


def problem() -> str | None:
  """Why the MUJOCO_GL this process was started with cannot be used, or None."""
  if not _USER_VALUE or _USER_VALUE.lower() in BACKENDS:
    return None
  return (f"MUJOCO_GL={_USER_VALUE!r} is not a rendering backend mjsoccer can use; set "
          "MUJOCO_GL to one of: egl (headless, GPU or Mesa), osmesa (software), "
          "glfw or glx (a display)")


def check() -> None:
  """Raises a clear error if MUJOCO_GL names no rendering backend."""
  message = problem()
  if message is not None:
    raise RuntimeError(message)
