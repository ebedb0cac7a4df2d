"""On what scale Q^g and Q^r stand, and which of them eq. 10 follows.

Eq. 10 adds Q^g(s^g, a) and Q^r(s^r, a); eq. 12 starts learn's Q^c from the
same sum. If one table's values are much larger than the other's, the sum is
that table almost everywhere. This module measures it from the tables and
from where they were used:

* `value_range`: a table's values over the states it visited while it
  learned (its saved ``visits``, `mjsoccer.learners.qtable_io`);
* `greedy_shares`: over a set of plain-perception pairs (s^g, s^r) where the
  enemy is seen and Q^r's values differ, how often a policy's greedy action
  (eq. 5, ties shared out as its random tie-breaking would) is one of Q^r's
  best actions, and how often one of Q^g's;
* `DecisionCounts`: the pairs a fixed method decided in during its tests,
  the set its shares are taken over;
* `combined_pairs`: the product states of a Q^c table (S^c) as such pairs.

Tables of a memory design (`mjsoccer.perception.memory`) index S^g as
``g * size + m`` and S^c as ``c * size + m``; a pair's s^g is then the
design's row.
"""

from __future__ import annotations

import numpy as np

from mjsoccer.perception import states


def value_range(q: np.ndarray, visits: np.ndarray | None) -> dict:
  """A table's values over the states it visited: ``states`` (how many), the
  ``min`` and ``max`` over the visited (state, action) pairs, and
  ``median_largest``, the median over the visited states of max_a |Q(s, a)|.
  With no visits (None, or none counted) only ``states`` (0 or None)."""
  if visits is None:
    return dict(states=None, min=None, max=None, median_largest=None)
  q, visits = np.asarray(q, float), np.asarray(visits)
  if visits.shape != q.shape:
    raise ValueError(f"visits has shape {visits.shape}; the table has {q.shape}")
  pairs = visits > 0
  visited = pairs.any(axis=1)
  if not visited.any():
    return dict(states=0, min=None, max=None, median_largest=None)
  return dict(states=int(visited.sum()), min=float(q[pairs].min()), max=float(q[pairs].max()),
              median_largest=float(np.median(np.abs(q[visited]).max(axis=1))))


def best_actions(rows: np.ndarray) -> np.ndarray:
  """(k, A) bool: each row's greedy actions (equal to its maximum, eq. 5)."""
  rows = np.asarray(rows, float)
  return rows == rows.max(axis=1, keepdims=True)


def informative_pairs(q_r: np.ndarray, state_r: np.ndarray) -> np.ndarray:
  """(k,) bool: the pairs whose enemy is seen (s^r not a lost side) and whose
  Q^r row is not constant, where following Q^r is a choice."""
  state_r = np.asarray(state_r)
  rows = np.asarray(q_r, float)[state_r]
  return (state_r < states.ENEMY_LOST_LEFT) & (rows.max(axis=1) > rows.min(axis=1))


def greedy_shares(values: np.ndarray, q_g_rows: np.ndarray, q_r_rows: np.ndarray) -> dict:
  """Over k states: the mean chance that a policy's greedy action (on
  ``values``, (k, 9); ties broken uniformly) is one of Q^r's best (``qr``)
  and one of Q^g's best (``qg``), by the rows of each, (k, 9). ``states``:
  k. With k = 0 the shares are None."""
  values = np.asarray(values, float)
  k = len(values)
  if k == 0:
    return dict(states=0, qr=None, qg=None)
  mine = best_actions(values)
  ties = mine.sum(axis=1)

  def share(rows):
    return float(np.mean((mine & best_actions(rows)).sum(axis=1) / ties))
  return dict(states=int(k), qr=share(q_r_rows), qg=share(q_g_rows))


class DecisionCounts:
  """How often a policy decided in each plain-perception pair (s^g, s^r)."""

  def __init__(self, n_states_g: int):
    self.pairs = np.zeros((n_states_g, states.N_STATES_R), np.int64)

  def add(self, state_g: np.ndarray, state_r: np.ndarray) -> None:
    """Counts one decision in each (state_g[i], state_r[i])."""
    np.add.at(self.pairs, (np.asarray(state_g), np.asarray(state_r)), 1)

  def visited(self) -> tuple[np.ndarray, np.ndarray]:
    """The (s^g, s^r) indices of the pairs decided in at least once."""
    return np.nonzero(self.pairs)


