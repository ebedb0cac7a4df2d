"""Tabular learners that act on one quantised state space, many envs at once.

`TabularLearner` wraps a Q-table with its update rule (eq. 4 or eq. 7), its
exploration (eq. 6, over Q or over -Q for the collision-seeking reflexive
learner) and its temperature, which may differ per state (section 6(c)). It
chooses and updates for a batch of environments in one call.

Experience replay (Lin 1992, contemporary with the paper) is optional: each
real held-action transition is stored, and after every batch of real updates
`replay_updates` stored transitions per real one, drawn at random, are
updated again by the same equation. It changes how often eq. 4/7 is applied,
not what it is; with ``replay_updates=0`` the learner is the paper's plain
online Q-learning.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from mjsoccer.learners import dyna
from mjsoccer.learners import exploration
from mjsoccer.learners import holding
from mjsoccer.learners import modular
from mjsoccer.learners import q_learning
from mjsoccer.learners import traces

_BUFFER_FIELDS = ("state", "action", "reward", "bootstrap", "next_state", "terminal")


class ReplayBuffer:
  """The most recent `capacity` held-action transitions, as arrays."""

  def __init__(self, capacity: int):
    if capacity < 1:
      raise ValueError(f"replay capacity {capacity} must be a positive integer")
    self.capacity = int(capacity)
    self.state = np.zeros(capacity, np.int64)
    self.action = np.zeros(capacity, np.int64)
    self.reward = np.zeros(capacity, np.float64)  # The hold's return (holding.hold_return).
    self.bootstrap = np.zeros(capacity, np.float64)  # Its bootstrap discount.
    self.next_state = np.zeros(capacity, np.int64)
    self.terminal = np.zeros(capacity, bool)
    self.size = 0
    self.position = 0

  def add(self, state, action, reward, bootstrap, next_state, terminal) -> None:
    """Stores arrays of transitions, overwriting the oldest when full."""
    n = len(state)
    if n > self.capacity:  # Only the newest fit.
      state, action, reward, bootstrap, next_state, terminal = (
          v[-self.capacity:] for v in (state, action, reward, bootstrap, next_state, terminal))
      n = self.capacity
    slots = (self.position + np.arange(n)) % self.capacity
    self.state[slots], self.action[slots], self.reward[slots] = state, action, reward
    self.bootstrap[slots], self.next_state[slots] = bootstrap, next_state
    self.terminal[slots] = terminal
    self.position = int((self.position + n) % self.capacity)
    self.size = min(self.size + n, self.capacity)

  def arrays(self) -> dict[str, np.ndarray]:
    """Everything needed to restore the buffer (for checkpoints)."""
    return {f"replay_{name}": getattr(self, name) for name in _BUFFER_FIELDS} | {
        "replay_cursor": np.array([self.size, self.position])}

  def restore(self, arrays) -> None:
    for name in _BUFFER_FIELDS:
      getattr(self, name)[:] = arrays[f"replay_{name}"]
    self.size, self.position = (int(v) for v in arrays["replay_cursor"])


BACKUP_MAX = modular.BACKUP_MAX  # Goal-directed, eq. 4.
BACKUP_MIN = modular.BACKUP_MIN  # Reflexive, eq. 7.
Temperature = Callable[[int], "float | np.ndarray"]
"""Training steps -> Boltzmann temperature, one for all states or one per state."""


@dataclasses.dataclass
class TabularLearner:
  """A Q-table being learned, with its update rule and exploration.

  Attributes:
    q: (n_states, 9) float64 table, updated in place.
    alpha: learning rate.
    gamma: discount per decision (or per step with smdp discounting).
    backup: "max" (eq. 4, goal-directed) or "min" (eq. 7, reflexive).
    discounting: "decision" or "smdp" (see mjsoccer.learners.holding).
    temperature: training steps -> Boltzmann temperature (eq. 6), a number or
      one per state.
    steps: control steps of training so far, set by the trainer; drives the
      temperature schedule.
    replay: stored transitions, or None for no replay.
    replay_updates: replayed updates per real one.
    replay_rng: the generator that draws replayed transitions.
    model: Dyna-Q's learned model (`mjsoccer.learners.dyna`), or None for none.
    planning_interval: real decisions between planning rounds.
    planning_sweeps: expected backups over the model per planning round.
    planning_min_count: pairs seen fewer times are not planned.
    traces: Watkins' Q(lambda) eligibility traces (`mjsoccer.learners.traces`),
      or None for one-step Q-learning. With traces, ``choose`` must be told
      the deciding environments (``envs``) and the trainer must call
      ``end_trials``.
    visits: (n_states, 9) int64 counts of the real held actions that updated
      each pair (replays and planning not counted), or None to keep none:
      which states the table was learned in (`mjsoccer.learners.scales`).
  """
  q: np.ndarray
  alpha: float
  gamma: float
  backup: str
  discounting: str
  temperature: Temperature
  steps: int = 0
  replay: ReplayBuffer | None = None
  replay_updates: int = 0
  replay_rng: np.random.Generator | None = None
  model: dyna.TransitionModel | None = None
  planning_interval: int = 2000
  planning_sweeps: int = 0
  planning_min_count: int = 3
  decisions_since_planning: int = 0
  traces: traces.EligibilityTraces | None = None
  visits: np.ndarray | None = None

  def __post_init__(self):
    q_learning.check_qtable(self.q)
    if self.visits is not None and self.visits.shape != self.q.shape:
      raise ValueError(f"visits has shape {self.visits.shape}; use the table's {self.q.shape}")
    q_learning.check_alpha(self.alpha)
    holding.check_gamma(self.gamma)
    holding.check_discounting(self.discounting)
    if self.backup not in (BACKUP_MAX, BACKUP_MIN):
      raise ValueError(f"unknown backup {self.backup!r}; choose 'max' (eq. 4) or 'min' (eq. 7)")

  def choose(self, states: np.ndarray, rng: np.random.Generator,
             envs: np.ndarray | None = None) -> np.ndarray:
    """Exploring actions (eq. 6) for ``states`` (of environments ``envs``);
    the reflexive learner seeks low Q (eq. 8-9)."""
    temperature = np.asarray(self.temperature(self.steps), np.float64)
    if temperature.ndim:
      temperature = temperature[states]
    rows = self.q[states]
    chosen = exploration.boltzmann_actions(-rows if self.backup == BACKUP_MIN else rows,
                                           temperature, rng)
    if self.traces is not None:
      if envs is None:
        raise ValueError("a learner with eligibility traces must be told the deciding envs")
      self.traces.note_actions(envs, traces.greedy_mask(rows, chosen, self.backup))
    return chosen

  def end_trials(self, envs: np.ndarray) -> None:
    """Trials of ``envs`` ended: their traces are forgotten."""
    if self.traces is not None:
      self.traces.end_trials(envs)

  def update(self, held: holding.HeldBatch, next_states: np.ndarray,
             terminal: np.ndarray) -> None:
    """Eq. 4 (max) or eq. 7 (min) for finished holds, along the traces if
    any, then any replays."""
    if self.visits is not None:
      np.add.at(self.visits, (held.state, held.action), 1)
    if self.traces is not None:
      self.traces.update(self.q, held.env, held.state, held.action, held.hold_return,
                         held.bootstrap, next_states, terminal, self.alpha, self.backup)
    else:
      q_learning.batch_update(self.q, held.state, held.action, held.hold_return, held.bootstrap,
                              next_states, terminal, self.alpha, self.backup)
    if self.model is not None and len(held):
      self.model.add(held.state, held.action, next_states, held.hold_return, held.bootstrap,
                     terminal)
      self.decisions_since_planning += len(held)
      if self.decisions_since_planning >= self.planning_interval:
        self.model.sweep(self.q, backup=self.backup, sweeps=self.planning_sweeps,
                         min_count=self.planning_min_count)
        self.decisions_since_planning = 0
    if self.replay is None or len(held) == 0:
      return
    buffer = self.replay
    buffer.add(held.state, held.action, held.hold_return, held.bootstrap, next_states, terminal)
    if not self.replay_updates:
      return
    # Each round replays one stored transition per real one, applied as a
    # batch, so a pair drawn twice in a round is updated twice (as c grouped
    # updates); the rounds follow each other. Every round's draws are taken
    # at once (the generator gives the same numbers as one call per round)
    # and applied in one go.
    drawn = self.replay_rng.integers(buffer.size, size=(self.replay_updates, len(held)))
    q_learning.replay_update(self.q, drawn, *(getattr(buffer, name) for name in _BUFFER_FIELDS),
                             self.alpha, self.backup)


def schedule_temperature(schedule: exploration.TemperatureSchedule) -> Temperature:
  """A temperature that depends on the training step only."""
  return schedule.value
