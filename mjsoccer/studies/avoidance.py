"""Does Q^r avoid, and how hard is the enemy to avoid?

In the ``avoid`` task (robot and enemy, no ball) on the batched simulator,
on common trials (placements and enemy draws the same for every policy):

* ``qr``: each training seed's learned Q^r, greedy (eq. 5, the least
  collision value), its holds ending when S^r changes, as at test;
* ``random``: a uniformly random action at every decision, the same holds;
* ``still``: the robot stands still;
* ``privileged``: it reads the true poses every control step and drives away
  from the enemy, turning back towards the field's middle near the walls.

Per policy: contact steps per control step, contact onsets per step, and the
longest contact. Beside them the robots' speeds, measured in the
simulation: straight at full speed, the enemy's chasing arc (one wheel
forward) and a spin on the spot, for the robot, the paper's enemy and the
calibrated one (`mjsoccer.tasks.enemy.CalibratedEnemy`). ``--enemy
calibrated`` tests (and with ``--train-qr`` learns) against the calibrated
enemy instead of the paper's.

  python -m mjsoccer.studies.avoidance --run runs/default --trials 200
  python -m mjsoccer.studies.avoidance --train-qr runs/qr_300k --qr-steps 300000 --policies ""
  python -m mjsoccer.studies.avoidance --enemy calibrated --train-qr runs/qr_calibrated
"""

from __future__ import annotations

import math
import pathlib

import numpy as np

from mjsoccer import cli
from mjsoccer import paper
from mjsoccer import run_folder
from mjsoccer.learners import exploration
from mjsoccer.learners import qtable_io
from mjsoccer.rollout import greedy
from mjsoccer.studies import output
from mjsoccer.tasks import enemy as enemy_lib
from mjsoccer.tasks import model as names
from mjsoccer.tasks.batched import BatchedSoccerPhysics
from mjsoccer.tasks.batched_env import BatchedVectorEnv

SEED = 20260123
TIME_LIMIT_STEPS = 1000
MAX_HOLD_STEPS = 30
CONTROL_DT = 1 / 30
WALL_MARGIN = 0.35  # Within this of a wall the privileged avoider turns back in.


_ACTION_OF_SIGNS = np.array([[paper.action_from_signs(left, right) for right in (-1, 0, 1)]
                             for left in (-1, 0, 1)], np.int64)


def _actions(motors: np.ndarray) -> np.ndarray:
  """(N,) actions of (N, 2) wheel signs in {-1, 0, 1} (`paper.action_from_signs`)."""
  signs = np.rint(motors).astype(np.int64) + 1
  return _ACTION_OF_SIGNS[signs[:, 0], signs[:, 1]]


def privileged_actions(robot: np.ndarray, enemy: np.ndarray) -> np.ndarray:
  """(N,) actions of the avoider that reads the poses ((N, 3) x, y, yaw):
  away from the enemy, plus a pull back to the middle that grows near the
  walls; it spins when that way lies behind it, arcs when it is off by more
  than 15 degrees, and drives straight otherwise."""
  away = robot[:, :2] - enemy[:, :2]
  away /= np.maximum(np.linalg.norm(away, axis=1, keepdims=True), 1e-9)
  edge = np.abs(robot[:, :2]) - (names.FIELD_HALF_SIZE - WALL_MARGIN)
  inward = -np.sign(robot[:, :2]) * np.clip(edge / WALL_MARGIN, 0.0, None) * 2.0
  way = away + inward
  angle = np.arctan2(way[:, 1], way[:, 0]) - robot[:, 2]
  angle = np.arctan2(np.sin(angle), np.cos(angle))
  spin = np.where((angle > 0)[:, None], (-1, 1), (1, -1))
  behind = np.abs(angle) > math.radians(100)
  return _actions(np.where(behind[:, None], spin, enemy_lib.steer_towards(angle, 15.0)))


def _summary(outcomes) -> dict:
  steps = sum(o.steps for o in outcomes)
  contact = sum(o.collisions for o in outcomes)
  onsets = sum(o.collision_onsets for o in outcomes)
  lengths = [length for o in outcomes for length in o.contact_lengths]
  return dict(trials=len(outcomes), steps=steps,
              contact_steps_per_step=round(contact / steps, 4),
              onsets_per_step=round(onsets / steps, 5),
              trials_touched=sum(o.collisions > 0 for o in outcomes),
              longest_contact=max(lengths, default=0))


ENEMIES = ("paper", "calibrated")


def _run(policy: str, trials: int, num_envs: int, q: np.ndarray | None = None,
         enemy_mode: str = "paper") -> dict:
  env = BatchedVectorEnv("avoid", min(num_envs, trials), seed=[SEED, 1], enemy_mode=enemy_mode)
  rngs: list = [None] * env.num_envs

  def on_start(index, trial):
    rngs[index] = np.random.default_rng([SEED, trial, 2])

  def decide(all_states, decision, ids):
    if policy == "qr":
      return exploration.greedy_actions_by(
          q[decision[ids]], np.array([rngs[i].random() for i in ids.tolist()]))
    if policy == "random":
      return np.array([rngs[i].integers(paper.NUM_ACTIONS) for i in ids.tolist()], np.int64)
    if policy == "still":
      return np.full(ids.size, paper.STOP_ACTION, np.int64)
    poses = env.physics.poses()
    return privileged_actions(poses[names.ROBOT][ids], poses[names.ENEMY][ids])

  outcomes = greedy.run_common_trials(
      env, key="r", decide=decide, trials=trials, seed=SEED,
      max_hold_steps=1 if policy == "privileged" else MAX_HOLD_STEPS,
      time_limit_steps=TIME_LIMIT_STEPS, on_start=on_start)
  env.close()
  return _summary(outcomes)


