"""The rendering backend: MUJOCO_GL, set before MuJoCo is first imported.

Imported first by the package. An unset MUJOCO_GL becomes "egl" (off-screen
rendering without a display); a user's own backend (glfw, osmesa) wins. A
value that names no backend is kept aside (`problem`) rather than left for
``import mujoco`` to refuse with a traceback: every command's parser
(`mjsoccer.cli.Parser`) and the first rendered frame refuse it with one line
that names the fix, and ``--help`` still works.
"""

import functools
import gc
import os
import sys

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


def cannot_start(error: Exception) -> str:
  """The message for an OpenGL context that failed to start with ``error``."""
  lines = str(error).splitlines() or [""]
  return (f"cannot start off-screen rendering with MUJOCO_GL={os.environ.get('MUJOCO_GL')} "
          f"({type(error).__name__}: {lines[0][:160]}); set MUJOCO_GL to one that works "
          "here: egl needs Mesa's EGL (libegl1, libgl1-mesa-dri), osmesa needs libosmesa6, "
          "glfw and glx a display")


@functools.cache
def start_failure() -> str | None:
  """Why this process cannot render with its MUJOCO_GL, found by starting
  (and freeing) a 1x1 OpenGL context once; None when it can."""
  message = problem()
  if message is not None:
    return message
  import mujoco  # After MUJOCO_GL is settled (above), as every import of it is.
  hook = sys.unraisablehook  # A context that failed half-made complains as it goes.
  sys.unraisablehook = lambda unraisable: None
  try:
    context = mujoco.GLContext(1, 1)
    context.make_current()
    context.free()
  except Exception as error:  # noqa: BLE001 (any backend's own failure)
    return cannot_start(error)
  finally:
    gc.collect()
    sys.unraisablehook = hook
  return None
