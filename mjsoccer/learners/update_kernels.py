"""Compiled Q updates: eq. 4 / eq. 7 for a batch of transitions, round after round.

The twin of `q_learning.batch_update` (and its `grouped_update`), for the
trainer's hot path: one real batch of finished holds and then
``replay_updates`` rounds of replayed ones (`mjsoccer.training.agents`) in
one call instead of one numpy call chain per round. The arithmetic is the
numpy code's, in its order: each round's targets from the table as it was
before the round, and a pair updated ``c`` times in a round moving towards
its targets' mean (summed in the order they come) by ``(1 - alpha)^c``.
``tests/test_compiled_kernels.py`` holds both equal, bit for bit.
"""

from __future__ import annotations

import math

import numpy as np

from mjsoccer.compiled import AVAILABLE
from mjsoccer.compiled import jit

__all__ = ["AVAILABLE", "update_batch", "update_replayed"]


@jit
def _round(q, state, action, hold_return, bootstrap, next_state, terminal, alpha, use_max,
           targets, index):
  """One round: targets from the table before it, then grouped updates."""
  n, n_actions = state.shape[0], q.shape[1]
  if n == 0:
    return
  for i in range(n):
    row = next_state[i]
    best = q[row, 0]
    for k in range(1, n_actions):  # numpy's max / min: NaN wins.
      value = q[row, k]
      if best == best and (value != value or (value > best if use_max else value < best)):
        best = value
    targets[i] = hold_return[i] + (0.0 if terminal[i] else bootstrap[i] * best)
    index[i] = state[i] * n_actions + action[i]
  flat = q.reshape(-1)
  order = np.argsort(index[:n], kind="mergesort")  # Stable: the targets in their order.
  start = 0
  while start < n:
    entry = index[order[start]]
    stop = start + 1
    total = targets[order[start]]
    while stop < n and index[order[stop]] == entry:
      total += targets[order[stop]]
      stop += 1
    count = stop - start
    if count == 1:
      keep = 1.0 - alpha
      flat[entry] = keep * flat[entry] + (1.0 - keep) * total
    else:
      keep = math.pow(1.0 - alpha, float(count))
      flat[entry] = keep * flat[entry] + (1.0 - keep) * (total / count)
    start = stop


@jit
def update_batch(q, state, action, hold_return, bootstrap, next_state, terminal, alpha,
                 use_max):
  """One batch of transitions, (n,) arrays: `q_learning.batch_update`."""
  n = state.shape[0]
  _round(q, state, action, hold_return, bootstrap, next_state, terminal, alpha, use_max,
         np.empty(n), np.empty(n, np.int64))


@jit
def update_replayed(q, drawn, state, action, hold_return, bootstrap, next_state, terminal,
                    alpha, use_max):
  """Rounds of stored transitions: round r replays entries ``drawn[r]`` of the
  buffer's (capacity,) field arrays."""
  rounds, n = drawn.shape
  targets = np.empty(n)
  index = np.empty(n, np.int64)
  picked_state = np.empty(n, np.int64)
  picked_action = np.empty(n, np.int64)
  picked_return = np.empty(n)
  picked_bootstrap = np.empty(n)
  picked_next = np.empty(n, np.int64)
  picked_terminal = np.empty(n, np.bool_)
  for r in range(rounds):
    for i in range(n):
      j = drawn[r, i]
      picked_state[i] = state[j]
      picked_action[i] = action[j]
      picked_return[i] = hold_return[j]
      picked_bootstrap[i] = bootstrap[j]
      picked_next[i] = next_state[j]
      picked_terminal[i] = terminal[j]
    _round(q, picked_state, picked_action, picked_return, picked_bootstrap, picked_next,
           picked_terminal, alpha, use_max, targets, index)
