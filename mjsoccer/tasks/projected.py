"""Projected perception for the soccer scenes: the projection geometry read
from the MJCF model, and feature batches from simulator poses.

`mjsoccer.perception.projection` computes from poses and shapes the features
segmentation would find in the robot camera's image. This module gives it
the shapes and the camera of the compiled model, so nothing is written down
twice::

  projector = make_projector(physics)  # The default 80 x 60 camera.
  batch = features_from_poses(projector, cam_xpos, cam_xmat, ball_xpos,
                              enemy_xpos, enemy_xmat)  # (N, ...) arrays
  percept = BatchPerception(config, n_scenes=N)(batch)

or, for one `SoccerPhysics`, ``features_of_physics(projector, physics)``.

Approximations of the model's shapes (all else is exact): the enemy's tyres
show only below its shell (and 5 mm above it, left out); each is a thin box
over its contact line (`_TYRE_CONTACT_HALF_LENGTH_M`). The enemy is taken
upright (its yaw; its small pitch moves the parts' centres, not their axes).
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np

from mjsoccer.perception import projection
from mjsoccer.perception.features import FeatureBatch
from mjsoccer.perception.pipeline import DEFAULT_HORIZONTAL_FOV_DEG
from mjsoccer.perception.pipeline import DEFAULT_IMAGE_HEIGHT
from mjsoccer.perception.pipeline import DEFAULT_IMAGE_WIDTH
from mjsoccer.perception.thresholds import DEFAULT_THRESHOLDS
from mjsoccer.tasks import model as names

GOAL_FACE_GEOM = "goal_back"
GOAL_CROSSBAR_GEOM = "goal_crossbar"
GOAL_WALL_GEOMS = ("wall_north_west", "wall_north_east")
GOAL_FRAME_GEOMS = {"left": ("goal_post_left", "goal_side_left"),
                    "right": ("goal_post_right", "goal_side_right")}
BALL_GEOM = "ball_geom"
ENEMY_BODY = "enemy/chassis"
ENEMY_BOX_GEOMS = ("enemy/shell", "enemy/mast")
ENEMY_SPHERE_GEOMS = ("enemy/front_caster", "enemy/rear_caster")
ENEMY_TYRE_GEOMS = ("enemy/left_tyre", "enemy/right_tyre")
ENEMY_SHELL_GEOM = "enemy/shell"
ROBOT_CAMERA = names.ROBOT_CAMERA
_TYRE_CONTACT_HALF_LENGTH_M = 0.004
"""Half length of the box standing for a tyre's lowest part: the tyre's
bottom rises under a millimetre within 4 mm of its contact (radius 3 cm);
fitted over 4000 rendered scenes (the enemy's lowest row then agrees in 84 %
of them, against 81 % for a sphere in the tyre's middle)."""
_TYRE_OVERLAP_M = 0.002  # The tyre box reaches this far into the shell.


def _id(model, kind, name: str) -> int:
  index = mujoco.mj_name2id(model, kind, name)
  if index < 0:
    raise ValueError(f"the soccer model has no {kind.name[6:].lower()} "
                     f"{name!r}; projected perception needs it")
  return index


def _static_geom_box(model, data, name: str):
  """(lower, upper) world corners of an axis-aligned static box geom."""
  geom = _id(model, mujoco.mjtObj.mjOBJ_GEOM, name)
  if model.geom_type[geom] != mujoco.mjtGeom.mjGEOM_BOX:
    raise ValueError(f"geom {name!r} must be a box for projected perception")
  if not np.allclose(data.geom_xmat[geom].reshape(3, 3), np.eye(3)):
    raise ValueError(f"geom {name!r} must be axis-aligned for projected "
                     "perception")
  centre, half = data.geom_xpos[geom], model.geom_size[geom]
  return centre - half, centre + half


def goal_geometry(model, data) -> projection.GoalGeometry:
  """The blue face and the white frame beside it, from the model's geoms."""
  face_low, face_high = _static_geom_box(model, data, GOAL_FACE_GEOM)
  frames = {side: [_static_geom_box(model, data, g) for g in geoms]
            for side, geoms in GOAL_FRAME_GEOMS.items()}
  boxes = frames["left"] + frames["right"]
  if any(low[2] > face_low[2] or high[2] < face_high[2] for low, high in boxes):
    raise ValueError("the goal's posts and side panels must be at least as "
                     "tall as its back panel for projected perception")
  bar_low, bar_high = _static_geom_box(model, data, GOAL_CROSSBAR_GEOM)
  walls = [_static_geom_box(model, data, name) for name in GOAL_WALL_GEOMS]
  return projection.GoalGeometry(
      face_back_y=float(face_high[1]),
      wall_top_z=float(min(high[2] for _, high in walls)),
      wall_back_y=float(min(high[1] for _, high in walls)),
      crossbar_back_y=float(bar_high[1]), crossbar_z=float(bar_low[2]),
      face_y=float(face_low[1]),
      face_x_min=float(face_low[0]), face_x_max=float(face_high[0]),
      face_z_min=float(face_low[2]), face_z_max=float(face_high[2]),
      mouth_x_min=float(max(high[0] for _, high in frames["left"])),
      mouth_x_max=float(min(low[0] for low, _ in frames["right"])),
      frame_front_y=float(min(low[1] for low, _ in boxes)))


def _in_body(model, body: int, geom: int) -> np.ndarray:
  """A geom's centre in ``body``'s frame (bodies on the way not rotated)."""
  pos = model.geom_pos[geom].copy()
  parent = model.geom_bodyid[geom]
  while parent != body:
    if not np.allclose(model.body_quat[parent], (1, 0, 0, 0)):
      raise ValueError("projected perception needs the enemy's bodies "
                       "unrotated in its chassis")
    pos += model.body_pos[parent]
    parent = model.body_parentid[parent]
  return pos


def enemy_geometry(model) -> projection.EnemyGeometry:
  """The enemy's shell, mast, casters and tyres in its chassis frame."""
  body = _id(model, mujoco.mjtObj.mjOBJ_BODY, ENEMY_BODY)
  geom = lambda name: _id(model, mujoco.mjtObj.mjOBJ_GEOM, name)
  boxes = [geom(name) for name in ENEMY_BOX_GEOMS]
  spheres = [geom(name) for name in ENEMY_SPHERE_GEOMS]
  shell = geom(ENEMY_SHELL_GEOM)
  shell_bottom = (_in_body(model, body, shell)[2] - model.geom_size[shell][2])
  box_centres = [_in_body(model, body, g) for g in boxes]
  box_half_sizes = [model.geom_size[g].copy() for g in boxes]
  for name in ENEMY_TYRE_GEOMS:
    tyre = geom(name)
    centre = _in_body(model, body, tyre)
    radius, half_width = model.geom_size[tyre][:2]
    # What shows of a tyre is below the shell: a thin box over its contact
    # line, across the tyre's width, up into the shell.
    bottom = centre[2] - radius
    box_centres.append(np.array([centre[0], centre[1],
                                 (bottom + shell_bottom) / 2 + _TYRE_OVERLAP_M]))
    box_half_sizes.append(np.array([_TYRE_CONTACT_HALF_LENGTH_M, half_width,
                                    (shell_bottom - bottom) / 2
                                    + _TYRE_OVERLAP_M]))
  return projection.EnemyGeometry(
      box_centres=np.array(box_centres), box_half_sizes=np.array(box_half_sizes),
      sphere_centres=np.array([_in_body(model, body, g) for g in spheres]),
      sphere_radii=np.array([model.geom_size[g][0] for g in spheres], float))


def scene_geometry(physics) -> projection.SceneGeometry:
  """`SceneGeometry` of a `SoccerPhysics` (any task: unused parts are kept)."""
  model, data = physics.model.ptr, physics.data.ptr
  scratch = mujoco.MjData(model)
  mujoco.mj_kinematics(model, scratch)  # Static geoms' world poses.
  ball = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, BALL_GEOM)
  enemy = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, ENEMY_BODY)
  del data
  return projection.SceneGeometry(
      ball_radius=float(model.geom_size[ball][0]) if ball >= 0 else
      names.BALL_RADIUS,
      goal=goal_geometry(model, scratch),
      enemy=enemy_geometry(model) if enemy >= 0 else _NO_ENEMY)


