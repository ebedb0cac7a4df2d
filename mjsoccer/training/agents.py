"""Tabular learners that act on one quantised state space.

`TabularLearner` wraps a Q-table with its update rule (eq. 4 or eq. 7), its
exploration (eq. 6, over Q or over -Q for the collision-seeking reflexive
learner) and its temperature, which may differ per state (section 6(c)).

Experience replay (Lin 1992, contemporary with the paper) is optional: each
real held-action transition is stored, and after every real update
`replay_updates` stored transitions drawn at random are updated again by the
same equation. It changes how often eq. 4/7 is applied, not what it is; with
``replay_updates=0`` the learner is the paper's plain online Q-learning.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from mjsoccer.learners import exploration, holding, q_learning

_BUFFER_FIELDS = ("state", "action", "reward", "hold", "next_state", "terminal")


class ReplayBuffer:
  """The most recent `capacity` held-action transitions, as arrays."""

  def __init__(self, capacity: int):
    if capacity < 1:
      raise ValueError(f"replay capacity {capacity} must be a positive integer")
    self.capacity = int(capacity)
    self.state = np.zeros(capacity, np.int32)
    self.action = np.zeros(capacity, np.int8)
    self.reward = np.zeros(capacity, np.float64)  # The hold's return (holding.hold_return).
    self.hold = np.zeros(capacity, np.int16)  # k, the hold length.
    self.next_state = np.zeros(capacity, np.int32)
    self.terminal = np.zeros(capacity, bool)
    self.size = 0
    self.position = 0

  def add(self, state, action, reward, hold, next_state, terminal) -> None:
    i = self.position
    self.state[i], self.action[i], self.reward[i] = state, action, reward
    self.hold[i], self.next_state[i], self.terminal[i] = hold, next_state, terminal
    self.position = (i + 1) % self.capacity
    self.size = min(self.size + 1, self.capacity)

  def arrays(self) -> dict[str, np.ndarray]:
    """Everything needed to restore the buffer (for checkpoints)."""
    return {f"replay_{name}": getattr(self, name) for name in _BUFFER_FIELDS} | {
        "replay_cursor": np.array([self.size, self.position])}

  def restore(self, arrays) -> None:
    for name in _BUFFER_FIELDS:
      getattr(self, name)[:] = arrays[f"replay_{name}"]
    self.size, self.position = (int(v) for v in arrays["replay_cursor"])

BACKUP_MAX = "max"  # Goal-directed, eq. 4.
BACKUP_MIN = "min"  # Reflexive, eq. 7.


@dataclasses.dataclass
class TabularLearner:
  """A Q-table being learned, with its update rule and exploration.

  Attributes:
    q: (n_states, 9) float64 table, updated in place.
    alpha: learning rate.
    gamma: discount per decision (or per step with smdp discounting).
    backup: "max" (eq. 4, goal-directed) or "min" (eq. 7, reflexive).
    discounting: "decision" or "smdp" (see mjsoccer.learners.holding).
    temperature: (training steps, state) -> Boltzmann temperature (eq. 6).
    steps: control steps of training so far, set by the trainer; drives the
      temperature schedule.
    replay: stored transitions, or None for no replay.
    replay_updates: replayed updates after each real one.
    replay_rng: the generator that draws replayed transitions.
  """
  q: np.ndarray
  alpha: float
  gamma: float
  backup: str
  discounting: str
  temperature: Callable[[int, int], float]
  steps: int = 0
  replay: ReplayBuffer | None = None
  replay_updates: int = 0
  replay_rng: np.random.Generator | None = None

  def choose(self, state: int, rng: np.random.Generator) -> int:
    """An exploring action (eq. 6); the reflexive learner seeks low Q (eq. 8-9)."""
    temperature = self.temperature(self.steps, state)
    if self.backup == BACKUP_MIN:
      return exploration.reflexive_boltzmann_action(self.q[state], temperature, rng)
    return exploration.boltzmann_action(self.q[state], temperature, rng)

  def _apply(self, state, action, rewards, next_state, terminal) -> None:
    update = (q_learning.reflexive_update if self.backup == BACKUP_MIN
              else q_learning.goal_directed_update)
    update(self.q, state, action, rewards, next_state, terminal, self.alpha, self.gamma,
           discounting=self.discounting)

  def update(self, held: holding.HeldAction, next_state: int, terminal: bool) -> None:
    """Eq. 4 (max) or eq. 7 (min) for one held action, then any replays."""
    self._apply(held.state, held.action, held.rewards, next_state, terminal)
    if self.replay is None:
      return
    hold_return = holding.hold_return(held.rewards, self.gamma, self.discounting)
    self.replay.add(held.state, held.action, hold_return, held.steps, next_state, terminal)
    buffer = self.replay
    for i in self.replay_rng.integers(buffer.size, size=self.replay_updates):
      # (R, 0, ..., 0) over k steps has return R and bootstrap factor gamma or
      # gamma^k in both discounting modes: the stored transition exactly.
      rewards = (float(buffer.reward[i]),) + (0.0,) * (int(buffer.hold[i]) - 1)
      self._apply(int(buffer.state[i]), int(buffer.action[i]), rewards,
                  int(buffer.next_state[i]), bool(buffer.terminal[i]))


def schedule_temperature(schedule: exploration.TemperatureSchedule):
  """A temperature that depends on the training step only."""
  return lambda steps, state: schedule.value(steps)
