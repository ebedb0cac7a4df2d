"""What a teacher may read in simulation: the true poses, in the robot's frame.

The camera-only robot, in simulation as on the real robot, sees only its
quantised states. A teacher (`mjsoccer.studies.privileged_teacher`) may read
more while it learns in simulation: where the ball, the goal and the enemy
really are. Only the simulated world has them; `tests/test_layers.py` holds
that no perception, learner, recording, real-robot, replay, hil or baseline
module imports this one, so no robot or camera-only policy can be fed them
(the adapters offer them as a teacher's observation).

* `privileged_observations`: (N, 13) floats per simulation, `FIELDS`: the
  ball's and the goal centre's (x, y) in the robot's frame (x ahead, y to
  the left, metres), the enemy's (x, y) and its heading's (cos, sin) in that
  frame, whether there is an enemy, and the robot's own (x, y) and heading's
  (cos, sin) on the field (without them the goal's centre alone leaves the
  robot's place on a circle round it, and so the walls, unknown).
* `teacher_states`: a discretised true state for a tabular teacher,
  `N_STATES_P` (1936) of them: the ball's bearing and distance from the
  robot, how far the robot's line to the ball is off the ball's line to the
  goal, whether the ball is near a wall, and whether it is far from the goal.
* `potentials`: a shaping potential on the true poses (Ng et al. 1999), for
  a learner in simulation that the goal's reward alone leaves unguided.
* `PrivilegedVectorEnv`: a batched env whose states also hold "p", the
  teacher's state, beside the camera's "g", "r" and "c"; the trial loop then
  holds a teacher's action until "p" changes.
"""

from __future__ import annotations

import numpy as np

from mjsoccer.checks import check_choice
from mjsoccer.tasks import enemy as enemy_lib
from mjsoccer.tasks import model as names
from mjsoccer.tasks.vector import VectorStep

FIELDS = ("ball_x", "ball_y", "goal_x", "goal_y", "enemy_x", "enemy_y",
          "enemy_heading_cos", "enemy_heading_sin", "enemy_present",
          "robot_x", "robot_y", "robot_heading_cos", "robot_heading_sin")
GOAL_CENTRE = (0.0, names.GOAL_LINE_Y)
PRIVILEGED_KEY = "p"
"""The teacher's decision key (`mjsoccer.learners.decisions.KEYS`)."""

# The teacher's state: 11 ball bearings x 4 distances x 11 alignments, finest
# round 0, where a kick (the ball rolls off along the robot's heading) must
# be lined up to a few degrees.
BALL_BEARING_EDGES_DEG = (-100.0, -45.0, -20.0, -8.0, -3.0, 3.0, 8.0, 20.0, 45.0, 100.0)
BALL_DISTANCE_EDGES_M = (0.2, 0.4, 0.8)
ALIGNMENT_EDGES_DEG = (-120.0, -60.0, -30.0, -15.0, -6.0, 6.0, 15.0, 30.0, 60.0, 120.0)
WALL_NEAR_M = 0.2  # The ball's centre this near a wall: no kick but one along it fits.
GOAL_FAR_M = 0.7  # The ball's centre this far from the goal's centre: one kick falls short.
N_BEARINGS = len(BALL_BEARING_EDGES_DEG) + 1
N_DISTANCES = len(BALL_DISTANCE_EDGES_M) + 1
N_ALIGNMENTS = len(ALIGNMENT_EDGES_DEG) + 1
N_FLAGS = 4  # (ball near a wall) x (ball far from the goal).
N_STATES_P = N_BEARINGS * N_DISTANCES * N_ALIGNMENTS * N_FLAGS


def _wrap(angle: np.ndarray) -> np.ndarray:
  return np.arctan2(np.sin(angle), np.cos(angle))


def in_robot_frame(robot: np.ndarray, xy: np.ndarray) -> np.ndarray:
  """(N, 2) points ``xy`` in the frame of (N, 3) poses ``robot`` (x ahead, y left)."""
  offset = xy - robot[:, :2]
  cos, sin = np.cos(robot[:, 2]), np.sin(robot[:, 2])
  return np.stack([cos * offset[:, 0] + sin * offset[:, 1],
                   -sin * offset[:, 0] + cos * offset[:, 1]], axis=1)


def privileged_observations(poses: dict[str, np.ndarray]) -> np.ndarray:
  """(N, len(FIELDS)) float32: `FIELDS` of every simulation, from its true
  ``poses`` ({object: (N, 3) x, y, yaw}; the ball must be there)."""
  robot = poses[names.ROBOT]
  n = robot.shape[0]
  out = np.zeros((n, len(FIELDS)), np.float32)
  out[:, 0:2] = in_robot_frame(robot, poses[names.BALL][:, :2])
  out[:, 2:4] = in_robot_frame(robot, np.broadcast_to(GOAL_CENTRE, (n, 2)))
  if names.ENEMY in poses:
    enemy = poses[names.ENEMY]
    out[:, 4:6] = in_robot_frame(robot, enemy[:, :2])
    heading = _wrap(enemy[:, 2] - robot[:, 2])
    out[:, 6], out[:, 7], out[:, 8] = np.cos(heading), np.sin(heading), 1.0
  out[:, 9:11] = robot[:, :2]
  out[:, 11], out[:, 12] = np.cos(robot[:, 2]), np.sin(robot[:, 2])
  return out