def speeds(steps: int = 90) -> dict:
  """Each robot's speed (m/s) and turn rate (degrees/s) over the last third
  of ``steps`` control steps from rest: straight, one-wheel arc, spin; the
  paper's enemy (``enemy``) at full wheel commands, as its chase drives, and
  the calibrated one (``calibrated enemy``) at `enemy_lib.CALIBRATED_SPEED`
  of them."""
  rows = {}
  for enemy_name, scale in ((names.ENEMY, 1.0), ("calibrated enemy", enemy_lib.CALIBRATED_SPEED)):
    for motion, signs in (("straight", (1, 1)), ("arc", (0, 1)), ("spin", (-1, 1))):
      sims = BatchedSoccerPhysics("avoid", 1, nthread=1, enemy_mode="static")
      sims.place(np.array([0]), {names.ROBOT: np.array([[-0.5, -0.5, 0.0]]),
                                 names.ENEMY: np.array([[0.5, 0.5, math.pi]])})
      action = np.array([paper.action_from_signs(*signs)])
      track = []
      for _ in range(steps):
        sims.step(action, enemy_motors=scale * np.array([signs], float))
        track.append(sims.poses())
      window = track[2 * steps // 3:]
      seconds = (len(window) - 1) * CONTROL_DT
      for name, row in ((names.ROBOT, names.ROBOT), (names.ENEMY, enemy_name)):
        moved = float(np.linalg.norm(window[-1][name][0, :2] - window[0][name][0, :2]))
        yaw = np.unwrap([t[name][0, 2] for t in window])
        turned = float(yaw[-1] - yaw[0])
        rows.setdefault(row, {})[motion] = dict(
            speed_m_s=round(moved / seconds, 3),
            turn_deg_s=round(math.degrees(turned) / seconds, 1))
  return rows


FIXED_POLICIES = ("random", "still", "privileged")


def run(run_dir: str | None, trials: int, num_envs: int = 128,
        policies: tuple[str, ...] = FIXED_POLICIES, enemy_mode: str = "paper") -> dict:
  """The study's rows: each of the fixed ``policies``, each seed's Q^r of
  ``run_dir`` (if given), against ``enemy_mode``, and the speeds."""
  rows = {policy: _run(policy, trials, num_envs, enemy_mode=enemy_mode) for policy in policies}
  if run_dir is not None:
    tables = sorted(run_folder.qtables_dir(run_dir).glob("qr_seed*.npz"))
    if not tables:
      raise SystemExit(f"no qr_seed*.npz in {run_folder.qtables_dir(run_dir)}: give --run a "
                       "finished run folder (python -m mjsoccer.train --out ...)")
    for path in tables:
      q = qtable_io.load_qtable(path, expected_space="r").values
      rows[f"qr {path.stem.split('_')[-1]}"] = _run("qr", trials, num_envs, q, enemy_mode)
  return dict(trials=trials, time_limit_steps=TIME_LIMIT_STEPS, seed=SEED, enemy=enemy_mode,
              run=None if run_dir is None else str(pathlib.Path(run_dir)), policies=rows,
              speeds=speeds())


def train_qr(work: str, seeds: tuple[int, ...], overrides: dict) -> str:
  """Learns Q^r for ``seeds`` in run folder ``work`` with the default run's
  arguments and ``overrides`` (resumable); returns the folder."""
  from mjsoccer.training import config
  from mjsoccer.training import tables
  args = config.TrainArgs(out=work, seeds=seeds, **overrides)
  for seed in seeds:
    tables.train_table(args, "qr", seed)
  return work


def main(argv=None) -> int:
  parser = output.parser("avoidance", __doc__)
  parser.add_argument("--run", default=None,
                      help="a finished run folder whose Q^r tables (qtables/qr_seed*.npz) "
                           "are tested (default: none, the other policies only)")
  parser.add_argument("--trials", type=int, default=200, help="common trials per policy")
  parser.add_argument("--num-envs", type=int, default=128, help="simulations in the batch")
  parser.add_argument("--policies", type=cli.choice_list("policy", FIXED_POLICIES, allow_empty=True),
                      default=FIXED_POLICIES,
                      help="fixed policies to test beside the run's Q^r, comma list of: "
                           + ", ".join(FIXED_POLICIES) + " (empty: none)")
  parser.add_argument("--train-qr", default=None, metavar="FOLDER",
                      help="learn Q^r in this folder first (5 seeds, the default run's "
                           "arguments and --qr-steps, --collision-cost) and test those tables")
  parser.add_argument("--qr-steps", type=int, default=None,
                      help="with --train-qr: Q^r's budget (default: the run's, 100,000)")
  parser.add_argument("--collision-cost", default=None,
                      help="with --train-qr: what Q^r pays -1 for (step, onset, hold)")
  parser.add_argument("--enemy", choices=ENEMIES, default="paper",
                      help="the enemy tested against (and, with --train-qr, learned "
                           "against): " + ", ".join(ENEMIES))
  args = parser.parse_args(argv)
  if args.trials < 1:
    parser.error(f"--trials {args.trials} must be >= 1")
  run_dir = args.run
  if args.train_qr is not None:
    if args.run is not None:
      parser.error("give --run (tables already learned) or --train-qr (learn them), not both")
    overrides = {key: value for key, value in (("qr_steps", args.qr_steps),
                                               ("collision_cost", args.collision_cost))
                 if value is not None}
    overrides["enemy_mode"] = args.enemy
    try:
      run_dir = train_qr(args.train_qr, (0, 1, 2, 3, 4), overrides)
    except ValueError as error:
      parser.error(str(error))
  output.write(args.out, run(run_dir, args.trials, args.num_envs, args.policies, args.enemy))
  return 0


if __name__ == "__main__":
  raise SystemExit(main())
