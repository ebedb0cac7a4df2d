"""Self-play: an enemy that learns to block shots and to collide, and a robot
that learns back.

The learning enemy sees through its own camera (the robot's camera, on the
enemy) and quantises what it sees as the robot does, into S^c: the ball, the
goal, and the robot as its "enemy" (`mjsoccer.tasks.batched_env`, enemy mode
"learner"). It learns Q^e by eq. 4 (gamma and discounting as Q^g's) with
eq. 6's exploration, paid +1 per control step in contact with the robot and
-3 when the robot scores (which ends the trial).

`selfplay_rounds` rounds alternate, each side learning `selfplay_steps`
control steps while the other acts greedily by its current table:

1. the enemy learns against the robot's current Q^c;
2. the robot goes on learning its Q^c as ``learn`` does (eq. 4 on S^c, from
   eq. 12's Q^g + Q^r in round 1, section 6(c)'s two temperatures, restarted
   each round) against the enemy's current Q^e.

Trials start from easy missions at `mission_distance` (the easy test's
distance, else the main test's: the start distribution the learning issue
calibrated; from random starts no learned
robot shoots, so there would be no shot to block). After each half both
greedy tables meet on `selfplay_eval_trials` held-out trials: one point of
each side's learning curve (the robot's shoot rate, collisions per step,
and the enemy's return per trial). The last Q^e is the run's learned enemy
(``--enemy-mode learned``): the enemy of every learning in shoot_avoid and
of every test. Q^g (shoot, no enemy) and Q^r (avoid, no ball to guard) are
learned against the paper's enemy first: self-play starts from them.

A finished half is saved (its tables and curve point) before the next
starts, so an interrupted self-play resumes at the last finished half.
"""

from __future__ import annotations

import pathlib
import time

import numpy as np

from mjsoccer import files
from mjsoccer import run_folder
from mjsoccer.learners import coordination
from mjsoccer.learners import exploration
from mjsoccer.learners import qtable_io
from mjsoccer.perception import states
from mjsoccer.rollout import greedy
from mjsoccer.rollout import loop
from mjsoccer.tasks import batched_env
from mjsoccer.tasks import vector
from mjsoccer.training import agents
from mjsoccer.training import factories
from mjsoccer.training import jobs
from mjsoccer.training.config import TrainArgs

JOB = "selfplay"
ENEMY_TABLE = "enemy"
"""The learned enemy's Q^e over its S^c: ``qtables/enemy_seed<k>.npz``."""
ROBOT_TABLE = "selfplay_robot"
"""The robot's Q^c at the end of self-play (for the record)."""
ENEMY_REWARDS = "enemy"
SIDES = ("enemy", "robot")
_SALT = 17
_CURVE = "curve"  # The halves' npz entry that holds the curve so far (JSON text).
EVAL_SEED_OFFSET = 2
"""Self-play's curve trials are seeded eval_seed + this: held out from the tests'."""


def _folder(out, seed: int) -> pathlib.Path:
  return run_folder.phase_dir(out, JOB, seed)


def curve_path(out, seed: int) -> pathlib.Path:
  return run_folder.curve_path(out, JOB, seed)


def _half_path(out, seed: int) -> pathlib.Path:
  return _folder(out, seed) / "halves.npz"


def mission_distance(args: TrainArgs) -> float:
  """Where self-play's trials start: the easy test's mission distance, else
  the main test's (`TrainArgs` refuses a learned enemy with neither)."""
  return args.easy_eval_distance if args.easy_eval_distance is not None else (
      args.eval_mission_distance)


def _enemy_learner(args: TrainArgs, q: np.ndarray, steps: int) -> agents.TabularLearner:
  schedule = exploration.TemperatureSchedule(*args.enemy_temperature, steps)
  return agents.TabularLearner(q, args.coord_alpha, args.qg_gamma, agents.BACKUP_MAX,
                               args.qg_discounting, agents.schedule_temperature(schedule))


