"""Tabular Q-learning: goal-directed (eqs. 4-5) and reflexive (eqs. 7-9).

Q-tables are float64 arrays of shape ``(n_states, N_ACTIONS)`` updated in
place. A transition is one decision: the action held for ``k`` control steps
(see `mjsoccer.learners.holding`), given to `batch_update` as its reward term
and bootstrap discount (`holding.hold_return`, `holding.bootstrap_factor`).
The paper's rewards and discounts are in `mjsoccer.paper`, the run's
discounting of a hold in `holding`.
"""

from __future__ import annotations

import numpy as np

from mjsoccer import paper
from mjsoccer.learners import exploration
from mjsoccer.learners import holding
from mjsoccer.learners import update_kernels

N_ACTIONS = paper.NUM_ACTIONS  # `mjsoccer.paper`'s nine motor pairs.


def check_alpha(alpha: float) -> float:
  """Returns the learning rate if 0 < alpha <= 1, else raises."""
  alpha = float(alpha)
  if not 0.0 < alpha <= 1.0:
    raise ValueError(f"learning rate alpha={alpha} out of range; "
                     "use 0 < alpha <= 1")
  return alpha


check_gamma = holding.check_gamma


def check_qtable(q: np.ndarray, n_states: int | None = None) -> np.ndarray:
  """Checks that ``q`` is a float64 ``(n_states, N_ACTIONS)`` table (or
  ``(n_states, 2 * N_ACTIONS)``: a design whose action sets a memory bit,
  `mjsoccer.perception.memory`)."""
  if not isinstance(q, np.ndarray) or q.dtype != np.float64 or q.ndim != 2:
    raise ValueError(
        f"a Q-table must be a 2-D float64 numpy array, got "
        f"{type(q).__name__} {getattr(q, 'dtype', '')} "
        f"{getattr(q, 'shape', '')}; create one with "
        f"np.zeros((n_states, {N_ACTIONS}))")
  if q.shape[1] not in (N_ACTIONS, 2 * N_ACTIONS) or (n_states is not None and
                                 q.shape[0] != n_states):
    expected = (n_states if n_states is not None else "n_states", N_ACTIONS)
    raise ValueError(f"Q-table has shape {q.shape}, expected {expected}")
  return q


def _random_tie(q_row: np.ndarray, best: float,
                rng: np.random.Generator) -> int:
  ties = np.flatnonzero(q_row == best)
  return int(ties[0] if ties.size == 1 else rng.choice(ties))


def greedy_action(q_row: np.ndarray, rng: np.random.Generator) -> int:
  """Eq. 5: an action of maximal Q, ties broken at random through ``rng``."""
  q_row = exploration.check_action_values(q_row)
  return _random_tie(q_row, q_row.max(), rng)  # eq. 5


def greedy_actions_each(values: np.ndarray, rngs) -> np.ndarray:
  """`greedy_action` of each row of ``values`` (k, 9), row i's ties broken
  through ``rngs[i]``: the same actions and draws as k calls."""
  if not len(values):
    return np.zeros(0, np.int64)
  best = values.max(axis=1)
  is_best = values == best[:, None]
  actions = is_best.argmax(axis=1)
  for row in np.flatnonzero(is_best.sum(axis=1) > 1).tolist():
    actions[row] = _random_tie(values[row], best[row], rngs[row])
  return actions.astype(np.int64)


def reflexive_learning_action(q_row: np.ndarray,
                              rng: np.random.Generator) -> int:
  """Eqs. 8-9: an action of minimal Q^r (collision-seeking), random ties.

  Used only while learning Q^r; after learning, act with `greedy_action`.
  """
  q_row = exploration.check_action_values(q_row)
  return _random_tie(q_row, q_row.min(), rng)  # eqs. 8-9


