"""Timings in alternating rounds, so that a machine whose speed drifts weighs
on every contender alike."""

from __future__ import annotations

from collections.abc import Callable


def alternate(rounds: int, timers: dict[str, Callable[[int], float]]) -> dict[str, list[float]]:
  """Each timer's figure in each of ``rounds`` rounds; in a round every timer
  runs once (called with the round's index), in the given order in even
  rounds and reversed in odd ones."""
  figures: dict[str, list[float]] = {name: [] for name in timers}
  for round_index in range(rounds):
    order = list(timers) if round_index % 2 == 0 else list(timers)[::-1]
    for name in order:
      figures[name].append(timers[name](round_index))
  return figures
