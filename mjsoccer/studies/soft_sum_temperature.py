"""Does eq. 6 at test help the simple sum? Boltzmann over Q^g + Q^r (eq. 10)
at several temperatures, on placements held out from Table 1's.

A run folder's tables (``qtables/qg_seed<k>.npz``, ``qr_seed<k>.npz``) are
tested in `shoot_avoid` against the run's enemy, batched, on placements
seeded eval_seed + 100 (not Table 1's), from easy missions at the run's easy
distance and from random starts. T = 0 is the greedy sum.

  python -m mjsoccer.studies.soft_sum_temperature --run RUN_DIR --trials 60
"""

from __future__ import annotations

import json
import pathlib

import numpy as np

from mjsoccer import cli
from mjsoccer import run_folder
from mjsoccer.learners import exploration
from mjsoccer.learners import qtable_io
from mjsoccer.studies import output
from mjsoccer.training import config
from mjsoccer.training import evaluation

TEMPERATURES = (0.0, 0.003, 0.01, 0.03, 0.1)
HELD_OUT_OFFSET = 100
ENV_SALT = 7


def run(run_dir: str, trials: int, temperatures=TEMPERATURES) -> list[dict]:
  """One row per test set and temperature, pooled over the run's seeds."""
  args = config.TrainArgs.from_json(json.loads((pathlib.Path(run_dir) / "args.json").read_text()))
  args = config.TrainArgs.from_json(args.to_json() | dict(
      out=run_dir, eval_seed=args.eval_seed + HELD_OUT_OFFSET, eval_trials=trials))
  rows = []
  for test, distance in (("easy", args.easy_eval_distance), ("main", None)):
    for temperature in temperatures:
      outcomes = []
      for seed in args.seeds:
        q_g = qtable_io.load_qtable(run_folder.qtable_path(run_dir, "qg", seed)).values
        q_r = qtable_io.load_qtable(run_folder.qtable_path(run_dir, "qr", seed)).values

        def chooser(trial, q_g=q_g, q_r=q_r, seed=seed, temperature=temperature):
          rng = evaluation.tie_breaking_rng(args.eval_seed, trial, seed)

          def act(g, r, c, poses):
            values = q_g[g] + q_r[r]  # Eq. 10.
            if temperature == 0.0:
              return int(exploration.greedy_actions(values[None], rng)[0])  # Eq. 5.
            return int(exploration.boltzmann_action(values, temperature, rng))  # Eq. 6.
          return act
        outcomes += evaluation.run_batched_trials(args, "gr", chooser, trials, distance,
                                                  env_seed=[args.eval_seed, seed, ENV_SALT])
      goals = [o for o in outcomes if o["success"]]
      steps = sum(o["steps"] for o in outcomes)
      rows.append(dict(
          test=test, temperature=temperature, **output.rate(len(goals), len(outcomes)),
          collisions_per_step=round(sum(o["collisions"] for o in outcomes) / steps, 4),
          steps_to_shoot=round(float(np.mean([o["steps"] for o in goals])), 1) if goals else None))
  return rows


def main(argv=None) -> int:
  parser = output.parser("soft_sum_temperature", __doc__)
  parser.add_argument("--run", required=True, help="a run folder with args.json and qtables/")
  parser.add_argument("--trials", type=int, default=60, help="test trials per seed")
  parser.add_argument("--temperatures", type=cli.float_list, default=TEMPERATURES,
                      help="Boltzmann temperatures, comma list (0: greedy)")
  args = parser.parse_args(argv)
  output.write(args.out, dict(run=args.run, trials_per_seed=args.trials,
                              rows=run(args.run, args.trials, args.temperatures)))
  return 0


if __name__ == "__main__":
  raise SystemExit(main())
