"""mjsoccer: a vision-based Q-learning soccer robot in MuJoCo.

Reproduces Asada, Uchibe, Noda, Tawaratsumida and Hosoda, "Coordination of
multiple behaviors acquired by a vision-based reinforcement learning" (IROS
1994): a robot that sees only through its camera learns to shoot a ball into a
goal, learns separately to avoid a moving enemy, and coordinates the two.
"""

import os as _os

__version__ = "0.1.0"

MUJOCO_GL_BACKENDS = ("egl", "osmesa", "glfw", "glx")

# Off-screen rendering without a display. Set before mujoco is first imported;
# a user's own MUJOCO_GL (glfw, osmesa) wins. A value that names no backend is
# kept aside (`mujoco_gl_problem`) rather than left for `import mujoco` to
# refuse with a traceback: every command's parser (`mjsoccer.cli.Parser`) and
# the first rendered frame refuse it with one line that names the fix.
_USER_MUJOCO_GL = _os.environ.get("MUJOCO_GL", "").strip()
if _USER_MUJOCO_GL.lower() not in MUJOCO_GL_BACKENDS:
  _os.environ["MUJOCO_GL"] = "egl"


def mujoco_gl_problem() -> str | None:
  """Why the MUJOCO_GL this process was started with cannot be used, or None."""
  if not _USER_MUJOCO_GL or _USER_MUJOCO_GL.lower() in MUJOCO_GL_BACKENDS:
    return None
  return (f"MUJOCO_GL={_USER_MUJOCO_GL!r} is not a rendering backend mjsoccer can use; set "
          "MUJOCO_GL to one of: egl (headless, GPU or Mesa), osmesa (software), "
          "glfw or glx (a display)")


def check_mujoco_gl() -> None:
  """Raises a clear error if MUJOCO_GL names no rendering backend."""
  problem = mujoco_gl_problem()
  if problem is not None:
    raise RuntimeError(problem)


def _register_gymnasium_ids() -> None:
  from mjsoccer import gym_registration
  gym_registration.register()


_register_gymnasium_ids()
