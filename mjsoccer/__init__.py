"""mjsoccer: a vision-based Q-learning soccer robot in MuJoCo.

Reproduces Asada, Uchibe, Noda, Tawaratsumida and Hosoda, "Coordination of
multiple behaviors acquired by a vision-based reinforcement learning" (IROS
1994): a robot that sees only through its camera learns to shoot a ball into a
goal, learns separately to avoid a moving enemy, and coordinates the two.
"""

import os as _os

# Off-screen rendering without a display. Set before mujoco is first imported;
# a user's own MUJOCO_GL (glfw, osmesa) wins.
if not _os.environ.get("MUJOCO_GL", "").strip():
  _os.environ["MUJOCO_GL"] = "egl"

__version__ = "0.1.0"

MUJOCO_GL_BACKENDS = ("egl", "osmesa", "glfw", "glx")


def _mujoco_gl_problem() -> str | None:
  value = _os.environ.get("MUJOCO_GL", "").lower().strip()
  if value in MUJOCO_GL_BACKENDS:
    return None
  return (f"MUJOCO_GL={value!r} is not a rendering backend mjsoccer can use; set "
          "MUJOCO_GL to one of: egl (headless, GPU or Mesa), osmesa (software), "
          "glfw or glx (a display)")


def check_mujoco_gl() -> None:
  """Raises a clear error if MUJOCO_GL names no rendering backend."""
  problem = _mujoco_gl_problem()
  if problem is not None:
    raise RuntimeError(problem)


_RENDER_FREE_COMMANDS = ("mjsoccer.realrobot", "mjsoccer.replay")
"""Commands that never import MuJoCo (the real robot's host needs none)."""


def _check_mujoco_gl_of_a_command() -> None:
  """For ``python -m mjsoccer...``: a bad MUJOCO_GL ends the command with its
  message alone, before any import could fail on it; ``--help`` renders
  nothing, so it works whatever MUJOCO_GL says."""
  import sys
  if sys.argv[:1] != ["-m"] or _mujoco_gl_problem() is None:  # "-m": runpy, finding the module.
    return
  command = sys.orig_argv[sys.orig_argv.index("-m") + 1] if "-m" in sys.orig_argv else ""
  if command.startswith(_RENDER_FREE_COMMANDS):
    return
  if {"-h", "--help"} & set(sys.argv[1:]):
    _os.environ["MUJOCO_GL"] = "egl"
    return
  print(f"mjsoccer: error: {_mujoco_gl_problem()}", file=sys.stderr)
  raise SystemExit(2)


def _register_gymnasium_ids() -> None:
  from mjsoccer import gym_registration
  gym_registration.register()


_check_mujoco_gl_of_a_command()
_register_gymnasium_ids()
