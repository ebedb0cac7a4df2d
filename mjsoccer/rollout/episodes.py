"""One trial in one dm_control environment: `TrialRunner` with a batch of one.

For callers that hold a single environment (the hardware-in-the-loop bench,
recorders): the trial is stepped by `mjsoccer.rollout.loop`, like every
other trial.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from mjsoccer.perception import memory
from mjsoccer.rollout.loop import StepBatch
from mjsoccer.rollout.loop import TrialOutcome
from mjsoccer.rollout.loop import TrialRunner
from mjsoccer.tasks import memory_env
from mjsoccer.tasks.vector import STATE_KEYS
from mjsoccer.tasks.vector import DmControlVectorEnv
from mjsoccer.tasks.vector import TrialStart

__all__ = ["StepInfo", "TrialOutcome", "run_trial"]


@dataclasses.dataclass(frozen=True)
class StepInfo:
  """One control step, for recorders: observation after the step and the choice."""
  step: int
  observation: dict
  decision_state: int
  action: int
  reward: float


def run_trial(env, *, key: str, choose: Callable[[dict, int], int], max_hold_steps: int,
              on_step: Callable[[StepInfo], None] | None = None,
              design: str = memory.PAPER) -> TrialOutcome:
  """Runs one trial of ``env`` from a reset to its end.

  Args:
    env: a soccer dm_control environment; its task's generator and
      ``mission_distance`` decide the start, its time limit the end.
    key: decision state, one of `mjsoccer.rollout.loop.DECISION_KEYS`.
    choose: (observation, decision state) -> action.
    max_hold_steps: cap on a hold, in control steps.
    on_step: called after every control step (recording).
    design: the state design (`mjsoccer.perception.memory`): the observation
      that ``choose`` and ``on_step`` see carries its extended ``state_g`` and
      ``state_c``.
  """
  paper = DmControlVectorEnv([env])
  vector = memory_env.with_memory(paper, design)

  def observation():
    if vector is paper:
      return paper.observations[0]
    extended = dict(paper.observations[0])
    for space, value in vector.observe().items():
      extended[STATE_KEYS[space]] = int(value[0])
    return extended

  outcomes = []
  starts = [TrialStart(seed=None, mission_distance=env.task.mission_distance)]

  def decide(states, decision, ids):
    return np.array([choose(observation(), int(decision[0]))])

  def record(batch: StepBatch):
    on_step(StepInfo(int(batch.step[0]), observation(), int(batch.decision_state[0]),
                     int(batch.action[0]), float(batch.reward[0])))

  runner = TrialRunner(
      vector, key=key, decide=decide, next_trial=lambda index: starts.pop() if starts else None,
      on_trial_end=lambda index, outcome: outcomes.append(outcome),
      max_hold_steps=max_hold_steps, time_limit_steps=env.task.options.time_limit_steps,
      on_step=record if on_step is not None else None)
  runner.run()
  return outcomes[0]
