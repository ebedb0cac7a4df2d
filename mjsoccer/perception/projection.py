"""Projected perception: the features segmentation would find, from geometry.

Given the camera's pose and the poses and shapes of the ball, the enemy and
the goal, `Projector` computes for N scenes at once the `FeatureBatch` that
`features.extract_features` would measure on the rendered images, without
rendering. Pure numpy: no simulator inside (the tasks build the geometry from
their model, see `mjsoccer.tasks.projected`).

How, one image column at a time. Pixel column ``i`` samples the rays through
its centre ``x = i + 0.5``; they span a plane through the camera, close to
vertical (the camera only pitches and rolls a little). Each object's rows in
that column are found analytically:

* a sphere (the ball; the enemy's casters): the rows whose rays pass within
  its radius of its centre, exactly (a quadratic per column);
* an upright box (the enemy's shell, mast and tyre bottoms): the rays of the
  column's vertical plane that cross the box's footprint, from its near to
  its far side, up to its top and down to its bottom;
* the goal's blue face, whose edges decide its orientation, more closely:
  its white posts and side panels, as tall as the face, hide its ends from
  oblique views, so the visible part is the span between the lines from the
  camera past the posts' inner front corners, a flat rectangle; its image is
  a quadrilateral, sampled at the renderer's four multisample positions a
  pixel (`MSAA_SAMPLES`), with the colour rules of its edges (half-blue
  pixels, the crossbar's row, the frame's lighting). The end of the back
  panel shows above the wall from beyond a post.

Elsewhere a row counts when its pixel centre is covered by the object grown
by its `EdgeGrowth`: 4x multisampling blends colours along edges, and the
colour thresholds keep an edge pixel from about half coverage (see
`thresholds`), so each edge moves by a fraction of a pixel that depends on
the object's shading and what lies behind it. Rows become bits of one uint64
a column, so occlusion is bit arithmetic: the ball and the enemy hide the
goal (it lies behind the field), and whichever of the two is nearer hides the
other. The largest blob and its features then come from `column_blobs`.

Each object is projected only in the scenes where a sphere around it meets
the view. At N = 256 this costs about 12 us a scene where objects are in view
as often as at random placements, 17 us when they nearly always are (2
cores, numpy; see `mjsoccer.studies.agreement` for the accuracy).

Camera convention (MuJoCo's): the camera looks along its -z axis, x is right
and y is up; ``camera_mat``'s columns are these axes in world coordinates.
World z is up; the goal faces -y.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from mjsoccer.perception import projection_kernels as kernels
from mjsoccer.perception.camera_view import CameraModel
from mjsoccer.perception.camera_view import ColumnView
from mjsoccer.perception.column_blobs import MAX_ROWS
from mjsoccer.perception.column_blobs import BlobMeasure
from mjsoccer.perception.features import FeatureBatch
from mjsoccer.perception.goal_raster import GoalGeometry
from mjsoccer.perception.goal_raster import GoalRaster
from mjsoccer.perception.thresholds import DEFAULT_THRESHOLDS
from mjsoccer.perception.thresholds import min_blob_pixels

__all__ = ["CameraModel", "EdgeGrowth", "EnemyGeometry", "GoalGeometry",
           "MAX_ROWS", "Projector", "SceneGeometry"]



@dataclasses.dataclass(frozen=True)
class EdgeGrowth:
  """How far (pixels) an object's mask reaches past its true outline.

  With 4x multisampling (sample offsets +-1/8 and +-3/8 of a pixel) a pixel
  whose colour needs 2 of 4 samples grows the outline by 1/8 pixel, one that
  needs 3 shrinks it by 1/8. Fitted to the rendered edges of ~900 scenes
  at 80x60: the ball, darker towards its rim and its bottom, -0.2 at its
  sides, -0.075 at its top and -0.325 at its bottom; the enemy +1/8 at its
  top, lit from above. (The goal's face is sampled instead.)
  """

  top: float = 0.0
  bottom: float = 0.0
  side: float = 0.0


MSAA_HALF_COVERAGE_GROWTH = 0.125
BALL_GROWTH = EdgeGrowth(top=-0.075, bottom=-0.325, side=-0.2)
ENEMY_GROWTH = EdgeGrowth(top=MSAA_HALF_COVERAGE_GROWTH)
HIDER_GROWTH = MSAA_HALF_COVERAGE_GROWTH
"""Growth of an object's outline where it hides another: the hidden one's
colour needs 3 of 4 samples (a blend with a quarter of red or yellow keeps
the goal's blue and the ball's red in range, half does not)."""
_CULL_GROWTH, _CULL_MARGIN_M = 1.05, 0.005
"""The compiled enemy masks skip the columns that pass farther than the
parts' bounding sphere, grown by these (the parts pitch with the body, their
footprints only yaw), from its centre."""
RED_HIDES_YELLOW_GROWTH = 0.375
"""A quarter of red already moves yellow out of the enemy's hue range."""


