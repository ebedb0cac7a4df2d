"""A held-action (semi-MDP) model learned from logged decisions, and its solver.

A logged decision is one held action (`mjsoccer.learners.holding`): action
``a`` chosen in state ``s`` and held ``k`` control steps, with reward ``r``,
ending in ``s'`` (``terminal`` if the trial ended there with no bootstrap, as
at a goal; a time-limit truncation is not terminal). `HeldActionModel` counts
the outcomes ``(s', k, r, terminal)`` of every pair ``(s, a)``, i.e. the
empirical semi-MDP, and `value_iteration` solves it for Q (eq. 3 with the
empirical transition probabilities in place of T):

``Q(s, a) = mean over outcomes of  R(r, k) + B(k) * (1 - terminal) * max_b Q(s', b)``

with, for ``discounting`` (the same two readings as `holding`):

``"smdp"``      ``B(k) = gamma^k`` and ``R = gamma^(k-1) r``: ``r`` counts as
                received on the hold's last step, as the goal reward is (it
                ends the trial);
``"decision"``  ``B(k) = gamma`` and ``R = r``: one decision is one step.

Pairs seen fewer than ``min_count`` times are not trusted: their Q is
``unseen_value`` (default 0, the value of never being rewarded, which is also
what the paper's Q-tables start from), and they bootstrap nothing.
"""

from __future__ import annotations

import numpy as np

from mjsoccer.learners import holding
from mjsoccer.learners import q_learning

DEFAULT_MIN_COUNT = 1
DEFAULT_UNSEEN_VALUE = 0.0
DEFAULT_TOLERANCE = 1e-9
DEFAULT_MAX_ITERATIONS = 100_000

_OUTCOME_FIELDS = ("state", "action", "next_state", "hold", "reward", "terminal")


def count_outcomes(outcomes: dict[str, np.ndarray], counts: np.ndarray,
                   pending: list[dict[str, np.ndarray]]) -> tuple[dict[str, np.ndarray],
                                                                  np.ndarray]:
  """Distinct rows of ``outcomes`` (counted ``counts`` times) and of the
  ``pending`` chunks (once each row), with how often each was seen."""
  names = tuple(outcomes)
  columns = [np.concatenate([outcomes[name]] + [chunk[name] for chunk in pending])
             for name in names]
  weights = np.concatenate([counts] + [np.ones(len(chunk[names[0]]), np.int64)
                                       for chunk in pending])
  unique, inverse = np.unique(np.rec.fromarrays(columns, names=names), return_inverse=True)
  merged = np.bincount(inverse.ravel(), weights=weights, minlength=unique.size)
  return {name: np.asarray(unique[name]) for name in names}, merged.astype(np.int64)


def pair_counts(states: np.ndarray, actions: np.ndarray, counts: np.ndarray,
                n_states: int, n_actions: int) -> np.ndarray:
  """(n_states, n_actions): the counts summed per (state, action) pair."""
  totals = np.zeros((n_states, n_actions), np.int64)
  np.add.at(totals, (states, actions), counts)
  return totals


class HeldActionModel:
  """Counts of held-action outcomes ``(s, a) -> (s', k, r, terminal)``."""

  def __init__(self, n_states: int, n_actions: int = q_learning.N_ACTIONS):
    if int(n_states) != n_states or n_states < 1:
      raise ValueError(f"n_states={n_states!r} must be a positive integer")
    if int(n_actions) != n_actions or n_actions < 1:
      raise ValueError(f"n_actions={n_actions!r} must be a positive integer")
    self.n_states, self.n_actions = int(n_states), int(n_actions)
    self._pending: list[dict[str, np.ndarray]] = []
    self._outcomes = {name: np.zeros(0, dtype) for name, dtype in zip(
        _OUTCOME_FIELDS, (np.int64, np.int64, np.int64, np.int64, np.float64, bool))}
    self._counts = np.zeros(0, np.int64)

  def add(self, states, actions, next_states, holds, rewards, terminals) -> None:
    """Adds logged decisions: equal-length 1-D arrays (or scalars for one
    decision), one entry per decision; ``rewards`` is each hold's summed reward."""
    arrays = dict(
        state=np.atleast_1d(states), action=np.atleast_1d(actions),
        next_state=np.atleast_1d(next_states), hold=np.atleast_1d(holds),
        reward=np.atleast_1d(np.asarray(rewards, np.float64)),
        terminal=np.atleast_1d(terminals))
    lengths = {name: value.shape for name, value in arrays.items()}
    if len(set(lengths.values())) != 1 or arrays["state"].ndim != 1:
      raise ValueError(f"add() needs six 1-D arrays of one length; got shapes {lengths}")
    for name in ("state", "action", "next_state", "hold"):
      value = arrays[name]
      if value.size and not np.array_equal(value, np.round(value)):
        raise ValueError(f"{name}s must be integers; got {value[:5]}...")
      arrays[name] = value.astype(np.int64)
    self._check_range("state", arrays["state"], self.n_states)
    self._check_range("next_state", arrays["next_state"], self.n_states)
    self._check_range("action", arrays["action"], self.n_actions)
    if (arrays["hold"] < 1).any():
      raise ValueError("hold lengths must be >= 1 control step; got "
                       f"{arrays['hold'][arrays['hold'] < 1][:5]}")
    if not np.isfinite(arrays["reward"]).all():
      raise ValueError("rewards must be finite")
    arrays["terminal"] = arrays["terminal"].astype(bool)
    self._pending.append(arrays)

  @staticmethod
  def _check_range(name: str, values: np.ndarray, upper: int) -> None:
    bad = (values < 0) | (values >= upper)
    if bad.any():
      raise ValueError(f"{name} {values[bad][0]} out of range; expected "
                       f"0 <= {name} < {upper}")

  def _compact(self) -> None:
    """Merges pending decisions into unique outcomes with their counts."""
    if self._pending:
      self._outcomes, self._counts = count_outcomes(self._outcomes, self._counts,
                                                    self._pending)
      self._pending = []

  @property
  def outcomes(self) -> dict[str, np.ndarray]:
    """The distinct outcomes, one array per field of `_OUTCOME_FIELDS`, plus
    ``"count"``: how often each was logged."""
    self._compact()
    return {**self._outcomes, "count": self._counts}

  def pair_counts(self) -> np.ndarray:
    """(n_states, n_actions) int array: decisions logged for each pair."""
    outcomes = self.outcomes
    return pair_counts(outcomes["state"], outcomes["action"], outcomes["count"],
                       self.n_states, self.n_actions)

  @property
  def n_decisions(self) -> int:
    return int(self.outcomes["count"].sum())


