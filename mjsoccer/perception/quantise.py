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

Thresholds come from the simulator's geometry (metres; 1 paper unit = 1 cm):
a horizontal camera 0.05 m above the floor, a 30-degree horizontal field of
view, a 0.06 m ball, a 0.50 m x 0.10 m goal on a 2 m x 2 m field, and an enemy
robot 0.16 m wide, 0.20 m long and 0.10 m tall.
"""

from __future__ import annotations

import dataclasses
import math

from mjsoccer.perception import states
from mjsoccer.perception.features import Box
from mjsoccer.perception.features import GoalFeatures
from mjsoccer.perception.features import ObjectFeatures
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


def position_of(centroid_x: float, width: int) -> int:
  """`states.LEFT` / `CENTER` / `RIGHT`: the third of the width holding x."""
  if centroid_x < width / 3:
    return states.LEFT
  if centroid_x < 2 * width / 3:
    return states.CENTER
  return states.RIGHT


def side_of(centroid_x: float, width: int) -> int:
  """`states.SIDE_LEFT` or `SIDE_RIGHT`: the image half holding x."""
  return states.SIDE_LEFT if centroid_x < width / 2 else states.SIDE_RIGHT


def size_of(angle_deg: float, small_below_deg: float,
            large_from_deg: float) -> int:
  """`states.SMALL` / `MEDIUM` / `LARGE` of an angular size."""
  if angle_deg < small_below_deg:
    return states.SMALL
  if angle_deg < large_from_deg:
    return states.MEDIUM
  return states.LARGE


def orientation_of(left_edge_height: float, right_edge_height: float,
                   tolerance: float) -> int:
  """`states.ORIENTATIONS` index from the goal's edge heights."""
  ratio = left_edge_height / right_edge_height
  if ratio > 1 + tolerance:
    return states.LEFT  # Left post nearer: robot left of the goal's axis.
  if ratio < 1 / (1 + tolerance):
    return states.RIGHT
  return states.CENTER  # "front"


def boxes_overlap(a: Box, b: Box) -> bool:
  """Whether two exclusive ``(x0, y0, x1, y1)`` boxes share any area."""
  return a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]


def grow_box(box: Box, margin: float) -> tuple[float, float, float, float]:
  return (box[0] - margin, box[1] - margin, box[2] + margin, box[3] + margin)


@dataclasses.dataclass
class ObjectMemory:
  """Where each object was last seen: the image half, and the ball's box."""

  ball_side: int = states.SIDE_LEFT
  goal_side: int = states.SIDE_LEFT
  enemy_side: int = states.SIDE_LEFT
  last_ball_bbox: Box | None = None
  """The ball's bbox when last seen; None until it is seen."""

  def reset(self, initial_side: int = states.SIDE_LEFT) -> None:
    """Forgets everything; unseen objects count as lost to ``initial_side``."""
    check_side(initial_side)
    self.ball_side = self.goal_side = self.enemy_side = initial_side
    self.last_ball_bbox = None

  def update(self, scene: SceneFeatures) -> None:
    """Records the objects visible in ``scene``; the others keep their memory,
    so updating twice with one scene is the same as once."""
    if scene.ball.visible:
      self.ball_side = side_of(scene.ball.centroid_x, scene.width)
      self.last_ball_bbox = scene.ball.bbox
    if scene.goal.visible:
      self.goal_side = side_of(scene.goal.centroid_x, scene.width)
    if scene.enemy.visible:
      self.enemy_side = side_of(scene.enemy.centroid_x, scene.width)


@dataclasses.dataclass(frozen=True, slots=True)
class SceneCodes:
  """Object codes (see `states`) of one scene."""

  ball: int
  """Ball code of S^c: 0-8 visible, 9/10 lost, 11 occluded."""
  ball_g: int
  """Ball code of S^g, which has no occluded state: an occluded ball counts as
  lost to the side where it was last seen."""
  goal: int
  enemy: int


def _ball_code(ball: ObjectFeatures, width: int, deg_per_pixel: float,
               config: QuantiserConfig) -> int:
  diameter_deg = max(ball.width, ball.height) * deg_per_pixel
  return states.visible_code(
      position_of(ball.centroid_x, width),
      size_of(diameter_deg, config.ball_small_below_deg,
              config.ball_large_from_deg))


def _goal_code(goal: GoalFeatures, width: int, deg_per_pixel: float,
               config: QuantiserConfig) -> int:
  height_deg = (goal.left_edge_height + goal.right_edge_height) / 2 * (
      deg_per_pixel)
  return states.goal_visible_code(
      position_of(goal.centroid_x, width),
      size_of(height_deg, config.goal_small_below_deg,
              config.goal_large_from_deg),
      orientation_of(goal.left_edge_height, goal.right_edge_height,
                     config.goal_orientation_tolerance))


def _enemy_code(enemy: ObjectFeatures, width: int, deg_per_pixel: float,
                config: QuantiserConfig) -> int:
  return states.visible_code(
      position_of(enemy.centroid_x, width),
      size_of(enemy.height * deg_per_pixel, config.enemy_small_below_deg,
              config.enemy_large_from_deg))


def ball_occluded(scene: SceneFeatures, memory: ObjectMemory,
                  margin_px: float) -> bool:
  """Section 6(c)'s "occluded": the ball has vanished where the enemy is."""
  if scene.ball.visible or not scene.enemy.visible:
    return False
  if memory.last_ball_bbox is None:
    return False
  return boxes_overlap(memory.last_ball_bbox,
                       grow_box(scene.enemy.bbox, margin_px))


def quantise_scene(scene: SceneFeatures, memory: ObjectMemory,
                   config: QuantiserConfig,
                   horizontal_fov_deg: float) -> SceneCodes:
  """`SceneCodes` of ``scene``; reads ``memory`` but does not update it."""
  width = scene.width
  deg_per_pixel = horizontal_fov_deg / width
  if scene.ball.visible:
    ball_g = ball = _ball_code(scene.ball, width, deg_per_pixel, config)
  else:
    ball_g = states.lost_code(states.N_BALL_VISIBLE, memory.ball_side)
    occluded = ball_occluded(scene, memory,
                             config.occlusion_margin_deg / deg_per_pixel)
    ball = states.BALL_OCCLUDED if occluded else ball_g
  if scene.goal.visible:
    goal = _goal_code(scene.goal, width, deg_per_pixel, config)
  else:
    goal = states.lost_code(states.N_GOAL_VISIBLE, memory.goal_side)
  if scene.enemy.visible:
    enemy = _enemy_code(scene.enemy, width, deg_per_pixel, config)
  else:
    enemy = states.lost_code(states.N_ENEMY_VISIBLE, memory.enemy_side)
  return SceneCodes(ball=ball, ball_g=ball_g, goal=goal, enemy=enemy)
