"""A table's trials, saved at its decisions and played on with other actions.

In simulation a trial can be saved at any control step, its whole state (the
physics, the perception's and the memory design's memory), and played on from
there as often as one likes: privileged information that only a simulator
has, never the robot's camera. `play_table` runs a deterministic table (one
action per decision state, as a greedy Q^g acts: the state's action at every
control step, whatever the hold cap) and saves the trials at their decisions,
the control steps where the state changed; `branch_goal_steps` plays each
saved trial on with one action held until the state changes, then the table
again, for a horizon. In the batched simulator a trial without an enemy plays
the same from a saved state every time, bit for bit, so the saved trial's own
continuation is the branch of the table's own action, and the branches of
one save differ only by their first action.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from mjsoccer.learners import holding
from mjsoccer.rollout import loop
from mjsoccer.tasks.vector import TrialStart


@dataclasses.dataclass(frozen=True)
class Saves:
  """Trials saved at decisions: one row per save."""
  rows: dict[str, np.ndarray]  # Each per-simulation array of the env's state, one row per save.
  shared: dict[str, np.ndarray]  # The env state's arrays that are not per simulation.
  state: np.ndarray  # The decision state the save was taken in.
  trial: np.ndarray  # The trial it belongs to.
  step: np.ndarray  # Control steps of that trial before it.

  def __len__(self) -> int:
    return int(self.state.size)

  def take(self, index) -> "Saves":
    index = np.asarray(index, np.int64)
    return Saves({k: v[index] for k, v in self.rows.items()}, self.shared, self.state[index],
                 self.trial[index], self.step[index])


@dataclasses.dataclass(frozen=True)
class TablePlay:
  """What a table did in its trials."""
  goal_step: np.ndarray  # Per trial: the control step of its goal, -1 without one.
  decisions: np.ndarray  # Per decision state: how often a trial entered it.
  saves: Saves | None  # The trials saved at every decision (``save=True``).

  @property
  def goals(self) -> int:
    return int((self.goal_step >= 0).sum())


def _split_state(arrays: dict, n: int) -> tuple[dict, dict]:
  rows = {k: np.asarray(v) for k, v in arrays.items() if np.ndim(v) >= 1 and np.shape(v)[0] == n}
  shared = {k: np.asarray(v) for k, v in arrays.items() if k not in rows}
  return rows, shared


def _check_table(table) -> np.ndarray:
  table = np.asarray(table)
  if table.ndim != 1 or not np.issubdtype(table.dtype, np.integer):
    raise ValueError(f"a table here is one integer action per state, got shape {table.shape} "
                     f"of {table.dtype}; pass q.argmax(axis=1)")
  return table


def play_table(env, table, seeds, *, key: str = "g", time_limit_steps: int,
               save: bool = False, mission_distance: float | None = None) -> TablePlay:
  """Trial i of ``seeds`` (each a trial's placement seed) played by ``table``
  in ``env`` through the one trial loop (`mjsoccer.rollout.loop`), from random
  starts or easy missions at ``mission_distance``; with ``save``, each trial
  saved as it enters a state."""
  table = _check_table(table)
  n = env.num_envs
  goal_step = np.full(len(seeds), -1, np.int64)
  decisions = np.zeros(table.size, np.int64)
  parts: list[tuple[dict, np.ndarray, np.ndarray, np.ndarray]] = []
  shared: dict = {}
  assigned = np.full(n, -1, np.int64)
  previous = np.full(n, -1, np.int64)  # The state each trial last decided in.
  steps = np.zeros(n, np.int64)  # Control steps of each trial so far.
  counter = iter(range(len(seeds)))

  def next_trial(index):
    trial = next(counter, None)
    if trial is None:
      return None
    assigned[index], previous[index], steps[index] = trial, -1, 0
    return TrialStart(seed=seeds[trial], mission_distance=mission_distance)

  def decide(states, decision, ids):
    entered = ids[decision[ids] != previous[ids]]  # A hold cap's new decision is no entry.
    np.add.at(decisions, decision[entered], 1)
    if save and entered.size:
      nonlocal shared
      rows, shared = _split_state(env.get_state()[0], n)
      parts.append(({k: v[entered] for k, v in rows.items()}, decision[entered],
                    assigned[entered], steps[entered]))
    previous[ids] = decision[ids]
    return table[decision[ids]]

  def on_step(batch):
    steps[batch.running] += 1

  def on_trial_end(index, outcome):
    if outcome.success:
      goal_step[assigned[index]] = outcome.steps

  loop.TrialRunner(env, key=key, decide=decide, next_trial=next_trial,
                   on_trial_end=on_trial_end, max_hold_steps=holding.DEFAULT_MAX_HOLD_STEPS,
                   time_limit_steps=time_limit_steps, on_step=on_step).run()
  saves = None
  if save:
    saves = Saves({k: np.concatenate([p[0][k] for p in parts]) for k in parts[0][0]}, shared,
                  *(np.concatenate([p[i] for p in parts]) for i in (1, 2, 3)))
  return TablePlay(goal_step, decisions, saves)


def branch_goal_steps(env, table, saves: Saves, actions, *, key: str = "g", horizon: int,
                      time_limit_steps: int, whole: bool = False) -> np.ndarray:
  """Each save played on from its state by ``actions`` (one per save), held
  until the decision state changes, then by ``table``, for at most
  ``horizon`` control steps and never past the trial's time limit: the
  control steps from the save to its goal, -1 without one. With ``whole``,
  the save's action is its state's at every later visit too: the branch
  plays the table changed in that one state."""
  table = _check_table(table)
  actions = np.asarray(actions, np.int64)
  if actions.shape != (len(saves),):
    raise ValueError(f"one action per save: {len(saves)} saves, actions of shape {actions.shape}")
  n = env.num_envs
  _, values = env.get_state()
  found = np.full(len(saves), -1, np.int64)
  for first in range(0, len(saves), n):
    index = np.arange(first, min(first + n, len(saves)))
    padded = np.concatenate([index, np.full(n - index.size, index[0])])
    env.set_state({**saves.shared, **{k: v[padded] for k, v in saves.rows.items()}}, values)
    running = np.arange(n) < index.size
    limit = np.minimum(horizon, time_limit_steps - saves.step[padded])
    branching = running.copy()
    start = saves.state[padded]
    first_action = actions[padded]
    for step in range(int(limit[running].max(initial=0))):
      running &= step < limit
      if not running.any():
        break
      states = env.observe()[key]
      if whole:
        branching = states == start
      else:
        branching &= states == start
      result = env.step(np.where(branching, first_action, table[states]), running)
      goal = running & result.goal
      found[padded[goal]] = step + 1
      running &= ~goal
      if result.fault is not None:
        running &= ~result.fault
  return found
