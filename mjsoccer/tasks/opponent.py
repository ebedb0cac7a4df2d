"""A fixed Q-table playing one side of the batched simulator.

Self-play (`mjsoccer.training.selfplay`) lets one side learn while the other
acts by its current table: the learned enemy on its own camera's S^c while
the robot learns, the robot's Q^c while the enemy learns. `HeldTablePolicy`
acts as the robot does at test: greedily (eq. 5, ties broken by each trial's
own draws, `mjsoccer.trial_draws`), each action held until its state changes or for
``max_hold_steps`` control steps ([8]).
"""

from __future__ import annotations

import numpy as np

from mjsoccer import trial_draws
from mjsoccer.learners import exploration
from mjsoccer.learners import holding
from mjsoccer.learners import q_learning


class HeldTablePolicy:
  """Greedy on ``table`` over one state per simulation, actions held.

  Args:
    table: (n_states, 9) action values.
    num_envs: simulations.
    max_hold_steps: cap on a hold.
  """

  def __init__(self, table: np.ndarray, num_envs: int,
               max_hold_steps: int = holding.DEFAULT_MAX_HOLD_STEPS):
    self.table = q_learning.check_qtable(np.array(table, dtype=np.float64))
    self._holds = holding.HeldActions(num_envs, max_hold_steps)
    self._ties = trial_draws.TrialCounters(num_envs)  # Each trial's ties broken.

  @property
  def n_states(self) -> int:
    return self.table.shape[0]

  def reset(self, ids: np.ndarray, keys: np.ndarray) -> None:
    """New trials in ``ids``, keyed ``keys``: nothing is held there."""
    self._holds.drop(np.isin(np.arange(self._holds.num_envs), ids))
    self._ties.reset(ids, keys)

  def act(self, states: np.ndarray, running: np.ndarray) -> np.ndarray:
    """The held or newly chosen action of every simulation (0 where not running)."""
    if states.min() < 0 or states.max() >= self.n_states:
      raise ValueError(f"states out of range for a table of {self.n_states} states")
    deciding = running & self._holds.needs_decision(states)
    self._holds.drop(deciding)
    ids = np.flatnonzero(deciding)
    if ids.size:
      draws = self._ties.uniforms(ids, trial_draws.TIE_STREAM)
      self._holds.start(deciding, states,
                        exploration.greedy_actions_by(self.table[states[ids]], draws))
    self._holds.tick(np.zeros(self._holds.num_envs))
    return np.where(running, self._holds.action, 0)

  def get_state(self) -> tuple[dict[str, np.ndarray], dict]:
    """(arrays, JSON-able values) of its holds and its trials' draws."""
    return self._holds.arrays() | {"trial_keys": self._ties.keys.copy(),
                                   "trial_ties": self._ties.counts.copy()}, {}

  def set_state(self, arrays, values: dict) -> None:
    self._holds.restore(arrays)
    self._ties.keys[:] = arrays["trial_keys"]
    self._ties.counts[:] = arrays["trial_ties"]
