"""Gymnasium versions of the tasks: ``mjsoccer/Shoot-v0``, ``Avoid-v0``, ``ShootAvoid-v0``.

A thin adapter over the dm_control environment: the observation is the same
dict (``spaces.Dict`` of a uint8 ``Box`` for pixels and ``Discrete`` spaces
for the quantised states and events); the action is ``Discrete(9)``. A trial
that ends on a goal is ``terminated``; one that reaches the time limit is
``truncated``. ``info`` carries the ground-truth poses, for analysis only.

``reset(seed=s)`` restarts every generator behind the env (the task's: the
placements, the initial lost side and the trial's random events), so that a
second ``reset(seed=s)`` repeats the first run exactly, as a fresh env does;
``reset()`` without a seed goes on with the stream. ``options`` may set
``mission_distance`` (m, or None) for the trials from then on. A `step` before
the first `reset`, or after an episode has ended, raises
``gymnasium.error.ResetNeeded`` (dm_control would start the next trial
unseen, with no reward).

``import mjsoccer`` registers the environments (`mjsoccer.gym_registration`)::

  import gymnasium as gym, mjsoccer
  env = gym.make("mjsoccer/ShootAvoid-v0")
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from dm_env import specs
from gymnasium import spaces

from mjsoccer import tasks
from mjsoccer.gym_registration import GYM_IDS  # noqa: F401  (re-exported: gym_envs.GYM_IDS)
from mjsoccer.gym_registration import register


def _space(spec) -> spaces.Space:
  if isinstance(spec, specs.DiscreteArray):
    return spaces.Discrete(spec.num_values)
  if isinstance(spec, specs.BoundedArray):
    return spaces.Box(spec.minimum, spec.maximum, spec.shape, spec.dtype)
  if spec.dtype == np.uint8:
    return spaces.Box(0, 255, spec.shape, np.uint8)
  return spaces.Box(-np.inf, np.inf, spec.shape, spec.dtype)


def check_can_step(needs_reset: bool) -> None:
  """Refuses a `step` of a single env before its first `reset` or after its
  episode ended (`SoccerGymEnv`, `mjsoccer.adapters.gym_vector.SoccerEnv`)."""
  if needs_reset:
    raise gym.error.ResetNeeded(
        "Cannot call env.step() before env.reset(), nor after an episode has ended "
        "(terminated or truncated): call env.reset() to start the next one")


class SoccerGymEnv(gym.Env):
  """A soccer task behind the Gymnasium API."""

  metadata = {"render_modes": ["rgb_array"], "render_fps": 30}

  def __init__(self, task: str = "shoot", render_mode: str | None = None, **options):
    if render_mode not in (None, "rgb_array"):
      raise ValueError(f"unknown render_mode {render_mode!r}; choose None or 'rgb_array'")
    self.render_mode = render_mode
    self._task_name = task
    self._options = options
    self._env = tasks.load(task, seed=None, **options)
    self._needs_reset = True
    self.observation_space = spaces.Dict(
        {key: _space(spec) for key, spec in self._env.observation_spec().items()})
    self.action_space = spaces.Discrete(self._env.action_spec().num_values)

  @property
  def dm_env(self):
    """The wrapped dm_control environment."""
    return self._env

  def _convert(self, observation) -> dict:
    converted = {}
    for key, value in observation.items():
      space = self.observation_space[key]
      converted[key] = (np.int64(value) if isinstance(space, spaces.Discrete)
                        else np.asarray(value, dtype=space.dtype))
    return converted

  def _info(self) -> dict:
    physics = self._env.physics
    return {"poses": {name: physics.pose(name) for name in physics.objects}}

  def reset(self, *, seed: int | None = None, options: dict | None = None):
    super().reset(seed=seed)
    if options:
      unknown = sorted(set(options) - {"mission_distance"})
      if unknown:
        raise ValueError(f"unknown reset options {unknown}; the one option is mission_distance")
      given = self._options | {"mission_distance": options["mission_distance"]}
      tasks.TaskOptions(**given)  # Refuses a bad distance, naming it.
      self._options = given
      self._env.task.mission_distance = options["mission_distance"]
    if seed is not None:  # A new env of this seed: every generator behind it restarts.
      self.close()
      self._env = tasks.load(self._task_name, seed=seed, **self._options)
    timestep = self._env.reset()
    self._needs_reset = False
    return self._convert(timestep.observation), self._info()

  def step(self, action):
    check_can_step(self._needs_reset)
    if not self.action_space.contains(action):
      raise ValueError(f"action {action!r} is invalid; use an integer in [0, 9)")
    timestep = self._env.step(np.int32(action))
    terminated = timestep.last() and timestep.discount == 0.0
    truncated = timestep.last() and not terminated
    self._needs_reset = timestep.last()
    return (self._convert(timestep.observation), float(timestep.reward), bool(terminated),
            bool(truncated), self._info())

  def render(self):
    if self.render_mode == "rgb_array":
      return self._env.physics.render_overhead()
    return None

  def close(self):
    self._env.physics.close_renderers()
    self._env.close()


register()