def batch_update(q: np.ndarray, s: np.ndarray, a: np.ndarray, hold_return: np.ndarray,
                 bootstrap: np.ndarray, s_next: np.ndarray, terminal: np.ndarray,
                 alpha: float, backup: str) -> None:
  """Eq. 4 (``backup="max"``) or eq. 7 (``"min"``) for many transitions at once.

  Transition i is ``(s[i], a[i])`` held with reward term ``hold_return[i]``
  and bootstrap discount ``bootstrap[i]`` (`holding.hold_return` and
  `holding.bootstrap_factor`) into ``s_next[i]``. Targets use the table as it
  was before the call. Several transitions of one (s, a) pair are applied as
  ``c`` updates towards their mean target: ``Q <- (1-alpha)^c Q + (1 -
  (1-alpha)^c) mean(target)``, which is exact when their targets agree and
  keeps ``Q`` inside the targets' range whatever ``c`` is. Arguments are
  trusted (the trainer builds them); validate tables with `check_qtable`.
  Compiled where numba is (`update_kernels`), with the same bits as
  `batch_update_numpy`.
  """
  if s.size == 0:
    return
  if _compiled(q):
    update_kernels.update_batch(
        q, np.ascontiguousarray(s, np.int64), np.ascontiguousarray(a, np.int64),
        np.ascontiguousarray(hold_return, np.float64),
        np.ascontiguousarray(bootstrap, np.float64), np.ascontiguousarray(s_next, np.int64),
        np.ascontiguousarray(terminal, bool), float(alpha), backup == "max")
    return
  batch_update_numpy(q, s, a, hold_return, bootstrap, s_next, terminal, alpha, backup)


def _compiled(q: np.ndarray) -> bool:
  return update_kernels.AVAILABLE and q.flags.c_contiguous


def replay_update(q: np.ndarray, drawn: np.ndarray, s, a, hold_return, bootstrap, s_next,
                  terminal, alpha: float, backup: str) -> None:
  """`batch_update` once per row of ``drawn`` ((rounds, n) indices into the
  stored transitions' arrays), the rounds one after another."""
  if _compiled(q) and all(array.flags.c_contiguous for array in
                          (s, a, hold_return, bootstrap, s_next, terminal)):
    update_kernels.update_replayed(q, np.ascontiguousarray(drawn, np.int64), s, a,
                                   hold_return, bootstrap, s_next, terminal, float(alpha),
                                   backup == "max")
    return
  for rows in drawn:
    batch_update_numpy(q, s[rows], a[rows], hold_return[rows], bootstrap[rows], s_next[rows],
                       terminal[rows], alpha, backup)


def batch_update_numpy(q: np.ndarray, s: np.ndarray, a: np.ndarray, hold_return: np.ndarray,
                       bootstrap: np.ndarray, s_next: np.ndarray, terminal: np.ndarray,
                       alpha: float, backup: str) -> None:
  """`batch_update` in numpy: the compiled kernel's twin."""
  if s.size == 0:
    return
  next_values = q[s_next].max(axis=1) if backup == "max" else q[s_next].min(axis=1)
  target = hold_return + np.where(terminal, 0.0, bootstrap * next_values)  # eq. 4 / eq. 7
  grouped_update(q.reshape(-1), s * q.shape[1] + a, target, alpha)


_DISTINCT_CHECK_MAX_SIZE = 256
"""Batches up to this size are checked for repeated entries with a Python set
(a few microseconds), which spares `np.unique` when there are none."""


def grouped_update(values: np.ndarray, index: np.ndarray, target: np.ndarray,
                   alpha: float) -> None:
  """``values[index[i]]`` moves towards ``target[i]`` at rate ``alpha``, in place.

  An entry indexed ``c`` times gets ``c`` updates towards its targets' mean:
  ``v <- (1-alpha)^c v + (1 - (1-alpha)^c) mean(target)``.
  """
  if index.size == 0:
    return
  if index.size <= _DISTINCT_CHECK_MAX_SIZE and len(set(index.tolist())) == index.size:
    # No entry twice (the usual small batch): c = 1 for each, the same
    # arithmetic as below without the grouping.
    keep = 1.0 - alpha
    values[index] = keep * values[index] + (1.0 - keep) * target
    return
  entries, inverse, counts = np.unique(index, return_inverse=True, return_counts=True)
  mean_target = np.bincount(inverse, weights=target, minlength=entries.size) / counts
  keep = (1.0 - alpha) ** counts
  values[entries] = keep * values[entries] + (1.0 - keep) * mean_target
