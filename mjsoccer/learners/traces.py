"""Eligibility traces for held-action Q-learning, many environments at once.

Watkins' Q(lambda) (Watkins 1989; Sutton & Barto 1998, section 7.6) on the
semi-MDP of held actions: each environment keeps a replacing trace over
(s, a) pairs; when a hold ends, its TD error of eq. 4 (or eq. 7)

    delta = R + B * max_a' Q(s', a') - Q(s, a)

(R the hold's return, B its bootstrap discount, `mjsoccer.learners.holding`)
updates every pair in proportion to its trace, not only (s, a). Between
holds a trace decays by ``B * lambda``; an exploratory (non-greedy) action
cuts it to zero, so credit only flows back along greedy actions, as
Watkins' rule requires for an off-policy max backup. ``cut=False`` keeps
the traces through exploratory actions ("naive" Q(lambda), Sutton & Barto
1998, section 7.6): credit then follows the behaviour actually taken, closer
to Sarsa(lambda) and Monte-Carlo returns, which is what aliased, non-Markov
states favour (Loch & Singh 1998). With ``lambda = 0`` either is one-step
Q-learning (eq. 4/7) exactly.

Updates of one batch (several environments' holds ending at the same step)
are combined as `q_learning.batch_update` combines repeated pairs: a pair
with total trace weight ``W`` moves ``min(alpha W, 1 - (1 - alpha)^W)`` of
the way to the trace-weighted mean of its targets. For one environment
(``W <= 1``) that is the textbook ``Q += alpha delta e``; for ``c``
environments sharing a pair it is ``c`` updates, so they cannot overshoot.
"""

from __future__ import annotations

import numpy as np


def check_lambda(value: float) -> float:
  if not 0.0 <= value <= 1.0:
    raise ValueError(f"trace lambda={value!r} must be in [0, 1]")
  return float(value)


class EligibilityTraces:
  """One replacing trace per environment over a (n_states, n_actions) table."""

  def __init__(self, num_envs: int, n_states: int, n_actions: int, trace_lambda: float,
               cut: bool = True):
    self.trace_lambda = check_lambda(trace_lambda)
    self.cut = bool(cut)
    self.values = np.zeros((num_envs, n_states, n_actions))
    # The decay to apply before an environment's next hold is credited:
    # B * lambda of its last hold, or 0 after a trial end or an exploratory action.
    self.pending_decay = np.zeros(num_envs)

  def note_actions(self, envs: np.ndarray, greedy: np.ndarray) -> None:
    """Records the actions just chosen: a non-greedy one cuts its env's trace
    (Watkins; nothing is cut with ``cut=False``)."""
    if not self.cut:
      return
    envs = np.asarray(envs, np.int64)
    self.pending_decay[envs[~np.asarray(greedy, bool)]] = 0.0

  def update(self, q: np.ndarray, envs: np.ndarray, s: np.ndarray, a: np.ndarray,
             hold_return: np.ndarray, bootstrap: np.ndarray, s_next: np.ndarray,
             terminal: np.ndarray, alpha: float, backup: str) -> None:
    """Credits the holds that ended (one per environment in ``envs``)."""
    envs = np.asarray(envs, np.int64)
    if envs.size == 0:
      return
    if np.unique(envs).size != envs.size:
      raise ValueError("one hold per environment per update")
    next_values = q[s_next].max(axis=1) if backup == "max" else q[s_next].min(axis=1)
    delta = hold_return + np.where(terminal, 0.0, bootstrap * next_values) - q[s, a]
    traces = self.values[envs]
    traces *= self.pending_decay[envs][:, None, None]
    traces[np.arange(envs.size), s, a] = 1.0  # Replacing traces.
    self.values[envs] = traces
    weight = traces.sum(axis=0)
    moved = weight > 0
    weighted_delta = np.tensordot(delta, traces, axes=1)
    w = weight[moved]
    step = np.minimum(alpha * w, 1.0 - (1.0 - alpha) ** w)
    q[moved] += step * weighted_delta[moved] / w
    self.pending_decay[envs] = bootstrap * self.trace_lambda

  def end_trials(self, envs: np.ndarray) -> None:
    """Forgets the traces of environments whose trials ended."""
    self.values[envs] = 0.0
    self.pending_decay[envs] = 0.0

  def arrays(self) -> dict[str, np.ndarray]:
    return {"trace_values": self.values, "trace_pending_decay": self.pending_decay}

  def restore(self, arrays) -> None:
    self.values[:] = arrays["trace_values"]
    self.pending_decay[:] = arrays["trace_pending_decay"]


def greedy_mask(q_rows: np.ndarray, actions: np.ndarray, backup: str) -> np.ndarray:
  """Whether each chosen action is greedy (eq. 5; for "min", the lowest Q)."""
  rows = np.asarray(q_rows)
  chosen = rows[np.arange(rows.shape[0]), actions]
  best = rows.max(axis=1) if backup == "max" else rows.min(axis=1)
  return chosen == best
