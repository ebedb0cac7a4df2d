"""Does eq. 6 at test help the simple sum? Boltzmann over Q^g + Q^r (eq. 10)
at several temperatures, on placements held out from Table 1's.

  python docs/experiments/soft_sum_temperature.py RUN_DIR [TRIALS_PER_SEED]

RUN_DIR holds a default run's tables (qtables/qg_seed<k>.npz, qr_seed<k>.npz);
every seed's pair is tested in shoot_avoid against the run's enemy, batched,
on placements seeded eval_seed + 100 (not Table 1's), from easy missions at
the run's easy distance and from random starts. T = 0 is the greedy sum.
Prints one JSON line per (test, temperature).
"""

import json
import pathlib
import sys

import numpy as np

from mjsoccer import run_folder
from mjsoccer.learners import exploration, qtable_io
from mjsoccer.training import config, evaluation

TEMPERATURES = (0.0, 0.003, 0.01, 0.03, 0.1)
HELD_OUT_OFFSET = 100


def main(run_dir, trials):
  args = config.TrainArgs.from_json(json.loads((pathlib.Path(run_dir) / "args.json").read_text()))
  args = config.TrainArgs.from_json(args.to_json() | dict(
      out=run_dir, eval_seed=args.eval_seed + HELD_OUT_OFFSET, eval_trials=trials))
  for test, distance in (("easy", args.easy_eval_distance), ("main", None)):
    for temperature in TEMPERATURES:
      outcomes = []
      for seed in args.seeds:
        q_g = qtable_io.load_qtable(run_folder.qtable_path(run_dir, "qg", seed)).values
        q_r = qtable_io.load_qtable(run_folder.qtable_path(run_dir, "qr", seed)).values

        def chooser(trial, q_g=q_g, q_r=q_r, seed=seed):
          rng = evaluation.tie_breaking_rng(args.eval_seed, trial, seed)

          def act(g, r, c, poses):
            values = q_g[g] + q_r[r]
            if temperature == 0.0:
              return int(exploration.greedy_actions(values[None], rng)[0])
            return int(exploration.boltzmann_action(values, temperature, rng))
          return act
        outcomes += evaluation.run_batched_trials(args, "gr", chooser, trials, distance,
                                              env_seed=[args.eval_seed, seed, 7])
      goals = [o for o in outcomes if o["success"]]
      steps = sum(o["steps"] for o in outcomes)
      print(json.dumps(dict(
          test=test, temperature=temperature, trials=len(outcomes),
          shoot_rate=round(100 * len(goals) / len(outcomes), 1),
          collisions_per_step=round(sum(o["collisions"] for o in outcomes) / steps, 4),
          steps_to_shoot=round(float(np.mean([o["steps"] for o in goals])), 1) if goals else None)),
          flush=True)


if __name__ == "__main__":
  main(sys.argv[1], int(sys.argv[2]) if len(sys.argv) > 2 else 60)
