"""Boltzmann action selection (eq. 6) and temperature schedules.

Temperatures are in units of Q, so they follow from the value scales of the
run's tables (the paper's rewards and discounts, `holding`'s discounting):

* Q^g: reward 3 at a goal, 0 otherwise, discounted by gamma^g = 0.8 per
  control step ("smdp"), so Q^g lies in [0, 3] and a state n control steps
  from a goal is worth about 3 * 0.8^(n-1). The run explores it at
  T = 0.1 -> 0.02 (`mjsoccer.training.config`); `goal_directed_schedule`,
  T = 1 -> 0.05, starts close to uniform (a gap of 0.3 is only a factor 1.35)
  and ends near-greedy (a gap of 0.15 is a factor 20): the run's learn at
  its occluded substates (`coordination.SUBSTATE_TEMPERATURE_START`).
* Q^r: reward -1 for each control step in contact with the enemy, a hold's
  steps summed and discounted once per decision by gamma^r = 0.1
  ("decision"). A hold of up to `holding.DEFAULT_MAX_HOLD_STEPS` (30) steps
  returns down to -30, so Q^r lies in [-30 / 0.9, 0] = [-33.3, 0]: 0 for
  actions that never touch, lower the longer the contact they lead to (a
  default run's tables reach -9 to -18). The reflexive learner seeks
  collisions while learning (section 2.2), so its distribution is taken over
  -Q^r; the run's T = 0.5 -> 0.05 keeps trying other actions early and ends
  nearly always taking the known colliding action.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from mjsoccer.checks import check_choice

SCHEDULE_EXPONENTIAL = "exponential"
SCHEDULE_LINEAR = "linear"
SCHEDULE_KINDS = (SCHEDULE_EXPONENTIAL, SCHEDULE_LINEAR)

# Decisions (Q updates) over which the default schedules decay. A training run
# should pass its own budget; after decay_steps the temperature stays at end.
DEFAULT_DECAY_STEPS = 100_000
GOAL_DIRECTED_TEMPERATURE_START = 1.0
GOAL_DIRECTED_TEMPERATURE_END = 0.05


def _check_temperature(temperature: float) -> float:
  temperature = float(temperature)
  if not (np.isfinite(temperature) and temperature > 0.0):
    raise ValueError(f"temperature T={temperature} must be finite and > 0; "
                     "for greedy selection use greedy_action instead")
  return temperature


def check_action_values(q_row: np.ndarray) -> np.ndarray:
  """One state's action values as a finite 1-D float64 array, else raises."""
  q_row = np.asarray(q_row, dtype=np.float64)
  if q_row.ndim != 1 or q_row.size == 0:
    raise ValueError(f"expected one state's action values (a 1-D array), got "
                     f"shape {q_row.shape}")
  if not np.isfinite(q_row).all():
    raise ValueError(f"action values must be finite, got {q_row}; the Q-table "
                     "has diverged or was loaded corrupt")
  return q_row


def boltzmann_probabilities(q_row: np.ndarray,
                            temperature: float) -> np.ndarray:
  """Eq. 6: P(a) = exp(Q(s,a)/T) / sum_b exp(Q(s,b)/T)."""
  q_row = check_action_values(q_row)
  temperature = _check_temperature(temperature)
  # Subtracting the max leaves eq. 6 unchanged and keeps every exponent <= 0.
  weights = np.exp((q_row - q_row.max()) / temperature)  # eq. 6 numerators
  return weights / weights.sum()  # eq. 6


def boltzmann_action(q_row: np.ndarray, temperature: float,
                     rng: np.random.Generator) -> int:
  """Samples an action by eq. 6 (higher Q is likelier)."""
  probabilities = boltzmann_probabilities(q_row, temperature)
  return int(rng.choice(probabilities.size, p=probabilities))


def reflexive_boltzmann_action(q_row: np.ndarray, temperature: float,
                               rng: np.random.Generator) -> int:
  """Eq. 6 over -Q^r: the reflexive learner prefers low (colliding) actions."""
  return boltzmann_action(-np.asarray(q_row, dtype=np.float64), temperature,
                          rng)


