"""Greedy tests of one Q-table on common placements, rendered or batched.

Trial i starts from the generator seeded ``[seed, i]`` whatever the
environment, so two tables (or the two simulators) meet the same placements.
Ties in eq. 5 are broken by a generator seeded from ``(seed, tie_salt)``.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from mjsoccer.learners import exploration
from mjsoccer.tasks.vector import TrialStart, VectorEnv
from mjsoccer.training import loop

_TIE_SALT = 97


@dataclasses.dataclass(frozen=True)
class GreedyResult:
  """Outcomes of the test trials, in trial order."""
  outcomes: tuple[loop.TrialOutcome, ...]

  @property
  def shoot_rate(self) -> float:
    return 100.0 * float(np.mean([o.success for o in self.outcomes]))

  @property
  def goals(self) -> int:
    return sum(o.success for o in self.outcomes)

  @property
  def steps_to_shoot(self) -> float | None:
    steps = [o.steps for o in self.outcomes if o.success]
    return float(np.mean(steps)) if steps else None

  def summary(self) -> dict:
    return dict(trials=len(self.outcomes), goals=self.goals, shoot_rate=round(self.shoot_rate, 2),
                steps_to_shoot=self.steps_to_shoot)


def run_greedy(env: VectorEnv, q: np.ndarray, *, key: str, trials: int, seed: int,
               max_hold_steps: int, time_limit_steps: int,
               mission_distance: float | None = None) -> GreedyResult:
  """Runs ``trials`` trials acting greedily on ``q`` (eq. 5) in ``env``."""
  rng = np.random.default_rng([seed, _TIE_SALT])
  assigned = np.full(env.num_envs, -1)
  outcomes: dict[int, loop.TrialOutcome] = {}
  counter = iter(range(trials))

  def next_trial(index):
    trial = next(counter, None)
    if trial is None:
      return None
    assigned[index] = trial
    return TrialStart(seed=[seed, trial], mission_distance=mission_distance)

  def decide(states, decision, ids):
    return exploration.greedy_actions(q[decision[ids]], rng)

  def on_trial_end(index, outcome):
    outcomes[int(assigned[index])] = outcome

  runner = loop.TrialRunner(env, key=key, decide=decide, next_trial=next_trial,
                            on_trial_end=on_trial_end, max_hold_steps=max_hold_steps,
                            time_limit_steps=time_limit_steps)
  runner.run()
  return GreedyResult(tuple(outcomes[t] for t in range(trials)))
