"""How the enemy moves.

Every behaviour maps the ground-truth poses (the enemy is scripted, not a
learner, so it may read them) to wheel commands in [-1, 1]:

* `PaperEnemy`: section 5.2's enemy. At every decision (each
  `DECISION_STEPS` control steps) it flips a fair coin: heads, it moves at
  random for the decision; tails, it chases the robot while the robot is in
  its own 30 degree view, and moves at random otherwise.
* `CalibratedEnemy`: the paper's enemy at `CALIBRATED_SPEED` of the robot's
  wheel speed. The paper leaves the enemy's speed open; at the robot's own
  (the ``paper`` mode) the enemy pins the robot and contact steps run 3-20x
  the paper's collision rates. The calibrated speed brings the enemy-ignoring
  ``only_qg``'s contact steps per step, from easy missions, to the paper's
  0.0232 (measured in docs/results/coordination_readings.md).
* `StaticEnemy`: stands still.
* `Goalkeeper`: starts in its goal and stays between the ball and the goal
  (the paper's future work), going round the ball, never through it.

Each behaviour is written once, vectorised over N scenes (`BatchedPaperEnemy`,
`BatchedStaticEnemy`, `BatchedGoalkeeper`: per-scene state arrays). The scalar
classes the single environment uses are batches of one, or (`PaperEnemy`) the
same rule in plain floats, so both share every rule and every random draw.
The draws are the trial's own (`mjsoccer.trial_draws`): decision k of the
trial keyed ``key`` flips coin ``uniforms(key, k, COIN_STREAM)`` and takes the
random move ``integers(key, k, MOVE_STREAM, 9)``, whatever batch, slot or
neighbours the trial has.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Protocol

import numpy as np

from mjsoccer import paper
from mjsoccer import trial_draws
from mjsoccer.checks import check_choice
from mjsoccer.perception.pipeline import DEFAULT_HORIZONTAL_FOV_DEG
from mjsoccer.tasks import model as names

Pose = tuple[float, float, float]

ENEMY_VIEW_DEG = DEFAULT_HORIZONTAL_FOV_DEG  # The enemy's visual angle: the robot's camera's, the paper's.
CHASE_PROBABILITY = 0.5  # Section 5.2.
CALIBRATED_SPEED = 0.55  # `CalibratedEnemy`'s wheel commands: this fraction of full.
DECISION_STEPS = 15  # 0.5 s at the 1/30 s control period.
# Chasing: drive straight when the robot is this close to dead ahead, else arc.
CHASE_STRAIGHT_DEG = 5.0
# Goalkeeper: guard this far from the goal's centre, towards the ball, but no
# nearer the ball than KEEPER_BALL_CLEARANCE (centre to centre, metres: its
# front just clear of the ball). Off the ball's goal side, a way that would pass
# the ball nearer than KEEPER_PASS_CLEARANCE goes round it instead, by waypoints
# KEEPER_DETOUR_STEP_DEG further round a circle of KEEPER_DETOUR_RADIUS.
# Within KEEPER_HOLD of its guard point it faces the ball, and drives at it
# (pushes it back out) when the ball is within KEEPER_PUSH_DISTANCE.
KEEPER_GUARD_DISTANCE = 0.25
KEEPER_BALL_CLEARANCE = names.BALL_RADIUS + names.ROBOT_HALF_LENGTH + 0.02
KEEPER_PASS_CLEARANCE = 0.17  # > ROBOT_RADIUS + BALL_RADIUS = 0.158: no touch
KEEPER_DETOUR_RADIUS = 0.24
KEEPER_DETOUR_STEP_DEG = 45.0
KEEPER_GOAL_SIDE_DEG = 22.5
KEEPER_HOLD = 0.08
KEEPER_PUSH_DISTANCE = KEEPER_BALL_CLEARANCE + 0.02
KEEPER_START_CLEARANCE = 2 * names.ROBOT_RADIUS + 0.02  # No overlap with the robot.
KEEPER_START_POINTS = 23  # Start candidates along the keeper's goal line.
KEEPER_TURN_IN_PLACE_DEG = 25.0

_STRAIGHT = (1.0, 1.0)
_ARC_LEFT = (0.0, 1.0)
_ARC_RIGHT = (1.0, 0.0)
_SPIN_LEFT = (-1.0, 1.0)
_SPIN_RIGHT = (1.0, -1.0)


@dataclasses.dataclass(frozen=True)
class Scene:
  """Ground-truth poses the enemy decides from (ball None when absent)."""
  enemy: Pose
  robot: Pose
  ball: Pose | None


@dataclasses.dataclass(frozen=True)
class Scenes:
  """N scenes: (N, 3) arrays of (x, y, yaw) poses (ball None when absent)."""
  enemy: np.ndarray
  robot: np.ndarray
  ball: np.ndarray | None

  @classmethod
  def of(cls, scene: Scene) -> "Scenes":
    """One scene as a batch of one."""
    ball = None if scene.ball is None else np.array([scene.ball], float)
    return cls(enemy=np.array([scene.enemy], float), robot=np.array([scene.robot], float),
               ball=ball)


def bearing(frm: Pose, to_xy: tuple[float, float]) -> float:
  """Angle (radians, left positive) of a point seen from a pose's heading."""
  return float(bearings(np.array([frm], float), np.array([to_xy], float))[0])


