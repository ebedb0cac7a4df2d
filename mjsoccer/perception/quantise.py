"""Quantisers of sections 5.1/5.2/6(c): image features to object codes.

* position: the centroid's third of the image width (left / center / right);
* size: small / medium / large from the *angular* size, ``pixels *
  horizontal_fov_deg / width`` (square pixels), so the same scene gives the
  same state at any resolution;
* goal orientation: from the ratio of the goal's left and right edge heights;
* lost-left / lost-right: an invisible object is lost to the image half where
  `ObjectMemory` last saw it;
* occluded (S^c only): the ball is invisible, the enemy is visible, and the
  ball's last box overlaps the enemy's box grown by a margin.

Every quantiser works on numpy arrays of N scenes (a scalar is a batch of
none: a 0-d array), so the image pipeline and the projected one share them.

Thresholds come from the simulator's geometry (metres; 1 paper unit = 1 cm):
a horizontal camera 0.05 m above the floor, a 30-degree horizontal field of
view, a 0.06 m ball, a 0.50 m x 0.10 m goal on a 2 m x 2 m field, and an enemy
robot 0.16 m wide, 0.20 m long and 0.10 m tall.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from mjsoccer.perception import states
from mjsoccer.perception.features import Box
from mjsoccer.perception.features import FeatureBatch
from mjsoccer.perception.features import SceneFeatures

CAMERA_HEIGHT_M = 0.08  # On a mast above the robot's centre.
BALL_DIAMETER_M = 0.06
GOAL_WIDTH_M = 0.50
GOAL_HEIGHT_M = 0.10
ENEMY_HEIGHT_M = 0.085  # Top of its camera mast; the chassis is 0.055.
FIELD_LENGTH_M = 2.0

BALL_PUSH_DISTANCE_M = 0.35  # Camera to ball centre: close enough to push.
BALL_FAR_DISTANCE_M = 0.80
GOAL_NEAR_DISTANCE_M = FIELD_LENGTH_M / 3  # Near third of the field.
GOAL_FAR_DISTANCE_M = 2 * FIELD_LENGTH_M / 3  # Far third.
# Camera (at the robot's centre) to the enemy's near face: 0.35 m from the
# robot's bumper. Nearer, the enemy's base leaves the 22.7 degree vertical view
# (0.08 m below the camera: at 0.4 m) and its apparent height saturates.
ENEMY_COLLISION_DISTANCE_M = 0.45
ENEMY_FAR_DISTANCE_M = 0.80
GOAL_ORIENTATION_TOLERANCE = 0.15  # See QuantiserConfig.goal_orientation_tolerance.


def sphere_angle_deg(diameter_m: float, distance_m: float) -> float:
  """Angular diameter of a sphere whose centre is ``distance_m`` away."""
  return math.degrees(2 * math.asin(diameter_m / 2 / distance_m))


def upright_angle_deg(height_m: float, distance_m: float) -> float:
  """Apparent height of an upright object standing on the floor at
  ``distance_m``, seen by the horizontal camera at `CAMERA_HEIGHT_M`."""
  below = math.atan(CAMERA_HEIGHT_M / distance_m)
  above = math.atan((height_m - CAMERA_HEIGHT_M) / distance_m)
  return math.degrees(below + above)


def post_height_ratio(off_axis_deg: float, distance_m: float) -> float:
  """Near post's over far post's image height, for a camera ``distance_m``
  from the goal centre, ``off_axis_deg`` off its axis, facing the centre.

  A pinhole image height is proportional to 1 / depth, and the posts' depths
  along the optical axis are ``distance -+ (width / 2) sin(off_axis)``.
  """
  offset = GOAL_WIDTH_M / 2 * math.sin(math.radians(off_axis_deg))
  return (distance_m + offset) / (distance_m - offset)


@dataclasses.dataclass(frozen=True, slots=True)
class QuantiserConfig:
  """Size, orientation and occlusion thresholds, in degrees of visual angle."""

  ball_small_below_deg: float = sphere_angle_deg(
      BALL_DIAMETER_M, BALL_FAR_DISTANCE_M)  # 2 asin(0.03 / 0.80) = 4.30
  """Ball angular diameter below which it is "small": beyond 0.8 m, several
  pushes away."""
  ball_large_from_deg: float = sphere_angle_deg(
      BALL_DIAMETER_M, BALL_PUSH_DISTANCE_M)  # 2 asin(0.03 / 0.35) = 9.83
  """Ball angular diameter from which it is "large": within 0.35 m of the
  camera, close enough to push. It is measured as max(bbox width, height),
  which a ball cut by one image border (near and low, or at a side) keeps."""
  goal_small_below_deg: float = upright_angle_deg(
      GOAL_HEIGHT_M, GOAL_FAR_DISTANCE_M)  # 2 atan(0.05 / 1.333) = 4.30
  """Goal apparent height (mean of its edge heights) below which it is
  "small": in the far third of the 2 m field, beyond 1.33 m."""
  goal_large_from_deg: float = upright_angle_deg(
      GOAL_HEIGHT_M, GOAL_NEAR_DISTANCE_M)  # 2 atan(0.05 / 0.667) = 8.58
  """Goal apparent height from which it is "large": in the near third of the
  field, within 0.67 m."""
  goal_orientation_tolerance: float = GOAL_ORIENTATION_TOLERANCE
  """left/right edge-height ratio above ``1 + tolerance`` reads "left" (the
  left edge is nearer: the robot stands left of the goal's axis), below
  ``1 / (1 + tolerance)`` "right", else "front". A flat goal face 30 degrees
  off axis at 1 m shows a ratio of 1.125 / 0.875 = 1.29 (`post_height_ratio`),
  but in the simulated goal the near side panel hides the near end of the blue
  back panel from oblique views, and the rendered ratio there is only about
  1.15-1.25 (measured at 80x60 and 160x120). 0.15 splits "front" from the
  sides at about 25-30 degrees off axis at mid-field. It is near a one-pixel
  error on a far goal at 80x60 (7 pixels tall at 2 m: 14 %), so a far goal's
  orientation is noisy there."""
  enemy_small_below_deg: float = upright_angle_deg(
      ENEMY_HEIGHT_M, ENEMY_FAR_DISTANCE_M)  # atan(0.08/0.8) + atan(0.005/0.8) = 6.07
  """Enemy apparent height (bbox height) below which it is "small": its near
  face beyond 0.8 m, no threat for several steps."""
  enemy_large_from_deg: float = upright_angle_deg(
      ENEMY_HEIGHT_M, ENEMY_COLLISION_DISTANCE_M)  # atan(.08/.45) + atan(.005/.45) = 10.72
  """Enemy apparent height from which it is "large", about to collide: its
  near face within 0.45 m of the camera, 0.35 m from the robot's bumper. Must
  stay below what the view can show of it (11.4 degrees below the horizon at
  4:3, plus the mast above), where a nearer enemy's height saturates."""
  occlusion_margin_deg: float = 2.0
  """How far (degrees, ~11 pixels at 160 wide) the enemy's box is grown before
  testing overlap with the ball's last box: the two move relative to each
  other between the ball's last sighting and now."""

  def __post_init__(self):
    for field in dataclasses.fields(self):
      value = getattr(self, field.name)
      if isinstance(value, bool) or not isinstance(value, (int, float)) or (
          not math.isfinite(value)):
        raise ValueError(f"{field.name} must be a finite number; got {value!r}")
    for name in ("ball_small_below_deg", "ball_large_from_deg",
                 "goal_small_below_deg", "goal_large_from_deg",
                 "enemy_small_below_deg", "enemy_large_from_deg"):
      value = getattr(self, name)
      if not 0.0 < value < 180.0:
        raise ValueError(f"{name} = {value} is out of range; expected an angle "
                         "with 0 < angle < 180 degrees")
    for obj in ("ball", "goal", "enemy"):
      small = getattr(self, f"{obj}_small_below_deg")
      large = getattr(self, f"{obj}_large_from_deg")
      if small >= large:
        raise ValueError(f"{obj}_small_below_deg = {small} must be below "
                         f"{obj}_large_from_deg = {large}, or nothing is medium")
    if self.goal_orientation_tolerance <= 0.0:
      raise ValueError("goal_orientation_tolerance = "
                       f"{self.goal_orientation_tolerance} is out of range; "
                       "expected > 0 (e.g. 0.286)")
    if self.occlusion_margin_deg < 0.0:
      raise ValueError(f"occlusion_margin_deg = {self.occlusion_margin_deg} is "
                       "out of range; expected >= 0 degrees")


def check_side(side: int) -> int:
  if side not in (states.SIDE_LEFT, states.SIDE_RIGHT):
    raise ValueError(f"side {side!r} is not a side; use states.SIDE_LEFT "
                     f"({states.SIDE_LEFT}) or states.SIDE_RIGHT "
                     f"({states.SIDE_RIGHT})")
  return side


def position_of(centroid_x, width: int):
  """`states.LEFT` / `CENTER` / `RIGHT`: the third of the width holding x."""
  centroid_x = np.asarray(centroid_x)
  return ((centroid_x >= width / 3).astype(np.int64)
          + (centroid_x >= 2 * width / 3))


def side_of(centroid_x, width: int):
  """`states.SIDE_LEFT` or `SIDE_RIGHT`: the image half holding x."""
  return (np.asarray(centroid_x) >= width / 2).astype(np.int64)


def size_of(angle_deg, small_below_deg: float, large_from_deg: float):
  """`states.SMALL` / `MEDIUM` / `LARGE` of an angular size."""
  angle_deg = np.asarray(angle_deg)
  return ((angle_deg >= small_below_deg).astype(np.int64)
          + (angle_deg >= large_from_deg))


def orientation_of(left_edge_height, right_edge_height, tolerance: float):
  """`states.ORIENTATIONS` index from the goal's edge heights: "left" when
  the left edge is over ``1 + tolerance`` times the right (the left post is
  nearer: the robot is left of the goal's axis), "right" when under
  ``1 / (1 + tolerance)`` times, else "front"."""
  with np.errstate(divide="ignore", invalid="ignore"):
    ratio = np.divide(left_edge_height, right_edge_height, dtype=float)
  return (states.CENTER - (ratio > 1 + tolerance).astype(np.int64)
          + (ratio < 1 / (1 + tolerance)))


def boxes_overlap(a, b):
  """Whether exclusive ``(..., 4)`` ``(x0, y0, x1, y1)`` boxes share area."""
  a, b = np.asarray(a), np.asarray(b)
  return ((a[..., 0] < b[..., 2]) & (b[..., 0] < a[..., 2])
          & (a[..., 1] < b[..., 3]) & (b[..., 1] < a[..., 3]))


def grow_box(box, margin: float):
  """``box`` (``(..., 4)``) grown by ``margin`` on every side."""
  return np.asarray(box) + np.array([-margin, -margin, margin, margin])


@dataclasses.dataclass(frozen=True, slots=True)
class SceneMemory:
  """One scene's `ObjectMemory`: the side each object was last seen on."""

  ball_side: int
  goal_side: int
  enemy_side: int
  last_ball_bbox: Box | None
  """The ball's bbox when last seen; None until it is seen."""


class ObjectMemory:
  """Where each object was last seen, in each of N scenes: the image half,
  and the ball's box.

  Arrays, one entry a scene: ``ball_side``, ``goal_side``, ``enemy_side``
  (`states.SIDE_LEFT` / `SIDE_RIGHT`), ``last_ball_bbox`` (N, 4) and
  ``ball_seen`` (whether ``last_ball_bbox`` holds a sighting).
  """

  FIELDS = ("ball_side", "goal_side", "enemy_side", "last_ball_bbox", "ball_seen")
  """The memory's arrays, one entry a scene."""

  def __init__(self, n_scenes: int = 1, initial_side: int = states.SIDE_LEFT):
    if n_scenes < 1:
      raise ValueError(f"n_scenes must be >= 1; got {n_scenes}")
    check_side(initial_side)
    self.ball_side = np.full(n_scenes, initial_side, np.int64)
    self.goal_side = self.ball_side.copy()
    self.enemy_side = self.ball_side.copy()
    self.last_ball_bbox = np.zeros((n_scenes, 4), np.int64)
    self.ball_seen = np.zeros(n_scenes, bool)

  def __len__(self) -> int:
    return len(self.ball_side)

  def reset(self, ids=slice(None), initial_sides=states.SIDE_LEFT) -> None:
    """Forgets everything in scenes ``ids`` (indices, a mask or a slice;
    default all); their unseen objects count as lost to ``initial_sides``
    (one side, or one a scene in ``ids``)."""
    sides = np.asarray(initial_sides)
    if not np.isin(sides, (states.SIDE_LEFT, states.SIDE_RIGHT)).all():
      bad = sides[~np.isin(sides, (states.SIDE_LEFT, states.SIDE_RIGHT))]
      check_side(bad.ravel()[0].item())
    for side in (self.ball_side, self.goal_side, self.enemy_side):
      side[ids] = sides
    self.last_ball_bbox[ids] = 0
    self.ball_seen[ids] = False

  def update(self, batch: FeatureBatch) -> None:
    """Records the objects visible in ``batch`` (one scene a memory entry);
    the others keep their memory, so updating twice with one batch is the
    same as once."""
    width = batch.width
    for memory, seen in ((self.ball_side, batch.ball),
                         (self.goal_side, batch.goal),
                         (self.enemy_side, batch.enemy)):
      np.copyto(memory, side_of(seen.centroid_x, width), where=seen.visible)
    np.copyto(self.last_ball_bbox, batch.ball.bbox,
              where=batch.ball.visible[:, None])
    self.ball_seen |= batch.ball.visible

  def take(self, ids) -> "ObjectMemory":
    """A copy holding only scenes ``ids`` (an index array), in that order."""
    part = ObjectMemory.__new__(ObjectMemory)
    for name in self.FIELDS:
      setattr(part, name, getattr(self, name)[ids])
    return part

  def put(self, ids, part: "ObjectMemory") -> None:
    """Writes ``part`` (from `take`) back into scenes ``ids``."""
    for name in self.FIELDS:
      getattr(self, name)[ids] = getattr(part, name)

  def scene(self, index: int) -> SceneMemory:
    """A copy of scene ``index``'s memory."""
    bbox = (tuple(int(v) for v in self.last_ball_bbox[index])
            if self.ball_seen[index] else None)
    return SceneMemory(int(self.ball_side[index]), int(self.goal_side[index]),
                       int(self.enemy_side[index]), bbox)


@dataclasses.dataclass(frozen=True, slots=True)
class SceneCodes:
  """Object codes (see `states`) of one scene, or arrays of them over N."""

  ball: int
  """Ball code of S^c: 0-8 visible, 9/10 lost, 11 occluded."""
  ball_g: int
  """Ball code of S^g, which has no occluded state: an occluded ball counts as
  lost to the side where it was last seen."""
  goal: int
  enemy: int


def _size_scale(batch: FeatureBatch, horizontal_fov_deg: float) -> float:
  return horizontal_fov_deg / batch.width  # Degrees a pixel.


def ball_occluded(batch: FeatureBatch, memory: ObjectMemory,
                  margin_px: float):
  """Section 6(c)'s "occluded" in each scene: the ball has vanished where
  the enemy is (its last box overlaps the enemy's, grown by the margin)."""
  return (~batch.ball.visible & batch.enemy.visible & memory.ball_seen
          & boxes_overlap(memory.last_ball_bbox,
                          grow_box(batch.enemy.bbox, margin_px)))


def quantise_batch(batch: FeatureBatch, memory: ObjectMemory,
                   config: QuantiserConfig,
                   horizontal_fov_deg: float) -> SceneCodes:
  """`SceneCodes` of arrays, one code a scene of ``batch``; reads ``memory``
  (one entry a scene) but does not update it."""
  width = batch.width
  deg_per_pixel = _size_scale(batch, horizontal_fov_deg)
  ball, goal, enemy = batch.ball, batch.goal, batch.enemy

  ball_box_px = np.maximum(ball.bbox[:, 2] - ball.bbox[:, 0],
                           ball.bbox[:, 3] - ball.bbox[:, 1])
  ball_seen_code = states.visible_code(
      position_of(ball.centroid_x, width),
      size_of(ball_box_px * deg_per_pixel, config.ball_small_below_deg,
              config.ball_large_from_deg))
  ball_g = np.where(ball.visible, ball_seen_code,
                    states.lost_code(states.N_BALL_VISIBLE, memory.ball_side))
  occluded = ball_occluded(batch, memory,
                           config.occlusion_margin_deg / deg_per_pixel)
  ball_c = np.where(occluded, states.BALL_OCCLUDED, ball_g)

  goal_height_deg = (goal.left_edge_height + goal.right_edge_height) / 2 * (
      deg_per_pixel)
  goal_seen_code = states.goal_visible_code(
      position_of(goal.centroid_x, width),
      size_of(goal_height_deg, config.goal_small_below_deg,
              config.goal_large_from_deg),
      orientation_of(goal.left_edge_height, goal.right_edge_height,
                     config.goal_orientation_tolerance))
  goal_code = np.where(goal.visible, goal_seen_code,
                       states.lost_code(states.N_GOAL_VISIBLE, memory.goal_side))

  enemy_seen_code = states.visible_code(
      position_of(enemy.centroid_x, width),
      size_of((enemy.bbox[:, 3] - enemy.bbox[:, 1]) * deg_per_pixel,
              config.enemy_small_below_deg, config.enemy_large_from_deg))
  enemy_code = np.where(enemy.visible, enemy_seen_code,
                        states.lost_code(states.N_ENEMY_VISIBLE,
                                         memory.enemy_side))
  return SceneCodes(ball=ball_c, ball_g=ball_g, goal=goal_code,
                    enemy=enemy_code)


def quantise_scene(scene: SceneFeatures, memory: SceneMemory,
                   config: QuantiserConfig,
                   horizontal_fov_deg: float) -> SceneCodes:
  """`quantise_batch` of one scene, in plain Python: the same codes (a test
  holds the two equal) without a batch's array overhead, for the one camera
  of the rendered env and the real robot. Reads ``memory``; `remember`
  gives the memory after the scene."""
  width = scene.width
  deg_per_pixel = horizontal_fov_deg / width
  ball, goal, enemy = scene.ball, scene.goal, scene.enemy

  def position(x):
    return (x >= width / 3) + (x >= 2 * width / 3)

  def size(angle_deg, small_below_deg, large_from_deg):
    return (angle_deg >= small_below_deg) + (angle_deg >= large_from_deg)

  if ball.visible:
    x0, y0, x1, y1 = ball.bbox
    ball_g = states.visible_code(
        position(ball.centroid_x),
        size(max(x1 - x0, y1 - y0) * deg_per_pixel,
             config.ball_small_below_deg, config.ball_large_from_deg))
  else:
    ball_g = states.lost_code(states.N_BALL_VISIBLE, memory.ball_side)
  ball_c = ball_g
  if not ball.visible and enemy.visible and memory.last_ball_bbox is not None:
    margin = config.occlusion_margin_deg / deg_per_pixel
    a, b = memory.last_ball_bbox, enemy.bbox
    if (a[0] < b[2] + margin and b[0] - margin < a[2]
        and a[1] < b[3] + margin and b[1] - margin < a[3]):
      ball_c = states.BALL_OCCLUDED

  if goal.visible:
    left, right = goal.left_edge_height, goal.right_edge_height
    tolerance = config.goal_orientation_tolerance
    if right == 0:  # numpy's division: +inf, or nan for 0 / 0 (front).
      ratio = math.inf if left > 0 else math.nan
    else:
      ratio = left / right
    orientation = states.CENTER - (ratio > 1 + tolerance) + (ratio < 1 / (1 + tolerance))
    goal_code = states.goal_visible_code(
        position(goal.centroid_x),
        size((left + right) / 2 * deg_per_pixel, config.goal_small_below_deg,
             config.goal_large_from_deg),
        orientation)
  else:
    goal_code = states.lost_code(states.N_GOAL_VISIBLE, memory.goal_side)

  if enemy.visible:
    enemy_code = states.visible_code(
        position(enemy.centroid_x),
        size((enemy.bbox[3] - enemy.bbox[1]) * deg_per_pixel,
             config.enemy_small_below_deg, config.enemy_large_from_deg))
  else:
    enemy_code = states.lost_code(states.N_ENEMY_VISIBLE, memory.enemy_side)
  return SceneCodes(ball=int(ball_c), ball_g=int(ball_g), goal=int(goal_code),
                    enemy=int(enemy_code))


def remember(memory: SceneMemory, scene: SceneFeatures) -> SceneMemory:
  """`ObjectMemory.update` of one scene: ``memory`` after seeing ``scene``."""
  half = scene.width / 2
  def side(seen, last):
    return int(seen.centroid_x >= half) if seen.visible else last
  return SceneMemory(
      side(scene.ball, memory.ball_side), side(scene.goal, memory.goal_side),
      side(scene.enemy, memory.enemy_side),
      tuple(int(v) for v in scene.ball.bbox) if scene.ball.visible
      else memory.last_ball_bbox)
