"""Initial placements of robot, ball and enemy for each trial.

`random_placement` draws non-overlapping poses anywhere on the field;
`random_placements` draws several, as arrays, for a batch of simulations.
With `mission_distance` set, it draws an "easy mission" ([8]): the ball within
that distance of the goal's centre and the robot behind the ball, facing it,
so the shot is short. The same distance also loosens the robot's start: the
farther the mission, the farther from the ball-goal line and the less
squarely it faces the ball, so that at about 2 m a mission is nearly a random
start. A curriculum raises the distance as the robot succeeds.
"""

from __future__ import annotations

import math

import numpy as np

from mjsoccer.tasks import model as names

Pose = tuple[float, float, float]

# Keep centres this far inside the walls.
ROBOT_MARGIN = names.ROBOT_RADIUS + 0.02
BALL_MARGIN = 0.08
# Minimum centre distances between objects at the start of a trial.
ROBOT_BALL_CLEARANCE = names.ROBOT_RADIUS + names.BALL_RADIUS + 0.05
ROBOT_ENEMY_CLEARANCE = 2 * names.ROBOT_RADIUS + 0.15
BALL_ENEMY_CLEARANCE = names.ROBOT_RADIUS + names.BALL_RADIUS + 0.05
# Easy missions: the robot stands behind the ball, facing it. Each of these
# grows linearly with the mission distance d (metres): value + slope * d.
MISSION_MIN_BALL_DISTANCE = 0.15
MISSION_ROBOT_BEHIND_MIN = 0.18
MISSION_ROBOT_BEHIND_SLOPE = 0.3  # Farthest robot-ball distance: 0.18 + 0.3 d.
MISSION_SIDE_NOISE = math.radians(20)  # Off the ball-goal line ...
MISSION_SIDE_NOISE_SLOPE = math.radians(70)  # ... up to 160 degrees at d = 2.
MISSION_YAW_NOISE = math.radians(10)  # Heading error from facing the ball ...
MISSION_YAW_NOISE_SLOPE = math.radians(40)  # ... up to 90 degrees at d = 2.
# Easy-mission balls lie within this angle of the goal's axis, in front of the mouth.
MISSION_MAX_ANGLE = math.radians(60)
MAX_TRIES = 10_000


def _uniform_xy(rng: np.random.Generator, margin: float) -> tuple[float, float]:
  half = names.FIELD_HALF_SIZE - margin
  x, y = rng.uniform(-half, half, size=2)
  return float(x), float(y)


def _far(a, b, clearance: float) -> bool:
  return math.hypot(a[0] - b[0], a[1] - b[1]) >= clearance


def _inside(xy, margin: float) -> bool:
  half = names.FIELD_HALF_SIZE - margin
  return abs(xy[0]) <= half and abs(xy[1]) <= half


def _mission_ball_and_robot(rng, distance: float):
  goal = (0.0, names.GOAL_LINE_Y)
  for _ in range(MAX_TRIES):
    radius = rng.uniform(MISSION_MIN_BALL_DISTANCE, max(distance, MISSION_MIN_BALL_DISTANCE))
    angle = -math.pi / 2 + rng.uniform(-MISSION_MAX_ANGLE, MISSION_MAX_ANGLE)
    ball = (goal[0] + radius * math.cos(angle), goal[1] + radius * math.sin(angle))
    behind = rng.uniform(MISSION_ROBOT_BEHIND_MIN,
                         MISSION_ROBOT_BEHIND_MIN + MISSION_ROBOT_BEHIND_SLOPE * distance)
    side_noise = min(MISSION_SIDE_NOISE + MISSION_SIDE_NOISE_SLOPE * distance, math.pi)
    yaw_noise = min(MISSION_YAW_NOISE + MISSION_YAW_NOISE_SLOPE * distance, math.pi)
    side = angle + rng.uniform(-side_noise, side_noise)
    robot_xy = (ball[0] + behind * math.cos(side), ball[1] + behind * math.sin(side))
    if not (_inside(ball, BALL_MARGIN) and _inside(robot_xy, ROBOT_MARGIN)):
      continue
    yaw = math.atan2(ball[1] - robot_xy[1], ball[0] - robot_xy[0])
    yaw += rng.uniform(-yaw_noise, yaw_noise)
    return (ball[0], ball[1], 0.0), (robot_xy[0], robot_xy[1], yaw)
  raise RuntimeError(f"no easy mission found at distance {distance}")


def random_placement(rng: np.random.Generator, *, with_ball: bool, with_enemy: bool,
                     mission_distance: float | None = None) -> dict[str, Pose]:
  """Non-overlapping poses for the objects present."""
  for _ in range(MAX_TRIES):
    poses: dict[str, Pose] = {}
    if with_ball and mission_distance is not None:
      poses[names.BALL], poses[names.ROBOT] = _mission_ball_and_robot(rng, mission_distance)
    else:
      poses[names.ROBOT] = (*_uniform_xy(rng, ROBOT_MARGIN), float(rng.uniform(-math.pi, math.pi)))
      if with_ball:
        ball = _uniform_xy(rng, BALL_MARGIN)
        if not _far(ball, poses[names.ROBOT], ROBOT_BALL_CLEARANCE):
          continue
        poses[names.BALL] = (*ball, 0.0)
    if with_enemy:
      enemy = _uniform_xy(rng, ROBOT_MARGIN)
      if not _far(enemy, poses[names.ROBOT], ROBOT_ENEMY_CLEARANCE):
        continue
      if with_ball and not _far(enemy, poses[names.BALL], BALL_ENEMY_CLEARANCE):
        continue
      poses[names.ENEMY] = (*enemy, float(rng.uniform(-math.pi, math.pi)))
    return poses
  raise RuntimeError("could not place the objects without overlap")


def random_placements(rng: np.random.Generator, count: int, *, with_ball: bool,
                      with_enemy: bool, mission_distance: float | None = None
                      ) -> dict[str, np.ndarray]:
  """`count` placements as {object: (count, 3) x, y, yaw}, for a batch's `place`.

  The same draws as `count` calls of `random_placement` in a row.
  """
  placements = [random_placement(rng, with_ball=with_ball, with_enemy=with_enemy,
                                 mission_distance=mission_distance) for _ in range(count)]
  objects = [names.ROBOT] + [names.BALL] * with_ball + [names.ENEMY] * with_enemy
  return {name: np.array([poses[name] for poses in placements], float).reshape(count, 3)
          for name in objects}
