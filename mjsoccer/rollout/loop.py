"""The one trial loop: held actions, Q updates and trial accounting, vectorised.

Every trial of mjsoccer, training or test, rendered or batched, one
environment or hundreds, is stepped here from its start (a trial saved in
the middle and played on is stepped by `mjsoccer.rollout.branches`). As in
[8], an action is held until the quantised decision state changes, or for at
most `max_hold_steps` control steps (`mjsoccer.learners.holding`); the
learner, if any, is updated once per held action. Each control step is one
call into the `VectorEnv` for all its environments, and the bookkeeping is
numpy over them.

A trial ends with a goal (a terminal transition: no bootstrap), at its time
limit, or when the runner's step budget is spent (both truncations), or as a
physics fault: MuJoCo warned in its simulation (`VectorStep.fault`), so the
step is invalid and its held action is dropped unlearned. An environment
whose trial ended waits for the next iteration, which starts its next trial,
if `next_trial` gives one: a fault stays in its trial.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from mjsoccer.checks import check_choice
from mjsoccer.learners import decisions
from mjsoccer.learners import holding
from mjsoccer.learners import rewards as reward_rules
from mjsoccer.learners.decisions import decision_states
from mjsoccer.learners.rewards import REWARDS
from mjsoccer.tasks.vector import TrialStart
from mjsoccer.tasks.vector import VectorEnv
from mjsoccer.tasks.vector import VectorStep

DECISION_KEYS = decisions.KEYS
"""Decision states: one space, or "gr", the (S^g, S^r) pair as g * 11 + r."""


@dataclasses.dataclass(frozen=True)
class TrialOutcome:
  """What happened in one trial."""
  success: bool  # The ball entered the goal.
  steps: int  # Control steps until the goal, the time limit or the budget.
  collisions: int  # Control steps with robot-enemy contact.
  decisions: int  # Held actions taken.
  collision_onsets: int = 0  # Contacts that began: a contact step after a step without one.
  contact_lengths: tuple[int, ...] = ()  # Control steps of each contact, in order.
  fault: bool = False  # The physics failed (MuJoCo warned): no goal; its last hold unlearned.
  cut_by_budget: bool = False  # The runner's step budget ended it: it has no outcome of its own.


@dataclasses.dataclass(frozen=True)
class StepBatch:
  """One control step of every environment, for recorders."""
  running: np.ndarray  # Which environments stepped.
  step: np.ndarray  # Control steps of each one's trial so far.
  decision_state: np.ndarray  # The state each action was decided in.
  action: np.ndarray
  reward: np.ndarray  # The learner's reward (or the combined one).
  vector_step: VectorStep


Decide = Callable[[dict[str, np.ndarray], np.ndarray, np.ndarray], np.ndarray]
"""(all states, decision states, ids of the deciding environments) -> their actions."""


class TrialRunner:
  """Runs trials in a `VectorEnv` until no trial is left or a budget is spent.

  Args:
    env: the environments.
    key: decision state, one of `DECISION_KEYS`.
    decide: chooses the actions of the environments that must decide.
    next_trial: environment index -> its next `TrialStart`, or None when it
      should start no more trials.
    on_trial_end: called with (environment index, `TrialOutcome`).
    max_hold_steps: cap on a hold.
    time_limit_steps: a trial without a goal ends after this many steps.
    learner: an object with ``update(held_batch, next_states, terminal)``,
      ``gamma``, ``discounting`` and a ``steps`` attribute (set to the
      runner's total steps), optionally ``end_trials(env_ids)`` (told when
      trials end), or None.
    rewards: the learner's (goal, collision) weights, from `REWARDS`.
    on_step: called after every control step with a `StepBatch`.
    collision_cost: which contact steps the collision weight is paid for
      (`mjsoccer.learners.rewards.COLLISION_COSTS`): every one, each
      contact's first, or each hold's first.
  """

  def __init__(self, env: VectorEnv, *, key: str, decide: Decide,
               next_trial: Callable[[int], TrialStart | None],
               on_trial_end: Callable[[int, TrialOutcome], None],
               max_hold_steps: int, time_limit_steps: int, learner=None,
               rewards: tuple[float, float] = REWARDS["combined"],
               on_step: Callable[[StepBatch], None] | None = None,
               collision_cost: str = reward_rules.COST_PER_STEP):
    check_choice("decision key", key, DECISION_KEYS)
    check_choice("collision cost", collision_cost, reward_rules.COLLISION_COSTS)
    if int(time_limit_steps) != time_limit_steps or time_limit_steps < 1:
      raise ValueError(f"time_limit_steps={time_limit_steps!r} must be a positive integer")
    self.env = env
    self.key = key
    self.decide = decide
    self.next_trial = next_trial
    self.on_trial_end = on_trial_end
    self.time_limit_steps = int(time_limit_steps)
    self.learner = learner
    self.rewards = rewards
    self.on_step = on_step
    self.collision_cost = collision_cost
    n = env.num_envs
    gamma = learner.gamma if learner is not None else 0.0
    discounting = learner.discounting if learner is not None else holding.DISCOUNTING_DECISION
    self.holds = holding.HeldActions(n, max_hold_steps, gamma, discounting)
    self.running = np.zeros(n, bool)
    self.waiting = np.ones(n, bool)  # Ready for a next trial at the next iteration.
    self.retired = np.zeros(n, bool)  # next_trial gave None: starts no more.
    self.trial_steps = np.zeros(n, np.int64)
    self.trial_collisions = np.zeros(n, np.int64)
    self.trial_onsets = np.zeros(n, np.int64)
    self.in_contact = np.zeros(n, bool)  # Whether the last step had a contact.
    self.hold_touched = np.zeros(n, bool)  # Whether the held action has touched yet.
    self.contact_run = np.zeros(n, np.int64)  # Steps of the contact going on, if any.
    self.contact_lengths: list[list[int]] = [[] for _ in range(n)]  # This trial's, ended.
    self.trial_decisions = np.zeros(n, np.int64)
    self.states = {space: np.zeros(n, np.int64) for space in env.observe()}
    self.total_steps = 0

  # --- Checkpoints ------------------------------------------------------------

  _ARRAYS = ("running", "waiting", "retired", "trial_steps", "trial_collisions", "trial_onsets",
             "in_contact", "contact_run", "trial_decisions")

  def arrays(self) -> dict[str, np.ndarray]:
    """The runner's own state (not the env's or the learner's)."""
    arrays = {f"runner_{name}": getattr(self, name).copy() for name in self._ARRAYS}
    arrays |= {f"runner_state_{space}": values.copy() for space, values in self.states.items()}
    arrays["runner_total_steps"] = np.array([self.total_steps])
    arrays["runner_hold_touched"] = self.hold_touched.copy()
    arrays["runner_contact_counts"] = np.array([len(c) for c in self.contact_lengths], np.int64)
    arrays["runner_contact_lengths"] = np.array(
        [length for lengths in self.contact_lengths for length in lengths], np.int64)
    return arrays | self.holds.arrays()

  def restore(self, arrays) -> None:
    for name in self._ARRAYS:
      getattr(self, name)[:] = arrays[f"runner_{name}"]
    for space, values in self.states.items():
      values[:] = arrays[f"runner_state_{space}"]
    self.total_steps = int(arrays["runner_total_steps"][0])
    if "runner_hold_touched" in arrays:  # Not in a checkpoint of an older version.
      self.hold_touched[:] = arrays["runner_hold_touched"]
    ends = np.cumsum(arrays["runner_contact_counts"])
    flat = arrays["runner_contact_lengths"].tolist()
    self.contact_lengths = [flat[end - count:end] for end, count in
                            zip(ends.tolist(), arrays["runner_contact_counts"].tolist())]
    self.holds.restore(arrays)

  # --- The loop ----------------------------------------------------------------

  def _start_waiting(self) -> None:
    waiting = np.flatnonzero(self.waiting & ~self.retired)
    ids, starts = [], []
    for index in waiting.tolist():
      start = self.next_trial(index)
      if start is None:
        self.retired[index] = True
      else:
        ids.append(index)
        starts.append(start)
    self.waiting[:] = False
    if ids:
      ids = np.array(ids)
      self.env.start_trials(ids, starts)
      observed = self.env.observe()
      for space, values in self.states.items():
        values[ids] = observed[space][ids]
      self.running[ids] = True
      self.trial_steps[ids] = self.trial_collisions[ids] = self.trial_decisions[ids] = 0
      self.trial_onsets[ids] = self.contact_run[ids] = 0
      self.in_contact[ids] = False
      for index in ids.tolist():
        self.contact_lengths[index] = []

  def _end_trials(self, ended: np.ndarray, goal: np.ndarray,
                  fault: np.ndarray | None = None, cut_by_budget: bool = False) -> None:
    if fault is not None:  # An invalid step teaches nothing: its hold is dropped.
      self.holds.drop(fault)
    held = self.holds.finish(ended & self.holds.active)
    if self.learner is not None and len(held):
      # A goal ends the trial (no bootstrap); a time limit only truncates it.
      self.learner.update(held, decision_states(self.states, self.key)[held.env],
                          goal[held.env])
    if self.learner is not None and hasattr(self.learner, "end_trials"):
      self.learner.end_trials(np.flatnonzero(ended))
    for index in np.flatnonzero(ended).tolist():
      if self.contact_run[index]:  # A contact going on when the trial ends.
        self.contact_lengths[index].append(int(self.contact_run[index]))
        self.contact_run[index] = 0
      self.on_trial_end(index, TrialOutcome(
          success=bool(goal[index]), steps=int(self.trial_steps[index]),
          collisions=int(self.trial_collisions[index]),
          collision_onsets=int(self.trial_onsets[index]),
          decisions=int(self.trial_decisions[index]),
          contact_lengths=tuple(self.contact_lengths[index]),
          fault=bool(fault is not None and fault[index]), cut_by_budget=cut_by_budget))
    self.running[ended] = False
    self.waiting[ended] = True

  def step(self) -> None:
    """One control step of every running environment."""
    # A copy: for one space this is the live state array, updated after the step.
    decision = decision_states(self.states, self.key).copy()
    deciding = self.running & self.holds.needs_decision(decision)
    held = self.holds.finish(deciding & self.holds.active)
    if self.learner is not None and len(held):
      self.learner.update(held, decision[held.env], np.zeros(len(held), bool))
    ids = np.flatnonzero(deciding)
    if ids.size:
      self.holds.start(deciding, decision, self.decide(self.states, decision, ids))
      self.trial_decisions[ids] += 1
      self.hold_touched[ids] = False
    result = self.env.step(self.holds.action, self.running)
    fault = None if result.fault is None or not result.fault.any() else result.fault & self.running
    goal = result.goal & self.running
    collision = result.collision & self.running
    goal_weight, collision_weight = self.rewards
    paid = reward_rules.paid_collisions(collision, self.in_contact, self.hold_touched,
                                        self.collision_cost)
    reward = goal_weight * goal + collision_weight * paid
    self.hold_touched |= collision
    self.holds.tick(reward)
    stepped = self.running.copy()
    self.trial_steps[stepped] += 1
    self.trial_collisions += collision
    self.trial_onsets += collision & ~self.in_contact
    released = stepped & self.in_contact & ~collision
    for index in np.flatnonzero(released).tolist():
      self.contact_lengths[index].append(int(self.contact_run[index]))
    self.contact_run[released] = 0
    self.contact_run += collision
    self.in_contact = np.where(stepped, collision, self.in_contact)
    self.total_steps += int(stepped.sum())
    for space, values in self.states.items():
      values[stepped] = result.states[space][stepped]
    if self.on_step is not None:
      self.on_step(StepBatch(stepped, self.trial_steps.copy(), decision, self.holds.action.copy(),
                             reward, result))
    ended = stepped & (goal | (self.trial_steps >= self.time_limit_steps))
    if result.truncated is not None:  # The env's own time limit, if shorter.
      ended |= stepped & result.truncated
    if fault is not None:
      ended |= fault
    if ended.any():
      self._end_trials(ended, goal, fault)

  def run(self, until_steps: int | None = None, budget: int | None = None) -> bool:
    """Steps until `until_steps` total steps (then stops at the next point
    where the env can be checkpointed) or until every trial is over.

    ``budget`` truncates every running trial once the total reaches it and
    starts no more. Returns True when nothing is left to run.
    """
    while True:
      if budget is not None and self.total_steps >= budget:
        if self.running.any():
          self._end_trials(self.running.copy(), np.zeros(self.env.num_envs, bool),
                           cut_by_budget=True)
        self.retired[:] = True
        return True
      if until_steps is not None and self.total_steps >= until_steps and (
          self.env.checkpointable(self.waiting | ~self.running)):
        return False
      self._start_waiting()
      if not self.running.any():
        return True
      if self.learner is not None:
        self.learner.steps = self.total_steps
      self.step()