def bearings(frm: np.ndarray, to_xy: np.ndarray) -> np.ndarray:
  """`bearing` of N points (N, 2) from N poses (N, 3): (N,) radians in [-pi, pi]."""
  angle = np.arctan2(to_xy[:, 1] - frm[:, 1], to_xy[:, 0] - frm[:, 0]) - frm[:, 2]
  return np.arctan2(np.sin(angle), np.cos(angle))


def steer_towards(angle: np.ndarray, straight_deg: float) -> np.ndarray:
  """(N, 2) motors: forward, arcing toward `angle` (left positive) when off by
  more than straight_deg."""
  arc = np.where((angle > 0)[:, None], _ARC_LEFT, _ARC_RIGHT)
  return np.where((np.abs(angle) <= math.radians(straight_deg))[:, None], _STRAIGHT, arc)


def decision_draws(keys, decisions) -> tuple[np.ndarray, np.ndarray]:
  """The draws of decision number ``decisions[i]`` of the trials keyed
  ``keys[i]``: coins in [0, 1) and random actions in [0, 9)."""
  return (trial_draws.uniforms(keys, decisions, trial_draws.COIN_STREAM),
          trial_draws.integers(keys, decisions, trial_draws.MOVE_STREAM, paper.NUM_ACTIONS))


class BatchedEnemyBehaviour(Protocol):
  """An enemy behaviour for N scenes at once."""

  def reset(self, ids: np.ndarray, keys: np.ndarray) -> None:
    """Starts new trials in scenes `ids`, keyed `keys` (`mjsoccer.trial_draws`)."""

  def motors(self, scenes: Scenes, active: np.ndarray | None = None) -> np.ndarray:
    """(N, 2) float (left, right) wheel commands in [-1, 1]; one control step
    of the ``active`` scenes ((N,) bool, None: all): the others' behaviour
    stands still, as their physics does."""

  def get_state(self) -> dict[str, np.ndarray]:
    """Copies of the per-scene state arrays."""

  def set_state(self, state: dict[str, np.ndarray]) -> None:
    """Restores what `get_state` returned."""


class _Stateless:
  """State handling of the behaviours that keep none."""

  def __init__(self, num_envs: int):
    self.num_envs = num_envs

  def reset(self, ids: np.ndarray, keys: np.ndarray) -> None:
    pass

  def get_state(self) -> dict[str, np.ndarray]:
    return {}

  def set_state(self, state: dict[str, np.ndarray]) -> None:
    pass


