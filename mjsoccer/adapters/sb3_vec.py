"""`SoccerSB3VecEnv`: the batched soccer simulations as a Stable-Baselines3 `VecEnv`.

  from mjsoccer.adapters.sb3_vec import SoccerSB3VecEnv
  from stable_baselines3 import PPO
  PPO("MlpPolicy", SoccerSB3VecEnv("shoot", 64, observation="features")).learn(300_000)

It wraps `gym_vector.SoccerVectorEnv` with SB3's conventions: `step_wait`
returns ``(obs, rewards, dones, infos)`` with one info dict per environment;
an ended episode's info holds its ``terminal_observation``,
``TimeLimit.truncated`` (true when the time limit, not a goal, ended it),
and the trial's ``goal``, ``trial_steps`` and ``collisions``; every info has
the step's ``control_steps`` (with held actions, more than one); the returned observation
is then the next trial's first. `seed` takes effect at the next `reset`, as
in SB3's own vector environments. Episode returns and lengths for SB3's
logger come from wrapping it in ``VecMonitor``. Needs the ``[deep]`` extra.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from mjsoccer.adapters.gym_vector import FINAL_INFO
from mjsoccer.adapters.gym_vector import SoccerVectorEnv


class SoccerSB3VecEnv(VecEnv):
  """``SoccerVectorEnv(task, num_envs, **options)`` for Stable-Baselines3."""

  def __init__(self, task: str = "shoot", num_envs: int = 64, **options):
    self.env = SoccerVectorEnv(task, num_envs, **options)
    self.render_mode = None
    super().__init__(num_envs, self.env.single_observation_space, self.env.single_action_space)
    self._actions: np.ndarray | None = None

  def reset(self):
    seed = self._seeds[0]
    obs, _ = self.env.reset(seed=seed)
    self._reset_seeds()
    self._reset_options()
    return obs

  def step_async(self, actions: np.ndarray) -> None:
    self._actions = np.asarray(actions).reshape(self.num_envs)

  def step_wait(self):
    obs, rewards, terminated, truncated, infos = self.env.step(self._actions)
    dones = terminated | truncated
    per_env: list[dict[str, Any]] = [
        {"goal": bool(infos["goal"][i]), "control_steps": int(infos["control_steps"][i])}
        for i in range(self.num_envs)]
    final = infos.get("final_info", {})
    for index in np.flatnonzero(dones).tolist():
      per_env[index] |= dict({key: final[key][index].item() for key in FINAL_INFO},
                            terminal_observation=infos["final_obs"][index],
                            **{"TimeLimit.truncated": bool(truncated[index] and
                                                           not terminated[index])})
    return obs, rewards.astype(np.float32), dones, per_env

  def seed(self, seed: int | None = None) -> Sequence[int | None]:
    """The next `reset` places trial k of environment i by ``[seed, i, k]``."""
    self._seeds = [seed] * self.num_envs
    return self._seeds

  def close(self) -> None:
    self.env.close()

  def get_attr(self, attr_name: str, indices=None) -> list[Any]:
    return [getattr(self.env, attr_name) for _ in self._get_indices(indices)]

  def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
    raise AttributeError(f"SoccerSB3VecEnv's environments share one simulator; "
                         f"{attr_name!r} cannot be set per environment")

  def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs) -> list:
    method = getattr(self.env, method_name)
    return [method(*method_args, **method_kwargs) for _ in self._get_indices(indices)]

  def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
    return [False for _ in self._get_indices(indices)]

  def get_images(self) -> Sequence[np.ndarray | None]:
    return [None] * self.num_envs
