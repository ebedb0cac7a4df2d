"""Several soccer environments behind one array interface, for the trial loop.

`mjsoccer.rollout.loop.TrialRunner` steps trials through a `VectorEnv`:

* `DmControlVectorEnv`: a few dm_control environments (`mjsoccer.tasks.load`,
  rendered or projected states) stepped one after another: the rendered path
  used for testing, recording and ``--sim rendered``;
* `BatchedVectorEnv`: N simulations in one `mujoco.batch.Batch` with states
  projected from geometry (`mjsoccer.tasks.batched`): the training path.

Both return the quantised states and the step's events as arrays over the
environments. Trials start through `start_trials`, each from a `TrialStart`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any
from typing import Protocol

import numpy as np

from mjsoccer.learners import decisions
from mjsoccer.tasks.soccer import TASK_KINDS

STATE_KEYS = decisions.OBSERVATION_KEYS


@dataclasses.dataclass(frozen=True)
class TrialStart:
  """How one trial starts."""
  seed: Any = None
  """Reseeds the environment's generator first (common random numbers across
  methods: trial i starts the same way for each); None continues its stream."""
  mission_distance: float | None = None
  """Easy missions ([8]): the ball within this distance (m) of the goal; None
  places everything at random on the field."""
  poses: Any = None
  """``{object: (x, y, yaw)}`` of every object the task has, at rest: a given
  start instead of a drawn one (the batched simulator; None: drawn)."""


@dataclasses.dataclass(frozen=True)
class VectorStep:
  """The quantised states after a control step, and its events."""
  states: dict[str, np.ndarray]
  """"g", "r" and/or "c" (those the task has): one state index per environment."""
  goal: np.ndarray
  """Whether the ball entered the goal at this step, per environment."""
  collision: np.ndarray
  """Whether robot and enemy touched at any substep of this step."""
  truncated: np.ndarray | None = None
  """Whether an environment's own time limit ended its trial (None: never)."""
  fault: np.ndarray | None = None
  """Whether an environment's physics failed at this step (MuJoCo warned): its
  trial ends as a fault, and it must start a new one (None: never)."""


class VectorEnv(Protocol):
  num_envs: int
  task: str

  def start_trials(self, ids: np.ndarray, starts: Sequence[TrialStart]) -> None:
    """Starts a new trial in each environment of ``ids``."""

  def observe(self) -> dict[str, np.ndarray]:
    """The current quantised states of every environment."""

  def reseed(self, seed) -> None:
    """Restarts the generators behind the environments as new ones of ``seed``."""

  def step(self, actions: np.ndarray, running: np.ndarray) -> VectorStep:
    """One control step with one action per environment; environments not
    ``running`` may be left as they are."""

  def checkpointable(self, waiting: np.ndarray) -> bool:
    """Whether `get_state` can save the environments now, given which of them
    wait for their next trial."""

  def get_state(self) -> tuple[dict[str, np.ndarray], dict]:
    """(arrays, JSON-able values) from which `set_state` continues exactly."""

  def set_state(self, arrays, values: dict) -> None:
    ...

  def close(self) -> None:
    ...


def _states_of(observation) -> dict[str, int]:
  return {space: int(observation[key]) for space, key in STATE_KEYS.items()
          if key in observation}


class DmControlVectorEnv:
  """dm_control soccer environments stepped in turn (a batch of a few)."""

  def __init__(self, envs: Sequence):
    if not envs:
      raise ValueError("DmControlVectorEnv needs at least one environment")
    self.envs = list(envs)
    self.num_envs = len(self.envs)
    names = {kind: name for name, kind in TASK_KINDS.items()}
    tasks = {names[env.task.kind] for env in self.envs}
    if len(tasks) != 1:
      raise ValueError(f"all environments of a DmControlVectorEnv must be one task; got {tasks}")
    self.task = tasks.pop()
    self.observations: list[dict | None] = [None] * self.num_envs
    spaces = [space for space, key in STATE_KEYS.items()
              if key in self.envs[0].observation_spec()]
    self._states = {space: np.zeros(self.num_envs, np.int64) for space in spaces}
    self._started = np.zeros(self.num_envs, bool)

  def _store(self, index: int, observation) -> None:
    self.observations[index] = observation
    for space, value in _states_of(observation).items():
      self._states[space][index] = value

  def reseed(self, seed) -> None:
    """Environment i's task generator restarts from ``[seed, i]``."""
    for index, env in enumerate(self.envs):
      env.task.reseed([seed, index])

  def start_trials(self, ids, starts) -> None:
    for index, start in zip(np.asarray(ids).tolist(), starts):
      env = self.envs[index]
      env.task.mission_distance = start.mission_distance
      if start.seed is not None:
        env.task.reseed(start.seed)
      self._store(index, env.reset().observation)
      self._started[index] = True

  def observe(self) -> dict[str, np.ndarray]:
    return {space: values.copy() for space, values in self._states.items()}

  def step(self, actions, running) -> VectorStep:
    goal = np.zeros(self.num_envs, bool)
    collision = np.zeros(self.num_envs, bool)
    truncated = np.zeros(self.num_envs, bool)
    for index in np.flatnonzero(running).tolist():
      timestep = self.envs[index].step(np.int32(actions[index]))
      observation = timestep.observation
      self._store(index, observation)
      goal[index] = bool(observation.get("goal_scored", 0))
      collision[index] = bool(observation.get("collision", 0))
      truncated[index] = timestep.last() and not goal[index]
    return VectorStep(self.observe(), goal, collision, truncated)

  def checkpointable(self, waiting) -> bool:
    # A dm_control env's private state (enemy, perception memory) is not
    # saved: only environments about to start a trial can be restored.
    return bool(np.all(waiting | ~self._started))

  def get_state(self):
    values = {"task_rngs": [env.task.rng.bit_generator.state for env in self.envs]}
    return {}, values

  def set_state(self, arrays, values) -> None:
    for env, state in zip(self.envs, values["task_rngs"]):
      env.task.rng.bit_generator.state = state

  def close(self) -> None:
    for env in self.envs:
      env.physics.close_renderers()