class BatchedPaperEnemy:
  """`PaperEnemy` for N scenes: random moves with probability 1/2, otherwise
  chases the robot it sees."""

  def __init__(self, num_envs: int, chase_probability: float = CHASE_PROBABILITY,
               decision_steps: int = DECISION_STEPS, speed: float = 1.0):
    _check_speed(speed)
    self.num_envs = num_envs
    self._speed = speed
    self._chase_probability = chase_probability
    self._decision_steps = decision_steps
    self._steps_left = np.zeros(num_envs, np.int64)
    self._chasing = np.zeros(num_envs, bool)
    self._random_motors = np.zeros((num_envs, 2))
    self._decisions = trial_draws.TrialCounters(num_envs)  # Each scene's trial's decisions.

  def reset(self, ids: np.ndarray, keys: np.ndarray) -> None:
    self._steps_left[ids] = 0
    self._decisions.reset(ids, keys)

  def sees_robot(self, scenes: Scenes) -> np.ndarray:
    """(N,) bool: the robot's centre is within the enemy's view."""
    angle = bearings(scenes.enemy, scenes.robot[:, :2])
    return np.abs(angle) <= math.radians(ENEMY_VIEW_DEG) / 2

  def motors(self, scenes: Scenes, active: np.ndarray | None = None) -> np.ndarray:
    stepping = np.ones(self.num_envs, bool) if active is None else active
    deciding = np.flatnonzero((self._steps_left <= 0) & stepping)
    if deciding.size:
      coins, random_actions = decision_draws(*self._decisions.next(deciding))
      self._steps_left[deciding] = self._decision_steps
      self._chasing[deciding] = coins < self._chase_probability
      self._random_motors[deciding] = paper.MOTOR_SIGNS[random_actions]
    self._steps_left -= stepping
    angle = bearings(scenes.enemy, scenes.robot[:, :2])
    chase = self._chasing & (np.abs(angle) <= math.radians(ENEMY_VIEW_DEG) / 2)
    motors = np.where(chase[:, None], steer_towards(angle, CHASE_STRAIGHT_DEG),
                      self._random_motors)
    return self._speed * motors  # Exact at speed 1.

  def get_state(self) -> dict[str, np.ndarray]:
    return dict(steps_left=self._steps_left.copy(), chasing=self._chasing.copy(),
                random_motors=self._random_motors.copy(), keys=self._decisions.keys.copy(),
                decisions=self._decisions.counts.copy())

  def set_state(self, state: dict[str, np.ndarray]) -> None:
    arrays = {"steps_left": self._steps_left, "chasing": self._chasing,
              "random_motors": self._random_motors, "keys": self._decisions.keys,
              "decisions": self._decisions.counts}
    for name, array in arrays.items():
      if name not in state:
        raise ValueError(f"the enemy's state lacks {name!r}: it was saved by an older "
                         "mjsoccer, whose enemy drew from one stream per batch; start the "
                         "run afresh in a new folder")
      array[:] = state[name]


class BatchedStaticEnemy(_Stateless):
  """`StaticEnemy` for N scenes."""

  def motors(self, scenes: Scenes, active: np.ndarray | None = None) -> np.ndarray:
    return np.zeros((self.num_envs, 2))


_GOAL_CENTRE = np.array([0.0, names.GOAL_LINE_Y])
_KEEPER_X_LIMIT = names.GOAL_HALF_WIDTH + names.ROBOT_HALF_WIDTH  # Across the goal mouth.
_KEEPER_LINE_Y = names.GOAL_LINE_Y - names.ROBOT_RADIUS  # The keeper's goal line, in the field.


