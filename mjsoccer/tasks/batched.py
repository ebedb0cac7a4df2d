"""N soccer simulations in one `mujoco.batch.Batch`, without rendering.

The physics of the single dm_control task (`mjsoccer.tasks.load`) for many
trials at once, for training: the same scene, timestep and substeps, the same
motors, enemy rules, goal and collision events, stepped on a thread pool. One
`step` is one control step (1/30 s) of every simulation in a few calls into
MuJoCo; nothing in it loops over the simulations in Python.

>>> sims = BatchedSoccerPhysics("shoot_avoid", num_envs=128)
>>> sims.place(np.arange(128), poses, keys)     # {name: (128, 3) x, y, yaw}, trial keys
>>> events = sims.step(robot_actions)           # (128,) ints in [0, 9)
>>> cam_xpos, cam_xmat = sims.camera_poses()    # for perception from poses

Robot-enemy contact is read from the scene's contact sensor
(`model.ROBOT_ENEMY_CONTACT_SENSOR`) after every substep, as
`SoccerPhysics.step` reads it. Kinematics for perception (`camera_poses`,
`body_frames`) are computed from the current joint positions; MuJoCo's own
derived fields lag one substep behind after a step.

A simulation whose physics warns (a NaN control, a full contact buffer, an
unstable acceleration) is invalid: its step reports a fault (`StepEvents.fault`)
and it must be placed again before it steps again; the others go on.
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
from mujoco import batch as mj_batch

from mjsoccer import paper
from mjsoccer.checks import check_choice
from mjsoccer.tasks import enemy as enemy_lib
from mjsoccer.tasks import model as names
from mjsoccer.tasks import pose_kernels
from mjsoccer.tasks import soccer
from mjsoccer.tasks.physics import yaw_from_quat

_FREE_JOINT_QPOS = 7  # x, y, z, then the (w, x, y, z) quaternion.
_ROBOT_MOTORS = paper.MOTOR_SIGNS * names.MOTOR_SPEED  # (9, 2) wheel commands by action.
_STATE_KEYS = ("task", "enemy_mode", "physics", "placed")
_ENEMY_STATE_PREFIX = "enemy/"


@dataclasses.dataclass(frozen=True)
class StepEvents:
  """What happened in each simulation during one control step."""
  goal: np.ndarray
  """(N,) bool: the ball is in the goal after the step (`SoccerPhysics.ball_in_goal`)."""
  collision: np.ndarray
  """(N,) bool: robot and enemy touched at any substep of the step."""
  fault: np.ndarray
  """(N,) bool: MuJoCo warned in the simulation during the step; its physics
  is invalid (no goal nor collision is reported) until it is placed again."""


@dataclasses.dataclass(frozen=True)
class _RigidFrame:
  """A frame fixed on a free-floating object: its offset in the object's frame."""
  object_index: int  # Into the batch's objects.
  pos: np.ndarray  # (3,)
  mat: np.ndarray  # (3, 3)
  is_origin: bool  # The object's own frame: no offset.


def _quat_to_mat(quat: np.ndarray) -> np.ndarray:
  """(..., 3, 3) rotations of (..., 4) quaternions, normalised as mj_kinematics does
  (the numpy twin of `pose_kernels.quat_to_mat`)."""
  quat = quat / np.linalg.norm(quat, axis=-1, keepdims=True)
  w, x, y, z = np.moveaxis(quat, -1, 0)
  return np.stack([
      w * w + x * x - y * y - z * z, 2 * (x * y - w * z), 2 * (x * z + w * y),
      2 * (x * y + w * z), w * w - x * x + y * y - z * z, 2 * (y * z - w * x),
      2 * (x * z - w * y), 2 * (y * z + w * x), w * w - x * x - y * y + z * z,
  ], axis=-1).reshape(*quat.shape[:-1], 3, 3)


