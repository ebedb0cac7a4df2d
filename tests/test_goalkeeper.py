"""The goalkeeper keeps its goal: it goes round the ball, starts in its goal,
never scores for the robot, and stops shots that a static enemy lets in."""

import math

import numpy as np
import pytest

from mjsoccer import paper
from mjsoccer.baselines import ground_truth
from mjsoccer.rollout import greedy
from mjsoccer.tasks import enemy as enemy_lib
from mjsoccer.tasks import model as names
from mjsoccer.tasks.batched_env import BatchedVectorEnv

TOUCH = names.ROBOT_RADIUS + names.BALL_RADIUS


@pytest.mark.parametrize("start", [(0.0, -0.5), (0.4, -0.2), (-0.3, 0.2), (0.05, 0.2)])
def test_the_keeper_goes_round_the_ball_to_its_guard_point(start):
  """A point keeper following `keeper_targets` 1 cm a step from behind the ball
  never comes within touching distance and ends on the ball's goal side."""
  ball = np.array([[0.0, 0.45]])
  keeper = np.array([start], float)
  nearest = math.inf
  for _ in range(400):
    target, goal_side = enemy_lib.keeper_targets(keeper, ball)
    step = target - keeper
    keeper = keeper + step * min(1.0, 0.01 / max(np.hypot(*step[0]), 1e-9))
    nearest = min(nearest, float(np.hypot(*(keeper - ball)[0])))
  guard = enemy_lib.guard_points(ball)
  assert nearest > TOUCH
  assert goal_side[0] and np.hypot(*(keeper - guard)[0]) < 0.02
  # The straight way from behind the ball would have gone through it.
  if start[0] == 0.0:
    assert enemy_lib.distances_to_segments(ball, np.array([start]), guard)[0] < TOUCH


def test_the_keeper_starts_in_its_goal_facing_the_ball():
  poses = {names.ROBOT: (0.0, 0.0, 0.0), names.BALL: (0.1, 0.4, 0.0),
           names.ENEMY: (-0.8, -0.8, 0.0)}
  x, y, yaw = enemy_lib.start_poses("goalkeeper", poses)[names.ENEMY]
  guard = enemy_lib.guard_points(np.array([[0.1, 0.4]]))[0]
  assert (x, y) == pytest.approx(tuple(guard))
  assert yaw == pytest.approx(math.atan2(0.4 - y, 0.1 - x))
  # A robot on the guard point: the nearest free point of the keeper's goal line.
  crowded = poses | {names.ROBOT: (float(guard[0]), float(guard[1]), 0.0)}
  x, y, _ = enemy_lib.start_poses("goalkeeper", crowded)[names.ENEMY]
  assert y == pytest.approx(names.GOAL_LINE_Y - names.ROBOT_RADIUS)
  assert math.hypot(x - guard[0], y - guard[1]) >= enemy_lib.KEEPER_START_CLEARANCE
  assert enemy_lib.start_poses("paper", poses) == poses  # Other enemies keep their draw.


def _goals(enemy_mode: str, act, trials: int = 40) -> int:
  env = BatchedVectorEnv("shoot_avoid", 20, seed=3, enemy_mode=enemy_mode)

  def decide(states, decision, ids):
    poses = env.physics.poses()
    return np.array([act(poses, i) for i in ids.tolist()], np.int64)

  outcomes = greedy.run_common_trials(env, key="g", decide=decide, trials=trials, seed=5,
                                      max_hold_steps=1, time_limit_steps=400,
                                      mission_distance=0.4)
  env.close()
  return sum(o.success for o in outcomes)


@pytest.mark.slow
def test_the_keeper_scores_no_own_goals_against_a_robot_that_stands_still():
  # The old keeper, driving through the ball to its guard point, scored 18 of 40.
  assert _goals("goalkeeper", lambda poses, i: paper.STOP_ACTION) == 0


@pytest.mark.slow
def test_the_keeper_stops_shots_that_a_static_enemy_lets_in():
  def shooter(poses, i):
    return ground_truth.ground_truth_action(tuple(poses[names.ROBOT][i]),
                                            tuple(poses[names.BALL][i]))
  against_static = _goals("static", shooter)
  assert against_static >= 30  # The shooter scores from these easy missions (40 of 40) ...
  # ... and the keeper stops a quarter or more (25 of 40 go in; through the old
  # keeper, which drove through the ball to its guard point, 39).
  assert _goals("goalkeeper", shooter) <= 0.75 * against_static