@dataclasses.dataclass(frozen=True)
class EnemyGeometry:
  """The enemy's yellow parts in its body frame (metres), all upright."""

  box_centres: np.ndarray
  """(P, 3) centres of boxes with axes along the body's (shell, mast)."""
  box_half_sizes: np.ndarray
  """(P, 3)."""
  sphere_centres: np.ndarray
  """(Q, 3) centres of spheres (casters, wheel bottoms)."""
  sphere_radii: np.ndarray
  """(Q,)."""

  @property
  def bounds(self) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) corners of a box around all parts, in the body frame."""
    radii = self.sphere_radii[:, None]
    lower = np.concatenate([self.box_centres - self.box_half_sizes,
                            self.sphere_centres - radii]).min(axis=0)
    upper = np.concatenate([self.box_centres + self.box_half_sizes,
                            self.sphere_centres + radii]).max(axis=0)
    return lower, upper


@dataclasses.dataclass(frozen=True)
class SceneGeometry:
  """Shapes of the objects the camera can see, and how they are lit."""

  ball_radius: float
  goal: GoalGeometry
  enemy: EnemyGeometry
  headlight_ambient: float = 0.35
  headlight_diffuse: float = 0.45
  """The camera's headlight: a surface facing the view direction is lit
  ``ambient + diffuse``, one turned by angle t ``ambient + diffuse cos t``
  (walls and faces get nothing from the light overhead)."""
  goal_rgb: tuple[float, float, float] = (0.1, 0.2, 0.9)
  frame_rgb: tuple[float, float, float] = (0.85, 0.85, 0.85)
  """Paint of the goal's blue face and of its white frame."""


