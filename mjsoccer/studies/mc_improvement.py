"""Does one Monte-Carlo improvement step improve the hand-written memoryless
S^g table where one-step bootstrapping on the aliased model (the ceiling
study) did not?

Every-visit Monte-Carlo returns (gamma 0.99 per control step) of the table
plus epsilon-random actions, from random starts in `shoot` (batched), one
collection per seed; then the greedy policy of the pooled returns where a
(state, action) pair was tried at least ``MIN_COUNT`` times, the table
elsewhere; both tested greedily on common random-start trials.

  python -m mjsoccer.studies.mc_improvement --steps 1000000 --seeds 0,1 --test-trials 500
"""

from __future__ import annotations

import numpy as np

from mjsoccer import cli
from mjsoccer.baselines import state_policy
from mjsoccer.learners import holding
from mjsoccer.perception import states
from mjsoccer.rollout import greedy
from mjsoccer.rollout import loop
from mjsoccer.studies import output
from mjsoccer.studies.table_search import one_hot
from mjsoccer.tasks import NUM_ACTIONS
from mjsoccer.tasks.batched_env import BatchedVectorEnv
from mjsoccer.tasks.vector import TrialStart

GAMMA = 0.99  # Per control step.
EPSILON = 0.3
MIN_COUNT = 20
MAX_HOLD_STEPS = 30
TIME_LIMIT_STEPS = 1000
TEST_SEED = 1


class _ReturnRecorder:
  """A `TrialRunner` learner that only records each held action's return."""

  gamma, discounting, steps = GAMMA, holding.DISCOUNTING_SMDP, 0

  def __init__(self):
    self.episodes: dict[int, list] = {}

  def update(self, held, next_states, terminal):
    for i, s, a, r, b in zip(held.env, held.state, held.action, held.hold_return, held.bootstrap):
      self.episodes.setdefault(int(i), []).append((int(s), int(a), float(r), float(b)))


def collect(steps: int, seed: int, num_envs: int = 128) -> tuple[np.ndarray, np.ndarray]:
  """(sums, counts) of the every-visit returns of each (S^g state, action)."""
  table = state_policy.memoryless_table()
  sums = np.zeros((states.N_STATES_G, NUM_ACTIONS))
  counts = np.zeros_like(sums)
  recorder = _ReturnRecorder()
  rng = np.random.default_rng([seed, 5])

  def on_trial_end(index, outcome):
    g = 0.0
    for s, a, r, b in reversed(recorder.episodes.pop(index, [])):
      g = r + b * g
      sums[s, a] += g
      counts[s, a] += 1

  def decide(all_states, decision, ids):
    chosen = table[decision[ids]]
    return np.where(rng.random(ids.size) < EPSILON, rng.integers(NUM_ACTIONS, size=ids.size),
                    chosen)

  env = BatchedVectorEnv("shoot", num_envs, seed=[seed, 6])
  runner = loop.TrialRunner(env, key="g", decide=decide, next_trial=lambda i: TrialStart(),
                            on_trial_end=on_trial_end, max_hold_steps=MAX_HOLD_STEPS,
                            time_limit_steps=TIME_LIMIT_STEPS, learner=recorder,
                            rewards=loop.REWARDS["shoot"])
  runner.run(budget=steps)
  return sums, counts


def improved_table(sums: np.ndarray, counts: np.ndarray) -> np.ndarray:
  """The greedy actions of the returns where tried often enough, the table elsewhere."""
  table = state_policy.memoryless_table()
  mc = np.where(counts >= MIN_COUNT, sums / np.maximum(counts, 1), -np.inf)
  return np.where(np.isfinite(mc).any(axis=1), mc.argmax(axis=1), table)


def main(argv=None) -> int:
  parser = output.parser("mc_improvement", __doc__)
  parser.add_argument("--steps", type=int, default=1_000_000, help="control steps per seed")
  parser.add_argument("--seeds", type=cli.int_list, default=(0, 1), help="collection seeds")
  parser.add_argument("--test-trials", type=int, default=500, help="greedy test trials")
  parser.add_argument("--num-envs", type=int, default=128, help="simulations in the batch")
  args = parser.parse_args(argv)
  sums = counts = 0
  for seed in args.seeds:
    seed_sums, seed_counts = collect(args.steps, seed, args.num_envs)
    sums, counts = sums + seed_sums, counts + seed_counts
  improved = improved_table(sums, counts)
  table = state_policy.memoryless_table()
  rows = {}
  for name, actions in (("table", table), ("mc_improved", improved)):
    env = BatchedVectorEnv("shoot", min(args.num_envs, args.test_trials), seed=0)
    result = greedy.run_greedy(env, one_hot(actions),
                               key="g", trials=args.test_trials, seed=TEST_SEED,
                               max_hold_steps=MAX_HOLD_STEPS, time_limit_steps=TIME_LIMIT_STEPS)
    rows[name] = output.rate(result.goals, args.test_trials)
  output.write(args.out, dict(steps_per_seed=args.steps, seeds=list(args.seeds),
                              pairs_counted=int((counts >= MIN_COUNT).sum()),
                              states_changed=int((improved != table).sum()), tests=rows))
  return 0


if __name__ == "__main__":
  raise SystemExit(main())
