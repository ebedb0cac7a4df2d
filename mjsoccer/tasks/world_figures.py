"""The figures of the simulated world that a change of the model must keep.

A faster model (another timestep, collision shapes, contact filters) must
drive, spin, roll, push and touch as the old one did. Each function here sets
up one scripted situation in a `SoccerPhysics` and returns what it measured,
so the physics tests (`tests/test_world_figures.py`) can hold today's model to
the reference figures of the model before it, and `python -m
mjsoccer.tasks.world_figures [--models DIR]` prints them for any model::

  physics = world_figures.make_physics("shoot")          # or models=DIR
  world_figures.straight_speed(physics)                  # m/s

Every figure steps whole control steps of the model's own substeps
(`soccer.substeps_for`), so models of different timesteps are compared at the
same simulated times.
"""

from __future__ import annotations

import dataclasses
import json
import math

import mujoco
import numpy as np

from mjsoccer import cli
from mjsoccer import paper
from mjsoccer.tasks import model as names
from mjsoccer.tasks import soccer
from mjsoccer.tasks.physics import SoccerPhysics

BALL_TEST_SPEED = 0.3  # m/s: the robot's own top speed.
BALL_STOPPED_SPEED = 0.005  # m/s: below this the ball counts as stopped.
_FAR_BALL = (0.8, 0.8)  # Out of the way of the robot's manoeuvres.
_FAR_ENEMY = (-0.8, 0.8)


def make_physics(task: str, models: str | None = None) -> SoccerPhysics:
  """A task's physics from the package's models or from folder ``models``."""
  return soccer.make_physics(soccer.TASK_KINDS[task], models)


def substeps(physics: SoccerPhysics) -> int:
  """Physics steps in one control step of this physics' model."""
  return soccer.substeps_for(physics.model.opt.timestep)


def _advance(physics: SoccerPhysics, seconds: float) -> None:
  steps = round(seconds / soccer.CONTROL_TIMESTEP)
  mujoco.mj_step(physics.model.ptr, physics.data.ptr, steps * substeps(physics))


def _speed(physics: SoccerPhysics, name: str) -> float:
  """Horizontal speed (m/s) of a free object."""
  joint = physics.model.ptr.joint(names.FREE_JOINT_NAMES[name])
  dof = physics.model.ptr.jnt_dofadr[joint.id]
  return float(np.hypot(*physics.data.qvel[dof:dof + 2]))


def straight_speed(physics: SoccerPhysics, spin_up_s: float = 0.5,
                   measure_s: float = 1.0) -> float:
  """Steady forward speed (m/s) with both motors full forward."""
  physics.set_pose(names.ROBOT, 0.0, -0.7, math.pi / 2)
  _park_others(physics)
  physics.set_motors(names.ROBOT, 1, 1)
  _advance(physics, spin_up_s)
  start = physics.pose(names.ROBOT)[1]
  _advance(physics, measure_s)
  return (physics.pose(names.ROBOT)[1] - start) / measure_s


def distance_in_first_second(physics: SoccerPhysics) -> float:
  """Metres driven in the first second from rest, both motors full forward
  (the motors' spin-up included)."""
  physics.set_pose(names.ROBOT, 0.0, -0.7, math.pi / 2)
  _park_others(physics)
  physics.set_motors(names.ROBOT, 1, 1)
  _advance(physics, 1.0)
  return physics.pose(names.ROBOT)[1] + 0.7


def spin_rate(physics: SoccerPhysics, spin_up_s: float = 0.5, measure_s: float = 1.0) -> float:
  """Steady turning rate (rad/s, counter-clockwise) with the wheels opposed."""
  physics.set_pose(names.ROBOT, 0.0, 0.0, 0.0)
  _park_others(physics)
  physics.set_motors(names.ROBOT, -1, 1)
  _advance(physics, spin_up_s)
  turned, yaw = 0.0, physics.pose(names.ROBOT)[2]
  for _ in range(round(measure_s / soccer.CONTROL_TIMESTEP)):
    _advance(physics, soccer.CONTROL_TIMESTEP)
    new_yaw = physics.pose(names.ROBOT)[2]
    turned += math.remainder(new_yaw - yaw, 2 * math.pi)
    yaw = new_yaw
  return turned / measure_s


