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

from mjsoccer.learners import planning

_FIELDS = ("state", "action", "next_state", "reward", "bootstrap", "terminal")
_DTYPES = (np.int64, np.int64, np.int64, np.float64, np.float64, bool)


class TransitionModel:
  """Counted outcomes of held actions: the empirical semi-MDP of the learner."""

  def __init__(self, n_states: int, n_actions: int):
    if n_states < 1 or n_actions < 1:
      raise ValueError(f"a model needs n_states >= 1 and n_actions >= 1; got "
                       f"{n_states}, {n_actions}")
    self.n_states, self.n_actions = int(n_states), int(n_actions)
    self._pending: list[dict[str, np.ndarray]] = []
    self._outcomes = {name: np.zeros(0, dtype) for name, dtype in zip(_FIELDS, _DTYPES)}
    self._counts = np.zeros(0, np.int64)

  def add(self, states, actions, next_states, rewards, bootstraps, terminals) -> None:
    """Counts transitions given as equal-length arrays."""
    values = (states, actions, next_states, rewards, bootstraps, terminals)
    self._pending.append({name: np.asarray(v, dtype).copy()
                          for name, v, dtype in zip(_FIELDS, values, _DTYPES)})

  def _compact(self) -> None:
    if self._pending:
      self._outcomes, self._counts = planning.count_outcomes(self._outcomes, self._counts,
                                                             self._pending)
      self._pending = []

  def arrays(self) -> dict[str, np.ndarray]:
    """The counted outcomes, for checkpoints (`restore` takes them back)."""
    self._compact()
    return {f"model_{name}": values for name, values in self._outcomes.items()} | {
        "model_count": self._counts}

  def restore(self, arrays) -> None:
    self._pending = []
    self._outcomes = {name: np.asarray(arrays[f"model_{name}"]) for name in _FIELDS}
    self._counts = np.asarray(arrays["model_count"])

  def pair_counts(self) -> np.ndarray:
    """(n_states, n_actions): real transitions counted for each pair."""
    self._compact()
    return planning.pair_counts(self._outcomes["state"], self._outcomes["action"],
                                self._counts, self.n_states, self.n_actions)

  def sweep(self, q: np.ndarray, *, backup: str, sweeps: int, min_count: int = 1) -> None:
    """``sweeps`` synchronous expected backups of ``q`` in place (module docstring)."""
    self._compact()
    if not self._counts.size:
      return
    outcomes = self._outcomes
    totals = self.pair_counts().reshape(-1)
    pair = outcomes["state"] * self.n_actions + outcomes["action"]
    trusted = totals >= min_count
    keep = trusted[pair]
    pair, next_state = pair[keep], outcomes["next_state"][keep]
    probability = self._counts[keep] / totals[pair]
    expected_reward = np.bincount(pair, probability * outcomes["reward"][keep],
                                  minlength=q.size)
    weight = probability * outcomes["bootstrap"][keep] * ~outcomes["terminal"][keep]
    flat = q.reshape(-1)
    for _ in range(int(sweeps)):
      value = q.max(axis=1) if backup == "max" else q.min(axis=1)
      backed_up = expected_reward + np.bincount(pair, weight * value[next_state],
                                                minlength=q.size)
      flat[trusted] = backed_up[trusted]
