"""How the enemy moves.

Every behaviour maps the ground-truth poses (the enemy is scripted, not a
learner, so it may read them) to wheel commands in [-1, 1]:

* `PaperEnemy`: section 5.2's enemy. At every decision (each
  `DECISION_STEPS` control steps) it flips a fair coin: heads, it moves at
  random for the decision; tails, it chases the robot while the robot is in
  its own 30 degree view, and moves at random otherwise.
* `StaticEnemy`: stands still.
* `Goalkeeper`: stays between the ball and the goal (the paper's future work).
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


@dataclasses.dataclass(frozen=True)
class Scene:
  """Ground-truth poses the enemy decides from (ball None when absent)."""
  enemy: Pose
  robot: Pose
  ball: Pose | None


def bearing(frm: Pose, to_xy: tuple[float, float]) -> float:
  """Angle (radians, left positive) of a point seen from a pose's heading."""
  x, y, yaw = frm
  angle = math.atan2(to_xy[1] - y, to_xy[0] - x) - yaw
  return math.atan2(math.sin(angle), math.cos(angle))


class EnemyBehaviour(Protocol):

  def reset(self, rng: np.random.Generator) -> None:
    ...

  def motors(self, scene: Scene, rng: np.random.Generator) -> tuple[float, float]:
    """(left, right) wheel commands in [-1, 1]."""


def _random_action_motors(rng: np.random.Generator) -> tuple[float, float]:
  left, right = actions.MOTOR_SIGNS[rng.integers(actions.NUM_ACTIONS)]
  return float(left), float(right)


def _steer_towards(angle: float, straight_deg: float) -> tuple[float, float]:
  """Forward, arcing toward `angle` (left positive) when off by more than straight_deg."""
  if abs(angle) <= math.radians(straight_deg):
    return 1.0, 1.0
  return (0.0, 1.0) if angle > 0 else (1.0, 0.0)


class PaperEnemy:
  """Random moves with probability 1/2, otherwise chases the robot it sees."""

  def __init__(self, chase_probability: float = CHASE_PROBABILITY,
               decision_steps: int = DECISION_STEPS):
    self._chase_probability = chase_probability
    self._decision_steps = decision_steps
    self._steps_left = 0
    self._chasing = False
    self._random_motors = (0.0, 0.0)

  def reset(self, rng: np.random.Generator) -> None:
    self._steps_left = 0

  def sees_robot(self, scene: Scene) -> bool:
    angle = bearing(scene.enemy, scene.robot[:2])
    return abs(angle) <= math.radians(ENEMY_VIEW_DEG) / 2

  def motors(self, scene: Scene, rng: np.random.Generator) -> tuple[float, float]:
    if self._steps_left <= 0:
      self._steps_left = self._decision_steps
      self._chasing = bool(rng.random() < self._chase_probability)
      self._random_motors = _random_action_motors(rng)
    self._steps_left -= 1
    if self._chasing and self.sees_robot(scene):
      return _steer_towards(bearing(scene.enemy, scene.robot[:2]), CHASE_STRAIGHT_DEG)
    return self._random_motors


class StaticEnemy:
  """An enemy that does not move."""

  def reset(self, rng: np.random.Generator) -> None:
    pass

  def motors(self, scene: Scene, rng: np.random.Generator) -> tuple[float, float]:
    return 0.0, 0.0


class Goalkeeper:
  """Stays on the line from the goal's centre to the ball, facing the ball."""

  def reset(self, rng: np.random.Generator) -> None:
    pass

  def guard_point(self, ball_xy: tuple[float, float]) -> tuple[float, float]:
    gx, gy = 0.0, names.GOAL_LINE_Y
    dx, dy = ball_xy[0] - gx, ball_xy[1] - gy
    norm = math.hypot(dx, dy) or 1.0
    x = gx + KEEPER_GUARD_DISTANCE * dx / norm
    y = gy + KEEPER_GUARD_DISTANCE * dy / norm
    limit = names.GOAL_HALF_WIDTH + names.ROBOT_HALF_WIDTH
    return float(np.clip(x, -limit, limit)), min(y, names.GOAL_LINE_Y - names.ROBOT_RADIUS)

  def motors(self, scene: Scene, rng: np.random.Generator) -> tuple[float, float]:
    ball = scene.ball[:2] if scene.ball is not None else (0.0, 0.0)
    target = self.guard_point(ball)
    distance = math.hypot(target[0] - scene.enemy[0], target[1] - scene.enemy[1])
    look = target if distance > KEEPER_ARRIVED else ball
    angle = bearing(scene.enemy, look)
    if abs(angle) > math.radians(KEEPER_TURN_IN_PLACE_DEG):
      return (-1.0, 1.0) if angle > 0 else (1.0, -1.0)
    if distance <= KEEPER_ARRIVED:
      return 0.0, 0.0
    return _steer_towards(angle, CHASE_STRAIGHT_DEG)


ENEMY_MODES = {"paper": PaperEnemy, "static": StaticEnemy, "goalkeeper": Goalkeeper}


def make_enemy(mode: str) -> EnemyBehaviour:
  if mode not in ENEMY_MODES:
    raise ValueError(f"unknown enemy mode {mode!r}; choose one of: "
                     f"{', '.join(ENEMY_MODES)}")
  return ENEMY_MODES[mode]()
