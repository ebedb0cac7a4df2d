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

  python -m mjsoccer.studies.stochastic_policies --run runs/default --seeds 0,1,2,3,4 \
      --trials 256 [--parts q,tables,shadow] [--test-task shoot] [--fit-seed N]

(``--parts`` picks the Q^g tables, the epsilon tables and the orbit's
stochastic shadow; ``--test-task`` is the task the shadow and the orbit policy
are tested in, shoot or shoot_avoid; ``--fit-seed`` seeds the orbit trials the
shadow is fitted on). One row per policy: goals, trials, rate, Wilson 95 %
interval.
"""

from __future__ import annotations

import numpy as np

from mjsoccer import cli
from mjsoccer import run_folder
from mjsoccer.baselines import state_policy
from mjsoccer.learners import exploration
from mjsoccer.learners import holding
from mjsoccer.learners import qtable_io
from mjsoccer.perception import states
from mjsoccer.rollout import greedy
from mjsoccer.studies import output
from mjsoccer.studies.memory_projection import FIT_SEED
from mjsoccer.studies.memory_projection import TEST_SEED
from mjsoccer.studies.memory_projection import run_policy
from mjsoccer.tasks import NUM_ACTIONS
from mjsoccer.tasks.batched_env import BatchedVectorEnv

TEMPERATURES = (0.002, 0.01, 0.05)
EPSILONS = (0.1, 0.25, 0.5)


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


PARTS = ("q", "tables", "shadow")


def rows_of(run: str | None, seeds, trials: int, parts=PARTS, test_task: str = "shoot",
            fit_seed: int = FIT_SEED) -> list[dict]:
  """One row per policy of the chosen ``parts``."""
  rows = []

  def row(policy, goals, **extra):
    rows.append(dict(policy=policy, **output.rate(int(goals), trials), **extra))
  for seed in seeds if "q" in parts else ():
    q = qtable_io.load_qtable(run_folder.qtable_path(run, "qg", seed)).values
    for temperature in (0.0,) + TEMPERATURES:
      row(f"Q^g seed {seed}, " + ("greedy" if temperature == 0 else f"eq. 6, T={temperature}"),
          _q_trials(q, trials, temperature, seed))
  table = state_policy.memoryless_table()
  streams = np.random.SeedSequence([TEST_SEED, 9])
  for epsilon in EPSILONS if "tables" in parts else ():
    row(f"memoryless table, epsilon {epsilon}",
        run_policy(lambda epsilon=epsilon: EpsilonTable(
            table, epsilon, np.random.default_rng(streams.spawn(1)[0])), None, trials, TEST_SEED))
  if "shadow" not in parts:
    return rows
  counts = np.zeros((states.N_STATES_G, NUM_ACTIONS))
  run_policy(state_policy.OrbitPolicy, None, 2 * trials, fit_seed, counts)
  probabilities = np.eye(NUM_ACTIONS)[table].astype(float)  # Unseen states: the table.
  seen = counts.sum(axis=1) > 0
  probabilities[seen] = counts[seen] / counts[seen].sum(axis=1, keepdims=True)
  row(f"orbit's stochastic shadow (fitted with seed {fit_seed}), {test_task}",
      run_policy(lambda: SampledTable(probabilities, np.random.default_rng(streams.spawn(1)[0])),
                 None, trials, TEST_SEED, task=test_task))
  row(f"orbit, {test_task}", run_policy(state_policy.OrbitPolicy, None, trials, TEST_SEED,
                                        task=test_task))
  return rows


def main(argv=None) -> int:
  parser = output.parser("stochastic_policies", __doc__)
  parser.add_argument("--run", default=None, help="a run folder with qtables/qg_seed<k>.npz "
                      "(needed for the q part)")
  parser.add_argument("--seeds", type=cli.int_list, default=(0,), help="table seeds, comma list")
  parser.add_argument("--trials", type=int, default=256, help="test trials per policy")
  parser.add_argument("--parts", default=PARTS, type=cli.choice_list("part", PARTS),
                      help="comma list of: " + ", ".join(PARTS))
  parser.add_argument("--test-task", default="shoot", choices=("shoot", "shoot_avoid"),
                      help="task of the shadow's and the orbit policy's tests")
  parser.add_argument("--fit-seed", type=int, default=FIT_SEED,
                      help="seed of the orbit trials the shadow is fitted on")
  args = parser.parse_args(argv)
  parts = tuple(args.parts)
  unknown = [p for p in parts if p not in PARTS]
  if unknown:
    parser.error(f"unknown part {unknown[0]!r}; choose from: {', '.join(PARTS)}")
  if "q" in parts and args.run is None:
    parser.error("the q part tests a run's Q^g tables: give --run RUN_DIR, or leave q out "
                 "of --parts")
  output.write(args.out, dict(vars(args), rows=rows_of(
      args.run, args.seeds, args.trials, parts, args.test_task, args.fit_seed)))
  return 0


if __name__ == "__main__":
  raise SystemExit(main())
