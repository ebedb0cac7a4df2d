"""A `VectorEnv` whose S^g and S^c states carry a memory design's value.

`MemoryVectorEnv` wraps any vector env (batched, projected or rendered) and
replaces its "g" and "c" states by ``s * size + m`` (`mjsoccer.perception.memory`),
with ``m`` computed from the S^g states it returns and the actions it was
given: what the robot has, never poses. "r" passes through. The trial loop
then holds an action until the extended state changes: a change of the memory
alone ends a hold, as a change of the percept does. A design whose action
sets a memory bit (``bit``) takes its 18 actions and steps the wrapped env
with their motor part.
"""

from __future__ import annotations

import numpy as np

from mjsoccer.perception import memory as memory_lib
from mjsoccer.tasks.vector import VectorStep

_PREFIX = "memory_"


class MemoryVectorEnv:
  """``env`` with the states of memory design ``design``."""

  def __init__(self, env, design: str | memory_lib.MemoryDesign):
    self.env = env
    self.design = memory_lib.get_design(design) if isinstance(design, str) else design
    self.num_envs = env.num_envs
    self.task = env.task
    self.history = memory_lib.PerceptHistory(self.num_envs)
    if "g" not in env.observe():
      raise ValueError(f"a memory design needs S^g, which task {env.task!r} has not; "
                       "use the paper's design for it")

  def __getattr__(self, name):
    return getattr(self.env, name)  # What the wrapped env offers besides (enemy_view, ...).

  def _extended(self, paper: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    m = self.design.value(self.history)
    out = dict(paper)
    for space in ("g", "c"):
      if space in paper:
        out[space] = memory_lib.extend(paper[space], m, self.design)
    return out

  def start_trials(self, ids, starts) -> None:
    self.env.start_trials(ids, starts)
    ids = np.asarray(ids)
    self.history.reset(ids, self.env.observe()["g"][ids])

  def observe(self) -> dict[str, np.ndarray]:
    return self._extended(self.env.observe())

  def step(self, actions, running) -> VectorStep:
    actions = np.asarray(actions)
    if self.design.action_bit and ((actions < 0) | (actions >= self.design.n_actions)).any():
      raise ValueError(f"design {self.design.name!r} takes actions 0..{self.design.n_actions - 1} "
                       f"(motor + 9 * bit), got {actions.min()}..{actions.max()}")
    motors, bits = self.design.split_actions(actions)
    result = self.env.step(motors, running)
    ids = np.flatnonzero(running)
    self.history.record(ids, result.states["g"][ids], motors[ids],
                        bits[ids] if self.design.action_bit else None)
    return VectorStep(self._extended(result.states), result.goal, result.collision,
                      result.truncated, result.fault)

  def checkpointable(self, waiting) -> bool:
    return self.env.checkpointable(waiting)

  def get_state(self):
    arrays, values = self.env.get_state()
    arrays = dict(arrays) | {_PREFIX + k: v for k, v in self.history.arrays().items()}
    return arrays, values

  def set_state(self, arrays, values) -> None:
    inner = {k: v for k, v in arrays.items() if not k.startswith(_PREFIX)}
    self.env.set_state(inner, values)
    self.history.restore({k[len(_PREFIX):]: v for k, v in arrays.items()
                          if k.startswith(_PREFIX)})

  def close(self) -> None:
    self.env.close()


def with_memory(env, design: str | memory_lib.MemoryDesign):
  """``env`` itself for the paper's design, else wrapped in `MemoryVectorEnv`."""
  name = design if isinstance(design, str) else design.name
  if name == memory_lib.PAPER:
    return env
  return MemoryVectorEnv(env, design)
