"""A privileged teacher: eq. 4 on the true state, from easy missions.

The first half of learning with privileged information: a tabular Q^g that
reads the true poses (`mjsoccer.tasks.privileged.teacher_states`: the
ball's bearing and distance, how far the robot's line to the ball is off the
ball's line to the goal, and whether the ball is near a wall or far from the
goal) instead of the camera, learned as the
default run learns the camera's Q^g (eq. 4-6, the same step size,
temperatures, held actions and easy-mission curriculum, in ``shoot``; its
discount below), with no hand-written controller anywhere in its learning. Each seed's greedy
teacher is then tested on Table 1's common trials in ``shoot_avoid`` against
the run's enemy, from random starts and from easy missions, as ``only_qg``
is: it ignores the enemy, as Q^g does.

  python -m mjsoccer.studies.privileged_teacher [--steps 300000] [--seeds 0,1,2] [--trials 100]

Its defaults differ from the run's Q^g in one choice, measured on seed 0 at
300k steps (easy missions / random starts): gamma 0.9 once per held action
(65 % / 1 %) instead of 0.8 per control step (the run's; 0 % from random
starts at every curve point), or 0.99 per control step (15 % / 0 %).

Beside it, a measure of the state alone (``state_check``, not part of any
learning): the ground-truth controller (`mjsoccer.baselines.ground_truth`)
drives ``--check-trials`` trials in ``shoot``, its actions are counted per
teacher state, and that table, each state's most counted action, is tested
greedily on the teacher's test trials in ``shoot``: what a deterministic
policy over the teacher's states can keep of the controller.

Writes ``<out>/results.json``: per seed the learning curve (greedy shoot rate
from random starts every ``--curve-every`` steps) and the two tests, and the
pooled shoot rates with Wilson 95 % intervals, and the state check; ``<work>/teacher_seed<k>.npz``
keeps each table (``q``, and ``visits``: its updates per pair).
"""

from __future__ import annotations

import dataclasses
import pathlib

import numpy as np

from mjsoccer import cli
from mjsoccer import files
from mjsoccer.baselines import ground_truth
from mjsoccer.rollout import greedy
from mjsoccer.rollout import loop
from mjsoccer.studies import output
from mjsoccer.tasks import model as names
from mjsoccer.tasks import privileged
from mjsoccer.tasks import vector
from mjsoccer.training import config
from mjsoccer.training.curriculum import Curriculum
from mjsoccer.training.factories import batched_env_for
from mjsoccer.training.factories import make_learner

SALT = 9301  # The teacher's own training streams, apart from every run job's.
CHECK_SEED_OFFSET = 4409  # The state check's controller trials, apart from the tests'.
CURVE_SEED_OFFSET = 7919  # The curve's held-out placements, apart from the tests'.
_arg = cli.arg


@dataclasses.dataclass(frozen=True)
class TeacherArgs:
  """What the study learns and tests."""
  steps: int = _arg(300_000, "control steps of learning per seed (Q^g's budget)")
  seeds: tuple[int, ...] = _arg((0, 1, 2), "training seeds")
  trials: int = _arg(100, "common test trials per seed and start distribution")
  curve_every: int = _arg(50_000, "steps between learning-curve points")
  curve_trials: int = _arg(100, "held-out trials per curve point (random starts)")
  gamma: float = _arg(0.9, "the teacher's discount (the run's Q^g: 0.8)")
  discounting: str = _arg("decision", "per held action ('decision') or per control step "
                                      "('smdp', the run's Q^g)")
  check_trials: int = _arg(400, "the state check's ground-truth trials (0: no check)")
  alpha: float = _arg(0.05, "the teacher's step size (the run's Q^g: 0.05)")
  temperature_start: float = _arg(0.1, "Boltzmann temperature at the start (the run's Q^g: 0.1)")
  temperature_end: float = _arg(0.02, "... and at the end (the run's Q^g: 0.02)")
  enemy_mode: str = _arg("paper", "the test's enemy (as train's --enemy-mode)")
  work: str = _arg("runs/privileged_teacher", "folder for the learned tables")
  out: str = _arg(output.report_dir("privileged_teacher"), "folder for results.json")

  def __post_init__(self):
    if self.check_trials < 0:
      raise ValueError(f"check_trials={self.check_trials} must be >= 0")
    for name in ("steps", "trials", "curve_every", "curve_trials"):
      if getattr(self, name) < 1:
        raise ValueError(f"{name}={getattr(self, name)} must be >= 1")
    if not self.seeds:
      raise ValueError("seeds must name at least one training seed")


def run_args(args: TeacherArgs) -> config.TrainArgs:
  """The default run's arguments with Q^g's budget, discount, step size and
  temperatures set to the teacher's."""
  return config.TrainArgs(qg_steps=args.steps, qg_gamma=args.gamma,
                          qg_discounting=args.discounting, qg_alpha=args.alpha,
                          qg_temperature_start=args.temperature_start,
                          qg_temperature_end=args.temperature_end, enemy_mode=args.enemy_mode)


def _greedy(targs: config.TrainArgs, q: np.ndarray, task: str, trials: int, seed: int,
            distance: float | None) -> greedy.GreedyResult:
  env = privileged.PrivilegedVectorEnv(
      batched_env_for(targs, task, min(targs.num_envs, trials), 0, 0))
  try:
    return greedy.run_greedy(env, q.copy(), key=privileged.PRIVILEGED_KEY, trials=trials,
                             seed=seed, max_hold_steps=targs.max_hold_steps,
                             time_limit_steps=targs.time_limit_steps, mission_distance=distance)
  finally:
    env.close()