def teacher_parts(poses: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
  """(bearing of the ball in degrees, left positive; its distance from the
  robot's centre in metres; the alignment in degrees: the direction from the
  ball to the goal's centre less the direction from the robot to the ball,
  0 when driving at the ball drives it at the goal), each (N,)."""
  robot, ball = poses[names.ROBOT], poses[names.BALL][:, :2]
  to_ball = ball - robot[:, :2]
  to_goal = np.asarray(GOAL_CENTRE) - ball
  bearing = enemy_lib.bearings(robot, ball)
  alignment = _wrap(np.arctan2(to_goal[:, 1], to_goal[:, 0])
                    - np.arctan2(to_ball[:, 1], to_ball[:, 0]))
  return np.degrees(bearing), np.hypot(to_ball[:, 0], to_ball[:, 1]), np.degrees(alignment)


def teacher_states(poses: dict[str, np.ndarray]) -> np.ndarray:
  """(N,) int64 in [0, N_STATES_P): ((bearing bin * N_DISTANCES + distance
  bin) * N_ALIGNMENTS + alignment bin) * N_FLAGS + 2 * near a wall + far
  from the goal, of `teacher_parts` and the ball's position."""
  bearing, distance, alignment = teacher_parts(poses)
  b = np.digitize(bearing, BALL_BEARING_EDGES_DEG)
  d = np.digitize(distance, BALL_DISTANCE_EDGES_M)
  a = np.digitize(alignment, ALIGNMENT_EDGES_DEG)
  ball = poses[names.BALL][:, :2]
  near_wall = (np.abs(ball) > names.FIELD_HALF_SIZE - WALL_NEAR_M).any(axis=1)
  far = np.hypot(ball[:, 0] - GOAL_CENTRE[0], ball[:, 1] - GOAL_CENTRE[1]) > GOAL_FAR_M
  return ((((b * N_DISTANCES + d) * N_ALIGNMENTS + a) * N_FLAGS)
          + 2 * near_wall + far).astype(np.int64)


SHAPINGS = ("none", "ball", "ball_and_robot", "behind_ball")
"""Shaping potentials (`potentials`): none; ``ball``: minus the ball's
distance from the goal's centre (metres); ``ball_and_robot``: that, less
half the robot's distance from the ball; ``behind_ball``: that, plus half
the cosine of the alignment (`teacher_parts`: 1 with the robot behind the
ball on its line to the goal, -1 in front of it)."""
ROBOT_TO_BALL_WEIGHT = 0.5
ALIGNMENT_WEIGHT = 0.5


def potentials(poses: dict[str, np.ndarray], shaping: str) -> np.ndarray:
  """(N,) float64 potential of every simulation's true ``poses`` under
  ``shaping`` (`SHAPINGS`), for potential-based shaping
  (`mjsoccer.adapters.gym_vector.shaping_rewards`): a function of the state
  alone, into which no controller's choices enter."""
  check_choice("shaping", shaping, SHAPINGS)
  robot, ball = poses[names.ROBOT], poses[names.BALL][:, :2]
  if shaping == "none":
    return np.zeros(robot.shape[0])
  value = -np.hypot(ball[:, 0] - GOAL_CENTRE[0], ball[:, 1] - GOAL_CENTRE[1])
  if shaping in ("ball_and_robot", "behind_ball"):
    value -= ROBOT_TO_BALL_WEIGHT * np.hypot(*(ball - robot[:, :2]).T)
  if shaping == "behind_ball":
    value += ALIGNMENT_WEIGHT * np.cos(np.radians(teacher_parts(poses)[2]))
  return value


class PrivilegedVectorEnv:
  """A batched env (`mjsoccer.tasks.batched_env.BatchedVectorEnv` of a task
  with a ball) whose states add "p", the teacher's `teacher_states`."""

  def __init__(self, env):
    if env.task == "avoid":
      raise ValueError("the teacher's state reads the ball, which task 'avoid' has not")
    self.env = env
    self.num_envs = env.num_envs
    self.task = env.task

  def __getattr__(self, name):
    return getattr(self.env, name)

  def privileged_observations(self) -> np.ndarray:
    """`privileged_observations` of every simulation now."""
    return privileged_observations(self.env.physics.poses())

  def _with_teacher(self, states: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    return dict(states, **{PRIVILEGED_KEY: teacher_states(self.env.physics.poses())})

  def start_trials(self, ids, starts) -> None:
    self.env.start_trials(ids, starts)

  def observe(self) -> dict[str, np.ndarray]:
    return self._with_teacher(self.env.observe())

  def step(self, actions, running) -> VectorStep:
    result = self.env.step(actions, running)
    return VectorStep(self._with_teacher(result.states), result.goal, result.collision,
                      result.truncated, result.fault)

  def checkpointable(self, waiting) -> bool:
    return self.env.checkpointable(waiting)

  def get_state(self):
    return self.env.get_state()

  def set_state(self, arrays, values) -> None:
    self.env.set_state(arrays, values)

  def close(self) -> None:
    self.env.close()
