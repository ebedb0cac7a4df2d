"""Dyna-Q on the learned held-action model (Sutton 1990), with expected backups.

Every real held-action transition ``(s, a) -> (s', R, B, terminal)`` (``R``
the hold's reward term and ``B`` its bootstrap discount, as eq. 4/7 use
them, `mjsoccer.learners.holding`) is counted in `TransitionModel`. Now and
then the learner *plans*: it sweeps eq. 4 (or eq. 7) over the model, in its
expected form (eq. 2 with the empirical ``T``):

``Q(s, a) <- sum_o p(o | s, a) (R_o + B_o (1 - terminal_o) max_b Q(s'_o, b))``

for every pair seen at least ``min_count`` times; the others keep what
online learning gave them. A few sweeps after each batch of experience carry
a goal's reward back along every path the robot has taken, where one-step
Q-learning moves it back one decision per visit. It is a deviation from the
paper's plain online eq. 4, which it keeps at its core: the online update
runs as before, planning only applies the same backup to remembered
experience.
"""

from __future__ import annotations

import numpy as np

_FIELDS = ("state", "action", "next_state", "reward", "bootstrap", "terminal")


class TransitionModel:
  """Counted outcomes of held actions: the empirical semi-MDP of the learner."""

  def __init__(self, n_states: int, n_actions: int):
    if n_states < 1 or n_actions < 1:
      raise ValueError(f"a model needs n_states >= 1 and n_actions >= 1; got "
                       f"{n_states}, {n_actions}")
    self.n_states, self.n_actions = int(n_states), int(n_actions)
    self._pending: list[tuple[np.ndarray, ...]] = []
    self._outcomes = tuple(np.zeros(0, dtype) for dtype in
                           (np.int64, np.int64, np.int64, np.float64, np.float64, bool))
    self._counts = np.zeros(0, np.int64)

  def add(self, states, actions, next_states, rewards, bootstraps, terminals) -> None:
    """Counts transitions given as equal-length arrays."""
    self._pending.append(tuple(np.asarray(v).copy() for v in
                               (states, actions, next_states, rewards, bootstraps, terminals)))

  def _compact(self) -> None:
    if not self._pending:
      return
    columns = [np.concatenate([old] + [chunk[i] for chunk in self._pending])
               for i, old in enumerate(self._outcomes)]
    weights = np.concatenate([self._counts] + [np.ones(len(c[0]), np.int64)
                                               for c in self._pending])
    self._pending = []
    table = np.rec.fromarrays(columns, names=_FIELDS)
    unique, inverse = np.unique(table, return_inverse=True)
    self._counts = np.bincount(inverse.ravel(), weights=weights,
                               minlength=unique.size).astype(np.int64)
    self._outcomes = tuple(np.asarray(unique[name]) for name in _FIELDS)

  def arrays(self) -> dict[str, np.ndarray]:
    """The counted outcomes, for checkpoints (`restore` takes them back)."""
    self._compact()
    return {f"model_{name}": values for name, values in zip(_FIELDS, self._outcomes)} | {
        "model_count": self._counts}

  def restore(self, arrays) -> None:
    self._pending = []
    self._outcomes = tuple(np.asarray(arrays[f"model_{name}"]) for name in _FIELDS)
    self._counts = np.asarray(arrays["model_count"])

  def pair_counts(self) -> np.ndarray:
    """(n_states, n_actions): real transitions counted for each pair."""
    self._compact()
    counts = np.zeros(self.n_states * self.n_actions, np.int64)
    state, action = self._outcomes[0], self._outcomes[1]
    np.add.at(counts, state * self.n_actions + action, self._counts)
    return counts.reshape(self.n_states, self.n_actions)

  def sweep(self, q: np.ndarray, *, backup: str, sweeps: int, min_count: int = 1) -> None:
    """``sweeps`` synchronous expected backups of ``q`` in place (module docstring)."""
    self._compact()
    if not self._counts.size:
      return
    state, action, next_state, reward, bootstrap, terminal = self._outcomes
    pair = state * self.n_actions + action
    totals = np.bincount(pair, weights=self._counts, minlength=q.size)
    trusted = totals >= min_count
    keep = trusted[pair]
    pair, next_state = pair[keep], next_state[keep]
    probability = self._counts[keep] / totals[pair]
    expected_reward = np.bincount(pair, probability * reward[keep], minlength=q.size)
    weight = probability * bootstrap[keep] * ~terminal[keep]
    flat = q.reshape(-1)
    for _ in range(int(sweeps)):
      value = q.max(axis=1) if backup == "max" else q.min(axis=1)
      backed_up = expected_reward + np.bincount(pair, weight * value[next_state],
                                                minlength=q.size)
      flat[trusted] = backed_up[trusted]
