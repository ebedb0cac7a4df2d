"""A crude probe: can Monte-Carlo policy iteration over stochastic memoryless
S^g policies improve the hand-written table (`shoot`, batched, random
starts)? After Jaakkola, Singh & Jordan (1995), without their credit
assignment in time.

Each iteration plays ``--trials`` trials of the current policy (starting
from the hand-written memoryless table with 25 % random actions), estimates
for each (state, action) taken the fraction of the trials it was taken in
that scored (one pseudo-trial at the state's mean), and moves each visited
state's row a step ``--eta`` towards the Boltzmann distribution of those
estimates at temperature ``--tau`` (plus a 1 % floor of every action).

  python -m mjsoccer.studies.mc_policy_iteration --iterations 8 --trials 256 --tau 0.05 --eta 0.5

Measured (rates per iteration, 256 fresh placements each): tau 0.05, eta 0.5:
15.6, 5.9, 2.3, 0.4, 0.4 %; tau 0.3, eta 0.2: 18.0, 8.2, 8.6, 7.0 % (stopped
there). Whole-trial credit blames the actions of long failing trials and
dismantles the policy: this naive improvement step is not the learner the
stochastic ceiling needs.
"""

from __future__ import annotations

import numpy as np

from mjsoccer.baselines import shadow
from mjsoccer.baselines import state_policy
from mjsoccer.perception import states
from mjsoccer.studies import output
from mjsoccer.tasks import NUM_ACTIONS

RANDOM_SHARE = 0.25  # Of the starting policy's actions.
FLOOR = 0.01  # Every action keeps this share.
PLACEMENT_SEED = 1000  # Iteration k plays placements seeded 1000 + k.


def iterate(iterations: int, trials: int, tau: float, eta: float, seed: int) -> list[dict]:
  """The shooting rate of the policy of each iteration."""
  pi = np.full((states.N_STATES_G, NUM_ACTIONS), RANDOM_SHARE / NUM_ACTIONS)
  pi[np.arange(states.N_STATES_G), state_policy.memoryless_table()] += 1 - RANDOM_SHARE
  streams = np.random.SeedSequence(seed)
  rows = []
  for iteration in range(iterations):
    outcomes, decisions = shadow.play(
        lambda pi=pi: shadow.ShadowPolicy(pi, np.random.default_rng(streams.spawn(1)[0])),
        trials, PLACEMENT_SEED + iteration, record=True)
    wins = np.zeros_like(pi)
    tries = np.zeros_like(pi)
    for outcome, made in zip(outcomes, decisions):
      for state, action in set(made):
        tries[state, action] += 1
        wins[state, action] += outcome.success
    rows.append(dict(iteration=iteration, **output.rate(
        int(sum(o.success for o in outcomes)), trials)))
    state_mean = wins.sum(1, keepdims=True) / np.maximum(tries.sum(1, keepdims=True), 1)
    estimate = (wins + state_mean) / (tries + 1)
    target = np.exp((estimate - estimate.max(1, keepdims=True)) / tau)
    target /= target.sum(1, keepdims=True)
    visited = tries.sum(1) > 0
    pi[visited] = (1 - eta) * pi[visited] + eta * target[visited]
    pi = (1 - FLOOR) * pi + FLOOR / NUM_ACTIONS
  return rows


def main(argv=None) -> int:
  parser = output.parser("mc_policy_iteration", __doc__)
  parser.add_argument("--iterations", type=int, default=8, help="improvement steps")
  parser.add_argument("--trials", type=int, default=256, help="trials per iteration")
  parser.add_argument("--tau", type=float, default=0.05, help="Boltzmann temperature of the target")
  parser.add_argument("--eta", type=float, default=0.5, help="step towards the target")
  parser.add_argument("--seed", type=int, default=5, help="the policies' random stream")
  args = parser.parse_args(argv)
  output.write(args.out, dict(vars(args), rows=iterate(
      args.iterations, args.trials, args.tau, args.eta, args.seed)),
      f"tau{args.tau}_eta{args.eta}.json")
  return 0


if __name__ == "__main__":
  raise SystemExit(main())
