"""One trial in an environment, with actions held until the state changes.

As in [8], an action is held until the quantised state changes, or for at
most `max_hold_steps` control steps (`mjsoccer.learners.holding`). The
learner (if any) is updated once per held action.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from mjsoccer.learners import holding
from mjsoccer.perception import states
from mjsoccer.tasks import REWARD_COLLISION, REWARD_GOAL

# Which observation a policy decides from, and when its held action ends.
DecisionKey = Callable[[dict], int]


def key_g(obs) -> int:
  return int(obs["state_g"])


def key_r(obs) -> int:
  return int(obs["state_r"])


def key_c(obs) -> int:
  return int(obs["state_c"])


def key_g_and_r(obs) -> int:
  """The (S^g, S^r) pair as its product index."""
  return int(obs["state_g"]) * states.N_STATES_R + int(obs["state_r"])


def shooting_reward(obs) -> float:
  return REWARD_GOAL * float(obs.get("goal_scored", 0))


def avoiding_reward(obs) -> float:
  return REWARD_COLLISION * float(obs.get("collision", 0))


def combined_reward(obs) -> float:
  return shooting_reward(obs) + avoiding_reward(obs)


@dataclasses.dataclass(frozen=True)
class TrialOutcome:
  """What happened in one trial."""
  success: bool  # The ball entered the goal.
  steps: int  # Control steps until the goal or the time limit.
  collisions: int  # Control steps with robot-enemy contact.
  decisions: int  # Held actions taken.


@dataclasses.dataclass(frozen=True)
class StepInfo:
  """One control step, for recorders: observation after the step and the choice."""
  step: int
  observation: dict
  decision_state: int
  action: int
  reward: float


def run_trial(env, *, key: DecisionKey, choose: Callable[[dict, int], int],
              max_hold_steps: int, learner=None, reward=combined_reward,
              on_step: Callable[[StepInfo], None] | None = None,
              step_budget: int | None = None) -> TrialOutcome:
  """Runs one trial from `env.reset()` to its end.

  Args:
    env: a soccer dm_control environment.
    key: maps an observation to the decision state (the held action ends when
      it changes).
    choose: (observation, decision state) -> action.
    max_hold_steps: cap on a hold, in control steps.
    learner: an object with `update(held, next_state, terminal)`, or None.
    reward: the learner's own reward from an observation's events.
    on_step: called after every control step (recording).
    step_budget: end the trial after this many steps even before its time
      limit (a truncation), so that a training phase takes an exact budget.
  """
  hold = holding.ActionHold(max_hold_steps)
  timestep = env.reset()
  observation = timestep.observation
  state = key(observation)
  steps = collisions = decisions = 0
  success = False
  while True:
    if hold.needs_decision(state):
      if hold.active:
        held = hold.finish()
        if learner is not None:
          learner.update(held, state, terminal=False)
      hold.start(state, choose(observation, state))
      decisions += 1
    action = hold.action
    timestep = env.step(np.int32(action))
    observation = timestep.observation
    step_reward = reward(observation)
    hold.tick(step_reward)
    decision_state = state
    state = key(observation)
    steps += 1
    collisions += int(observation.get("collision", 0))
    success = success or bool(observation.get("goal_scored", 0))
    if on_step is not None:
      on_step(StepInfo(steps, observation, decision_state, action, step_reward))
    if timestep.last() or steps == step_budget:
      held = hold.finish()
      if learner is not None:
        # A goal ends the trial (no bootstrap); the time limit only truncates it.
        learner.update(held, state, terminal=timestep.discount == 0.0)
      return TrialOutcome(success, steps, collisions, decisions)
