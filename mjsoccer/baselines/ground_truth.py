"""A controller that reads the true poses: what the task allows at all.

It ignores the camera and the enemy. Each control step it picks one of the
nine discrete actions (`mjsoccer.paper`) from the robot's and the
ball's true poses. The robot's front is a flat bumper, and a ball it hits
rolls away along the robot's heading, faster than the robot drives, until a
wall stops it; so a shot is one kick, and the controller lines the kick up:

1. shot: toward a point inside the goal mouth, or, where the robot cannot
   stand behind the ball for that (a ball by a wall), the nearest direction in
   which it can;
2. round the ball: from beside or in front of the ball the robot drives
   tangent to a circle of `ORBIT_RADIUS` round it, toward its back;
3. approach: from behind, it pursues a point on the shot line just ahead of
   itself, held back at the *stand point* (`STAND_DISTANCE` behind the ball)
   while it is off the line, so that it joins the line behind the ball;
4. kick: on the line behind the ball, it drives along the shot.

Near a wall it drives only along it, never into it. It is memoryless: the
action is a function of the two poses only. From random starts in ``shoot``
it scores about three trials in four; most misses start with the ball by a
wall, where no kick but one along the wall fits, and the ball rolls into a
corner, from which no robot can get it out.
"""

from __future__ import annotations

import math

from mjsoccer import paper
from mjsoccer.tasks import model as names

Pose = tuple[float, float, float]

# Aim this far past the goal line, and at most this far off the goal's centre.
AIM_DEPTH = 0.12
AIM_MAX_OFFSET = 0.05
# The stand point: robot centre this far behind the ball centre (touching at
# ROBOT_HALF_LENGTH + BALL_RADIUS = 0.13), its footprint, facing along the
# shot, at least STAND_MARGIN inside the walls. Shots are turned off the goal
# in SHOT_TURN_STEP steps until it is.
STAND_DISTANCE = 0.2
STAND_MARGIN = 0.02
SHOT_TURN_STEP = math.radians(5)
SHOT_TURNS = tuple(sign * i * SHOT_TURN_STEP for i in range(37) for sign in (1, -1))
# Kick: with its centre less than KICK_LATERAL off the shot line and less
# than KICK_RANGE behind the ball, the robot heads along the shot, turned back
# toward the line by KICK_STEERING radians per metre off it.
KICK_LATERAL = 0.03
KICK_RANGE = STAND_DISTANCE + 0.15
KICK_STEERING = 2.0
# Round the ball: a robot more than ORBIT_FROM off the line behind the ball
# heads tangent to a circle of ORBIT_RADIUS round it (its front corner,
# ROBOT_RADIUS 0.128 m, plus the ball plus clearance); inside the circle it
# turns outward by OUTWARD_GAIN per metre.
ORBIT_FROM = math.radians(60)
ORBIT_RADIUS = 0.25
OUTWARD_GAIN = math.radians(300)
# Approach: the robot steers at a point on the shot line LOOKAHEAD ahead of
# it, held back to the stand point while it is more than KICK_LATERAL +
# LATERAL_SCALE off the line.
LOOKAHEAD = 0.1
LATERAL_SCALE = 0.05
# Within this distance of a wall (robot centre), no driving into it.
WALL_NEAR = 0.12
# Heading error above which the robot spins in place, and above which it arcs
# (one wheel stopped); below it drives straight.
SPIN_ABOVE = math.radians(45)
ARC_ABOVE = math.radians(3)


def _wrap(angle: float) -> float:
  return math.atan2(math.sin(angle), math.cos(angle))


def _direction(frm, to) -> float:
  return math.atan2(to[1] - frm[1], to[0] - frm[0])


def aim_point(ball_xy) -> tuple[float, float]:
  """Where in the goal the ball is sent."""
  offset = max(-AIM_MAX_OFFSET, min(AIM_MAX_OFFSET, ball_xy[0]))
  return offset, names.GOAL_LINE_Y + AIM_DEPTH