def guard_points(ball_xy: np.ndarray) -> np.ndarray:
  """(N, 2) goalkeeper targets: on the line from the goal's centre to each ball,
  KEEPER_GUARD_DISTANCE from the centre or KEEPER_BALL_CLEARANCE short of the
  ball, whichever is nearer the goal, inside the field."""
  offset = ball_xy - _GOAL_CENTRE
  norm = np.hypot(offset[:, 0], offset[:, 1])
  norm = np.where(norm == 0, 1.0, norm)
  depth = np.clip(np.minimum(KEEPER_GUARD_DISTANCE, norm - KEEPER_BALL_CLEARANCE), 0.0, None)
  point = _GOAL_CENTRE + depth[:, None] * offset / norm[:, None]
  return np.stack([np.clip(point[:, 0], -_KEEPER_X_LIMIT, _KEEPER_X_LIMIT),
                   np.minimum(point[:, 1], _KEEPER_LINE_Y)], axis=1)


def distances_to_segments(points: np.ndarray, starts: np.ndarray, ends: np.ndarray) -> np.ndarray:
  """(N,) distance from each point (N, 2) to the segment from start to end."""
  span = ends - starts
  length2 = np.maximum(np.sum(span * span, axis=1), 1e-12)
  t = np.clip(np.sum((points - starts) * span, axis=1) / length2, 0.0, 1.0)
  nearest = starts + t[:, None] * span
  return np.hypot(*(points - nearest).T)


def _unit(vectors: np.ndarray) -> np.ndarray:
  return vectors / np.maximum(np.hypot(*vectors.T), 1e-9)[:, None]