class Projector:
  """Projected `FeatureBatch`es of one camera and scene geometry.

  Construct once (it checks its inputs and precomputes the columns), then
  call with (N, ...) arrays of poses; everything is vectorised over scenes.
  Each object is only projected in the scenes where a sphere around it meets
  the view, so the cost follows how often objects are in sight.

  ``compiled``: the per-column work in `projection_kernels`, one compiled
  call per object and step, with the same bits as the numpy code (None:
  where numba is installed; False: numpy alone).
  """

  def __init__(self, camera: CameraModel, geometry: SceneGeometry,
               min_blob_fraction: float | None = None,
               ball_growth: EdgeGrowth = BALL_GROWTH,
               enemy_growth: EdgeGrowth = ENEMY_GROWTH,
               goal_s_min: int | None = None, compiled: bool | None = None):
    self._compiled = kernels.AVAILABLE if compiled is None else bool(compiled)
    if min_blob_fraction is None:
      min_blob_fraction = DEFAULT_THRESHOLDS.min_blob_fraction
    if goal_s_min is None:
      goal_s_min = DEFAULT_THRESHOLDS.goal.s_min
    self._camera = camera
    self._geometry = geometry
    self._ball_growth = ball_growth
    self._enemy_growth = enemy_growth
    self._view = view = ColumnView(camera)
    self._focal = view.focal
    self._goal = GoalRaster(view, geometry.goal, geometry.headlight_ambient,
                            geometry.headlight_diffuse, geometry.goal_rgb,
                            geometry.frame_rgb, goal_s_min, self._compiled)
    self._measure = BlobMeasure(camera.width, min_blob_pixels(
        min_blob_fraction, camera.width, camera.height), self._compiled)
    enemy = geometry.enemy
    self._enemy_lower, self._enemy_upper = enemy.bounds
    self._enemy_centre = (self._enemy_lower + self._enemy_upper) / 2
    self._enemy_radius = float(np.linalg.norm(self._enemy_upper
                                              - self._enemy_lower) / 2)
    self._enemy_box_centres = np.asarray(enemy.box_centres, float)
    self._enemy_box_halves = np.asarray(enemy.box_half_sizes, float)[:, None, :]
    self._enemy_sphere_centres = np.asarray(enemy.sphere_centres, float)
    self._enemy_sphere_radii = np.asarray(enemy.sphere_radii, float)[:, None, None]

  @property
  def camera(self) -> CameraModel:
    return self._camera

  @property
  def geometry(self) -> SceneGeometry:
    return self._geometry

  # --- Spheres ---------------------------------------------------------------

  def _sphere_rows(self, centre_cam, radius, growth: EdgeGrowth):
    """(top, bottom) slopes (..., M, W) of spheres, centres (..., M, 3) in
    camera coordinates (a radius each: a number or (..., 1, 1)); top <
    bottom in columns that miss them.

    A ray (a, b, -1) meets a sphere (centre c, radius r) when ``(c . ray)^2
    >= (|c|^2 - r^2) |ray|^2`` on the side in front: a quadratic in b for
    each column's a.
    """
    cx, cy, cz = (centre_cam[..., k:k + 1] for k in range(3))
    radius = radius + growth.side / self._focal * -cz
    spread = cx**2 + cz**2 - radius**2  # > 0: off the camera's vertical.
    reach = spread + cy**2  # |c|^2 - r^2
    along = cx * self._view.a - cz
    half_b = along * cy
    discriminant = half_b**2 + spread * (along**2
                                         - reach * self._view.a_squared_plus_1)
    seen = discriminant > 0
    seen &= along * spread + cy * half_b > 0  # In front of the camera.
    root = np.sqrt(np.maximum(discriminant, 0.0))
    inverse = 1.0 / spread
    top = (half_b + root) * inverse + (growth.top - growth.side) / self._focal
    bottom = (half_b - root) * inverse - (
        growth.bottom - growth.side) / self._focal
    return np.where(seen, top, -np.inf), bottom

  # --- Upright boxes ---------------------------------------------------------

  def _column_planes(self, camera_mat):
    """Per column (M, W), the world-horizontal direction (dx, dy) of its
    central ray (depth-scaled: the ray is ``a x_cam - z_cam``), and the
    slope coefficients: a point ``camera + t (dx, dy, 0) + (0, 0, dz)`` is
    seen at slope ``(alpha + beta s) / (gamma + delta s)``, ``s = dz / t``.
    """
    a = self._view.a
    right, up, back = camera_mat[:, :, 0], camera_mat[:, :, 1], camera_mat[:, :, 2]
    dx = a * right[:, 0:1] - back[:, 0:1]
    dy = a * right[:, 1:2] - back[:, 1:2]
    alpha = up[:, 0:1] * dx + up[:, 1:2] * dy
    gamma = -(back[:, 0:1] * dx + back[:, 1:2] * dy)
    return dx, dy, alpha, gamma, up[:, 2:3], -back[:, 2:3]

  def _box_rows(self, planes, camera_pos, centre, heading, half,
                growth: EdgeGrowth):
    """(top, bottom) slopes (..., M, W) of upright boxes; top < bottom in
    columns that miss them. ``centre`` (..., M, 3) world; ``heading`` (M, 2)
    the unit horizontal direction of their first axis; ``half`` (..., M, 3)
    (or (..., 1, 3)) half sizes.
    The footprint grows by ``growth.side`` pixels at its centre's distance.

    In each column's vertical plane the box is a rectangle: the ray's
    horizontal distances ``t_near .. t_far`` through the footprint (two slab
    tests) by the box's height; its top edge is highest at the near end when
    above the camera, at the far end when below.
    """
    dx, dy, alpha, gamma, beta, delta = planes
    offset = centre[..., :2] - camera_pos[:, :2]
    half_x, half_y = half[..., 0:1], half[..., 1:2]
    if growth.side:
      spread = growth.side / self._focal * np.hypot(offset[..., 0:1],
                                                    offset[..., 1:2])
      half_x, half_y = half_x + spread, half_y + spread
    hx, hy = heading[:, 0:1], heading[:, 1:2]
    t_near = t_far = None
    with np.errstate(divide="ignore", invalid="ignore"):
      for (px, py), extent in (((hx, hy), half_x), ((-hy, hx), half_y)):
        middle = px * offset[..., 0:1] + py * offset[..., 1:2]
        inverse_speed = 1.0 / (px * dx + py * dy)
        first = (middle - extent) * inverse_speed
        second = (middle + extent) * inverse_speed
        low, high = np.fmin(first, second), np.fmax(first, second)
        t_near = low if t_near is None else np.fmax(t_near, low)
        t_far = high if t_far is None else np.fmin(t_far, high)
      np.maximum(t_near, self._camera.near, out=t_near)
      seen = t_near <= t_far
      w_near, w_far = 1.0 / t_near, 1.0 / t_far
    rise = centre[..., 2:3] - camera_pos[:, 2:3]
    top_dz, bottom_dz = rise + half[..., 2:3], rise - half[..., 2:3]
    top_s = np.maximum(top_dz * w_near, top_dz * w_far)
    bottom_s = np.minimum(bottom_dz * w_near, bottom_dz * w_far)
    top = (alpha + beta * top_s) / (gamma + delta * top_s) + (
        growth.top / self._focal)
    bottom = (alpha + beta * bottom_s) / (gamma + delta * bottom_s) - (
        growth.bottom / self._focal)
    return np.where(seen, top, -np.inf), bottom

  # --- The goal --------------------------------------------------------------

  # --- The ball and the enemy ------------------------------------------------

  def _ball_masks(self, centre_cam, growth: EdgeGrowth):
    """(M, W) masks of balls centred at ``centre_cam`` (M, 3)."""
    if self._compiled:
      view = self._view
      return kernels.sphere_masks(
          np.ascontiguousarray(centre_cam), float(self._geometry.ball_radius), growth.top,
          growth.bottom, growth.side, view.a, view.a_squared_plus_1, view.focal,
          view.row_offset, view.height, view.table)
    top, bottom = self._sphere_rows(centre_cam, self._geometry.ball_radius,
                                    growth)
    return self._view.slope_masks(top, bottom)

  def _enemy_masks(self, camera_pos, camera_mat, enemy_pos, enemy_mat,
                   growth: EdgeGrowth, centre, centre_cam):
    """(M, W) masks of the enemy, all its parts (poses (M, ...)); ``centre``
    and ``centre_cam`` (M, 3) the middle of its parts in world and camera
    coordinates, which the compiled masks cull columns by."""
    heading = enemy_mat[:, :2, 0]
    box_centres = np.stack([enemy_pos + enemy_mat @ centre
                            for centre in self._enemy_box_centres])
    if self._compiled:
      view = self._view
      sphere_centres = np.stack([
          view.to_camera(enemy_pos + enemy_mat @ centre, camera_pos, camera_mat)
          for centre in self._enemy_sphere_centres]) if len(self._enemy_sphere_centres) else (
              np.zeros((0, len(camera_pos), 3)))
      return kernels.enemy_masks(
          camera_pos, camera_mat, box_centres, np.ascontiguousarray(heading),
          np.ascontiguousarray(self._enemy_box_halves[:, 0, :]), sphere_centres,
          self._enemy_sphere_radii.ravel(), growth.top, growth.bottom, growth.side, view.a,
          view.a_squared_plus_1, view.focal, self._camera.near, view.row_offset,
          view.height, view.table, centre, centre_cam,
          0.0 if growth.side else self._enemy_radius * _CULL_GROWTH + _CULL_MARGIN_M)
    heading = heading / np.linalg.norm(heading, axis=1, keepdims=True)
    planes = self._column_planes(camera_mat)
    # Every box at once, then every sphere: (parts, M, W).
    box_tops, box_bottoms = self._box_rows(planes, camera_pos, box_centres, heading,
                                           self._enemy_box_halves, growth)
    tops, bottoms = box_tops, box_bottoms
    if len(self._enemy_sphere_centres):
      sphere_centres = np.stack([self._view.to_camera(enemy_pos + enemy_mat @ centre,
                                                      camera_pos, camera_mat)
                                 for centre in self._enemy_sphere_centres])
      sphere_tops, sphere_bottoms = self._sphere_rows(sphere_centres,
                                                      self._enemy_sphere_radii, growth)
      tops = np.concatenate([tops, sphere_tops])
      bottoms = np.concatenate([bottoms, sphere_bottoms])
    # The parts touch: in each column their union is one run of rows.
    top = tops.max(axis=0)
    bottom = np.where(tops > -np.inf, bottoms, np.inf).min(axis=0)
    return self._view.slope_masks(top, bottom)

  def _ball_in_front(self, camera_pos, ball_pos, enemy_pos, enemy_mat):
    """(N,) whether the ball is nearer than the enemy where they overlap:
    the camera is on the ball's side of the plane separating the ball from
    the box around the enemy's parts."""
    ball = np.einsum("nji,nj->ni", enemy_mat, ball_pos - enemy_pos)
    camera = np.einsum("nji,nj->ni", enemy_mat, camera_pos - enemy_pos)
    closest = np.clip(ball, self._enemy_lower, self._enemy_upper)
    return np.einsum("ni,ni->n", ball - closest, camera - closest) > 0

  def __call__(self, camera_pos, camera_mat, ball_pos=None, enemy_pos=None,
               enemy_mat=None) -> FeatureBatch:
    """`FeatureBatch` of N scenes.

    Args:
      camera_pos: (N, 3) camera positions (world, metres).
      camera_mat: (N, 3, 3) camera orientations (columns: the camera's x
        right, y up and z back axes in world coordinates), e.g. MuJoCo's
        ``cam_xmat`` reshaped.
      ball_pos: (N, 3) ball centres, or None where the task has no ball.
      enemy_pos, enemy_mat: (N, 3) and (N, 3, 3) enemy body poses, or None
        where the task has no enemy.
    """
    camera_pos = np.asarray(camera_pos, float)
    camera_mat = np.asarray(camera_mat, float)
    n, width = len(camera_pos), self._camera.width
    goal = self._goal(camera_pos, camera_mat)
    goal_seen = (goal != 0).any(axis=1)
    ball = enemy = None
    if ball_pos is not None:
      ball_pos = np.asarray(ball_pos, float)
      ball_cam = self._view.to_camera(ball_pos, camera_pos, camera_mat)
      ball = np.zeros((n, width), np.uint64)
      scenes = np.flatnonzero(self._view.in_view(ball_cam,
                                            self._geometry.ball_radius))
      if scenes.size:
        ball[scenes] = self._ball_masks(ball_cam[scenes], self._ball_growth)
    if enemy_pos is not None:
      enemy_pos = np.asarray(enemy_pos, float)
      enemy_mat = np.asarray(enemy_mat, float)
      middle = enemy_pos + enemy_mat @ self._enemy_centre
      middle_cam = self._view.to_camera(middle, camera_pos, camera_mat)
      enemy = np.zeros((n, width), np.uint64)
      scenes = np.flatnonzero(self._view.in_view(middle_cam, self._enemy_radius))
      if scenes.size:
        enemy[scenes] = self._enemy_masks(
            camera_pos[scenes], camera_mat[scenes], enemy_pos[scenes],
            enemy_mat[scenes], self._enemy_growth, middle[scenes], middle_cam[scenes])
    # What lies in front hides what is behind, with the blend at the
    # boundary: the hider's outline grown by HIDER_GROWTH.
    hider = EdgeGrowth(HIDER_GROWTH, HIDER_GROWTH, HIDER_GROWTH)
    ball_seen = None if ball is None else (ball != 0).any(axis=1)
    enemy_seen = None if enemy is None else (enemy != 0).any(axis=1)
    if ball is not None:
      scenes = np.flatnonzero(ball_seen & goal_seen)
      if scenes.size:
        goal[scenes] &= ~self._ball_masks(ball_cam[scenes], hider)
    if enemy is not None:
      goal &= ~enemy  # Its own outline: its growth is close to HIDER_GROWTH.
    if ball is not None and enemy is not None:
      both = np.flatnonzero(ball_seen & enemy_seen)
      if both.size:
        front = self._ball_in_front(camera_pos[both], ball_pos[both],
                                    enemy_pos[both], enemy_mat[both])
        over = both[front]  # The ball hides part of the enemy ...
        if over.size:
          ball_hider = EdgeGrowth(RED_HIDES_YELLOW_GROWTH,
                                  RED_HIDES_YELLOW_GROWTH,
                                  RED_HIDES_YELLOW_GROWTH)
          enemy[over] &= ~self._ball_masks(ball_cam[over], ball_hider)
        under = both[~front]  # ... or the enemy hides part of the ball.
        ball[under] &= ~enemy[under]
    empty = np.zeros_like(goal)
    ball, goal, enemy = self._measure.scene_objects(
        empty if ball is None else ball, goal, empty if enemy is None else enemy)
    return FeatureBatch(ball=ball, goal=goal, enemy=enemy,
                        width=self._camera.width, height=self._camera.height)