def learn_teacher(args: TeacherArgs, seed: int) -> tuple[np.ndarray, np.ndarray, list[dict]]:
  """Seed ``seed``'s teacher table after ``args.steps`` steps, its visit
  counts (real updates per pair) and its curve."""
  targs = run_args(args)
  env = privileged.PrivilegedVectorEnv(
      batched_env_for(targs, "shoot", targs.num_envs, [seed, SALT], seed))
  rng = np.random.default_rng([seed, SALT, 1])
  learner = make_learner(targs, "qg", np.zeros((privileged.N_STATES_P, 9)),
                         np.random.default_rng([seed, SALT, 2]), num_envs=env.num_envs)
  curriculum = Curriculum(targs.mission_start)

  def next_trial(index):
    return vector.TrialStart(seed=None, mission_distance=curriculum.start(index, targs))

  def on_trial_end(index, outcome):
    if not outcome.fault:
      curriculum.record(index, outcome.success, targs)

  runner = loop.TrialRunner(
      env, key=privileged.PRIVILEGED_KEY,
      decide=lambda states, decision, ids: learner.choose(decision[ids], rng, envs=ids),
      next_trial=next_trial, on_trial_end=on_trial_end, max_hold_steps=targs.max_hold_steps,
      time_limit_steps=targs.train_time_limit_steps, learner=learner,
      rewards=loop.REWARDS["shoot"], collision_cost=targs.collision_cost)
  curve = []
  done = False
  while not done:
    target = (runner.total_steps // args.curve_every + 1) * args.curve_every
    done = runner.run(until_steps=min(target, args.steps), budget=args.steps)
    result = _greedy(targs, learner.q, "shoot", args.curve_trials,
                     targs.eval_seed + CURVE_SEED_OFFSET, None)
    curve.append(dict(step=runner.total_steps, greedy_shoot_rate=result.shoot_rate,
                      mission_m=curriculum.distance))
  env.close()
  return learner.q.copy(), learner.visits.copy(), curve


def state_check(args: TeacherArgs) -> dict:
  """The ground-truth controller's shoot rate in ``shoot`` from random starts,
  and that of its actions counted per teacher state, greedy, on the test's trials."""
  targs = run_args(args)
  env = privileged.PrivilegedVectorEnv(
      batched_env_for(targs, "shoot", min(targs.num_envs, args.check_trials), 0, 0))
  counts = np.zeros((privileged.N_STATES_P, 9))

  def controller(states, decision, ids):
    poses = env.physics.poses()
    actions = np.array([ground_truth.ground_truth_action(
        tuple(poses[names.ROBOT][i]), tuple(poses[names.BALL][i])) for i in ids.tolist()],
        np.int64)
    np.add.at(counts, (decision[ids], actions), 1)
    return actions

  try:
    driven = greedy.run_common_trials(
        env, key=privileged.PRIVILEGED_KEY, decide=controller, trials=args.check_trials,
        seed=targs.eval_seed + CHECK_SEED_OFFSET, max_hold_steps=1,
        time_limit_steps=targs.time_limit_steps)
  finally:
    env.close()
  cloned = _greedy(targs, counts / np.maximum(counts.sum(1, keepdims=True), 1), "shoot",
                   args.trials, targs.eval_seed, None)
  return dict(controller=output.rate(sum(o.success for o in driven), len(driven)),
              cloned_table=output.rate(cloned.goals, len(cloned.outcomes)),
              states_seen=int((counts.sum(1) > 0).sum()))


def _summary(result: greedy.GreedyResult) -> dict:
  steps = sum(o.steps for o in result.outcomes)
  return dict(trials=len(result.outcomes), goals=int(result.goals), shoot_rate=result.shoot_rate,
              steps_to_shoot=result.steps_to_shoot,
              contact_steps_per_step=sum(o.collisions for o in result.outcomes) / steps)


def run(args: TeacherArgs) -> dict:
  targs = run_args(args)
  work = pathlib.Path(args.work)
  work.mkdir(parents=True, exist_ok=True)
  seeds = {}
  tests = {"random_starts": None, "easy_missions": targs.easy_eval_distance}
  for seed in args.seeds:
    table = work / f"teacher_seed{seed}.npz"
    curve_file = work / f"teacher_seed{seed}.curve.json"
    if table.exists() and curve_file.exists():
      q, curve = np.load(table)["q"], files.read_json(curve_file)
    else:
      q, visits, curve = learn_teacher(args, seed)
      files.write_npz_atomic(table, q=q, visits=visits)
      files.write_json_atomic(curve_file, curve)  # Last: it marks the seed done.
    seeds[seed] = dict(curve=curve, **{
        name: _summary(_greedy(targs, q, "shoot_avoid", args.trials, targs.eval_seed, distance))
        for name, distance in tests.items()})
  pooled = {}
  for name in tests:
    goals = sum(s[name]["goals"] for s in seeds.values())
    trials = sum(s[name]["trials"] for s in seeds.values())
    pooled[name] = output.rate(goals, trials)
  return dict(args=dataclasses.asdict(args), state=dict(
      n_states=privileged.N_STATES_P, bearing_edges_deg=privileged.BALL_BEARING_EDGES_DEG,
      distance_edges_m=privileged.BALL_DISTANCE_EDGES_M,
      alignment_edges_deg=privileged.ALIGNMENT_EDGES_DEG, wall_near_m=privileged.WALL_NEAR_M,
      goal_far_m=privileged.GOAL_FAR_M), seeds=seeds, pooled=pooled,
      state_check=state_check(args) if args.check_trials else None)


def main(argv=None) -> int:
  args = cli.parse_preset_args(TeacherArgs, None, config.parse_value,
                               prog="python -m mjsoccer.studies.privileged_teacher",
                               description=__doc__, argv=argv)
  output.write(args.out, run(args))
  return 0


if __name__ == "__main__":
  raise SystemExit(main())
