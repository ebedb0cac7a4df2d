"""Monte-Carlo policy improvement of the hand-written memoryless S^g table.

Every-visit Monte-Carlo returns (gamma 0.99 per control step) of the table
plus epsilon-random actions, from random starts; then the greedy policy of
those returns where a pair was tried often enough, the table elsewhere.

  python docs/experiments/mc_collect.py 1000000 0 runs/mc0.npz   # and seed 1 into runs/mc1.npz

Tests whether returns measured along real trials improve a memoryless policy
where one-step bootstrapping on the aliased model (the ceiling study) did not.
"""
import json, sys
import numpy as np
from mjsoccer.baselines import state_policy
from mjsoccer.learners import holding
from mjsoccer.tasks.batched_env import BatchedVectorEnv
from mjsoccer.tasks.vector import TrialStart
from mjsoccer.rollout import loop

GAMMA, EPSILON, MIN_COUNT = 0.99, 0.3, 20
steps, seed, out = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3]
table = state_policy.memoryless_table()
sums = np.zeros((319, 9)); counts = np.zeros((319, 9))
episodes = {}

class Recorder:
  gamma, discounting, steps = GAMMA, holding.DISCOUNTING_SMDP, 0
  def update(self, held, next_states, terminal):
    for i, s, a, r, b in zip(held.env, held.state, held.action, held.hold_return, held.bootstrap):
      episodes.setdefault(int(i), []).append((int(s), int(a), float(r), float(b)))

def on_trial_end(index, outcome):
  g = 0.0
  for s, a, r, b in reversed(episodes.pop(index, [])):
    g = r + b * g
    sums[s, a] += g; counts[s, a] += 1

rng = np.random.default_rng([seed, 5])
def decide(states, decision, ids):
  chosen = table[decision[ids]]
  return np.where(rng.random(ids.size) < EPSILON, rng.integers(9, size=ids.size), chosen)

env = BatchedVectorEnv("shoot", 128, seed=[seed, 6])
runner = loop.TrialRunner(env, key="g", decide=decide, next_trial=lambda i: TrialStart(),
                          on_trial_end=on_trial_end, max_hold_steps=30, time_limit_steps=1000,
                          learner=Recorder(), rewards=loop.REWARDS["shoot"])
runner.run(budget=steps)
np.savez(out, sums=sums, counts=counts)
print(json.dumps(dict(steps=runner.total_steps, pairs=int((counts >= MIN_COUNT).sum()))))
