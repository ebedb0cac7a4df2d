"""At which easy-mission distance does `only_qg` shoot the paper's 46.7 %?

Greedy Q^g (a run's tables) in `shoot_avoid` against the paper's enemy, by
easy-mission distance, on held-out placements (seeded eval_seed + 9, not
Table 1's); it picked the start distribution of the second Table 1.

  python -m mjsoccer.studies.easy_distance --run runs/ablation/small_alpha --seeds 0,1,2
"""

from __future__ import annotations

from mjsoccer import cli
from mjsoccer import run_folder
from mjsoccer.learners import qtable_io
from mjsoccer.rollout import greedy
from mjsoccer.studies import output
from mjsoccer.tasks.batched_env import BatchedVectorEnv
from mjsoccer.training.config import TrainArgs

DISTANCES = (0.3, 0.35, 0.4, 0.5, 0.6)
HELD_OUT_SEED_OFFSET = 9


def run(run_dir: str, seeds: tuple[int, ...], distances=DISTANCES, trials: int = 100) -> list[dict]:
  """One row per distance, pooled over the seeds' tables."""
  args = TrainArgs()
  seed = args.eval_seed + HELD_OUT_SEED_OFFSET
  rows = []
  for distance in distances:
    goals = 0
    for table_seed in seeds:
      q = qtable_io.load_qtable(run_folder.qtable_path(run_dir, "qg", table_seed)).values
      env = BatchedVectorEnv("shoot_avoid", trials, seed=[seed, table_seed])
      goals += greedy.run_greedy(env, q, key="g", trials=trials, seed=seed,
                                 max_hold_steps=args.max_hold_steps,
                                 time_limit_steps=args.time_limit_steps,
                                 mission_distance=distance).goals
    rows.append(dict(distance=distance, **output.rate(goals, trials * len(seeds))))
  return rows


def main(argv=None) -> int:
  parser = output.parser("easy_distance", __doc__)
  parser.add_argument("--run", required=True, help="a run folder with qtables/qg_seed<k>.npz")
  parser.add_argument("--seeds", type=cli.int_list, default=(0,), help="table seeds, comma list")
  parser.add_argument("--distances", type=cli.float_list, default=DISTANCES,
                      help="mission distances (m), comma list")
  parser.add_argument("--trials", type=int, default=100, help="test trials per seed and distance")
  args = parser.parse_args(argv)
  output.write(args.out, dict(run=args.run, seeds=list(args.seeds), rows=run(
      args.run, args.seeds, args.distances, args.trials)))
  return 0


if __name__ == "__main__":
  raise SystemExit(main())