def _offset_from_root(model: mujoco.MjModel, body: int, pos=(0.0, 0.0, 0.0),
                      quat=(1.0, 0.0, 0.0, 0.0)) -> tuple[int, np.ndarray, np.ndarray]:
  """(root body, pos, mat) of frame (pos, quat) on `body` in its free-floating root."""
  pos, quat = np.array(pos, float), np.array(quat, float)
  while model.body_jntnum[body] == 0:  # Welded to its parent: fold in the offset.
    rotated, product = np.zeros(3), np.zeros(4)
    mujoco.mju_rotVecQuat(rotated, pos, model.body_quat[body])
    mujoco.mju_mulQuat(product, model.body_quat[body], quat)
    pos, quat = model.body_pos[body] + rotated, product
    body = model.body_parentid[body]
  joint = model.body_jntadr[body]
  if model.body_jntnum[body] != 1 or model.jnt_type[joint] != mujoco.mjtJoint.mjJNT_FREE:
    raise ValueError(f"body {model.body(body).name!r} is not on a free joint")
  mat = np.zeros(9)
  mujoco.mju_quat2Mat(mat, quat)
  return body, pos, mat.reshape(3, 3)


def _check_task(task: str) -> soccer.TaskKind:
  check_choice("task", task, soccer.TASK_KINDS)
  return soccer.TASK_KINDS[task]


def _check_count(name: str, value, minimum: int) -> int:
  if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
    raise ValueError(f"{name}={value!r} is invalid; use an integer >= {minimum}")
  return int(value)


