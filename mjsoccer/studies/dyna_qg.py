"""Does Dyna-Q planning help Q^g? Greedy shooting rate with and without it
(``--out``/sweeps<N>.json).

Q^g learns in `shoot` on the batched simulator (the run's devices and easy
missions), with ``--planning-sweeps`` Dyna-Q sweeps every
``--planning-interval`` decisions (0: none); its greedy curve comes from the
training job, and the final table is tested greedily on the rendered env from
random starts.

  python -m mjsoccer.studies.dyna_qg --planning-sweeps 0 --work runs/dyna0
  python -m mjsoccer.studies.dyna_qg --planning-sweeps 30 --work runs/dyna30
"""

from __future__ import annotations

import time

from mjsoccer import files
from mjsoccer import run_folder
from mjsoccer import tasks
from mjsoccer.learners import qtable_io
from mjsoccer.rollout import greedy
from mjsoccer.studies import output
from mjsoccer.tasks.vector import DmControlVectorEnv
from mjsoccer.training import config
from mjsoccer.training import tables

TEST_SEED = 1
TIME_LIMIT_STEPS = 1000
MAX_HOLD_STEPS = 30


def run(work: str, planning_sweeps: int, qg_steps: int = 600_000, planning_interval: int = 5000,
        greedy_interval: int = 200_000, greedy_trials: int = 64, test_trials: int = 100) -> dict:
  """Learns Q^g into ``work`` (a run folder) and tests it."""
  args = config.TrainArgs(out=work, qg_steps=qg_steps, planning_sweeps=planning_sweeps,
                          planning_interval=planning_interval, greedy_interval=greedy_interval,
                          greedy_trials=greedy_trials, num_envs=128, sim_threads=1)
  start = time.monotonic()
  tables.train_table(args, "qg", 0)
  q = qtable_io.load_qtable(run_folder.qtable_path(work, "qg", 0)).values
  env = DmControlVectorEnv([tasks.load("shoot", seed=0, time_limit_steps=TIME_LIMIT_STEPS)])
  rendered = greedy.run_greedy(env, q, key="g", trials=test_trials, seed=TEST_SEED,
                               max_hold_steps=MAX_HOLD_STEPS, time_limit_steps=TIME_LIMIT_STEPS)
  curve = files.read_json(run_folder.curve_path(work, "qg", 0))
  missions = [p["mission_distance"] for p in curve if "mission_distance" in p]
  return dict(planning_sweeps=planning_sweeps, qg_steps=qg_steps,
              wall_s=round(time.monotonic() - start),
              greedy_curve=[(p["step"], p["greedy_shoot_rate"]) for p in curve
                            if "greedy_shoot_rate" in p],
              final_mission=missions[-1] if missions else None,
              rendered_random_starts=rendered.summary())


def main(argv=None) -> int:
  parser = output.parser("dyna_qg", __doc__)
  parser.add_argument("--work", required=True, help="run folder for the learned table")
  parser.add_argument("--planning-sweeps", type=int, default=0, help="Dyna-Q sweeps (0: none)")
  parser.add_argument("--planning-interval", type=int, default=5000,
                      help="decisions between planning rounds")
  parser.add_argument("--qg-steps", type=int, default=600_000, help="control steps of learning")
  parser.add_argument("--greedy-interval", type=int, default=200_000,
                      help="control steps between greedy tests")
  parser.add_argument("--greedy-trials", type=int, default=64,
                      help="trials of each greedy test along learning")
  parser.add_argument("--test-trials", type=int, default=100, help="rendered test trials")
  args = parser.parse_args(argv)
  result = run(args.work, args.planning_sweeps, args.qg_steps, args.planning_interval,
               args.greedy_interval, args.greedy_trials, args.test_trials)
  output.write(args.out, result, f"sweeps{args.planning_sweeps}.json")
  return 0


if __name__ == "__main__":
  raise SystemExit(main())