@dataclasses.dataclass(frozen=True)
class RollOut:
  """A ball set rolling at `BALL_TEST_SPEED` on open floor."""
  first_second_m: float
  """Metres rolled in the first second."""
  stopping_distance_m: float
  """Metres rolled until it stops (below `BALL_STOPPED_SPEED`)."""
  stopping_time_s: float


def ball_roll_out(physics: SoccerPhysics, limit_s: float = 15.0) -> RollOut:
  """Rolls the ball along +y from (0, -0.9) at 0.3 m/s, without slip."""
  _park_robots(physics)
  physics.set_pose(names.BALL, 0.0, -0.9)
  joint = physics.model.ptr.joint(names.FREE_JOINT_NAMES[names.BALL])
  dof = physics.model.ptr.jnt_dofadr[joint.id]
  # Rolling along +y: angular velocity about -x of v / r.
  physics.data.qvel[dof:dof + 6] = (0, BALL_TEST_SPEED, 0,
                                    -BALL_TEST_SPEED / names.BALL_RADIUS, 0, 0)
  mujoco.mj_forward(physics.model.ptr, physics.data.ptr)
  start = physics.pose(names.BALL)[1]
  first_second = None
  steps = round(limit_s / soccer.CONTROL_TIMESTEP)
  for step in range(1, steps + 1):
    _advance(physics, soccer.CONTROL_TIMESTEP)
    if step == round(1 / soccer.CONTROL_TIMESTEP):
      first_second = physics.pose(names.BALL)[1] - start
    if _speed(physics, names.BALL) < BALL_STOPPED_SPEED:
      return RollOut(first_second_m=first_second if first_second is not None else math.nan,
                     stopping_distance_m=physics.pose(names.BALL)[1] - start,
                     stopping_time_s=step * soccer.CONTROL_TIMESTEP)
  raise RuntimeError(f"the ball still rolls after {limit_s} s; its rolling friction is too low")


@dataclasses.dataclass(frozen=True)
class Push:
  """The robot driving at full speed into a still ball 0.3 m ahead of its centre."""
  ball_peak_speed: float
  """m/s: the ball's fastest while pushed and after."""
  ball_travel_m: float
  """Metres the ball moved along the robot's heading by the end."""
  robot_travel_m: float
  """Metres the robot drove."""


def push(physics: SoccerPhysics, drive_s: float = 2.0, coast_s: float = 3.0) -> Push:
  """Drives into the ball for ``drive_s``, then stops the motors and waits."""
  physics.set_pose(names.ROBOT, 0.0, -0.8, math.pi / 2)
  physics.set_pose(names.BALL, 0.0, -0.5)
  if names.ENEMY in physics.objects:
    physics.set_pose(names.ENEMY, *_FAR_ENEMY, 0.0)
  physics.set_motors(names.ROBOT, 1, 1)
  peak = 0.0
  for step in range(round((drive_s + coast_s) / soccer.CONTROL_TIMESTEP)):
    if step == round(drive_s / soccer.CONTROL_TIMESTEP):
      physics.set_motors(names.ROBOT, 0, 0)
    _advance(physics, soccer.CONTROL_TIMESTEP)
    peak = max(peak, _speed(physics, names.BALL))
  return Push(ball_peak_speed=peak, ball_travel_m=physics.pose(names.BALL)[1] + 0.5,
              robot_travel_m=physics.pose(names.ROBOT)[1] + 0.8)


@dataclasses.dataclass(frozen=True)
class RandomEpisode:
  """Extremes over a long shoot_avoid episode of random held actions."""
  deepest_penetration_m: float
  """The deepest any two geoms overlapped at any physics step (0: never)."""
  robot_peak_speed: float
  """m/s, of either robot: above the motors' 0.3 m/s only when pushed."""
  ball_peak_speed: float
  """m/s: a ball hit by a robot at 0.3 m/s can reach at most about twice that."""
  robot_peak_height_m: float
  """Highest the robots' frames rose off the floor (they sit at z = 0)."""
  contact_steps: int
  """Control steps with robot-enemy contact."""
  warnings: int
  """MuJoCo warnings (any kind)."""


