"""How strong is the goalkeeper? One run's methods against each scripted enemy.

  python -m mjsoccer.studies.goalkeeper_probe --run RUN_DIR [--methods M1,M2] [--enemies E1,E2]

``--run`` is a finished run (its args.json and qtables/). Each method
(default: only_qg, sum, soft_sum, gm_sarsa; ``still`` is a robot that always
stops, a control for goals the enemy scores itself) is tested with the run's tables on
the run's own easy-mission placements (the same trials, the same ties) against
the goalkeeper, the paper's enemy and a static enemy: only the enemy changes,
so the shoot rates compare the enemies. For the goalkeeper it also reads the
true poses at every decision: the share of decisions at which the keeper
stands within `IN_PLACE` of its guard point (on the line from the goal's
centre to the ball), and, for the goals, where the keeper was at the robot's
last decision before the ball went in; for every enemy, where the robot and
the ball were at the last decision of the trials that missed. One row per (seed,
method, enemy).
"""

from __future__ import annotations

import json
import pathlib

import numpy as np

from mjsoccer import cli
from mjsoccer import paper
from mjsoccer.learners import decisions as decision_keys
from mjsoccer.studies import output
from mjsoccer.tasks import enemy as enemy_lib
from mjsoccer.tasks import model as names
from mjsoccer.training import config
from mjsoccer.training import evaluation

ENEMIES = ("goalkeeper", "paper", "static")
DEFAULT_METHODS = ("still", "only_qg", "sum", "soft_sum", "gm_sarsa")
STILL = "still"


class _Still:
  """Always stops: what the enemy does to the ball on its own."""

  def act(self, g, r, c, rng) -> int:
    return paper.STOP_ACTION


IN_PLACE = 0.10  # metres from the guard point


def probe(args: config.TrainArgs, method: str, seed: int) -> dict:
  policy = _Still() if method == STILL else evaluation.build_policy(args, method, seed)
  decisions: dict[int, list] = {}
  final: dict[int, tuple[float, float]] = {}  # Robot to ball, ball to goal, at the last decision.

  def chooser(trial):
    rng = evaluation.tie_breaking_rng(args.eval_seed, trial, seed)
    seen = decisions.setdefault(trial, [])

    def act(g, r, c, poses):
      now = poses()
      robot, ball = np.array(now[names.ROBOT][:2]), np.array(now[names.BALL][:2])
      final[trial] = (float(np.hypot(*(robot - ball))),
                      float(np.hypot(ball[0], ball[1] - names.GOAL_LINE_Y)))
      if names.ENEMY in now and names.BALL in now:
        guard = enemy_lib.guard_points(np.array([now[names.BALL][:2]]))[0]
        keeper = np.array(now[names.ENEMY][:2])
        seen.append((float(np.hypot(*(keeper - guard))),
                     float(np.hypot(*(keeper - np.array(now[names.BALL][:2])))),
                     float(keeper[1])))
      return policy.act(g, r, c, rng)
    return act

  key = decision_keys.DECISION_SPACES["only_qg" if method == STILL else method]
  outcomes = evaluation.run_batched_trials(
      args, key, chooser, args.eval_trials, evaluation.test_distance(args, "main"),
      env_seed=[args.eval_seed, seed, evaluation.TIE_SALT], table_seed=seed)
  goals = [t for t, o in enumerate(outcomes) if o["success"]]
  steps = sum(o["steps"] for o in outcomes)
  record = dict(seed=seed, method=method, enemy=args.enemy_mode, trials=len(outcomes),
                shoot_rate=round(100 * len(goals) / len(outcomes), 1),
                collisions_per_step=round(sum(o["collisions"] for o in outcomes) / steps, 4),
                steps_to_shoot=round(float(np.mean([outcomes[t]["steps"] for t in goals])), 1)
                if goals else None)
  missed = np.array([final[t] for t in range(len(outcomes)) if t not in goals and t in final])
  if len(missed):
    record |= dict(missed_robot_to_ball_median=round(float(np.median(missed[:, 0])), 3),
                   missed_ball_to_goal_median=round(float(np.median(missed[:, 1])), 3))
  if args.enemy_mode == "goalkeeper":
    everything = np.array([d for t in decisions.values() for d in t])
    last = np.array([decisions[t][-1] for t in goals if decisions[t]])
    record |= dict(
        keeper_in_place_share=round(float(np.mean(everything[:, 0] <= IN_PLACE)), 3),
        goals_with_keeper_in_place=round(float(np.mean(last[:, 0] <= IN_PLACE)), 3)
        if len(last) else None,
        keeper_to_guard_at_goal_median=round(float(np.median(last[:, 0])), 3)
        if len(last) else None,
        keeper_to_ball_at_goal_median=round(float(np.median(last[:, 1])), 3)
        if len(last) else None)
  return record


def main(argv=None) -> int:
  parser = output.parser("goalkeeper_probe", __doc__)
  parser.add_argument("--run", required=True, help="a finished run folder (args.json, qtables/)")
  parser.add_argument("--methods", default=DEFAULT_METHODS,
                      type=cli.choice_list("method", (STILL, *config.ALL_METHODS)),
                      help="comma list of the run's methods, and still")
  parser.add_argument("--enemies", default=ENEMIES, type=cli.choice_list("enemy", ENEMIES),
                      help="comma list of: " + ", ".join(ENEMIES))
  options = parser.parse_args(argv)
  run_dir = pathlib.Path(options.run)
  if not (run_dir / "args.json").exists():
    parser.error(f"{run_dir} has no args.json; give the folder of a finished run")
  args = config.TrainArgs.from_json(json.loads((run_dir / "args.json").read_text()))
  rows = []
  for seed in args.seeds:
    for method in options.methods:
      for enemy in options.enemies:
        probed = config.TrainArgs.from_json(args.to_json() | dict(out=str(run_dir),
                                                                  enemy_mode=enemy))
        rows.append(probe(probed, method, seed))
  output.write(options.out, dict(run=options.run, rows=rows))
  return 0


if __name__ == "__main__":
  raise SystemExit(main())