_NO_ENEMY = projection.EnemyGeometry(
    box_centres=np.zeros((1, 3)), box_half_sizes=np.zeros((1, 3)),
    sphere_centres=np.zeros((1, 3)), sphere_radii=np.zeros(1))


def camera_model(physics, width: int, height: int,
                 horizontal_fov_deg: float = DEFAULT_HORIZONTAL_FOV_DEG) -> projection.CameraModel:
  """The robot camera at ``width`` x ``height`` and ``horizontal_fov_deg``
  (its fovy set as `SoccerPhysics.configure_robot_camera` sets it)."""
  physics.configure_robot_camera(width, height, horizontal_fov_deg)
  model = physics.model.ptr
  camera = _id(model, mujoco.mjtObj.mjOBJ_CAMERA, ROBOT_CAMERA)
  return projection.CameraModel(
      width=width, height=height, fovy_deg=float(model.cam_fovy[camera]),
      near=float(model.vis.map.znear * model.stat.extent))


def make_projector(physics, width: int = DEFAULT_IMAGE_WIDTH, height: int = DEFAULT_IMAGE_HEIGHT,
                   min_blob_fraction: float | None = None,
                   horizontal_fov_deg: float = DEFAULT_HORIZONTAL_FOV_DEG) -> projection.Projector:
  """A `Projector` of ``physics``' robot camera and scene shapes."""
  if min_blob_fraction is None:
    min_blob_fraction = DEFAULT_THRESHOLDS.min_blob_fraction
  return projection.Projector(camera_model(physics, width, height, horizontal_fov_deg),
                              scene_geometry(physics), min_blob_fraction)


