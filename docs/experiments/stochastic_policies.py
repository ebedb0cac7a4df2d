"""Stochastic memoryless S^g policies from random starts (`shoot`, batched).

Every ceiling measured so far is a deterministic map S^g -> action. In a
partially observable task a *stochastic* memoryless policy can do strictly
better than every deterministic one (Singh, Jaakkola & Jordan 1994): a
random choice between "drive on" and "turn back" in one aliased state gives
blind legs of random length, which no fixed action can. The paper's own
eq. 6 (Boltzmann selection) is such a policy, so it is within the
specification. This measures, on the same random-start placements:

* the learned Q^g tables of a run, greedy (eq. 5) and by eq. 6 at fixed
  temperatures;
* the hand-written memoryless table with probability epsilon of a uniformly
  random action;
* the orbit policy's stochastic shadow: in each S^g state, an action drawn
  from the orbit policy's action frequencies there in its won trials
  (fitted on other placements).

  python docs/experiments/stochastic_policies.py runs/default 0,1,2,3,4 256 [q,tables,shadow [TASK [FIT_SEED]]]

(the optional arguments pick the parts: the Q^g tables, the epsilon tables,
the orbit's stochastic shadow; the
task the shadow and the orbit policy are tested in, shoot or shoot_avoid;
the seed of the orbit trials the shadow is fitted on).

Prints one JSON line per policy: goals, trials, rate, Wilson 95 % interval.
"""

import json
import pathlib
import sys

import numpy as np

from mjsoccer.baselines import state_policy
from mjsoccer.learners import exploration, holding, qtable_io
from mjsoccer.perception import states
from mjsoccer.stats import wilson_interval
from mjsoccer.tasks import NUM_ACTIONS
from mjsoccer.tasks.batched_env import BatchedVectorEnv
from mjsoccer.rollout import greedy

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from memory_projection import FIT_SEED, TEST_SEED, run_policy  # noqa: E402

TEMPERATURES = (0.002, 0.01, 0.05)
EPSILONS = (0.1, 0.25, 0.5)


def _line(policy, goals, trials, **extra):
  interval = wilson_interval(goals, trials)
  print(json.dumps(dict(policy=policy, goals=int(goals), trials=trials,
                        rate=round(100 * interval.rate, 1),
                        ci95=[round(100 * interval.low, 1), round(100 * interval.high, 1)],
                        **extra)), flush=True)


def _q_trials(q, trials: int, temperature: float, seed: int) -> int:
  """Trials acting on Q^g greedily (temperature 0) or by eq. 6."""
  env = BatchedVectorEnv("shoot", min(128, trials), seed=[TEST_SEED, 1])
  rng = np.random.default_rng([seed, 5])

  def decide(all_states, decision, ids):
    rows = q[decision[ids]]
    if temperature == 0:
      return exploration.greedy_actions(rows, rng)
    return exploration.boltzmann_actions(rows, temperature, rng)
  outcomes = greedy.run_common_trials(
      env, key="g", decide=decide, trials=trials, seed=TEST_SEED,
      max_hold_steps=holding.DEFAULT_MAX_HOLD_STEPS, time_limit_steps=1000)
  return sum(o.success for o in outcomes)


class EpsilonTable:
  """A deterministic table, with probability epsilon a uniformly random action."""

  def __init__(self, table, epsilon: float, rng: np.random.Generator):
    self.table, self.epsilon, self.rng = table, epsilon, rng

  def __call__(self, state_g: int) -> int:
    if self.rng.random() < self.epsilon:
      return int(self.rng.integers(NUM_ACTIONS))
    return int(self.table[state_g])


class SampledTable:
  """In each state, an action drawn from fixed per-state probabilities."""

  def __init__(self, probabilities, rng: np.random.Generator):
    self.probabilities, self.rng = probabilities, rng

  def __call__(self, state_g: int) -> int:
    return int(self.rng.choice(NUM_ACTIONS, p=self.probabilities[state_g]))


def main(run: str, seeds: str, trials: str, parts: str = "q,tables,shadow",
         test_task: str = "shoot", fit_seed: str = str(FIT_SEED)) -> None:
  trials = int(trials)
  for seed in (int(s) for s in seeds.split(",") if "q" in parts.split(",")):
    q = qtable_io.load_qtable(pathlib.Path(run) / "qtables" / f"qg_seed{seed}.npz").values
    for temperature in (0.0,) + TEMPERATURES:
      _line(f"Q^g seed {seed}, " + ("greedy" if temperature == 0 else f"eq. 6, T={temperature}"),
            _q_trials(q, trials, temperature, seed), trials)
  table = state_policy.memoryless_table()
  streams = np.random.SeedSequence([TEST_SEED, 9])
  for epsilon in EPSILONS if "tables" in parts.split(",") else ():
    _line(f"memoryless table, epsilon {epsilon}",
          run_policy(lambda: EpsilonTable(table, epsilon,
                                          np.random.default_rng(streams.spawn(1)[0])),
                     None, trials, TEST_SEED), trials)
  if "shadow" not in parts.split(","):
    return
  counts = np.zeros((states.N_STATES_G, NUM_ACTIONS))
  run_policy(state_policy.OrbitPolicy, None, 2 * trials, int(fit_seed), counts)
  probabilities = np.eye(NUM_ACTIONS)[table].astype(float)  # Unseen states: the table.
  seen = counts.sum(axis=1) > 0
  probabilities[seen] = counts[seen] / counts[seen].sum(axis=1, keepdims=True)
  _line(f"orbit's stochastic shadow (fitted with seed {fit_seed}), {test_task}",
        run_policy(lambda: SampledTable(probabilities,
                                        np.random.default_rng(streams.spawn(1)[0])),
                   None, trials, TEST_SEED, task=test_task), trials)
  _line(f"orbit, {test_task}", run_policy(state_policy.OrbitPolicy, None, trials, TEST_SEED,
                                          task=test_task), trials)


if __name__ == "__main__":
  main(*sys.argv[1:])
