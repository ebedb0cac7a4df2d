"""The goal's blue face in the robot camera's image, sample by sample.

The goal's orientation comes from the heights of its blob's edge columns, a
few pixels each at 80x60, so its face is drawn more closely than the other
objects. The white posts and side panels, as tall as the face, hide its ends
from oblique views; what they hide depends on the top view only, so the
visible part is the span between the lines from the camera past the posts'
inner front corners: a flat rectangle, whose image is a quadrilateral. Each
pixel is sampled at the renderer's four multisample positions
(`MSAA_SAMPLES`) and is blue when enough samples are, by the colour rules of
its edge: half-blue pixels, one blue sample beside white under the dark sky
(`GoalRaster._crossbar_row`), the frame's lighting (`_frame_edge_shifts`).
Seen from beyond a post, the end of the back panel shows above the wall.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from mjsoccer.perception import projection_kernels as kernels
from mjsoccer.perception.camera_view import ROW_ROUNDING
from mjsoccer.perception.camera_view import ColumnView
from mjsoccer.perception.thresholds import CHANNEL_MAX

MSAA_SAMPLES = ((-0.125, 0.375), (0.375, 0.125), (-0.375, -0.125),
                (0.125, -0.375))
"""The renderer's 4x multisample positions: (right, down) offsets from a
pixel's centre, in pixels (OpenGL's standard pattern, whose y points up, in
the image flipped top to bottom). Fitted: with it the goal's edge columns
match the rendered ones in 89 % of scenes, against 71 % with pixel centres
and 78 % with the pattern upside down."""
GOAL_MIN_SAMPLES = 2
"""Samples of a pixel that must be blue for the goal's mask: a half-blue
blend with the floor, a wall or the dark sky stays in its colour range
(`_second_smallest` picks the rows that 2 of 4 samples cover)."""
MIN_FACE_DEPTH = 0.05  # Metres; the goal face is cut where it gets nearer.


_THIRD_SAMPLE_SHIFT = 0.25  # Pixels between the 2nd and 3rd sample across.


_SAMPLE_DX = np.array([dx for dx, _ in MSAA_SAMPLES])[:, None, None]
_SAMPLE_DY = np.array([dy for _, dy in MSAA_SAMPLES])[:, None, None]


def _half_blue_brightness_ratio(goal_rgb, frame_rgb, s_min: int) -> float:
  """Least face/frame brightness ratio at which a half-blue, half-white
  pixel keeps the goal's minimum saturation: with face colour ``L c`` and
  frame ``L' w``, S = (L (c_max - c_min)) / (L c_max + L' w) >= s_min / 255
  (the frame is grey; blue is the blend's largest channel)."""
  s = s_min / CHANNEL_MAX
  spread = max(goal_rgb) - min(goal_rgb)
  white = max(frame_rgb)
  return s * white / (spread - s * max(goal_rgb))


def _second_smallest(a, b, c, d):
  """Elementwise second smallest of four arrays."""
  return np.minimum(np.maximum(np.minimum(a, b), np.minimum(c, d)),
                    np.minimum(np.maximum(a, b), np.maximum(c, d)))


@dataclasses.dataclass(frozen=True)
class GoalGeometry:
  """The goal's blue face and the white frame beside it, in world metres.

  The face is the front of the back panel: the rectangle ``face_x_min ..
  face_x_max`` by ``face_z_min .. face_z_max`` in the plane ``y = face_y``,
  facing -y. The posts and side panels on either side run from
  ``frame_front_y`` back to the face, with inner faces at ``x =
  mouth_x_min`` and ``x = mouth_x_max``, and are at least as tall as it.
  The crossbar above spans the face's width.
  """

  face_y: float
  face_x_min: float
  face_x_max: float
  face_z_min: float
  face_z_max: float
  mouth_x_min: float
  mouth_x_max: float
  frame_front_y: float
  crossbar_back_y: float
  """The white crossbar over the mouth: its lower face's back edge (the
  edge the camera, below it, sees lowest) at this y ..."""
  crossbar_z: float
  """... and this height."""
  face_back_y: float
  """The back of the blue panel: its ends, ``face_back_y - face_y`` deep,
  are blue too."""
  wall_top_z: float
  wall_back_y: float
  """The walls beside the goal: their top and their back face."""


class GoalRaster:
  """Column masks of the goal's blue face, for N camera poses at once.

  ``compiled``: cull and sample in `projection_kernels` (the same bits as
  the numpy code; None: where numba is installed).
  """

  def __init__(self, view: ColumnView, goal: GoalGeometry,
               headlight_ambient: float, headlight_diffuse: float,
               goal_rgb, frame_rgb, goal_s_min: int, compiled: bool | None = None):
    self._compiled = kernels.AVAILABLE if compiled is None else bool(compiled)
    self._view = view
    self._goal = goal
    self._ambient, self._diffuse = headlight_ambient, headlight_diffuse
    self._half_blue_ratio = _half_blue_brightness_ratio(goal_rgb, frame_rgb,
                                                        goal_s_min)

  def span(self, camera_pos):
    """(M,) ends ``left, right`` (world x) of the part of the blue face that
    the frame leaves visible from each camera position."""
    goal = self._goal
    cx, cy = camera_pos[:, 0], camera_pos[:, 1]
    depth_ratio = (goal.face_y - cy) / (goal.frame_front_y - cy)
    # Past the right frame's inner front corner, seen from its right ...
    right = np.where(cx > goal.mouth_x_max,
                     cx + (goal.mouth_x_max - cx) * depth_ratio,
                     goal.mouth_x_max)
    left = np.where(cx < goal.mouth_x_min,
                    cx + (goal.mouth_x_min - cx) * depth_ratio,
                    goal.mouth_x_min)
    return (np.maximum(left, goal.face_x_min),
            np.minimum(right, goal.face_x_max))

  def __call__(self, camera_pos, camera_mat):
    """(N, W) masks of the goal's blue face where nothing in the field
    hides it.

    The visible part of the face is a flat rectangle, so its image is a
    quadrilateral: straight top and bottom edges between (nearly vertical)
    side edges. Its pixels are found sample by sample: a pixel is blue when
    at least `GOAL_MIN_SAMPLES` of its `MSAA_SAMPLES` fall inside.
    """
    view = self._view
    goal = self._goal
    if self._compiled:
      return self._compiled_masks(camera_pos, camera_mat)
    left, right = self.span(camera_pos)
    middle_z = (goal.face_z_min + goal.face_z_max) / 2
    # Keep the face in front of the camera: cut it where its depth
    # (linear along x) falls below MIN_FACE_DEPTH.
    depth_at_0 = -view.to_camera(
        np.stack([np.zeros_like(left), np.full_like(left, goal.face_y),
                  np.full_like(left, middle_z)], axis=1),
        camera_pos, camera_mat)[:, 2]
    depth_per_x = -camera_mat[:, 0, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
      limit = (MIN_FACE_DEPTH - depth_at_0) / depth_per_x
    left = np.where(depth_per_x > 0, np.maximum(left, limit), left)
    right = np.where(depth_per_x < 0, np.minimum(right, limit), right)
    seen = (right > left) & (depth_at_0 + np.minimum(
        left * depth_per_x, right * depth_per_x) > 0)
    centre = np.stack([(left + right) / 2, np.full_like(left, goal.face_y),
                       np.full_like(left, middle_z)], axis=1)
    radius = np.hypot((right - left) / 2, (goal.face_z_max - goal.face_z_min) / 2)
    seen &= view.in_view(view.to_camera(centre, camera_pos, camera_mat),
                          radius)
    masks = np.zeros((len(camera_pos), view.width), np.uint64)
    scenes = np.flatnonzero(seen)
    if scenes.size:
      corners = np.empty((scenes.size, 4, 3))
      corners[:, 0::2, 0] = left[scenes, None]
      corners[:, 1::2, 0] = right[scenes, None]
      corners[:, :, 1] = goal.face_y
      corners[:, :2, 2] = goal.face_z_max
      corners[:, 2:, 2] = goal.face_z_min
      pos, mat = camera_pos[scenes], camera_mat[scenes]
      first, stop, tops, outsides = self._quad_samples(
          corners, pos, mat, *self._frame_edge_shifts(pos, mat))
      masks[scenes] = view.row_masks(first, stop) | self._crossbar_row(
          scenes, left, right, camera_pos, camera_mat, first, tops, outsides)
    self._add_end_strips(masks, camera_pos, camera_mat)
    return masks

  def _compiled_masks(self, camera_pos, camera_mat):
    """`__call__` in compiled kernels (`projection_kernels`): the same culling
    and masks, the views' tests in numpy."""
    view = self._view
    goal = self._goal
    camera_pos = np.ascontiguousarray(camera_pos, float)
    camera_mat = np.ascontiguousarray(camera_mat, float)
    (left, right, face_seen, face_centre, face_radius, end_x, low, end_seen, end_centre,
     end_radius) = kernels.goal_culling(
        camera_pos, camera_mat, goal.face_y, goal.face_x_min, goal.face_x_max,
        goal.face_z_min, goal.face_z_max, goal.mouth_x_min, goal.mouth_x_max,
        goal.frame_front_y, goal.face_back_y, goal.wall_top_z, goal.wall_back_y,
        MIN_FACE_DEPTH)
    masks = np.zeros((len(camera_pos), view.width), np.uint64)
    samples = (view.pixel_centres, _SAMPLE_DX.ravel(), _SAMPLE_DY.ravel(), view.height,
               ROW_ROUNDING, view.table)
    scenes = np.flatnonzero(face_seen & view.in_view(face_centre, face_radius))
    if scenes.size:
      masks[scenes] = kernels.goal_face_masks(
          camera_pos[scenes], camera_mat[scenes], left[scenes], right[scenes], goal.face_y,
          goal.face_z_min, goal.face_z_max, goal.crossbar_back_y, goal.crossbar_z,
          goal.mouth_x_min, goal.mouth_x_max, goal.frame_front_y, self._ambient,
          self._diffuse, self._half_blue_ratio, _THIRD_SAMPLE_SHIFT, view.width, view.focal,
          *samples)
    scenes = np.flatnonzero(end_seen & view.in_view(end_centre, end_radius))
    if scenes.size:
      masks[scenes] |= kernels.end_strip_masks(
          camera_pos[scenes], camera_mat[scenes], end_x[scenes], low[scenes], goal.face_y,
          goal.face_back_y, goal.face_z_max, view.width, view.focal, *samples)
    return masks

  def _add_end_strips(self, masks, camera_pos, camera_mat):
    """Adds the blue panel's end, where it shows above the wall.

    Seen from beyond a post (``|x| > face_x_max``), the end of the back
    panel faces the camera past the frame; the wall beside the goal hides
    it up to the wall's top, extended along the ray to the panel.
    """
    view = self._view
    goal = self._goal
    cx, cy, cz = camera_pos[:, 0], camera_pos[:, 1], camera_pos[:, 2]
    end_x = np.where(cx > 0, goal.face_x_max, goal.face_x_min)
    beyond = np.abs(cx) > np.maximum(goal.face_x_max, -goal.face_x_min)
    low = cz + (goal.wall_top_z - cz) * (goal.face_y - cy) / (
        goal.wall_back_y - cy)
    centre = np.stack([end_x, np.full_like(cx, (goal.face_y + goal.face_back_y)
                                           / 2), (low + goal.face_z_max) / 2],
                      axis=1)
    radius = np.hypot(goal.face_back_y - goal.face_y, goal.face_z_max - low)
    beyond &= low < goal.face_z_max
    beyond &= view.in_view(view.to_camera(centre, camera_pos, camera_mat),
                            radius)
    scenes = np.flatnonzero(beyond)
    if not scenes.size:
      return
    corners = np.empty((scenes.size, 4, 3))
    corners[:, :, 0] = end_x[scenes, None]
    corners[:, 0::2, 1] = goal.face_y
    corners[:, 1::2, 1] = goal.face_back_y
    corners[:, :2, 2] = goal.face_z_max
    corners[:, 2:, 2] = low[scenes, None]
    no_shift = np.zeros((scenes.size, 1))
    first, stop, _, _ = self._quad_samples(
        corners, camera_pos[scenes], camera_mat[scenes], no_shift, no_shift)
    masks[scenes] |= view.row_masks(first, stop)

  def _quad_samples(self, corners, camera_pos, camera_mat, left_shift,
                    right_shift):
    """Rows covered by a flat quad's image, sample by sample.

    ``corners`` (M, 4, 3) world: two top corners then the two bottom ones
    below them. Returns ``first, stop`` (M, W): the rows (image, down
    positive) that at least `GOAL_MIN_SAMPLES` of a pixel's `MSAA_SAMPLES`
    cover, and per sample the top rows and whether it lies beside the quad
    (for `_crossbar_row`). The quad's left and right ends move in by
    ``left_shift`` and ``right_shift`` (M, 1) pixels.
    """
    view = self._view
    u, v = view.project(corners, camera_pos, camera_mat)
    swap = u[:, 1] < u[:, 0]  # Order each edge left to right in the image.
    u = np.where(swap[:, None], u[:, [1, 0, 3, 2]], u)
    v = np.where(swap[:, None], v[:, [1, 0, 3, 2]], v)
    (u_tl, u_tr, u_bl, u_br), (v_tl, v_tr, v_bl, v_br) = (
        np.moveaxis(u, 1, 0)[..., None], np.moveaxis(v, 1, 0)[..., None])
    with np.errstate(divide="ignore", invalid="ignore"):
      top_slope = (v_tr - v_tl) / (u_tr - u_tl)
      bottom_slope = (v_br - v_bl) / (u_br - u_bl)
    u_left = (u_tl + u_bl) / 2 + np.where(swap[:, None], right_shift,
                                          left_shift)
    u_right = (u_tr + u_br) / 2 - np.where(swap[:, None], left_shift,
                                           right_shift)
    # Every sample at once: (samples, M, W).
    x = view.pixel_centres + _SAMPLE_DX
    outsides = (x < u_left) | (x > u_right)
    tops = np.where(outsides, np.inf, v_tl + (x - u_tl) * top_slope - _SAMPLE_DY)
    bottoms = np.where(outsides, -np.inf, v_bl + (x - u_bl) * bottom_slope - _SAMPLE_DY)
    first = _second_smallest(*tops)
    stop = -_second_smallest(*-bottoms)
    return first, stop, tops, outsides

  def _frame_edge_shifts(self, camera_pos, camera_mat):
    """(M, 1) inward shifts (pixels) of the blue face's left and right ends.

    Where blue meets the white frame, a pixel with 2 of 4 blue samples
    stays saturated enough for the mask only while the face is lit at least
    `_half_blue_brightness_ratio` as brightly as the frame beside it (the
    headlight lights surfaces by how squarely they face the view); else it
    takes 3 samples, which moves the edge in by a quarter pixel. Beside the
    face is a side panel's inner face seen from inside the mouth, the
    post's front (lit like the face) from outside.
    """
    goal = self._goal
    ambient, diffuse = self._ambient, self._diffuse
    forward = -camera_mat[:, :, 2]
    face = ambient + diffuse * np.maximum(forward[:, 1], 0.0)
    left_panel = ambient + diffuse * np.maximum(-forward[:, 0], 0.0)
    right_panel = ambient + diffuse * np.maximum(forward[:, 0], 0.0)
    left = np.where(camera_pos[:, 0] > goal.mouth_x_min, left_panel, face)
    right = np.where(camera_pos[:, 0] < goal.mouth_x_max, right_panel, face)
    ratio = self._half_blue_ratio
    return ((face < ratio * left) * _THIRD_SAMPLE_SHIFT)[:, None], (
        (face < ratio * right) * _THIRD_SAMPLE_SHIFT)[:, None]

  def _crossbar_row(self, scenes, left, right, camera_pos, camera_mat, first,
                    tops, outsides):
    """The row above the goal's top edge where white shows beside or just
    above it (the crossbar's lower edge, a post, a side panel): a pixel with
    one blue sample, one white and two of the dark sky is still blue enough
    for the mask (one blue and three sky is too dark, two white too pale).

    White above: the crossbar's lower back edge. White beside: the frame;
    seen from inside the mouth that is a side panel, whose top edge runs
    from the face's top corner outwards and up; from outside, the post.
    """
    view = self._view
    goal = self._goal
    pos, mat = camera_pos[scenes], camera_mat[scenes]
    points = np.empty((scenes.size, 6, 3))
    points[:, 0:2, 0] = np.stack([left[scenes], right[scenes]], axis=1)
    points[:, 0:2, 1] = goal.crossbar_back_y
    points[:, 0:2, 2] = goal.crossbar_z
    points[:, 2:6, 0] = (goal.mouth_x_min, goal.mouth_x_min,
                         goal.mouth_x_max, goal.mouth_x_max)
    points[:, 2:6, 1] = (goal.face_y, goal.frame_front_y,
                         goal.face_y, goal.frame_front_y)
    points[:, 2:6, 2] = goal.face_z_max
    u, v = view.project(points, pos, mat)
    with np.errstate(divide="ignore", invalid="ignore"):
      slopes = (v[:, 1::2] - v[:, 0::2]) / (u[:, 1::2] - u[:, 0::2])
    lines = [(u[:, k:k + 1], v[:, k:k + 1], slopes[:, k // 2:k // 2 + 1])
             for k in (0, 2, 4)]  # Crossbar, left panel, right panel.
    row = np.floor(first + ROW_ROUNDING) - 1  # Just above the blue rows.
    centre = row + 0.5
    blue = sum((top <= centre).astype(np.int8) for top in tops)
    # Only pixels with one blue sample can join; count white where they are.
    candidates = np.flatnonzero((blue == 1) & (row >= 0))
    scene, column = np.divmod(candidates, first.shape[1])
    centre = centre.ravel()[candidates]
    inside_left = pos[scene, 0] > goal.mouth_x_min
    inside_right = pos[scene, 0] < goal.mouth_x_max
    (bar_u, bar_v, bar_slope), (left_u, left_v, left_slope), (
        right_u, right_v, right_slope) = (
            tuple(array[scene, 0] for array in line) for line in lines)
    white = np.zeros(candidates.size, np.int8)
    for (dx, dy), outside in zip(MSAA_SAMPLES, outsides):
      x = view.pixel_centres[column] + dx
      y = centre + dy
      panel = np.where(x < left_u,
                       ~inside_left | (y >= left_v + (x - left_u) * left_slope),
                       ~inside_right | (y >= right_v + (x - right_u)
                                        * right_slope))
      white += (outside.ravel()[candidates] & panel) | (
          y < bar_v + (x - bar_u) * bar_slope)
    extra = np.zeros(first.shape, bool)
    extra.ravel()[candidates[white == 1]] = True
    bits = np.where(extra, row, 0).astype(np.uint64)
    return np.where(extra, np.uint64(1) << bits, np.uint64(0))
