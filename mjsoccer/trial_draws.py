"""Random draws that belong to one trial: keyed by the trial, counted within it.

A trial's random events during play (the paper enemy's coins and random
moves, a table player's tie-breaking) are drawn as a function of the trial's
key and of how many draws the trial has made, not from a stream shared by a
batch. So the same trial meets the same events whatever batch it runs in,
whichever slot it has and whatever runs beside it, in the batched simulator
and in the rendered one alike (common random numbers across methods).

The key comes from the trial's own generator (`draw_key`), after its
placement and its lost side; the draws are SplitMix64 (Steele, Lea and Flood
2014) of the key and the counter, vectorised over trials.

>>> keys = np.array([draw_key(np.random.default_rng([0, trial])) for trial in range(4)])
>>> coins = uniforms(keys, counters=np.zeros(4, np.int64), stream=COIN_STREAM)
"""

from __future__ import annotations

import numpy as np

KEY_BOUND = 2**63
"""Keys are integers in [0, KEY_BOUND)."""

# Streams: independent sequences of one trial, one per kind of draw.
COIN_STREAM = 1  # The paper enemy's chase-or-move coin.
MOVE_STREAM = 2  # The paper enemy's random move.
TIE_STREAM = 3  # A table player's choice among tied best actions.

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_MIX1 = np.uint64(0xBF58476D1CE4E5B9)
_MIX2 = np.uint64(0x94D049BB133111EB)
_STREAM_STRIDE = np.uint64(0xD1B54A32D192ED03)
_DOUBLE_BITS = 53


def draw_key(rng: np.random.Generator) -> int:
  """A new trial's key, the one draw it takes from the trial's generator."""
  return int(rng.integers(KEY_BOUND))


def _splitmix64(z: np.ndarray) -> np.ndarray:
  """SplitMix64's output function of (N,) uint64 states (wrapping arithmetic)."""
  z = z + _GOLDEN
  z = (z ^ (z >> np.uint64(30))) * _MIX1
  z = (z ^ (z >> np.uint64(27))) * _MIX2
  return z ^ (z >> np.uint64(31))


def _bits(keys, counters, stream: int) -> np.ndarray:
  keys = np.asarray(keys, np.int64).astype(np.uint64)
  counters = np.asarray(counters, np.int64).astype(np.uint64)
  with np.errstate(over="ignore"):
    seeded = _splitmix64(keys ^ (np.uint64(stream) * _STREAM_STRIDE))
    return _splitmix64(seeded + counters)


def uniforms(keys, counters, stream: int) -> np.ndarray:
  """(N,) floats in [0, 1): draw number ``counters[i]`` of stream ``stream`` of
  the trial keyed ``keys[i]``."""
  return (_bits(keys, counters, stream) >> np.uint64(64 - _DOUBLE_BITS)).astype(
      np.float64) * (1.0 / 2**_DOUBLE_BITS)


def integers(keys, counters, stream: int, high: int) -> np.ndarray:
  """(N,) integers in [0, high), as `uniforms` (Lemire's multiply-shift on
  the top 32 bits: unbiased to 2^-32 for a small ``high``)."""
  top = (_bits(keys, counters, stream) >> np.uint64(32)).astype(np.uint64)
  with np.errstate(over="ignore"):
    return ((top * np.uint64(high)) >> np.uint64(32)).astype(np.int64)


class TrialCounters:
  """For N slots: the key of the trial each runs and how many draws of a kind
  it has made, so that draw k of the trial in slot i is numbered by the trial,
  not by the slot's history."""

  def __init__(self, num_slots: int):
    self.keys = np.zeros(num_slots, np.int64)
    self.counts = np.zeros(num_slots, np.int64)

  def reset(self, ids, keys) -> None:
    """New trials in slots ``ids``, keyed ``keys``: none has drawn yet."""
    self.keys[ids] = keys
    self.counts[ids] = 0

  def next(self, ids) -> tuple[np.ndarray, np.ndarray]:
    """(keys, counters) of the next draw of slots ``ids``, which it counts."""
    keys, counts = self.keys[ids], self.counts[ids]
    self.counts[ids] += 1
    return keys, counts

  def uniforms(self, ids, stream: int) -> np.ndarray:
    """`uniforms` for the next draw of slots ``ids``."""
    return uniforms(*self.next(ids), stream)
