"""Q^g on the batched simulator, with and without Dyna-Q planning: greedy shoot rate.

  python docs/experiments/dyna_qg.py plain 0 runs/dyna0
  python docs/experiments/dyna_qg.py dyna 30 runs/dyna30
"""
import json, sys, time
from mjsoccer import run_folder
from mjsoccer.training import config, tables
from mjsoccer.learners import qtable_io
from mjsoccer import tasks
from mjsoccer.tasks.vector import DmControlVectorEnv
from mjsoccer.rollout import greedy
name, sweeps, out = sys.argv[1], int(sys.argv[2]), sys.argv[3]
args = config.TrainArgs(out=out, qg_steps=600_000, planning_sweeps=sweeps, planning_interval=5000,
                        greedy_interval=200_000, greedy_trials=64, num_envs=128, sim_threads=1)
start = time.time()
tables.train_table(args, "qg", 0)
q = qtable_io.load_qtable(run_folder.qtable_path(out, "qg", 0)).values
env = DmControlVectorEnv([tasks.load("shoot", seed=0, time_limit_steps=1000)])
rendered = greedy.run_greedy(env, q, key="g", trials=100, seed=1, max_hold_steps=30,
                             time_limit_steps=1000)
curve = json.load(open(f"{out}/phases/qg/seed0/curve.json"))
print(json.dumps(dict(name=name, sweeps=sweeps, wall_s=round(time.time() - start),
                      greedy_curve=[(p["step"], p["greedy_shoot_rate"]) for p in curve
                                    if "greedy_shoot_rate" in p],
                      final_mission=[p for p in curve if "mission_distance" in p][-1]["mission_distance"],
                      rendered_random_starts=rendered.summary())))
