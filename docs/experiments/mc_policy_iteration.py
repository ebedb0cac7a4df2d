"""A crude probe: Monte-Carlo policy iteration over stochastic memoryless S^g
policies (`shoot`, batched, random starts), after Jaakkola, Singh & Jordan
(1995) but without their credit assignment in time.

Each iteration plays ``trials`` trials of the current policy (starting from
the hand-written memoryless table with 25 % random actions), estimates for
each (state, action) taken the fraction of the trials it was taken in that
scored (one pseudo-trial at the state's mean), and moves each visited
state's row a step ``eta`` towards the Boltzmann distribution of those
estimates at temperature ``tau`` (plus a 1 % floor of every action).

  python docs/experiments/mc_policy_iteration.py 8 256 0.05 0.5 5
  python docs/experiments/mc_policy_iteration.py 8 256 0.3 0.2 6

Measured (rates per iteration, 256 fresh placements each): tau 0.05,
eta 0.5: 15.6, 5.9, 2.3, 0.4, 0.4 %; tau 0.3, eta 0.2: 18.0, 8.2, 8.6,
7.0 % (stopped there). Whole-trial credit blames the actions of long failing trials and
dismantles the policy: this naive improvement step is not the learner the
stochastic ceiling needs.
"""

import json
import sys

import numpy as np

from mjsoccer.baselines import shadow, state_policy
from mjsoccer.perception import states
from mjsoccer.tasks import NUM_ACTIONS


def main(iterations: str, trials: str, tau: str, eta: str, seed: str) -> None:
  trials, tau, eta = int(trials), float(tau), float(eta)
  pi = np.full((states.N_STATES_G, NUM_ACTIONS), 0.25 / NUM_ACTIONS)
  pi[np.arange(states.N_STATES_G), state_policy.memoryless_table()] += 0.75
  streams = np.random.SeedSequence(int(seed))
  for iteration in range(int(iterations)):
    outcomes, decisions = shadow.play(
        lambda: shadow.ShadowPolicy(pi, np.random.default_rng(streams.spawn(1)[0])),
        trials, 1000 + iteration, record=True)
    wins = np.zeros_like(pi)
    tries = np.zeros_like(pi)
    for outcome, made in zip(outcomes, decisions):
      for state, action in set(made):
        tries[state, action] += 1
        wins[state, action] += outcome.success
    print(json.dumps(dict(iteration=iteration, trials=trials, rate=round(
        100 * float(np.mean([o.success for o in outcomes])), 1))), flush=True)
    state_mean = wins.sum(1, keepdims=True) / np.maximum(tries.sum(1, keepdims=True), 1)
    estimate = (wins + state_mean) / (tries + 1)
    target = np.exp((estimate - estimate.max(1, keepdims=True)) / tau)
    target /= target.sum(1, keepdims=True)
    visited = tries.sum(1) > 0
    pi[visited] = (1 - eta) * pi[visited] + eta * target[visited]
    pi = 0.99 * pi + 0.01 / NUM_ACTIONS


if __name__ == "__main__":
  main(*sys.argv[1:])
