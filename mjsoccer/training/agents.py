"""Tabular learners that act on one quantised state space.

`TabularLearner` wraps a Q-table with its update rule (eq. 4 or eq. 7), its
exploration (eq. 6, over Q or over -Q for the collision-seeking reflexive
learner) and its temperature, which may differ per state (section 6(c)).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from mjsoccer.learners import exploration, holding, q_learning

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
  """
  q: np.ndarray
  alpha: float
  gamma: float
  backup: str
  discounting: str
  temperature: Callable[[int, int], float]
  steps: int = 0

  def choose(self, state: int, rng: np.random.Generator) -> int:
    """An exploring action (eq. 6); the reflexive learner seeks low Q (eq. 8-9)."""
    temperature = self.temperature(self.steps, state)
    if self.backup == BACKUP_MIN:
      return exploration.reflexive_boltzmann_action(self.q[state], temperature, rng)
    return exploration.boltzmann_action(self.q[state], temperature, rng)

  def update(self, held: holding.HeldAction, next_state: int, terminal: bool) -> None:
    """Eq. 4 (max) or eq. 7 (min) for one held action."""
    update = (q_learning.reflexive_update if self.backup == BACKUP_MIN
              else q_learning.goal_directed_update)
    update(self.q, held.state, held.action, held.rewards, next_state, terminal,
           self.alpha, self.gamma, discounting=self.discounting)


def schedule_temperature(schedule: exploration.TemperatureSchedule):
  """A temperature that depends on the training step only."""
  return lambda steps, state: schedule.value(steps)
