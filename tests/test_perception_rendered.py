"""Perception on rendered frames with known geometry."""

import math

import numpy as np
import pytest

from mjsoccer import paper
from mjsoccer import tasks
from mjsoccer.perception import states

STOP = np.int32(paper.STOP_ACTION)


def _scene(task="shoot_avoid", **options):
  env = tasks.load(task, seed=0, enemy_mode="static", **options)
  env.reset()
  return env


def _look(env):
  """Step once without moving and return (ball, goal, enemy) codes."""
  env.step(STOP)
  percept = env.task.last_percept
  return percept.ball_code, percept.goal_code, percept.enemy_code


def _park_enemy(env):
  if "enemy" in env.physics.objects:
    env.physics.set_pose("enemy", -0.85, -0.85, 0.0)


@pytest.mark.parametrize("size", [(160, 120), (80, 60)])
def test_ball_straight_ahead_grows_from_small_to_large_as_it_nears(size):
  env = _scene("shoot", image_width=size[0], image_height=size[1])
  env.physics.set_pose("robot", 0.0, -0.9, math.pi / 2)
  labels = []
  for distance in (1.6, 0.6, 0.25):  # Camera to ball centre.
    env.physics.set_pose("ball", 0.0, -0.9 + distance)  # The camera is above the centre.
    ball, _, _ = _look(env)
    labels.append(states.ball_label(ball))
  assert labels == ["ball:center/small", "ball:center/medium", "ball:center/large"]


def test_ball_left_and_right_of_centre_and_outside_the_view():
  env = _scene("shoot")
  env.physics.set_pose("robot", 0.0, -0.5, math.pi / 2)
  # 0.6 m ahead of the camera, 10 degrees left: inside the 30 degree view, left third.
  ahead = 0.6
  env.physics.set_pose("ball", -ahead * math.tan(math.radians(10)), -0.5 + ahead)
  assert states.ball_label(_look(env)[0]).startswith("ball:left/")
  env.physics.set_pose("ball", ahead * math.tan(math.radians(10)), -0.5 + ahead)
  assert states.ball_label(_look(env)[0]).startswith("ball:right/")
  # 25 degrees right: outside the 15 degree half-angle, not visible, lost to the right.
  env.physics.set_pose("ball", ahead * math.tan(math.radians(25)), -0.5 + ahead)
  assert states.ball_label(_look(env)[0]) == "ball:lost-right"


def test_a_ball_that_leaves_on_the_left_is_lost_left():
  env = _scene("shoot")
  env.physics.set_pose("robot", 0.0, -0.5, math.pi / 2)
  env.physics.set_pose("ball", -0.12, 0.2)  # 11 degrees left.
  assert states.ball_label(_look(env)[0]).startswith("ball:left/")
  env.physics.set_pose("ball", -0.6, 0.2)  # Far out of the view to the left.
  assert states.ball_label(_look(env)[0]) == "ball:lost-left"
  env.physics.set_pose("ball", -0.6, -0.8)  # Anywhere unseen: memory holds.
  assert states.ball_label(_look(env)[0]) == "ball:lost-left"


def test_goal_position_size_and_orientation_from_where_the_robot_stands():
  env = _scene("shoot")
  env.physics.set_pose("ball", 0.9, -0.9)
  # Straight in front of the goal, far: centred, small, seen from the front.
  env.physics.set_pose("robot", 0.0, -0.75, math.pi / 2)
  assert states.goal_label(_look(env)[1]) == "goal:center/small/front"
  # Close in front: large.
  env.physics.set_pose("robot", 0.0, 0.5, math.pi / 2)
  assert states.goal_label(_look(env)[1]).startswith("goal:center/large")
  # Standing well to the left of the goal's axis (about 40 degrees), facing the goal.
  x, y = -0.6, 0.6
  env.physics.set_pose("robot", x, y, math.atan2(1.16 - y, 0.0 - x))
  assert states.goal_label(_look(env)[1]).endswith("/left")
  env.physics.set_pose("robot", -x, y, math.atan2(1.16 - y, 0.0 + x))
  assert states.goal_label(_look(env)[1]).endswith("/right")


def test_the_goal_behind_the_robot_is_lost():
  env = _scene("shoot")
  env.physics.set_pose("ball", 0.9, -0.9)
  env.physics.set_pose("robot", 0.0, 0.0, -math.pi / 2)
  assert _look(env)[1] in (states.GOAL_LOST_LEFT, states.GOAL_LOST_RIGHT)


def test_enemy_is_seen_yellow_and_sized_by_distance():
  env = _scene("avoid")
  env.physics.set_pose("robot", 0.0, -0.8, math.pi / 2)
  labels = []
  for gap in (1.2, 0.6, 0.3):  # Camera to the enemy's near face.
    env.physics.set_pose("enemy", 0.0, -0.8 + gap + 0.1, math.pi / 2)
    labels.append(states.enemy_label(_look(env)[2]))
  assert labels == ["enemy:center/small", "enemy:center/medium", "enemy:center/large"]


def test_ball_hidden_behind_the_enemy_is_occluded_in_the_combined_state():
  env = _scene("shoot_avoid")
  env.physics.set_pose("robot", 0.0, -0.6, math.pi / 2)
  env.physics.set_pose("enemy", -0.6, 0.2, 0.0)
  # Just behind the enemy's shell: farther back the top of the ball shows over
  # the shell (the camera is higher than both; at y = 0.2 a 4-pixel sliver).
  env.physics.set_pose("ball", 0.0, 0.08)
  assert states.ball_label(_look(env)[0]).startswith("ball:center/")
  env.physics.set_pose("enemy", 0.0, -0.05, 0.0)  # Now between the robot and the ball.
  for _ in range(3):  # Settled on its wheels, as it stands in a trial.
    env.step(STOP)
  percept = env.task.last_percept
  assert percept.ball_code == states.BALL_OCCLUDED
  assert states.is_occluded_substate(percept.state_c)
  assert states.state_label("c", percept.state_c).startswith("ball:occluded ")
  # S^g has no occluded state: there the ball is simply lost.
  assert states.decode_g(percept.state_g)[0] in (states.BALL_LOST_LEFT, states.BALL_LOST_RIGHT)
