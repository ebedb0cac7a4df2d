"""How the enemy moves.

Every behaviour maps the ground-truth poses (the enemy is scripted, not a
learner, so it may read them) to wheel commands in [-1, 1]:

* `PaperEnemy`: section 5.2's enemy. At every decision (each
  `DECISION_STEPS` control steps) it flips a fair coin: heads, it moves at
  random for the decision; tails, it chases the robot while the robot is in
  its own 30 degree view, and moves at random otherwise.
* `StaticEnemy`: stands still.
* `Goalkeeper`: stays between the ball and the goal (the paper's future work).

Each behaviour is written once, vectorised over N scenes (`BatchedPaperEnemy`,
`BatchedStaticEnemy`, `BatchedGoalkeeper`: per-scene state arrays, one
generator for the batch). The scalar classes the single environment uses are
batches of one, so both share every rule and every random draw: a decision
draws ``rng.random(k)`` (the coins) then ``rng.integers(9, size=k)`` (the
random moves) for the k scenes deciding at that step, in scene order.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Protocol

import numpy as np

from mjsoccer.tasks import actions
from mjsoccer.tasks import model as names

Pose = tuple[float, float, float]

ENEMY_VIEW_DEG = 30.0  # The enemy's visual angle, the same camera as the robot's.
CHASE_PROBABILITY = 0.5  # Section 5.2.
DECISION_STEPS = 15  # 0.5 s at the 1/30 s control period.
# Chasing: drive straight when the robot is this close to dead ahead, else arc.
CHASE_STRAIGHT_DEG = 5.0
# Goalkeeper: guard this far in front of the goal line, on the ball's side.
KEEPER_GUARD_DISTANCE = 0.25
KEEPER_ARRIVED = 0.04  # metres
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


def draw_decisions(rng: np.random.Generator, count: int) -> tuple[np.ndarray, np.ndarray]:
  """The random draws of `count` decisions: coins in [0, 1) and random actions."""
  return rng.random(count), rng.integers(actions.NUM_ACTIONS, size=count)


class BatchedEnemyBehaviour(Protocol):
  """An enemy behaviour for N scenes at once."""

  def reset(self, ids: np.ndarray | None = None) -> None:
    """Starts new trials in scenes `ids` (None: all)."""

  def motors(self, scenes: Scenes, rng: np.random.Generator) -> np.ndarray:
    """(N, 2) float (left, right) wheel commands in [-1, 1]; one control step."""

  def get_state(self) -> dict[str, np.ndarray]:
    """Copies of the per-scene state arrays."""

  def set_state(self, state: dict[str, np.ndarray]) -> None:
    """Restores what `get_state` returned."""


class _Stateless:
  """State handling of the behaviours that keep none."""

  def __init__(self, num_envs: int):
    self.num_envs = num_envs

  def reset(self, ids: np.ndarray | None = None) -> None:
    pass

  def get_state(self) -> dict[str, np.ndarray]:
    return {}

  def set_state(self, state: dict[str, np.ndarray]) -> None:
    pass


class BatchedPaperEnemy:
  """`PaperEnemy` for N scenes: random moves with probability 1/2, otherwise
  chases the robot it sees."""

  def __init__(self, num_envs: int, chase_probability: float = CHASE_PROBABILITY,
               decision_steps: int = DECISION_STEPS):
    self.num_envs = num_envs
    self._chase_probability = chase_probability
    self._decision_steps = decision_steps
    self._steps_left = np.zeros(num_envs, np.int64)
    self._chasing = np.zeros(num_envs, bool)
    self._random_motors = np.zeros((num_envs, 2))

  def reset(self, ids: np.ndarray | None = None) -> None:
    self._steps_left[slice(None) if ids is None else ids] = 0

  def sees_robot(self, scenes: Scenes) -> np.ndarray:
    """(N,) bool: the robot's centre is within the enemy's view."""
    angle = bearings(scenes.enemy, scenes.robot[:, :2])
    return np.abs(angle) <= math.radians(ENEMY_VIEW_DEG) / 2

  def motors(self, scenes: Scenes, rng: np.random.Generator) -> np.ndarray:
    deciding = np.flatnonzero(self._steps_left <= 0)
    if deciding.size:
      coins, random_actions = draw_decisions(rng, deciding.size)
      self._steps_left[deciding] = self._decision_steps
      self._chasing[deciding] = coins < self._chase_probability
      self._random_motors[deciding] = actions.MOTOR_SIGNS[random_actions]
    self._steps_left -= 1
    angle = bearings(scenes.enemy, scenes.robot[:, :2])
    chase = self._chasing & (np.abs(angle) <= math.radians(ENEMY_VIEW_DEG) / 2)
    return np.where(chase[:, None], steer_towards(angle, CHASE_STRAIGHT_DEG),
                    self._random_motors)

  def get_state(self) -> dict[str, np.ndarray]:
    return dict(steps_left=self._steps_left.copy(), chasing=self._chasing.copy(),
                random_motors=self._random_motors.copy())

  def set_state(self, state: dict[str, np.ndarray]) -> None:
    self._steps_left[:] = state["steps_left"]
    self._chasing[:] = state["chasing"]
    self._random_motors[:] = state["random_motors"]


class BatchedStaticEnemy(_Stateless):
  """`StaticEnemy` for N scenes."""

  def motors(self, scenes: Scenes, rng: np.random.Generator) -> np.ndarray:
    return np.zeros((self.num_envs, 2))


def guard_points(ball_xy: np.ndarray) -> np.ndarray:
  """(N, 2) goalkeeper targets: on the line from the goal's centre to each ball."""
  goal = np.array([0.0, names.GOAL_LINE_Y])
  offset = ball_xy - goal
  norm = np.hypot(offset[:, 0], offset[:, 1])
  norm = np.where(norm == 0, 1.0, norm)
  point = goal + KEEPER_GUARD_DISTANCE * offset / norm[:, None]
  limit = names.GOAL_HALF_WIDTH + names.ROBOT_HALF_WIDTH
  return np.stack([np.clip(point[:, 0], -limit, limit),
                   np.minimum(point[:, 1], names.GOAL_LINE_Y - names.ROBOT_RADIUS)], axis=1)


