"""The soccer physics: poses by name, motors, contact events and the cameras."""

from __future__ import annotations

import functools
import math

import mujoco
import numpy as np
from dm_control.mujoco import engine

from mjsoccer import gl_backend
from mjsoccer.perception.pipeline import DEFAULT_HORIZONTAL_FOV_DEG
from mjsoccer.perception.pipeline import DEFAULT_IMAGE_HEIGHT
from mjsoccer.perception.pipeline import DEFAULT_IMAGE_WIDTH
from mjsoccer.tasks import model as names

# Centre distance below which robot and enemy are checked for contact at every
# physics substep: two footprint circles plus what both can travel in a step.
_CONTACT_WATCH_DISTANCE = 2 * names.ROBOT_RADIUS + 0.1


def vertical_fov_deg(width: int, height: int,
                     horizontal_fov_deg: float = DEFAULT_HORIZONTAL_FOV_DEG) -> float:
  """MuJoCo's `fovy` (vertical) giving `horizontal_fov_deg` across the image."""
  half = math.radians(horizontal_fov_deg) / 2
  return math.degrees(2 * math.atan(math.tan(half) * height / width))


def yaw_from_quat(quat: np.ndarray) -> np.ndarray:
  """Heading (radians) of (..., 4) (w, x, y, z) quaternions about the vertical."""
  quat = np.asarray(quat)
  w, x, y, z = quat[..., 0], quat[..., 1], quat[..., 2], quat[..., 3]
  return np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


