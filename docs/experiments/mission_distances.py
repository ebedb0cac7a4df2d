"""Where the learners stall: reference policies and a learned table at easy-
mission distances (`shoot`, batched, 128 trials per distance, 1000 steps).

  python docs/experiments/mission_distances.py [Q_TABLE.npz T]

Policies: the orbit policy (S^g with a 2-value memory), its stochastic
shadow (the shipped fit), the hand-written memoryless table and, if given,
a Q-table (an array ``q`` in an .npz, as `boltzmann_sarsa.py` saves) acting
by eq. 6 at temperature T (eq. 5 at T = 0).
"""

import json
import sys

import numpy as np

from mjsoccer.baselines import shadow, state_policy
from mjsoccer.learners import exploration, holding
from mjsoccer.tasks.batched_env import BatchedVectorEnv
from mjsoccer.rollout import greedy

DISTANCES = (0.6, 0.85, 1.1, 1.6)


def rate(name, distance, q=None, temperature=0.0, trials=128, seed=4242):
  env = BatchedVectorEnv("shoot", trials, seed=[seed, 1], nthread=1)
  rng = np.random.default_rng(1)
  table = state_policy.memoryless_table()
  probabilities = shadow.load_shadow()
  orbits = [None] * env.num_envs

  def on_start(index, trial):
    orbits[index] = state_policy.OrbitPolicy()

  def decide(all_states, decision, ids):
    s = all_states["g"][ids]
    if name == "orbit":
      return np.array([orbits[i](int(all_states["g"][i])) for i in ids.tolist()], np.int64)
    if name == "memoryless":
      return table[s]
    if name == "shadow":
      cumulative = np.cumsum(probabilities[s], axis=1)
      draws = rng.random(len(s))[:, None] * cumulative[:, -1:]
      return np.minimum((cumulative <= draws).sum(axis=1), probabilities.shape[1] - 1)
    if temperature == 0:
      return exploration.greedy_actions(q[s], rng)
    return exploration.boltzmann_actions(q[s], temperature, rng)

  outcomes = greedy.run_common_trials(
      env, key="g", decide=decide, trials=trials, seed=seed,
      max_hold_steps=holding.DEFAULT_MAX_HOLD_STEPS, time_limit_steps=1000,
      mission_distance=distance, on_start=on_start)
  return round(100 * float(np.mean([o.success for o in outcomes])), 1)


def main(q_path=None, temperature="0"):
  q = None if q_path is None else np.load(q_path)["q"]
  names = ("orbit", "shadow", "memoryless") + (("table",) if q is not None else ())
  for distance in DISTANCES:
    print(json.dumps({"distance": distance, **{
        name: rate(name, distance, q, float(temperature)) for name in names}}), flush=True)


if __name__ == "__main__":
  main(*sys.argv[1:])