@dataclasses.dataclass(frozen=True)
class TemperatureSchedule:
  """Temperature that decays from ``start`` to ``end`` over ``decay_steps``.

  ``kind="exponential"`` interpolates geometrically,
  ``start * (end / start) ** (step / decay_steps)``; ``"linear"`` linearly.
  The temperature is ``end`` from ``decay_steps`` on; use ``start == end``
  for a constant temperature.
  """
  start: float
  end: float
  decay_steps: int
  kind: str = SCHEDULE_EXPONENTIAL

  def __post_init__(self):
    for name in ("start", "end"):
      value = getattr(self, name)
      if not (np.isfinite(value) and value > 0):
        raise ValueError(f"TemperatureSchedule.{name}={value} must be finite "
                         "and > 0 (a temperature in units of Q)")
    if int(self.decay_steps) != self.decay_steps or self.decay_steps < 1:
      raise ValueError(f"TemperatureSchedule.decay_steps={self.decay_steps!r} "
                       "must be a positive integer number of steps")
    check_choice("schedule kind", self.kind, SCHEDULE_KINDS)

  def value(self, step: int) -> float:
    """Temperature at ``step`` (0 = start of learning)."""
    if step < 0:
      raise ValueError(f"step {step} is negative; steps count from 0")
    fraction = min(step / self.decay_steps, 1.0)
    if self.kind == SCHEDULE_LINEAR:
      return float(self.start + (self.end - self.start) * fraction)
    return float(self.start * (self.end / self.start)**fraction)


def goal_directed_schedule(
    decay_steps: int = DEFAULT_DECAY_STEPS) -> TemperatureSchedule:
  """T = 1 -> 0.05 over ``decay_steps``: `coordination.ScratchConfig`'s default."""
  return TemperatureSchedule(GOAL_DIRECTED_TEMPERATURE_START,
                             GOAL_DIRECTED_TEMPERATURE_END, decay_steps)


def boltzmann_actions(q_rows: np.ndarray, temperatures: np.ndarray | float,
                      rng: np.random.Generator) -> np.ndarray:
  """Eq. 6 for many states at once: one sampled action per row of ``q_rows``.

  ``temperatures`` is one temperature or one per row. Rows are trusted to be
  finite (the trainer's own tables).
  """
  temperatures = np.broadcast_to(np.asarray(temperatures, np.float64), q_rows.shape[:1])
  weights = np.exp((q_rows - q_rows.max(axis=1, keepdims=True))
                   / temperatures[:, None])  # eq. 6 numerators
  return sample_actions(weights, rng)


def boltzmann_rows(q_rows: np.ndarray, temperature: float) -> np.ndarray:
  """Eq. 6's probabilities for many states at once: one distribution per row."""
  weights = np.exp((q_rows - q_rows.max(axis=1, keepdims=True)) / temperature)
  return weights / weights.sum(axis=1, keepdims=True)


def sample_actions(weights: np.ndarray, rng: np.random.Generator) -> np.ndarray:
  """One action per row, drawn in proportion to the row's non-negative
  ``weights`` (probabilities, or eq. 6's numerators), with one uniform draw a row."""
  cumulative = np.cumsum(weights, axis=1)
  draws = rng.random(weights.shape[0]) * cumulative[:, -1]
  actions = (cumulative <= draws[:, None]).sum(axis=1)
  return np.minimum(actions, weights.shape[1] - 1)


def greedy_actions(q_rows: np.ndarray, rng: np.random.Generator) -> np.ndarray:
  """Eq. 5 for many states at once, ties broken at random through ``rng``."""
  best = q_rows == q_rows.max(axis=1, keepdims=True)
  # A random key per action; the best-scoring tie wins, uniformly among ties.
  keys = np.where(best, rng.random(q_rows.shape), -1.0)
  return keys.argmax(axis=1)


def greedy_actions_by(q_rows: np.ndarray, uniforms: np.ndarray) -> np.ndarray:
  """Eq. 5 for many states at once, each row's tie broken by its own draw in
  [0, 1): the ``floor(u * ties)``-th of its best actions, in action order."""
  best = q_rows == q_rows.max(axis=1, keepdims=True)
  pick = np.floor(np.asarray(uniforms) * best.sum(axis=1)).astype(np.int64)
  return np.argmax(np.cumsum(best, axis=1) > pick[:, None], axis=1)