class BatchedSoccerPhysics:
  """N simulations of one soccer task's scene (shoot, avoid or shoot_avoid).

  Every simulation must be placed (`place`) before it steps. The enemy
  (where the task has one) follows `enemy_mode`'s behaviour, vectorised; its
  random draws are each trial's own, from the key it was placed with.
  """

  def __init__(self, task: str, num_envs: int, *, nthread: int = 2,
               enemy_mode: str = "paper"):
    self.kind = _check_task(task)
    self.task = task
    self.num_envs = _check_count("num_envs", num_envs, 1)
    nthread = _check_count("nthread", nthread, 0)
    check_choice("enemy_mode", enemy_mode, enemy_lib.ENEMY_MODES)
    self.enemy_mode = enemy_mode
    xml = names.scene_xml(with_ball=self.kind.with_ball, with_enemy=self.kind.with_enemy)
    self.model = mujoco.MjModel.from_xml_string(xml)
    self.substeps = soccer.substeps_for(self.model.opt.timestep)
    self._batch = mj_batch.Batch(self.model, self.num_envs, nthread, persistent=True)
    self._qpos = self._batch.bind("qpos")
    self._ctrl = self._batch.bind("ctrl")
    self._lookup_ids()
    self._enemy = (enemy_lib.make_batched_enemy(enemy_mode, self.num_envs)
                   if self.kind.with_enemy else None)
    self._placed = np.zeros(self.num_envs, bool)
    self._state_changed()
    self._no_events = np.zeros(self.num_envs, bool)
    self._substep_sensors = {"sensordata": np.zeros(
        (self.num_envs, self.substeps, self.model.nsensordata))}

  def _lookup_ids(self) -> None:
    model = self.model
    def find(kind, name):
      return mujoco.mj_name2id(model, kind, name)
    objects = [name for name in (names.ROBOT, names.BALL, names.ENEMY)
               if find(mujoco.mjtObj.mjOBJ_JOINT, names.FREE_JOINT_NAMES[name]) >= 0]
    self.objects = tuple(objects)
    self._qpos_adr = {name: int(model.jnt_qposadr[find(
        mujoco.mjtObj.mjOBJ_JOINT, names.FREE_JOINT_NAMES[name])]) for name in objects}
    def motor_columns(name):  # A slice where the (left, right) pair is adjacent.
      left, right = (find(mujoco.mjtObj.mjOBJ_ACTUATOR, m) for m in names.MOTORS[name])
      return slice(left, left + 2) if right == left + 1 else [left, right]
    self._motor_ids = {name: motor_columns(name) for name in objects if name in names.MOTORS}
    # One gather of every free joint's qpos: (N, objects, 7).
    self._free_qpos = np.concatenate([np.arange(self._qpos_adr[name],
                                                self._qpos_adr[name] + _FREE_JOINT_QPOS)
                                      for name in objects])
    root_bodies = [find(mujoco.mjtObj.mjOBJ_BODY, names.BODY_NAMES[name]) for name in objects]
    def rigid_frame(body, pos=(0.0, 0.0, 0.0), quat=(1.0, 0.0, 0.0, 0.0)):
      root, pos, mat = _offset_from_root(model, body, pos, quat)
      is_origin = not pos.any() and np.array_equal(mat, np.eye(3))
      return _RigidFrame(root_bodies.index(root), pos, mat, is_origin)
    camera = find(mujoco.mjtObj.mjOBJ_CAMERA, names.ROBOT_CAMERA)
    self._camera = rigid_frame(model.cam_bodyid[camera], model.cam_pos[camera],
                               model.cam_quat[camera])
    enemy_camera = find(mujoco.mjtObj.mjOBJ_CAMERA, names.ENEMY_CAMERA)
    self._enemy_camera = None if enemy_camera < 0 else rigid_frame(
        model.cam_bodyid[enemy_camera], model.cam_pos[enemy_camera],
        model.cam_quat[enemy_camera])
    # Robots: the chassis, which holds every geom; the ball: its own body.
    frame_bodies = {**names.CHASSIS_NAMES, names.BALL: names.BODY_NAMES[names.BALL]}
    self._frames = {name: rigid_frame(find(mujoco.mjtObj.mjOBJ_BODY, body))
                    for name, body in frame_bodies.items() if name in objects}
    sensor = find(mujoco.mjtObj.mjOBJ_SENSOR, names.ROBOT_ENEMY_CONTACT_SENSOR)
    self._contact_adr = None if sensor < 0 else int(model.sensor_adr[sensor])

  @property
  def batch(self) -> mj_batch.Batch:
    """The underlying batch, e.g. `batch.get_data(i)` with `model` to render one."""
    return self._batch

  # --- Trials ----------------------------------------------------------------

  def place(self, ids, poses: dict[str, np.ndarray], keys=None) -> None:
    """Starts new trials in simulations `ids`: every object at rest at its pose.

    As `env.reset()` then `SoccerPhysics.set_pose` for each object: the
    simulations restart from the model's defaults (time, wheels, motors,
    solver warm start), then each object in `poses` ((len(ids), 3) arrays of
    x, y, yaw; every object of the scene) is put at rest on the floor; the
    enemy's behaviour restarts and the kinematics are made current. Other
    simulations are untouched. ``keys`` ((len(ids),) integers, from each
    trial's generator: `mjsoccer.trial_draws.draw_key`) key the trials'
    random events; None keys each by its simulation's index.
    """
    ids = np.asarray(ids)
    if ids.ndim != 1 or not np.issubdtype(ids.dtype, np.integer):
      raise ValueError(f"ids must be a 1-D integer array of simulation indices, got "
                       f"shape {ids.shape} dtype {ids.dtype}")
    if ids.size and (ids.min() < 0 or ids.max() >= self.num_envs):
      raise ValueError(f"ids must be in [0, {self.num_envs}), got {ids.min()}..{ids.max()}")
    if np.unique(ids).size != ids.size:
      raise ValueError("ids must not repeat a simulation")
    if set(poses) != set(self.objects):
      raise ValueError(f"poses has {', '.join(sorted(poses)) or 'nothing'}; give a (len(ids), 3) "
                       f"array of (x, y, yaw) for each of: {', '.join(self.objects)}")
    keys = ids.copy() if keys is None else np.asarray(keys, np.int64)
    if keys.shape != ids.shape:
      raise ValueError(f"keys has shape {keys.shape}; give one trial key per id, {ids.shape}")
    order = np.argsort(ids)
    ids, keys = ids[order], keys[order]
    rows = {}
    for name in self.objects:
      pose = np.asarray(poses[name], float)
      if pose.shape != (ids.size, 3):
        raise ValueError(f"poses[{name!r}] has shape {pose.shape}; use ({ids.size}, 3): "
                         "x, y, yaw per simulation")
      x, y = pose[:, 0], pose[:, 1]
      limit = names.FIELD_HALF_SIZE + names.GOAL_DEPTH
      off = ~((np.abs(x) <= names.FIELD_HALF_SIZE) & (-names.FIELD_HALF_SIZE <= y) & (y <= limit))
      if off.any():
        k = int(np.flatnonzero(off)[0])
        raise ValueError(f"pose ({x[k]:.3f}, {y[k]:.3f}) of {name!r} is off the field; "
                         f"x must be in [-1, 1] and y in [-1, {limit}] metres")
      rows[name] = pose[order]
    if not ids.size:
      return
    self._batch.reset(ids, stage=mujoco.mjtStage.mjSTAGE_NONE)
    for name, pose in rows.items():
      adr = self._qpos_adr[name]
      z = names.BALL_RADIUS if name == names.BALL else 0.0
      half_yaw = pose[:, 2] / 2
      self._qpos[ids, adr:adr + _FREE_JOINT_QPOS] = np.stack(
          [pose[:, 0], pose[:, 1], np.full(ids.size, z), np.cos(half_yaw),
           np.zeros(ids.size), np.zeros(ids.size), np.sin(half_yaw)], axis=1)
    self._batch.forward(ids)
    self._state_changed()
    if self._enemy is not None:
      self._enemy.reset(ids, keys)
    self._placed[ids] = True

  # --- Stepping --------------------------------------------------------------

  def _check_actions(self, robot_actions) -> np.ndarray:
    robot_actions = np.asarray(robot_actions)
    if robot_actions.shape != (self.num_envs,) or not np.issubdtype(robot_actions.dtype, np.integer):
      raise ValueError(f"robot_actions has shape {robot_actions.shape} dtype "
                       f"{robot_actions.dtype}; use ({self.num_envs},) integers in "
                       f"[0, {paper.NUM_ACTIONS}) (see mjsoccer.paper)")
    low, high = robot_actions.min(), robot_actions.max()
    if low < 0 or high >= paper.NUM_ACTIONS:
      bad = low if low < 0 else high
      raise ValueError(f"action {bad} is invalid; use integers in "
                       f"[0, {paper.NUM_ACTIONS}) (see mjsoccer.paper)")
    return robot_actions

  def _check_enemy_motors(self, enemy_motors) -> np.ndarray:
    if self._enemy is None:
      raise ValueError(f"task {self.task!r} has no enemy; leave enemy_motors None")
    enemy_motors = np.asarray(enemy_motors, float)
    if enemy_motors.shape != (self.num_envs, 2):
      raise ValueError(f"enemy_motors has shape {enemy_motors.shape}; use "
                       f"({self.num_envs}, 2) (left, right) commands in [-1, 1]")
    return enemy_motors

  def step(self, robot_actions, enemy_motors=None, active=None) -> StepEvents:
    """Advances every simulation one control step (`substeps` physics steps).

    `robot_actions`: (N,) integers in [0, 9), `mjsoccer.paper`. The
    enemy's motors come from its behaviour, or from `enemy_motors` ((N, 2)
    wheel commands in [-1, 1]) where given, which then leaves the behaviour
    untouched. `active` ((N,) booleans, None: all) picks the simulations that
    advance; the others stay as they are and report no events, and need not
    be placed. Each trial's random draws are its own, so no simulation's
    future depends on which others are active.
    """
    robot_actions = self._check_actions(robot_actions)
    ids = None
    if active is not None:
      active = np.asarray(active, bool)
      if active.shape != (self.num_envs,):
        raise ValueError(f"active has shape {active.shape}; use ({self.num_envs},) booleans")
      if not active.all():
        ids = np.flatnonzero(active)
    every = ids is None  # The usual training step: no mask to apply.
    if not (self._placed.all() if every else self._placed[active].all()):
      unplaced = np.flatnonzero(~self._placed if every else active & ~self._placed)
      raise ValueError(f"simulations {unplaced[:5].tolist()}{'...' if unplaced.size > 5 else ''} "
                       "were never placed; call place(ids, poses) first")
    if enemy_motors is not None:
      enemy_motors = self._check_enemy_motors(enemy_motors)
    self._ctrl[:, self._motor_ids[names.ROBOT]] = _ROBOT_MOTORS[robot_actions]
    if self._enemy is not None and enemy_motors is None:
      enemy_motors = self._enemy.motors(self.scenes(), None if every else active)
    if not every and not ids.size:
      return StepEvents(goal=self._no_events.copy(), collision=self._no_events.copy(),
                        fault=self._no_events.copy())
    if self._enemy is None:
      self._batch.step(ids, nstep=self.substeps)
      collision = self._no_events.copy()
    else:
      self._ctrl[:, self._motor_ids[names.ENEMY]] = (
          np.clip(enemy_motors, -1, 1) * names.MOTOR_SPEED)
      # The sensor of each substep: the contacts its mj_step found.
      out = (self._substep_sensors if every else
             {"sensordata": self._substep_sensors["sensordata"][:ids.size]})
      found = self._batch.rollout(self.substeps, record=("sensordata",), ids=ids,
                                  out=out)["sensordata"]
      touched = (found[:, :, self._contact_adr] > 0).any(axis=1)
      if every:
        collision = touched
      else:
        collision = self._no_events.copy()
        collision[active] = touched
    self._state_changed()
    fault = self._faults()
    goal = self.ball_in_goal()
    if not every:
      fault &= active
      goal &= active
    if fault.any():
      goal &= ~fault
      collision &= ~fault
    return StepEvents(goal=goal, collision=collision, fault=fault)

  def _faults(self) -> np.ndarray:
    """(N,) bool: the simulations MuJoCo warned in since they were placed,
    which are then unplaced: invalid until `place` starts them again."""
    warned = self._batch.warning[:, :, 1].any(axis=1) & self._placed
    self._placed[warned] = False
    return warned

  def warnings(self, index: int) -> list[str]:
    """The names of the MuJoCo warnings simulation ``index`` has had since it
    was placed (e.g. ``["mjWARN_BADCTRL"]``)."""
    return [mujoco.mjtWarning(k).name for k in np.flatnonzero(self._batch.warning[index, :, 1])]

  def ball_in_goal(self) -> np.ndarray:
    """(N,) bool: the whole ball has crossed the goal line between the posts."""
    if not self.kind.with_ball:
      return self._no_events.copy()
    adr = self._qpos_adr[names.BALL]
    x, y = self._qpos[:, adr], self._qpos[:, adr + 1]
    return (y > names.GOAL_LINE_Y + names.BALL_RADIUS) & (np.abs(x) < names.GOAL_HALF_WIDTH)

  # --- Poses -----------------------------------------------------------------

  def _joints(self) -> np.ndarray:
    """(N, objects, 7) free-joint positions of the current state (cached)."""
    if self._joints_cache is None:
      self._joints_cache = self._qpos[:, self._free_qpos].reshape(
          self.num_envs, len(self.objects), _FREE_JOINT_QPOS)
    return self._joints_cache

  def _world(self, frame: _RigidFrame) -> tuple[np.ndarray, np.ndarray]:
    if self._rotations_cache is None:
      quats = self._joints()[:, :, 3:]
      self._rotations_cache = (pose_kernels.quat_to_mat(np.ascontiguousarray(quats))
                               if pose_kernels.AVAILABLE else _quat_to_mat(quats))
    rotation = self._rotations_cache[:, frame.object_index]
    position = self._joints()[:, frame.object_index, :3]
    if frame.is_origin:
      return position.copy(), rotation.copy()
    return position + rotation @ frame.pos, rotation @ frame.mat

  def _state_changed(self) -> None:
    self._joints_cache = None
    self._rotations_cache = None

  def poses(self) -> dict[str, np.ndarray]:
    """{object: (N, 3) x, y, yaw} as `SoccerPhysics.pose`, for each object present."""
    joints = self._joints()
    xy, yaw = joints[:, :, :2], yaw_from_quat(joints[:, :, 3:])
    return {name: np.concatenate([xy[:, k], yaw[:, k, None]], axis=1)
            for k, name in enumerate(self.objects)}

  def scenes(self) -> enemy_lib.Scenes:
    """What the enemy decides from: the current ground-truth poses."""
    poses = self.poses()
    return enemy_lib.Scenes(enemy=poses.get(names.ENEMY), robot=poses[names.ROBOT],
                            ball=poses.get(names.BALL))

  def camera_poses(self) -> tuple[np.ndarray, np.ndarray]:
    """(N, 3) world positions and (N, 3, 3) orientations (MuJoCo's cam_xmat:
    columns are the camera's x right, y up and z backward axes) of the robot
    camera "robot/eye", at the current state."""
    return self._world(self._camera)

  def enemy_camera_poses(self) -> tuple[np.ndarray, np.ndarray]:
    """As `camera_poses`, of the enemy's camera "enemy/eye" (the same camera
    as the robot's): what a learning enemy sees from."""
    if self._enemy_camera is None:
      raise ValueError(f"task {self.task!r} has no enemy, so no enemy camera")
    return self._world(self._enemy_camera)

  def body_frames(self) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """{object: ((N, 3) xpos, (N, 3, 3) xmat)} at the current state.

    Robots give their chassis body (robot.xml's "chassis", which holds the
    shell and every other geom), the ball its body, whose centre is the ball's.
    """
    return {name: self._world(frame) for name, frame in self._frames.items()}

  # --- Checkpoints -----------------------------------------------------------

  def get_state(self) -> dict[str, np.ndarray]:
    """Everything a restored batch needs to continue bit for bit (copies).

    The MuJoCo integration state of every simulation (time, positions,
    velocities, controls, solver warm start, ...), which simulations are
    placed and the enemy's per-simulation state (with its trials' keys and
    draw counts); an `np.savez`-able dict of arrays (no pickling).
    """
    state = {
        "task": np.array(self.task),
        "enemy_mode": np.array(self.enemy_mode),
        "physics": self._batch.state.copy(),
        "placed": self._placed.copy(),
    }
    if self._enemy is not None:
      for key, value in self._enemy.get_state().items():
        state[_ENEMY_STATE_PREFIX + key] = value
    return state

  def set_state(self, state: dict[str, np.ndarray]) -> None:
    """Restores a `get_state` of a batch of the same task, size and enemy."""
    missing = [key for key in _STATE_KEYS if key not in state]
    if missing:
      raise ValueError(f"state lacks {', '.join(missing)}; pass what get_state() returned")
    for key, mine in (("task", self.task), ("enemy_mode", self.enemy_mode)):
      if str(state[key]) != mine:
        raise ValueError(f"state is of {key} {str(state[key])!r}, this batch of {mine!r}; "
                         f"restore it into a BatchedSoccerPhysics({key}={str(state[key])!r})")
    physics = np.asarray(state["physics"])
    if physics.shape != self._batch.state.shape:
      raise ValueError(f"state['physics'] has shape {physics.shape}; this batch needs "
                       f"{self._batch.state.shape} (num_envs, MuJoCo state size)")
    self._batch.state[:] = physics
    self._placed[:] = state["placed"]
    if self._enemy is not None:
      self._enemy.set_state({key[len(_ENEMY_STATE_PREFIX):]: value
                             for key, value in state.items()
                             if key.startswith(_ENEMY_STATE_PREFIX)})
    self._batch.forward()
    self._state_changed()
