"""Greedy only_qg (Q^g alone) in shoot_avoid, by easy-mission distance, on held-out placements.

Picks the start distribution for the second Table 1: the distance at which
`only_qg` shoots about the paper's 46.7 %. The placements are seeded
eval_seed + 9, not Table 1's.

  python docs/experiments/easy_distance_sweep.py runs/ablation/small_alpha 0,1,2
"""

import json
import pathlib
import sys

from mjsoccer.learners import qtable_io
from mjsoccer.stats import wilson_interval
from mjsoccer.tasks.batched_env import BatchedVectorEnv
from mjsoccer.rollout import greedy
from mjsoccer.training.config import TrainArgs

DISTANCES = (0.3, 0.35, 0.4, 0.5, 0.6)
TRIALS = 100


def main(folder: str, seeds: str) -> None:
  args = TrainArgs()
  rows = {}
  for distance in DISTANCES:
    goals = trials = 0
    for seed in (int(s) for s in seeds.split(",")):
      q = qtable_io.load_qtable(pathlib.Path(folder) / "qtables" / f"qg_seed{seed}.npz").values
      env = BatchedVectorEnv("shoot_avoid", 100, seed=[args.eval_seed + 9, seed])
      result = greedy.run_greedy(env, q, key="g", trials=TRIALS, seed=args.eval_seed + 9,
                                 max_hold_steps=args.max_hold_steps,
                                 time_limit_steps=args.time_limit_steps,
                                 mission_distance=distance)
      goals += result.goals
      trials += TRIALS
    interval = wilson_interval(goals, trials)
    rows[distance] = dict(goals=goals, trials=trials, rate=100 * interval.rate,
                          ci95=[100 * interval.low, 100 * interval.high])
    print(distance, json.dumps(rows[distance]), flush=True)
  print(json.dumps(rows))


if __name__ == "__main__":
  main(*sys.argv[1:])