def pair_shares(policy_values, q_g: np.ndarray, q_r: np.ndarray, state_g: np.ndarray,
                state_r: np.ndarray) -> dict:
  """`greedy_shares` over the informative ones of pairs (state_g, state_r);
  ``policy_values(state_g, state_r)`` gives the policy's (k, 9) values there."""
  state_g, state_r = np.asarray(state_g), np.asarray(state_r)
  keep = informative_pairs(q_r, state_r)
  g, r = state_g[keep], state_r[keep]
  return greedy_shares(policy_values(g, r) if g.size else np.zeros((0, q_r.shape[1])),
                       np.asarray(q_g)[g], np.asarray(q_r)[r])


def combined_pairs(visits: np.ndarray, memory_size: int = 1) -> tuple[np.ndarray, ...]:
  """(S^c index, s^g row, s^r) of the product states a Q^c table visited
  (``visits`` (n, 9)), a memory design's rows mapped to its Q^g rows."""
  index = np.flatnonzero(np.asarray(visits).sum(axis=1) > 0)
  c, m = np.divmod(index, memory_size)
  keep = c < states.N_STATES_PRODUCT
  index, c, m = index[keep], c[keep], m[keep]
  g, r = np.divmod(c, states.N_STATES_R)
  return index, g * memory_size + m, r


SCALE_NONE = "none"
"""The paper's: eq. 10 and eq. 12 add the tables as they were learned."""
SCALE_RANGE = "range"
"""A table's scale is its value range (max - min) over its visited pairs."""
SCALE_SPREAD = "spread"
"""A table's scale is its mean spread max_a Q - min_a Q over its visited
states: what a module stands to lose when another chooses, the stake
W-learning's W measures (Humphrys 1996)."""
SCALES = (SCALE_NONE, SCALE_RANGE, SCALE_SPREAD)
"""How Q^r is brought onto Q^g's scale before the two are combined (a
deviation beyond the paper; `on_goal_scale`)."""


def table_scale(q: np.ndarray, visits: np.ndarray | None, mode: str, name: str = "table") -> float:
  """A table's scale under ``mode`` (`SCALE_RANGE` or `SCALE_SPREAD`) over
  the states it visited; refuses a table without visits or without spread."""
  if mode not in (SCALE_RANGE, SCALE_SPREAD):
    raise ValueError(f"scale {mode!r} is not a table scale; choose {SCALE_RANGE!r} or "
                     f"{SCALE_SPREAD!r}")
  if visits is None:
    raise ValueError(f"{name} was saved without visit counts, which the {mode!r} scale "
                     "reads; retrain it with this version (or use coord_scale 'none')")
  q, pairs = np.asarray(q, float), np.asarray(visits) > 0
  visited = pairs.any(axis=1)
  if not visited.any():
    raise ValueError(f"{name} visited no state: it has no {mode} to scale by; train it first")
  if mode == SCALE_RANGE:
    scale = float(q[pairs].max() - q[pairs].min())
  else:
    rows = q[visited]
    scale = float(np.mean(rows.max(axis=1) - rows.min(axis=1)))
  if not scale > 0:
    raise ValueError(f"{name}'s values do not differ over the states it visited: its {mode} "
                     "is 0 and cannot set a scale (use coord_scale 'none')")
  return scale


def on_goal_scale(q_g: np.ndarray, visits_g: np.ndarray | None, q_r: np.ndarray,
                  visits_r: np.ndarray | None, mode: str) -> np.ndarray:
  """Q^r multiplied by scale(Q^g) / scale(Q^r) (Q^r itself for `SCALE_NONE`):
  the two tables on one scale, in Q^g's units, so that eq. 12's sum still
  counts the goal reward as Q^c learns it. The greedy action of their sum is
  that of Q^g / scale(Q^g) + Q^r / scale(Q^r)."""
  return np.asarray(q_r, float) * goal_scale_factor(q_g, visits_g, q_r, visits_r, mode)


def goal_scale_factor(q_g: np.ndarray, visits_g: np.ndarray | None, q_r: np.ndarray,
                      visits_r: np.ndarray | None, mode: str) -> float:
  """scale(Q^g) / scale(Q^r) under ``mode`` (1 for `SCALE_NONE`): what
  `on_goal_scale` multiplies Q^r by."""
  if mode not in SCALES:
    raise ValueError(f"coord_scale {mode!r} is unknown; choose one of: {', '.join(SCALES)}")
  if mode == SCALE_NONE:
    return 1.0
  return table_scale(q_g, visits_g, mode, "Q^g") / table_scale(q_r, visits_r, mode, "Q^r")