@dataclasses.dataclass(frozen=True)
class PoseIds:
  """Where a `SoccerPhysics`' data holds the poses projection reads."""

  camera: int
  """Index into ``data.cam_xpos`` / ``cam_xmat``."""
  ball: int | None
  """Body index into ``data.xpos`` of the ball (None: no ball)."""
  enemy: int | None
  """Body index into ``data.xpos`` / ``xmat`` of the enemy's chassis."""


def pose_ids(physics) -> PoseIds:
  model = physics.model.ptr
  def body(name):
    index = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)
    return None if index < 0 else index
  return PoseIds(
      camera=_id(model, mujoco.mjtObj.mjOBJ_CAMERA, ROBOT_CAMERA),
      ball=body(names.BODY_NAMES[names.BALL]), enemy=body(ENEMY_BODY))


def features_from_poses(projector: projection.Projector, cam_xpos, cam_xmat,
                        ball_xpos=None, enemy_xpos=None,
                        enemy_xmat=None) -> FeatureBatch:
  """Projected features of N scenes from (N, ...) pose arrays.

  ``cam_xmat`` and ``enemy_xmat`` may be MuJoCo's flat (N, 9) rows or
  (N, 3, 3); pass None for an object the task does not have.
  """
  def matrices(mat):
    return None if mat is None else np.asarray(mat, float).reshape(-1, 3, 3)
  return projector(cam_xpos, matrices(cam_xmat), ball_xpos, enemy_xpos,
                   matrices(enemy_xmat))


def features_of_physics(projector: projection.Projector, physics,
                        ids: PoseIds | None = None) -> FeatureBatch:
  """Projected features (a batch of one) of a `SoccerPhysics`' current
  state (its ``data.cam_xpos`` etc., as of the last forward pass)."""
  ids = pose_ids(physics) if ids is None else ids
  data = physics.data.ptr
  ball = None if ids.ball is None else data.xpos[ids.ball][None]
  enemy_pos = enemy_mat = None
  if ids.enemy is not None:
    enemy_pos, enemy_mat = data.xpos[ids.enemy][None], data.xmat[ids.enemy][None]
  return features_from_poses(projector, data.cam_xpos[ids.camera][None],
                             data.cam_xmat[ids.camera][None], ball,
                             enemy_pos, enemy_mat)
