"""The orbit policy read through a memory design: a ceiling proxy, as a table.

The hand-written orbit policy (`state_policy.OrbitPolicy`) decides on the
paper's S^g with a memory of its own (its phase and turn side). Read through
a memory design (`mjsoccer.perception.memory`) it becomes a deterministic
table over the design's S^g: the orbit plays ``trials`` trials, every control
step of its won trials counts its action in the design's state it was taken
in, and each state takes its most counted action (states never met take the
hand-written memoryless table's action for their paper state). A greedy
Q^g on the design could represent this table, so what it scores is a
ceiling proxy for what learning on the design can reach (docs/learning.md,
section 15).
"""

from __future__ import annotations

import numpy as np

from mjsoccer.baselines import state_policy
from mjsoccer.learners import holding
from mjsoccer.paper import NUM_ACTIONS
from mjsoccer.perception import memory
from mjsoccer.perception import states
from mjsoccer.perception.pipeline import DEFAULT_HORIZONTAL_FOV_DEG
from mjsoccer.rollout import loop
from mjsoccer.tasks.batched_env import BatchedVectorEnv
from mjsoccer.tasks.vector import TrialStart

FIT_SEED = 777
"""Fitting trial i is placed by ``[FIT_SEED, i]``: apart from every test seed."""
FIT_TRIALS = 512
FIT_TIME_LIMIT_STEPS = 1000


def orbit_counts(design: memory.MemoryDesign, trials: int = FIT_TRIALS, seed: int = FIT_SEED, *,
                 task: str = "shoot", nthread: int = 1,
                 camera_fov_deg: float = DEFAULT_HORIZONTAL_FOV_DEG) -> tuple[np.ndarray, dict]:
  """(states, actions) counts of the orbit policy's actions per control step
  of its won trials, in ``design``'s S^g, and the fit's figures; the orbit
  decides as it always does (on the paper's S^g and its hold rule), the
  design only labels the steps. On a design whose action sets a memory bit
  (``bit``), the orbit sets it to its own phase, 1 while it orbits (backing
  off, turning away, passing, turning back) and 0 otherwise, and its action
  counts as ``motor + 9 * bit``."""
  env = BatchedVectorEnv(task, min(128, trials), seed=[seed, 1], nthread=nthread,
                         camera_fov_deg=camera_fov_deg)
  n = env.num_envs
  counts = np.zeros((states.N_STATES_G * design.size, design.n_actions))
  history = memory.PerceptHistory(n)
  policies = [None] * n
  bits = np.zeros(n, np.int64)  # The bit each env's orbit set at its last decision.
  trial_steps: list[list] = [[] for _ in range(n)]
  counter = iter(range(trials))
  goals = []

  def next_trial(index):
    trial = next(counter, None)
    if trial is None:
      return None
    policies[index] = state_policy.OrbitPolicy()
    trial_steps[index] = []
    return TrialStart(seed=[seed, trial])

  def decide(all_states, decision, ids):
    actions = np.array([policies[i](int(decision[i])) for i in ids.tolist()], np.int64)
    bits[ids] = [policies[i].phase != state_policy.REACT for i in ids.tolist()]
    return actions

  def on_step(batch: loop.StepBatch):
    ids = np.flatnonzero(batch.running)
    first = ids[batch.step[ids] == 1]
    history.reset(first, batch.decision_state[first])
    extended = memory.extend(batch.decision_state[ids], design.value(history)[ids], design)
    column = batch.action[ids] + (NUM_ACTIONS * bits[ids] if design.action_bit else 0)
    for index, state, action in zip(ids.tolist(), extended.tolist(), column.tolist()):
      trial_steps[index].append((state, action))
    history.record(ids, batch.vector_step.states["g"][ids], batch.action[ids],
                   bits[ids] if design.action_bit else None)

  def on_trial_end(index, outcome):
    goals.append(outcome.success)
    if outcome.success:
      for state, action in trial_steps[index]:
        counts[state, action] += 1

  loop.TrialRunner(env, key="g", decide=decide, next_trial=next_trial,
                   on_trial_end=on_trial_end, max_hold_steps=holding.DEFAULT_MAX_HOLD_STEPS,
                   time_limit_steps=FIT_TIME_LIMIT_STEPS, on_step=on_step).run()
  env.close()
  return counts, dict(fit_trials=trials, fit_goals=int(sum(goals)),
                      states_met=int((counts.sum(axis=1) > 0).sum()))


def proxy_table(design: memory.MemoryDesign, counts: np.ndarray) -> np.ndarray:
  """The deterministic table of each state's most counted action; states
  never counted take the memoryless table's action for their paper state."""
  paper, _ = memory.reduce(np.arange(len(counts)), design)
  table = state_policy.memoryless_table()[paper]
  met = counts.sum(axis=1) > 0
  table[met] = counts[met].argmax(axis=1)
  return table


def proxy_q(table: np.ndarray, n_actions: int = NUM_ACTIONS) -> np.ndarray:
  """A deterministic table as a Q-table of ``n_actions`` columns: 1 at its
  action, 0 elsewhere, so that a greedy test (eq. 5) or the real robot acts
  as the table says."""
  return np.eye(n_actions)[np.asarray(table)]