def value_iteration(model: HeldActionModel, gamma: float, *,
                    discounting: str = holding.DISCOUNTING_SMDP,
                    min_count: int = DEFAULT_MIN_COUNT,
                    unseen_value: float = DEFAULT_UNSEEN_VALUE,
                    tol: float = DEFAULT_TOLERANCE,
                    max_iterations: int = DEFAULT_MAX_ITERATIONS) -> np.ndarray:
  """Q (n_states, n_actions) of the model's empirical semi-MDP (module docstring).

  Iterates the Bellman optimality backup until no Q changes by more than
  `tol`. Pairs with fewer than `min_count` logged decisions get `unseen_value`.
  """
  holding.check_discounting(discounting)
  gamma = holding.check_gamma(gamma)
  if int(min_count) != min_count or min_count < 1:
    raise ValueError(f"min_count={min_count!r} must be a positive integer")
  if not np.isfinite(unseen_value):
    raise ValueError(f"unseen_value={unseen_value!r} must be finite")
  if not tol > 0:
    raise ValueError(f"tol={tol!r} must be > 0")
  outcomes = model.outcomes
  n_actions = model.n_actions
  pair_counts = model.pair_counts()
  trusted = pair_counts >= min_count
  pair = outcomes["state"] * n_actions + outcomes["action"]
  keep = trusted.ravel()[pair]
  pair, count = pair[keep], outcomes["count"][keep]
  hold, reward = outcomes["hold"][keep], outcomes["reward"][keep]
  next_state = outcomes["next_state"][keep]
  alive = ~outcomes["terminal"][keep]
  probability = count / pair_counts.ravel()[pair]
  if discounting == holding.DISCOUNTING_SMDP:
    immediate = gamma ** (hold - 1) * reward
    bootstrap = gamma ** hold * alive
  else:
    immediate = reward
    bootstrap = gamma * alive
  n_pairs = model.n_states * n_actions
  expected_reward = np.bincount(pair, probability * immediate, n_pairs)
  weight = probability * bootstrap
  q = np.full(n_pairs, float(unseen_value))
  q[trusted.ravel()] = 0.0
  for _ in range(int(max_iterations)):
    value = q.reshape(model.n_states, n_actions).max(axis=1)
    new_q = expected_reward + np.bincount(pair, weight * value[next_state], n_pairs)
    new_q[~trusted.ravel()] = unseen_value
    change = np.abs(new_q - q).max(initial=0.0)
    q = new_q
    if change <= tol:
      return q.reshape(model.n_states, n_actions)
  raise RuntimeError(f"value iteration did not converge to tol={tol} in "
                     f"{max_iterations} sweeps (gamma={gamma}); raise "
                     "max_iterations or tol")


def greedy_policy(q: np.ndarray, rng: np.random.Generator) -> np.ndarray:
  """(n_states,) int array: an action of maximal Q per state, ties at random."""
  q = np.asarray(q, dtype=np.float64)
  if q.ndim != 2 or not np.isfinite(q).all():
    raise ValueError(f"expected a finite (n_states, n_actions) table; got shape {q.shape}")
  best = q == q.max(axis=1, keepdims=True)
  # A random key per entry, kept only where the entry is maximal.
  keys = np.where(best, rng.random(q.shape), -1.0)
  return keys.argmax(axis=1)