def keeper_targets(keeper_xy: np.ndarray, ball_xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
  """Where each of N goalkeepers heads now, (N, 2), and whether it is on its
  ball's goal side, (N,) bool.

  A keeper on the goal side (within KEEPER_GOAL_SIDE_DEG of the line from the
  ball to the goal's centre, seen from the ball) heads for its guard point.
  Elsewhere it heads there straight while the way passes the ball no nearer
  than KEEPER_PASS_CLEARANCE, and otherwise for the next waypoint round the
  ball on its own side: it never pushes the ball towards its own goal on the
  way.
  """
  guard = guard_points(ball_xy)
  away = _unit(ball_xy - _GOAL_CENTRE)  # The ball's frame: from the goal through the ball ...
  across = np.stack([-away[:, 1], away[:, 0]], axis=1)  # ... and to its left.
  rel = keeper_xy - ball_xy
  around = np.arctan2(np.sum(rel * across, axis=1), np.sum(rel * away, axis=1))
  goal_side = np.abs(around) >= math.pi - math.radians(KEEPER_GOAL_SIDE_DEG)
  # The guard point may lie within the pass clearance: judge the way to the
  # point on the same ray from the ball just outside it.
  ray = guard - ball_xy
  reach = np.maximum(np.hypot(*ray.T), KEEPER_PASS_CLEARANCE + 0.01)
  beyond = ball_xy + _unit(ray) * reach[:, None]
  blocked = ~goal_side & (distances_to_segments(ball_xy, keeper_xy, beyond)
                          < KEEPER_PASS_CLEARANCE)
  step = math.radians(KEEPER_DETOUR_STEP_DEG)
  onward = np.where(around >= 0, np.minimum(around + step, math.pi),
                    np.maximum(around - step, -math.pi))
  waypoint = ball_xy + KEEPER_DETOUR_RADIUS * (np.cos(onward)[:, None] * away
                                               + np.sin(onward)[:, None] * across)
  return np.where(blocked[:, None], waypoint, guard), goal_side


class BatchedGoalkeeper(_Stateless):
  """`Goalkeeper` for N scenes."""

  def motors(self, scenes: Scenes, active: np.ndarray | None = None) -> np.ndarray:
    keeper = scenes.enemy[:, :2]
    ball = np.zeros_like(keeper) if scenes.ball is None else scenes.ball[:, :2]
    target, goal_side = keeper_targets(keeper, ball)
    distance = np.hypot(*(target - keeper).T)
    holding = goal_side & (distance <= KEEPER_HOLD)
    to_ball = bearings(scenes.enemy, ball)
    ball_distance = np.hypot(*(ball - keeper).T)
    angle = np.where(holding, to_ball, bearings(scenes.enemy, target))
    # Holding: face the ball, and push it back out when it comes within reach.
    push = holding & (ball_distance <= KEEPER_PUSH_DISTANCE)
    hold = np.where(push[:, None], _STRAIGHT, 0.0)
    motors = np.where(holding[:, None], hold, steer_towards(angle, CHASE_STRAIGHT_DEG))
    spin = np.where((angle > 0)[:, None], _SPIN_LEFT, _SPIN_RIGHT)
    turn = np.abs(angle) > math.radians(KEEPER_TURN_IN_PLACE_DEG)
    # A turn in place this near the ball would sweep it with a corner: hold still.
    cramped = holding & (ball_distance < KEEPER_PASS_CLEARANCE)
    return np.where(turn[:, None], np.where(cramped[:, None], 0.0, spin), motors)


def keeper_start(poses: dict[str, Pose]) -> dict[str, Pose]:
  """A goalkeeper's start: in its goal, facing the ball, on its guard point or
  else the nearest point of its goal line (KEEPER_START_POINTS) that overlaps
  neither robot nor ball; the drawn pose when none is free."""
  if names.ENEMY not in poses or names.BALL not in poses:
    return poses
  ball, robot = np.array(poses[names.BALL][:2]), np.array(poses[names.ROBOT][:2])
  guard = guard_points(ball[None])[0]
  line = np.stack([np.linspace(-_KEEPER_X_LIMIT, _KEEPER_X_LIMIT, KEEPER_START_POINTS),
                   np.full(KEEPER_START_POINTS, _KEEPER_LINE_Y)], axis=1)
  line = line[np.argsort(np.hypot(*(line - guard).T), kind="stable")]
  for x, y in np.concatenate([guard[None], line]):
    if (math.hypot(robot[0] - x, robot[1] - y) >= KEEPER_START_CLEARANCE
        and math.hypot(ball[0] - x, ball[1] - y) >= KEEPER_BALL_CLEARANCE):
      yaw = math.atan2(ball[1] - y, ball[0] - x)
      return poses | {names.ENEMY: (float(x), float(y), yaw)}
  return poses


def start_poses(mode: str, poses: dict[str, Pose]) -> dict[str, Pose]:
  """A drawn placement as the enemy of `mode` starts it (only the goalkeeper
  moves its own start: into its goal)."""
  return keeper_start(poses) if mode == "goalkeeper" else poses


class EnemyBehaviour(Protocol):

  def reset(self, key: int) -> None:
    """Starts a new trial keyed ``key`` (`mjsoccer.trial_draws`)."""

  def motors(self, scene: Scene) -> tuple[float, float]:
    """(left, right) wheel commands in [-1, 1]."""


_ONE = np.zeros(1, np.int64)


class _OneScene:
  """A batched behaviour run as a batch of one, for the single environment."""

  def __init__(self, batch: BatchedEnemyBehaviour):
    self._batch = batch

  def reset(self, key: int) -> None:
    self._batch.reset(_ONE, np.array([key], np.int64))

  def motors(self, scene: Scene) -> tuple[float, float]:
    left, right = self._batch.motors(Scenes.of(scene))[0]
    return float(left), float(right)


class PaperEnemy:
  """Random moves with probability 1/2, otherwise chases the robot it sees.

  `BatchedPaperEnemy`'s rules and draws for one scene, in plain floats (the
  rendered env calls it every control step); a test holds the two equal.
  """

  def __init__(self, chase_probability: float = CHASE_PROBABILITY,
               decision_steps: int = DECISION_STEPS, speed: float = 1.0):
    _check_speed(speed)
    self._speed = speed
    self._chase_probability = chase_probability
    self._decision_steps = decision_steps
    self._steps_left = 0
    self._chasing = False
    self._random_motors = (0.0, 0.0)
    self._key = 0
    self._decisions = 0

  def reset(self, key: int) -> None:
    self._steps_left = 0
    self._key = int(key)
    self._decisions = 0

  def sees_robot(self, scene: Scene) -> bool:
    return abs(_bearing(scene.enemy, scene.robot)) <= math.radians(ENEMY_VIEW_DEG) / 2

  def motors(self, scene: Scene) -> tuple[float, float]:
    left, right = self._full_speed_motors(scene)
    return left * self._speed, right * self._speed

  def _full_speed_motors(self, scene: Scene) -> tuple[float, float]:
    if self._steps_left <= 0:
      coins, random_actions = decision_draws([self._key], [self._decisions])  # The batch's.
      self._decisions += 1
      self._steps_left = self._decision_steps
      self._chasing = bool(coins[0] < self._chase_probability)
      self._random_motors = tuple(float(v) for v in paper.MOTOR_SIGNS[random_actions[0]])
    self._steps_left -= 1
    if not self._chasing:
      return self._random_motors
    angle = _bearing(scene.enemy, scene.robot)
    if abs(angle) > math.radians(ENEMY_VIEW_DEG) / 2:
      return self._random_motors
    if abs(angle) <= math.radians(CHASE_STRAIGHT_DEG):
      return _STRAIGHT
    return _ARC_LEFT if angle > 0 else _ARC_RIGHT


def _bearing(frm: Pose, to: Pose) -> float:
  """`bearings` of one point in plain floats."""
  angle = math.atan2(to[1] - frm[1], to[0] - frm[0]) - frm[2]
  return math.atan2(math.sin(angle), math.cos(angle))


def _check_speed(speed: float) -> None:
  if not (math.isfinite(speed) and 0 < speed <= 1):
    raise ValueError(f"enemy speed={speed} must be a fraction of full wheel speed in (0, 1]")


class CalibratedEnemy(PaperEnemy):
  """`PaperEnemy` at `CALIBRATED_SPEED` of the robot's wheel speed."""

  def __init__(self):
    super().__init__(speed=CALIBRATED_SPEED)


class BatchedCalibratedEnemy(BatchedPaperEnemy):
  """`CalibratedEnemy` for N scenes."""

  def __init__(self, num_envs: int):
    super().__init__(num_envs, speed=CALIBRATED_SPEED)


class StaticEnemy(_OneScene):
  """An enemy that does not move."""

  def __init__(self):
    super().__init__(BatchedStaticEnemy(1))


class Goalkeeper(_OneScene):
  """Starts in its goal and stays on the line from the goal's centre to the ball,
  facing it; goes round the ball, never through it; pushes it back out."""

  def __init__(self):
    super().__init__(BatchedGoalkeeper(1))

  def guard_point(self, ball_xy: tuple[float, float]) -> tuple[float, float]:
    x, y = guard_points(np.array([ball_xy], float))[0]
    return float(x), float(y)


ENEMY_MODES = {"paper": PaperEnemy, "calibrated": CalibratedEnemy, "static": StaticEnemy,
               "goalkeeper": Goalkeeper}
BATCHED_ENEMY_MODES = {"paper": BatchedPaperEnemy, "calibrated": BatchedCalibratedEnemy,
                       "static": BatchedStaticEnemy, "goalkeeper": BatchedGoalkeeper}


def _check_mode(mode: str) -> None:
  check_choice("enemy mode", mode, ENEMY_MODES)


def make_enemy(mode: str) -> EnemyBehaviour:
  _check_mode(mode)
  return ENEMY_MODES[mode]()


def make_batched_enemy(mode: str, num_envs: int) -> BatchedEnemyBehaviour:
  """The behaviour `mode` for `num_envs` scenes."""
  _check_mode(mode)
  return BATCHED_ENEMY_MODES[mode](num_envs)