class BatchedGoalkeeper(_Stateless):
  """`Goalkeeper` for N scenes."""

  def motors(self, scenes: Scenes, rng: np.random.Generator) -> np.ndarray:
    enemy_xy = scenes.enemy[:, :2]
    ball = np.zeros_like(enemy_xy) if scenes.ball is None else scenes.ball[:, :2]
    target = guard_points(ball)
    distance = np.hypot(target[:, 0] - enemy_xy[:, 0], target[:, 1] - enemy_xy[:, 1])
    arrived = distance <= KEEPER_ARRIVED
    angle = bearings(scenes.enemy, np.where(arrived[:, None], ball, target))
    motors = np.where(arrived[:, None], 0.0, steer_towards(angle, CHASE_STRAIGHT_DEG))
    spin = np.where((angle > 0)[:, None], _SPIN_LEFT, _SPIN_RIGHT)
    turn = np.abs(angle) > math.radians(KEEPER_TURN_IN_PLACE_DEG)
    return np.where(turn[:, None], spin, motors)


class EnemyBehaviour(Protocol):

  def reset(self, rng: np.random.Generator) -> None:
    ...

  def motors(self, scene: Scene, rng: np.random.Generator) -> tuple[float, float]:
    """(left, right) wheel commands in [-1, 1]."""


class _OneScene:
  """A batched behaviour run as a batch of one, for the single environment."""

  def __init__(self, batch: BatchedEnemyBehaviour):
    self._batch = batch

  def reset(self, rng: np.random.Generator) -> None:
    self._batch.reset()

  def motors(self, scene: Scene, rng: np.random.Generator) -> tuple[float, float]:
    left, right = self._batch.motors(Scenes.of(scene), rng)[0]
    return float(left), float(right)


class PaperEnemy(_OneScene):
  """Random moves with probability 1/2, otherwise chases the robot it sees."""

  def __init__(self, chase_probability: float = CHASE_PROBABILITY,
               decision_steps: int = DECISION_STEPS):
    super().__init__(BatchedPaperEnemy(1, chase_probability, decision_steps))

  def sees_robot(self, scene: Scene) -> bool:
    return bool(self._batch.sees_robot(Scenes.of(scene))[0])


class StaticEnemy(_OneScene):
  """An enemy that does not move."""

  def __init__(self):
    super().__init__(BatchedStaticEnemy(1))


class Goalkeeper(_OneScene):
  """Stays on the line from the goal's centre to the ball, facing the ball."""

  def __init__(self):
    super().__init__(BatchedGoalkeeper(1))

  def guard_point(self, ball_xy: tuple[float, float]) -> tuple[float, float]:
    x, y = guard_points(np.array([ball_xy], float))[0]
    return float(x), float(y)


ENEMY_MODES = {"paper": PaperEnemy, "static": StaticEnemy, "goalkeeper": Goalkeeper}
BATCHED_ENEMY_MODES = {"paper": BatchedPaperEnemy, "static": BatchedStaticEnemy,
                       "goalkeeper": BatchedGoalkeeper}


def _check_mode(mode: str) -> None:
  if mode not in ENEMY_MODES:
    raise ValueError(f"unknown enemy mode {mode!r}; choose one of: "
                     f"{', '.join(ENEMY_MODES)}")


def make_enemy(mode: str) -> EnemyBehaviour:
  _check_mode(mode)
  return ENEMY_MODES[mode]()


def make_batched_enemy(mode: str, num_envs: int) -> BatchedEnemyBehaviour:
  """The behaviour `mode` for `num_envs` scenes."""
  _check_mode(mode)
  return BATCHED_ENEMY_MODES[mode](num_envs)
