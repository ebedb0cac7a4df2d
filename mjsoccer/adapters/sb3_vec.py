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
is then the next trial's first. Episode returns and lengths for SB3's
logger come from wrapping it in ``VecMonitor``. Needs the ``[deep]`` extra.

`seed` and `set_options` take effect at the next `reset`, as in SB3's own
vector environments (``DummyVecEnv``): ``seed(s)`` places trial k of
environment i by ``[s, i, k]`` and restarts every generator behind the
simulations, so that the same seed repeats the same run; ``set_options``
takes `SoccerVectorEnv.reset`'s options (``mission_distance``), one set for
all the environments, which are one simulator.

The N environments are N simulations of one batched simulator, not N env
objects: `get_attr` and `env_method` reach each one through a
`SubEnvironment` view (its spaces, the shared settings, its index), once per
environment as SB3's contract says; what acts on the whole simulator
(`reset`, `step`, `seed`, `close`, `SoccerVectorEnv`'s own methods) is
refused there with a message naming the call to make instead.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from mjsoccer.adapters.config import AdapterConfig
from mjsoccer.adapters.gym_vector import FINAL_INFO
from mjsoccer.adapters.gym_vector import SoccerVectorEnv

_WHOLE_SIMULATOR = {
    "reset": "venv.reset() (after venv.seed(s) and venv.set_options(...) if wanted)",
    "step": "venv.step(actions)", "seed": "venv.seed(s)", "close": "venv.close()",
}
"""A `SubEnvironment`'s refused methods: the calls that act on all environments."""
_CONFIG_FIELDS = frozenset(field.name for field in dataclasses.fields(AdapterConfig))


class SubEnvironment:
  """Environment ``index`` of a `SoccerSB3VecEnv`, as `get_attr` and
  `env_method` see it: its spaces, ``render_mode`` and ``spec``, the
  simulator's settings (``config`` and each of its fields, the same for every
  environment), its ``index``, and Gymnasium's ``get_wrapper_attr``,
  ``has_wrapper_attr`` and ``render``. It is a view, not an env: the
  simulations are reset and stepped together."""

  def __init__(self, vector: SoccerVectorEnv, index: int):
    self._vector = vector
    self.index = index
    self.observation_space = vector.single_observation_space
    self.action_space = vector.single_action_space
    self.render_mode = vector.render_mode
    self.metadata = {"render_modes": []}

  @property
  def spec(self):
    return self._vector.spec

  @property
  def config(self) -> AdapterConfig:
    return self._vector.config

  def get_wrapper_attr(self, name: str) -> Any:
    return getattr(self, name)

  def has_wrapper_attr(self, name: str) -> bool:
    return hasattr(self, name)

  def render(self) -> None:
    return None  # render_mode is None: nothing is drawn.

  def __getattr__(self, name: str) -> Any:
    if name.startswith("_"):
      raise AttributeError(name)
    if name in _CONFIG_FIELDS:
      return getattr(self._vector.config, name)
    whole = ("the simulations are one batched simulator (SoccerVectorEnv), reset and "
             "stepped together")
    if name in _WHOLE_SIMULATOR:
      raise AttributeError(f"environment {self.index} of SoccerSB3VecEnv has no {name!r} of "
                           f"its own: {whole}; call {_WHOLE_SIMULATOR[name]} instead")
    if hasattr(self._vector, name):
      raise AttributeError(f"{name!r} belongs to the whole simulator, not to environment "
                           f"{self.index} of SoccerSB3VecEnv ({whole}); use venv.env.{name}, "
                           "once")
    raise AttributeError(f"environment {self.index} of SoccerSB3VecEnv has no {name!r}; it "
                         "has observation_space, action_space, render_mode, spec, config and "
                         "its fields, index, get_wrapper_attr, has_wrapper_attr and render")


class SoccerSB3VecEnv(VecEnv):
  """``SoccerVectorEnv(task, num_envs, **options)`` for Stable-Baselines3."""

  def __init__(self, task: str = "shoot", num_envs: int = 64, **options):
    self.env = SoccerVectorEnv(task, num_envs, **options)
    self.render_mode = None
    self._views = [SubEnvironment(self.env, index) for index in range(self.env.num_envs)]
    super().__init__(num_envs, self.env.single_observation_space, self.env.single_action_space)
    self._actions: np.ndarray | None = None

  def reset(self):
    options = self._reset_options_for_all()
    obs, _ = self.env.reset(seed=self._seeds[0], options=options or None)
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
    """The next `reset` places trial k of environment i by ``[seed, i, k]``
    and restarts every generator behind the simulations (None: a fresh seed)."""
    self._seeds = [seed] * self.num_envs
    return self._seeds

  def set_options(self, options: list[dict] | dict | None = None) -> None:
    """Options of the next `reset`: `SoccerVectorEnv.reset`'s (``mission_distance``),
    one dict for all the environments, or a list of equal ones."""
    super().set_options(options)
    try:
      self._reset_options_for_all()
    except ValueError:
      self._reset_options()
      raise

  def _reset_options_for_all(self) -> dict:
    if len(self._options) != self.num_envs:
      raise ValueError(f"set_options got {len(self._options)} dicts for {self.num_envs} "
                       "environments; pass one dict for all of them")
    differ = [i for i, options in enumerate(self._options) if options != self._options[0]]
    if differ:
      raise ValueError(
          f"SoccerSB3VecEnv's {self.num_envs} environments are one simulator, reset with one set "
          f"of options; environment 0 has {self._options[0]!r}, environment {differ[0]} "
          f"{self._options[differ[0]]!r}. Pass one dict, set_options({{'mission_distance': "
          "0.3}), or give the env a starts object (SoccerVectorEnv's) to place each "
          "environment's trials its own way")
    unknown = sorted(set(self._options[0]) - {"mission_distance"})
    if unknown:
      raise ValueError(f"unknown reset options {unknown}; the one option is mission_distance")
    return dict(self._options[0])

  def close(self) -> None:
    self.env.close()

  def get_attr(self, attr_name: str, indices=None) -> list[Any]:
    """``attr_name`` of each environment's `SubEnvironment`."""
    return [getattr(self._views[i], attr_name) for i in self._get_indices(indices)]

  def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
    fix = ("set_options({'mission_distance': d}) and reset()" if attr_name == "mission_distance"
           else f"make a new SoccerSB3VecEnv with {attr_name}=...")
    raise AttributeError(f"SoccerSB3VecEnv's environments share one simulator; {attr_name!r} "
                         f"cannot be set per environment: {fix}")

  def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs) -> list:
    """Calls ``method_name`` once on each environment's `SubEnvironment`."""
    return [getattr(self._views[i], method_name)(*method_args, **method_kwargs)
            for i in self._get_indices(indices)]

  def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
    return [False for _ in self._get_indices(indices)]

  def get_images(self) -> Sequence[np.ndarray | None]:
    return [None] * self.num_envs