class SoccerPhysics(engine.Physics):
  """Physics with named poses, motors, robot-enemy contact and the robot camera."""

  @functools.cached_property
  def _ids(self):
    model = self.model.ptr
    def find(kind, name):
      index = mujoco.mj_name2id(model, kind, name)
      return None if index < 0 else index
    joints = {name: find(mujoco.mjtObj.mjOBJ_JOINT, joint)
              for name, joint in names.FREE_JOINT_NAMES.items()}
    joints = {name: index for name, index in joints.items() if index is not None}
    bodies = {name: find(mujoco.mjtObj.mjOBJ_BODY, body)
              for name, body in names.BODY_NAMES.items() if name in joints}
    motors = {name: [find(mujoco.mjtObj.mjOBJ_ACTUATOR, m) for m in pair]
              for name, pair in names.MOTORS.items() if name in joints}
    sensor = find(mujoco.mjtObj.mjOBJ_SENSOR, names.ROBOT_ENEMY_CONTACT_SENSOR)
    return dict(
        joints=joints, bodies=bodies, motors=motors,
        qpos={n: model.jnt_qposadr[j] for n, j in joints.items()},
        dof={n: model.jnt_dofadr[j] for n, j in joints.items()},
        contact_sensor=None if sensor is None else model.sensor_adr[sensor],
        robot_camera=find(mujoco.mjtObj.mjOBJ_CAMERA, names.ROBOT_CAMERA),
        overhead_camera=find(mujoco.mjtObj.mjOBJ_CAMERA, names.OVERHEAD_CAMERA),
    )

  # --- Objects ---------------------------------------------------------------

  @property
  def objects(self) -> tuple[str, ...]:
    """Names of the objects this scene has, of "robot", "enemy" and "ball"."""
    return tuple(self._ids["joints"])

  def _check_object(self, name: str) -> None:
    if name not in self._ids["joints"]:
      raise ValueError(f"unknown object {name!r}; this scene has: "
                       f"{', '.join(self.objects)}")

  def pose(self, name: str) -> tuple[float, float, float]:
    """(x, y, yaw) of "robot", "enemy" or "ball" in metres and radians.

    The origin is the field's centre, +y points at the goal, and yaw 0 faces +x.
    """
    self._check_object(name)
    adr = self._ids["qpos"][name]
    x, y, _, w, qx, qy, qz = self.data.qpos[adr:adr + 7].tolist()
    # yaw_from_quat in plain floats: a pose is read several times a step.
    return x, y, math.atan2(2 * (w * qz + qx * qy), 1 - 2 * (qy * qy + qz * qz))

  def set_pose(self, name: str, x: float, y: float, yaw: float = 0.0) -> None:
    """Places an object at rest; the next observation shows the new scene."""
    self._check_object(name)
    limit = names.FIELD_HALF_SIZE + names.GOAL_DEPTH
    if not (abs(x) <= names.FIELD_HALF_SIZE and -names.FIELD_HALF_SIZE <= y <= limit):
      raise ValueError(f"pose ({x:.3f}, {y:.3f}) of {name!r} is off the field; "
                       f"x must be in [-1, 1] and y in [-1, {limit}] metres")
    adr = self._ids["qpos"][name]
    z = names.BALL_RADIUS if name == names.BALL else 0.0
    self.data.qpos[adr:adr + 3] = (x, y, z)
    self.data.qpos[adr + 3:adr + 7] = (math.cos(yaw / 2), 0, 0, math.sin(yaw / 2))
    dof = self._ids["dof"][name]
    self.data.qvel[dof:dof + 6] = 0
    mujoco.mj_forward(self.model.ptr, self.data.ptr)

  def set_motors(self, name: str, left: float, right: float) -> None:
    """Sets wheel commands of "robot" or "enemy", each in [-1, 1] of full speed."""
    self._check_object(name)
    left_id, right_id = self._ids["motors"][name]
    ctrl = self.data.ptr.ctrl
    ctrl[left_id] = min(max(float(left), -1.0), 1.0) * names.MOTOR_SPEED
    ctrl[right_id] = min(max(float(right), -1.0), 1.0) * names.MOTOR_SPEED

  # --- Events ----------------------------------------------------------------

  def ball_in_goal(self) -> bool:
    """Whether the whole ball has crossed the goal line between the posts."""
    if names.BALL not in self._ids["joints"]:
      return False
    x, y, _ = self.pose(names.BALL)
    return (y > names.GOAL_LINE_Y + names.BALL_RADIUS
            and abs(x) < names.GOAL_HALF_WIDTH)

  def robot_enemy_contact(self) -> bool:
    """Whether any robot geom touched any enemy geom at the last physics step.

    Reads the scene's contact sensor (`model.ROBOT_ENEMY_CONTACT_SENSOR`),
    computed with the contacts of the last `mj_step` or `mj_forward`.
    """
    adr = self._ids["contact_sensor"]
    return adr is not None and bool(self.data.sensordata[adr] > 0)

  @property
  def contact_in_last_step(self) -> bool:
    """Whether robot and enemy touched at any substep of the last `step`."""
    return getattr(self, "_contact_in_step", False)

  def step(self, nstep: int = 1) -> None:
    """Advances `nstep` substeps, noting any robot-enemy contact among them.

    While the two robots are far apart no contact is possible within a control
    step, and all substeps run in one call into MuJoCo; when they are close,
    each substep is checked. Afterwards the kinematics (body and camera poses)
    describe the new state, so that the camera sees the world as it is now,
    as the batched simulator's projection does; `mj_step` alone leaves them
    one substep behind. The dynamics are unchanged: every step recomputes them.
    """
    self._contact_in_step = False
    enemy = self._ids["joints"].get(names.ENEMY)
    near = False
    if enemy is not None:
      rx, ry, _ = self.pose(names.ROBOT)
      ex, ey, _ = self.pose(names.ENEMY)
      near = math.hypot(rx - ex, ry - ey) < _CONTACT_WATCH_DISTANCE
    if not near:
      super().step(nstep)
    else:
      for _ in range(nstep):
        super().step(1)
        if self.robot_enemy_contact():
          self._contact_in_step = True
    model, data = self.model.ptr, self.data.ptr
    mujoco.mj_kinematics(model, data)
    mujoco.mj_camlight(model, data)

  # --- Cameras ---------------------------------------------------------------

  def _renderer(self, key: str, width: int, height: int) -> mujoco.Renderer:
    renderers = self.__dict__.setdefault("_renderers", {})
    renderer = renderers.get(key)
    if renderer is None or (renderer.width, renderer.height) != (width, height):
      if renderer is not None:
        renderer.close()
      gl_backend.check()  # A MUJOCO_GL of no backend: refused before any frame.
      try:
        renderer = mujoco.Renderer(self.model.ptr, height, width)
      except Exception as error:  # OpenGL context creation failed.
        raise RuntimeError(gl_backend.cannot_start(error)) from error
      # The CPU renderer spends ~10x a frame on these; the robot camera needs none.
      for flag in (mujoco.mjtRndFlag.mjRND_SHADOW, mujoco.mjtRndFlag.mjRND_REFLECTION,
                   mujoco.mjtRndFlag.mjRND_SKYBOX):
        renderer.scene.flags[flag] = 0
      renderers[key] = renderer
    return renderer

  def configure_robot_camera(self, width: int, height: int,
                             horizontal_fov_deg: float = DEFAULT_HORIZONTAL_FOV_DEG) -> None:
    """Sets the robot camera's image size and horizontal angle (the paper's 30 degrees)."""
    camera = self._ids["robot_camera"]
    self.model.cam_fovy[camera] = vertical_fov_deg(width, height, horizontal_fov_deg)
    self._robot_camera_size = (width, height)

  def render_robot_camera(self) -> np.ndarray:
    """What the robot sees: a new (H, W, 3) uint8 RGB image."""
    width, height = getattr(self, "_robot_camera_size",
                            (DEFAULT_IMAGE_WIDTH, DEFAULT_IMAGE_HEIGHT))
    renderer = self._renderer("robot", width, height)
    renderer.update_scene(self.data.ptr, camera=self._ids["robot_camera"])
    return renderer.render()

  def render_overhead(self, width: int = 320, height: int = 320) -> np.ndarray:
    """The whole field from above, for videos: (H, W, 3) uint8 RGB."""
    renderer = self._renderer("overhead", width, height)
    renderer.update_scene(self.data.ptr, camera=self._ids["overhead_camera"])
    return renderer.render()

  def close_renderers(self) -> None:
    for renderer in self.__dict__.pop("_renderers", {}).values():
      renderer.close()