def _pursue(physics: SoccerPhysics) -> tuple[float, float]:
  """Wheel commands that turn the enemy towards the robot, then drive at it."""
  rx, ry, _ = physics.pose(names.ROBOT)
  ex, ey, yaw = physics.pose(names.ENEMY)
  error = math.remainder(math.atan2(ry - ey, rx - ex) - yaw, 2 * math.pi)
  if abs(error) > _PURSUIT_AIM_RAD:
    return (-1.0, 1.0) if error > 0 else (1.0, -1.0)
  return 1.0, 1.0


_PURSUIT_AIM_RAD = 0.3


def random_episode(physics: SoccerPhysics, seconds: float = 60.0, seed: int = 0,
                   hold_steps: int = 15) -> RandomEpisode:
  """The robot drives random actions, each held ``hold_steps`` control steps,
  for ``seconds`` while the enemy chases it, so that they meet, push and
  collide, and kick the ball about."""
  rng = np.random.default_rng(seed)
  physics.set_pose(names.ROBOT, -0.3, 0.0, 0.0)
  physics.set_pose(names.ENEMY, 0.3, 0.0, math.pi)
  physics.set_pose(names.BALL, 0.0, 0.05)
  model, data = physics.model.ptr, physics.data.ptr
  n_sub = substeps(physics)
  deepest = robot_speed = ball_speed = height = 0.0
  contact_steps = 0
  steps = round(seconds / soccer.CONTROL_TIMESTEP)
  for step in range(steps):
    if step % hold_steps == 0:
      physics.set_motors(names.ROBOT, *paper.MOTOR_SIGNS[rng.integers(paper.NUM_ACTIONS)])
    physics.set_motors(names.ENEMY, *_pursue(physics))
    touched = False
    for _ in range(n_sub):
      mujoco.mj_step(model, data)
      if data.ncon:
        deepest = max(deepest, float(-data.contact.dist[:data.ncon].min()))
      touched |= physics.robot_enemy_contact()
    contact_steps += touched
    robot_speed = max(robot_speed, _speed(physics, names.ROBOT), _speed(physics, names.ENEMY))
    ball_speed = max(ball_speed, _speed(physics, names.BALL))
    for name in (names.ROBOT, names.ENEMY):
      joint = model.joint(names.FREE_JOINT_NAMES[name])
      height = max(height, float(data.qpos[model.jnt_qposadr[joint.id] + 2]))
  return RandomEpisode(deepest_penetration_m=deepest, robot_peak_speed=robot_speed,
                       ball_peak_speed=ball_speed, robot_peak_height_m=height,
                       contact_steps=contact_steps,
                       warnings=int(sum(w.number for w in data.warning)))


def _park_robots(physics: SoccerPhysics) -> None:
  physics.set_pose(names.ROBOT, 0.8, -0.8, 0.0)
  if names.ENEMY in physics.objects:
    physics.set_pose(names.ENEMY, *_FAR_ENEMY, 0.0)


def _park_others(physics: SoccerPhysics) -> None:
  if names.BALL in physics.objects:
    physics.set_pose(names.BALL, *_FAR_BALL)
  if names.ENEMY in physics.objects:
    physics.set_pose(names.ENEMY, *_FAR_ENEMY, 0.0)


def measure_all(models: str | None = None, seed: int = 0) -> dict:
  """Every figure of this module for one model, as a JSON-able dict."""
  figures = {
      "timestep_s": make_physics("shoot", models).model.opt.timestep,
      "straight_speed_m_per_s": straight_speed(make_physics("shoot", models)),
      "first_second_m": distance_in_first_second(make_physics("shoot", models)),
      "spin_rate_rad_per_s": spin_rate(make_physics("shoot", models)),
      "roll_out": dataclasses.asdict(ball_roll_out(make_physics("shoot", models))),
      "push": dataclasses.asdict(push(make_physics("shoot", models))),
      "random_episode": dataclasses.asdict(random_episode(make_physics("shoot_avoid", models),
                                                          seed=seed)),
  }
  return figures


def main(argv=None) -> int:
  parser = cli.Parser(prog="python -m mjsoccer.tasks.world_figures",
                      description=__doc__.splitlines()[0])
  parser.add_argument("--models", default=None,
                      help="folder with field.xml and robot.xml (default: the package's)")
  parser.add_argument("--seed", type=int, default=0, help="the random episode's seed")
  args = parser.parse_args(argv)
  print(json.dumps(measure_all(args.models, args.seed), indent=2))
  return 0


if __name__ == "__main__":
  raise SystemExit(main())