def _learn_half(args: TrainArgs, side: str, q_robot: np.ndarray, q_enemy: np.ndarray,
                seed: int, round_index: int) -> dict:
  """One side learns ``selfplay_steps`` steps against the other's greedy table, in place."""
  env_seed = [seed, _SALT, round_index, SIDES.index(side)]
  rng = np.random.default_rng(env_seed + [1])
  steps = args.selfplay_steps
  if side == "enemy":
    env = factories.batched_env(args, "shoot_avoid", args.num_envs, env_seed,
                             batched_env.ENEMY_LEARNER, robot_table=q_robot)
    learner = _enemy_learner(args, q_enemy, steps)
    rewards = loop.REWARDS[ENEMY_REWARDS]
  else:
    env = factories.batched_env(args, "shoot_avoid", args.num_envs, env_seed,
                             batched_env.ENEMY_LEARNED, enemy_table=q_enemy)
    learner = factories.make_learner(args, "learn", q_robot, np.random.default_rng(env_seed + [2]),
                                  num_envs=env.num_envs)
    rewards = loop.REWARDS["combined"]
  tally = dict(trials=0, goals=0, steps=0, collisions=0)

  def on_trial_end(index, outcome):
    tally["trials"] += 1
    tally["goals"] += outcome.success
    tally["steps"] += outcome.steps
    tally["collisions"] += outcome.collisions

  runner = loop.TrialRunner(
      env, key="c", decide=lambda all_states, decision, ids: learner.choose(decision[ids], rng,
                                                                            envs=ids),
      next_trial=lambda index: vector.TrialStart(mission_distance=mission_distance(args)),
      on_trial_end=on_trial_end, max_hold_steps=args.max_hold_steps,
      time_limit_steps=args.train_time_limit_steps, learner=learner, rewards=rewards,
      collision_cost=args.collision_cost)
  runner.run(budget=steps)
  env.close()
  return dict(learner_shoot_rate=100.0 * tally["goals"] / max(tally["trials"], 1),
              learner_collisions_per_step=tally["collisions"] / max(tally["steps"], 1),
              learner_trials=tally["trials"], learner_steps=runner.total_steps)


def meet(args: TrainArgs, q_robot: np.ndarray, q_enemy: np.ndarray, trials: int,
         seed, distance: float | None) -> dict:
  """Both greedy tables on common trials 0..trials-1: the robot's shoot rate
  and collisions per step, and the enemy's return per trial."""
  env = factories.batched_env(args, "shoot_avoid", min(args.num_envs, trials), [seed, _SALT],
                           batched_env.ENEMY_LEARNED, enemy_table=q_enemy)
  result = greedy.run_greedy(env, q_robot.copy(), key="c", trials=trials, seed=seed,
                             max_hold_steps=args.max_hold_steps,
                             time_limit_steps=args.time_limit_steps, mission_distance=distance)
  env.close()
  collisions = sum(o.collisions for o in result.outcomes)
  total = sum(o.steps for o in result.outcomes)
  goal_weight, collision_weight = loop.REWARDS[ENEMY_REWARDS]
  return dict(shoot_rate=result.shoot_rate, collisions_per_step=collisions / max(total, 1),
              enemy_return=(goal_weight * result.goals + collision_weight * collisions) / trials)


