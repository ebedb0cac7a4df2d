"""mjsoccer: a vision-based Q-learning soccer robot in MuJoCo.

Reproduces Asada, Uchibe, Noda, Tawaratsumida and Hosoda, "Coordination of
multiple behaviors acquired by a vision-based reinforcement learning" (IROS
1994): a robot that sees only through its camera learns to shoot a ball into a
goal, learns separately to avoid a moving enemy, and coordinates the two.
"""

from mjsoccer import gl_backend as _gl_backend  # First: MUJOCO_GL before mujoco loads.

__version__ = "0.1.0"

MUJOCO_GL_BACKENDS = _gl_backend.BACKENDS
mujoco_gl_problem = _gl_backend.problem
check_mujoco_gl = _gl_backend.check


def _register_gymnasium_ids() -> None:
  from mjsoccer import gym_registration
  gym_registration.register()


_register_gymnasium_ids()