def _fits(x: float, y: float, yaw: float) -> bool:
  """Whether the robot's footprint at this pose keeps STAND_MARGIN off the walls."""
  cos, sin = abs(math.cos(yaw)), abs(math.sin(yaw))
  reach_x = names.ROBOT_HALF_LENGTH * cos + names.ROBOT_HALF_WIDTH * sin
  reach_y = names.ROBOT_HALF_LENGTH * sin + names.ROBOT_HALF_WIDTH * cos
  half = names.FIELD_HALF_SIZE - STAND_MARGIN
  return abs(x) + reach_x <= half and abs(y) + reach_y <= half


def shot_direction(ball_xy) -> float:
  """The direction (radians) to kick the ball in: at the aim point if the
  robot can stand behind the ball for it, else the nearest direction in which
  it can (off a wall, into the field)."""
  shot = _direction(ball_xy, aim_point(ball_xy))
  for turn in SHOT_TURNS:
    direction = shot + turn
    if _fits(ball_xy[0] - STAND_DISTANCE * math.cos(direction),
             ball_xy[1] - STAND_DISTANCE * math.sin(direction), direction):
      return direction
  return shot


def heading(robot: Pose, ball: Pose) -> float:
  """The direction (radians) the robot should drive in."""
  ball_xy = ball[:2]
  shot = shot_direction(ball_xy)
  # The robot's centre in the shot's frame at the ball: along < 0 is behind
  # the ball, lateral > 0 left of the line.
  dx, dy = robot[0] - ball_xy[0], robot[1] - ball_xy[1]
  along = dx * math.cos(shot) + dy * math.sin(shot)
  lateral = dy * math.cos(shot) - dx * math.sin(shot)
  if -KICK_RANGE < along < 0 and abs(lateral) < KICK_LATERAL:
    return shot - KICK_STEERING * lateral
  to_ball = _direction(robot, ball_xy)
  around = _wrap(to_ball - shot)  # 0: the robot is on the line behind the ball.
  if abs(around) > ORBIT_FROM:
    distance = math.hypot(dx, dy)
    if distance > ORBIT_RADIUS:  # Toward the tangent to the circle.
      offset = math.asin(ORBIT_RADIUS / distance)
    else:  # Along the circle, or out of it.
      offset = math.pi / 2 + OUTWARD_GAIN * (ORBIT_RADIUS - distance)
    return to_ball + math.copysign(offset, around)
  # Pure pursuit of a carrot on the shot line, LOOKAHEAD ahead of the robot
  # but no nearer the ball than the stand point while the robot is well off
  # the line, so that it joins the line behind the ball.
  off_line = min(1.0, max(0.0, (abs(lateral) - KICK_LATERAL) / LATERAL_SCALE))
  carrot = min(along + LOOKAHEAD, -STAND_DISTANCE * off_line)
  return _direction(robot, (ball_xy[0] + carrot * math.cos(shot),
                            ball_xy[1] + carrot * math.sin(shot)))


def along_walls(robot: Pose, direction: float) -> float:
  """`direction`, less any part of it into a wall the robot is close to."""
  dx, dy = math.cos(direction), math.sin(direction)
  limit = names.FIELD_HALF_SIZE - WALL_NEAR
  x, y = robot[0], robot[1]
  if (x > limit and dx > 0) or (x < -limit and dx < 0):
    dx = 0.0
  if (y > limit and dy > 0) or (y < -limit and dy < 0):
    dy = 0.0
  if dx == dy == 0.0:
    return direction
  return math.atan2(dy, dx)


def steer(robot: Pose, direction: float) -> int:
  """The discrete action that turns toward, or drives along, `direction`."""
  error = _wrap(direction - robot[2])
  turn = 1 if error > 0 else -1  # +1: turn left (counter-clockwise).
  if abs(error) > SPIN_ABOVE:
    return paper.action_from_signs(-turn, turn)
  if abs(error) > ARC_ABOVE:
    return paper.action_from_signs(max(0, -turn), max(0, turn))
  return paper.FORWARD_ACTION


def ground_truth_action(robot: Pose, ball: Pose) -> int:
  """The controller's action for the robot's and ball's (x, y, yaw) poses."""
  return steer(robot, along_walls(robot, heading(robot, ball)))


class GroundTruthController:
  """Reads ``env.physics``' poses each control step; see the module docstring."""

  def __call__(self, physics) -> int:
    return ground_truth_action(physics.pose(names.ROBOT), physics.pose(names.BALL))