def train_selfplay(args: TrainArgs, seed: int, progress=None) -> None:
  """Self-play for ``seed`` from its Q^g and Q^r; writes the enemy's and the
  robot's last tables, the curve, and done.json. Resumes at the last half."""
  if jobs.table_job_done(args.out, JOB, seed):
    return
  started = time.monotonic()
  folder = _folder(args.out, seed)
  halves = _half_path(args.out, seed)
  curve_file = folder / "curve_partial.json"
  saved = np.load(halves, allow_pickle=False) if halves.exists() else None
  if saved is not None and (_CURVE in saved.files or curve_file.exists()):
    q_robot, q_enemy = np.array(saved["q_robot"]), np.array(saved["q_enemy"])
    # The curve of the tables' own half lies in their one atomic file; the JSON,
    # written after it, may be a half behind if a kill fell between the two.
    curve = files.read_json_entry(saved, _CURVE, curve_file)
    started -= curve[-1]["wall_s"]
  else:
    q_robot = coordination.learn_initial_table(factories.load_table(args, "qg", seed),
                                               factories.load_table(args, "qr", seed))
    q_enemy = np.zeros((states.N_STATES_C, q_robot.shape[1]))
    curve = [dict(round=0, side=None, step=0, wall_s=0.0,
                  **meet(args, q_robot, q_enemy, args.selfplay_eval_trials,
                         args.eval_seed + EVAL_SEED_OFFSET, mission_distance(args)))]
  total = 0
  for point in curve[1:]:
    total += point["learner_steps"]
  for round_index in range(1, args.selfplay_rounds + 1):
    for side in SIDES:
      if any(p["round"] == round_index and p["side"] == side for p in curve):
        continue
      learned = _learn_half(args, side, q_robot, q_enemy, seed, round_index)
      total += learned["learner_steps"]
      met = meet(args, q_robot, q_enemy, args.selfplay_eval_trials,
                 args.eval_seed + EVAL_SEED_OFFSET, mission_distance(args))
      curve.append(dict(round=round_index, side=side, step=total,
                        wall_s=time.monotonic() - started, **learned, **met))
      files.write_npz_atomic(halves, q_robot=q_robot, q_enemy=q_enemy,
                             **{_CURVE: files.json_entry(curve)})
      files.write_json_atomic(curve_file, curve)  # For people; resume reads the npz.
      if progress is not None:
        progress(total, {"round": round_index, "side": side,
                         "robot_shoot%": round(met["shoot_rate"], 1)})
  hyperparameters = dict(rounds=args.selfplay_rounds, steps_per_half=args.selfplay_steps,
                         alpha=args.coord_alpha, gamma=args.qg_gamma,
                         discounting=args.qg_discounting,
                         enemy_temperature=list(args.enemy_temperature),
                         mission_distance=mission_distance(args),
                         image_size=[args.image_width, args.image_height],
                         max_hold_steps=args.max_hold_steps)
  run_folder.qtable_path(args.out, ENEMY_TABLE, seed).parent.mkdir(parents=True, exist_ok=True)
  for name, values in ((ENEMY_TABLE, q_enemy), (ROBOT_TABLE, q_robot)):
    qtable_io.save_qtable(run_folder.qtable_path(args.out, name, seed), values, space="c",
                          hyperparameters=hyperparameters, seed=seed, extra=dict(steps=total))
  files.write_json_atomic(curve_path(args.out, seed), curve)
  files.write_json_atomic(run_folder.done_path(args.out, JOB, seed), dict(
      steps=total, trials=sum(p.get("learner_trials", 0) for p in curve),
      wall_s=time.monotonic() - started))
  halves.unlink(missing_ok=True)
  curve_file.unlink(missing_ok=True)


CURVE_NAME = "robot vs learning enemy, both greedy"


def read_curves(args: TrainArgs) -> dict[int, list[dict]]:
  """Each seed's self-play curve (after its self-play has finished)."""
  return {seed: files.read_json(curve_path(args.out, seed)) for seed in args.seeds}


def plot_curves(path, curves: dict[int, list[dict]]):
  """Both sides' learning curves: the robot's greedy shoot rate and the
  collisions per step, and the enemy's return per trial, after each half."""
  from mjsoccer import stats
  from mjsoccer.training import plots
  by_name = {CURVE_NAME: curves}
  return plots.plot_curves(path, by_name, [
      plots.CurvePanel("Robot: shooting against the enemy", stats.SHOOT_RATE,
                        "shooting rate (%)", (CURVE_NAME,)),
      plots.CurvePanel("Contact", stats.COLLISIONS_PER_STEP, "collisions / step",
                        (CURVE_NAME,)),
      plots.CurvePanel("Enemy: its return per trial", "enemy_return",
                        "+1 per contact step, -3 per goal", (CURVE_NAME,))])


def notes(args: TrainArgs, curves: dict[int, list[dict]]) -> list[str]:
  """results.md's lines on the self-play that learned the enemy."""
  lines = [f"The enemy was learned by self-play (mjsoccer.training.selfplay): "
           f"{args.selfplay_rounds} rounds, each side learning {args.selfplay_steps} control "
           f"steps per round against the other's greedy table, from easy missions at "
           f"{mission_distance(args)} m; after each half both greedy tables met on "
           f"{args.selfplay_eval_trials} held-out trials (selfplay_curves.png):"]
  for seed, points in sorted(curves.items()):
    cells = [f"{_half_label(p)}: {p['shoot_rate']:.0f} % / {p['collisions_per_step']:.3f} / "
             f"{p['enemy_return']:+.2f}" for p in points]
    lines.append(f"self-play seed {seed} (after: robot shoot % / collisions per step / "
                 f"enemy return per trial): " + "; ".join(cells) + ".")
  return lines


def _half_label(point: dict) -> str:
  if point["side"] is None:
    return "start"
  return f"round {point['round']} {point['side']}"
