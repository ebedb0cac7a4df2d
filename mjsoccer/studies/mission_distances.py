"""Where do the learners stall? Reference policies, and optionally a learned
table, at easy-mission distances (`shoot`, batched, 1000-step trials).

Policies: the orbit policy (S^g with a 2-value memory), its stochastic shadow
(the shipped fit), the hand-written memoryless table and, if given, a Q-table
(an array ``q`` in an .npz, as the Boltzmann-Sarsa probe saves) acting by eq.
6 at temperature T (eq. 5 at T = 0).

  python -m mjsoccer.studies.mission_distances [--table Q_TABLE.npz --temperature T]
"""

from __future__ import annotations

import numpy as np

from mjsoccer import cli
from mjsoccer.baselines import shadow
from mjsoccer.baselines import state_policy
from mjsoccer.learners import exploration
from mjsoccer.learners import holding
from mjsoccer.rollout import greedy
from mjsoccer.studies import output
from mjsoccer.tasks.batched_env import BatchedVectorEnv

DISTANCES = (0.6, 0.85, 1.1, 1.6)
SEED = 4242
TIME_LIMIT_STEPS = 1000
POLICIES = ("orbit", "shadow", "memoryless")


def shoot_rate(policy: str, distance: float, trials: int, q: np.ndarray | None = None,
               temperature: float = 0.0) -> float:
  """``policy``'s shooting rate (%) from easy missions at ``distance``."""
  env = BatchedVectorEnv("shoot", trials, seed=[SEED, 1], nthread=1)
  rng = np.random.default_rng(1)
  table = state_policy.memoryless_table()
  probabilities = shadow.load_shadow()
  orbits = [None] * env.num_envs

  def on_start(index, trial):
    orbits[index] = state_policy.OrbitPolicy()

  def decide(all_states, decision, ids):
    s = all_states["g"][ids]
    if policy == "orbit":
      return np.array([orbits[i](int(all_states["g"][i])) for i in ids.tolist()], np.int64)
    if policy == "memoryless":
      return table[s]
    if policy == "shadow":
      return exploration.sample_actions(probabilities[s], rng)
    if temperature == 0:
      return exploration.greedy_actions(q[s], rng)
    return exploration.boltzmann_actions(q[s], temperature, rng)

  outcomes = greedy.run_common_trials(
      env, key="g", decide=decide, trials=trials, seed=SEED,
      max_hold_steps=holding.DEFAULT_MAX_HOLD_STEPS, time_limit_steps=TIME_LIMIT_STEPS,
      mission_distance=distance, on_start=on_start)
  return round(100 * float(np.mean([o.success for o in outcomes])), 1)


def main(argv=None) -> int:
  parser = output.parser("mission_distances", __doc__)
  parser.add_argument("--distances", type=cli.float_list, default=DISTANCES,
                      help="mission distances (m), comma list")
  parser.add_argument("--trials", type=int, default=128, help="trials per policy and distance")
  parser.add_argument("--table", default=None, help="an .npz with a Q-table ``q`` on S^g")
  parser.add_argument("--temperature", type=float, default=0.0,
                      help="the table's Boltzmann temperature (0: greedy)")
  args = parser.parse_args(argv)
  q = None if args.table is None else np.load(args.table)["q"]
  policies = POLICIES + (("table",) if q is not None else ())
  rows = [dict(distance=distance, **{
      policy: shoot_rate(policy, distance, args.trials, q, args.temperature)
      for policy in policies}) for distance in args.distances]
  output.write(args.out, dict(trials=args.trials, table=args.table,
                              temperature=args.temperature, rows=rows))
  return 0


if __name__ == "__main__":
  raise SystemExit(main())
