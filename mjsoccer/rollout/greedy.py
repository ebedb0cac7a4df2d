"""Greedy tests of one Q-table on common placements, rendered or batched.

Trial i starts from the generator seeded ``[seed, i]`` whatever the
environment, so two tables (or the two simulators) meet the same placements
and enemies. Ties in eq. 5 are broken by trial i's own draws, keyed from
``[seed, i, tie_salt]`` (`mjsoccer.trial_draws`), whatever slot it runs in.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from mjsoccer import trial_draws
from mjsoccer.learners import exploration
from mjsoccer.rollout import loop
from mjsoccer.tasks.vector import TrialStart
from mjsoccer.tasks.vector import VectorEnv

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


def run_common_trials(env: VectorEnv, *, key: str, decide: loop.Decide, trials: int, seed,
                      max_hold_steps: int, time_limit_steps: int,
                      mission_distance: float | None = None,
                      on_start: Callable[[int, int], None] | None = None
                      ) -> tuple[loop.TrialOutcome, ...]:
  """Runs trials 0..trials-1 in ``env``, trial i placed by seed ``[seed, i]``.

  ``on_start(env_index, trial)`` is called as each trial starts (for
  per-trial policies); the outcomes come back in trial order.
  """
  assigned = np.full(env.num_envs, -1)
  outcomes: dict[int, loop.TrialOutcome] = {}
  counter = iter(range(trials))

  def next_trial(index):
    trial = next(counter, None)
    if trial is None:
      return None
    assigned[index] = trial
    if on_start is not None:
      on_start(index, trial)
    return TrialStart(seed=[seed, trial], mission_distance=mission_distance)

  def on_trial_end(index, outcome):
    outcomes[int(assigned[index])] = outcome

  loop.TrialRunner(env, key=key, decide=decide, next_trial=next_trial,
                   on_trial_end=on_trial_end, max_hold_steps=max_hold_steps,
                   time_limit_steps=time_limit_steps).run()
  return tuple(outcomes[t] for t in range(trials))


def run_greedy(env: VectorEnv, q: np.ndarray, *, key: str, trials: int, seed: int,
               max_hold_steps: int, time_limit_steps: int,
               mission_distance: float | None = None) -> GreedyResult:
  """Runs ``trials`` trials acting greedily on ``q`` (eq. 5) in ``env``."""
  ties = trial_draws.TrialCounters(env.num_envs)  # Each slot's trial's ties broken.

  def on_start(index, trial):
    ties.reset(index, trial_draws.draw_key(np.random.default_rng([seed, trial, _TIE_SALT])))

  def decide(states, decision, ids):
    draws = ties.uniforms(ids, trial_draws.TIE_STREAM)
    return exploration.greedy_actions_by(q[decision[ids]], draws)

  return GreedyResult(run_common_trials(
      env, key=key, decide=decide, trials=trials, seed=seed, max_hold_steps=max_hold_steps,
      time_limit_steps=time_limit_steps, mission_distance=mission_distance, on_start=on_start))


def shoot_rates_from_random_starts(q: np.ndarray, *, seed: int, num_envs: int, batched_trials: int,
                                  rendered_trials: int, max_hold_steps: int,
                                  time_limit_steps: int, nthread: int = 1) -> dict:
  """Greedy shoot rate of a Q^g table from random starts in `shoot`, on the
  batched simulator and (if ``rendered_trials``) the rendered camera, on the
  same placements: ``{"batched": summary, "rendered": summary}``."""
  from mjsoccer import tasks
  from mjsoccer.tasks.batched_env import BatchedVectorEnv
  from mjsoccer.tasks.vector import DmControlVectorEnv
  common = dict(key="g", seed=seed, max_hold_steps=max_hold_steps,
                time_limit_steps=time_limit_steps)
  env = BatchedVectorEnv("shoot", min(num_envs, batched_trials), seed=[seed, 3], nthread=nthread)
  result = {"batched": run_greedy(env, q, trials=batched_trials, **common).summary()}
  if rendered_trials:
    rendered = DmControlVectorEnv([tasks.load("shoot", seed=0, time_limit_steps=time_limit_steps)])
    result["rendered"] = run_greedy(rendered, q, trials=rendered_trials, **common).summary()
    rendered.close()
  return result
