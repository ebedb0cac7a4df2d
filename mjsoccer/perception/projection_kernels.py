"""Compiled kernels of projected perception: the per-column loops, one call a batch.

`mjsoccer.perception.projection`, `goal_raster` and `column_blobs` compute
the camera's column masks and blob features with numpy, on (M, W) arrays; at
a training batch of 128 scenes most of their time is numpy's per-call cost,
not arithmetic. The kernels here do the same work, column by column, in one
numba call each:

* `sphere_masks`: a sphere's rows in each column, as masks (the ball);
* `enemy_masks`: the enemy's boxes and spheres, their union, as masks;
* `quad_masks`: a flat quad sampled at the multisample positions, with the
  crossbar row above it; `goal_face_masks` and `end_strip_masks` project
  the goal's face and the back panel's ends into it;
* `measure_blobs`: the largest blob of each row of masks and its features.

Each is the numpy code's twin, operation for operation in the same order and
with numpy's rules for NaN in `minimum` and `maximum`, so both give the same
bits (``tests/test_projection_kernels.py`` holds them equal). The poses'
rotations into the camera (einsum, matmul) stay in numpy, outside the
kernels. Without numba installed, `AVAILABLE` is False and the numpy code runs.
"""

from __future__ import annotations

import math

import numpy as np

from mjsoccer.compiled import AVAILABLE
from mjsoccer.compiled import jit as _jit

__all__ = ["AVAILABLE", "end_strip_masks", "enemy_masks", "goal_culling", "goal_face_masks",
           "measure_blobs", "quad_masks", "sphere_masks"]


# --- numpy's elementwise rules ---------------------------------------------------


@_jit
def _np_maximum(a, b):
  """np.maximum of two floats: NaN if either is (the first one's, if both)."""
  return a if (a >= b or a != a) else b


@_jit
def _np_minimum(a, b):
  return a if (a <= b or a != a) else b


@_jit
def _np_fmax(a, b):
  """np.fmax: the other one where one is NaN."""
  if b != b:
    return a
  if a != a:
    return b
  return a if a >= b else b


@_jit
def _np_fmin(a, b):
  if b != b:
    return a
  if a != a:
    return b
  return a if a <= b else b


@_jit
def _clip_row(value, height):
  """``np.clip(value, 0, height).astype(np.intp)``."""
  return int(_np_minimum(_np_maximum(value, 0.0), float(height)))


@_jit
def _rows_mask(first, stop, table):
  """``table[max(stop, first)] ^ table[first]``: rows first .. stop - 1."""
  if stop < first:
    stop = first
  return table[stop] ^ table[first]


# --- Spheres ---------------------------------------------------------------------


@_jit
def _sphere_slopes(cx, cy, cz, radius, growth_top, growth_bottom, growth_side, a, a2p1,
                   focal, w):
  """`Projector._sphere_rows` in column ``w``: (top, bottom) slopes."""
  radius = radius + growth_side / focal * -cz
  spread = cx * cx + cz * cz - radius * radius
  reach = spread + cy * cy
  along = cx * a[w] - cz
  half_b = along * cy
  discriminant = half_b * half_b + spread * (along * along - reach * a2p1[w])
  seen = discriminant > 0 and along * spread + cy * half_b > 0
  root = math.sqrt(_np_maximum(discriminant, 0.0))
  inverse = 1.0 / spread
  top = (half_b + root) * inverse + (growth_top - growth_side) / focal
  bottom = (half_b - root) * inverse - (growth_bottom - growth_side) / focal
  return (top if seen else -np.inf), bottom


@_jit
def sphere_masks(centres, radius, growth_top, growth_bottom, growth_side, a, a2p1, focal,
                 row_offset, height, table):
  """(M, W) column masks of spheres of one ``radius``, centres (M, 3) in camera
  coordinates (`Projector._ball_masks`)."""
  m_count, width = centres.shape[0], a.shape[0]
  masks = np.zeros((m_count, width), np.uint64)
  for m in range(m_count):
    cx, cy, cz = centres[m, 0], centres[m, 1], centres[m, 2]
    for w in range(width):
      top, bottom = _sphere_slopes(cx, cy, cz, radius, growth_top, growth_bottom,
                                   growth_side, a, a2p1, focal, w)
      first = _clip_row(row_offset - focal * top, height)
      stop = _clip_row(row_offset - focal * bottom, height)
      masks[m, w] = _rows_mask(first, stop, table)
  return masks


# --- The enemy -------------------------------------------------------------------


@_jit
def enemy_masks(camera_pos, camera_mat, box_centres, heading, box_halves, sphere_centres,
                sphere_radii, growth_top, growth_bottom, growth_side, a, a2p1, focal, near,
                row_offset, height, table, centre, centre_cam, cull_radius):
  """(M, W) column masks of the enemy (`Projector._enemy_masks`): its upright
  boxes (centres (P, M, 3) world, half sizes (P, 3), ``heading`` (M, 2) its
  first axis's horizontal part, normalised here as ``np.linalg.norm`` does)
  and spheres (centres (Q, M, 3) camera, radii (Q,)), one run a column.

  Columns that pass farther than ``cull_radius`` (> 0) from the enemy's
  centre, ``centre`` (M, 3) world and ``centre_cam`` camera, miss every part
  and are left empty unmeasured: both the box test's vertical plane and the
  spheres' ray plane. The radius must hold every part with a margin far
  above rounding (the caller's: the parts' bounding sphere, grown by 5 %
  and 5 mm); 0 measures every column.
  """
  m_count, width = camera_pos.shape[0], a.shape[0]
  parts, spheres = box_centres.shape[0], sphere_centres.shape[0]
  masks = np.zeros((m_count, width), np.uint64)
  for m in range(m_count):
    right_x, right_y = camera_mat[m, 0, 0], camera_mat[m, 1, 0]
    up_x, up_y, beta = camera_mat[m, 0, 1], camera_mat[m, 1, 1], camera_mat[m, 2, 1]
    back_x, back_y, delta = camera_mat[m, 0, 2], camera_mat[m, 1, 2], -camera_mat[m, 2, 2]
    length = math.sqrt(heading[m, 0] * heading[m, 0] + heading[m, 1] * heading[m, 1])
    hx, hy = heading[m, 0] / length, heading[m, 1] / length
    centre_x = centre[m, 0] - camera_pos[m, 0]
    centre_y = centre[m, 1] - camera_pos[m, 1]
    for w in range(width):
      dx = a[w] * right_x - back_x
      dy = a[w] * right_y - back_y
      if cull_radius > 0.0 and (
          abs(dx * centre_y - dy * centre_x) > cull_radius * math.sqrt(dx * dx + dy * dy)
          and abs(centre_cam[m, 0] + a[w] * centre_cam[m, 2])
          > cull_radius * math.sqrt(a2p1[w])):
        continue
      alpha = up_x * dx + up_y * dy
      gamma = -(back_x * dx + back_y * dy)
      inverse_x = 1.0 / (hx * dx + hy * dy)
      inverse_y = 1.0 / (-hy * dx + hx * dy)
      top = -np.inf
      bottom = np.inf
      top_nan = False
      for p in range(parts):
        offset_x = box_centres[p, m, 0] - camera_pos[m, 0]
        offset_y = box_centres[p, m, 1] - camera_pos[m, 1]
        half_x, half_y, half_z = box_halves[p, 0], box_halves[p, 1], box_halves[p, 2]
        if growth_side:
          spread = growth_side / focal * math.hypot(offset_x, offset_y)
          half_x, half_y = half_x + spread, half_y + spread
        middle = hx * offset_x + hy * offset_y
        first = (middle - half_x) * inverse_x
        second = (middle + half_x) * inverse_x
        t_near = _np_fmin(first, second)
        t_far = _np_fmax(first, second)
        middle = -hy * offset_x + hx * offset_y
        first = (middle - half_y) * inverse_y
        second = (middle + half_y) * inverse_y
        t_near = _np_fmax(t_near, _np_fmin(first, second))
        t_far = _np_fmin(t_far, _np_fmax(first, second))
        t_near = _np_maximum(t_near, near)
        seen = t_near <= t_far
        w_near, w_far = 1.0 / t_near, 1.0 / t_far
        rise = box_centres[p, m, 2] - camera_pos[m, 2]
        top_dz, bottom_dz = rise + half_z, rise - half_z
        top_s = _np_maximum(top_dz * w_near, top_dz * w_far)
        bottom_s = _np_minimum(bottom_dz * w_near, bottom_dz * w_far)
        part_top = (alpha + beta * top_s) / (gamma + delta * top_s) + growth_top / focal
        part_bottom = (alpha + beta * bottom_s) / (gamma + delta * bottom_s) - (
            growth_bottom / focal)
        if not seen:
          part_top = -np.inf
        top_nan |= part_top != part_top
        top = _np_maximum(top, part_top)
        if part_top > -np.inf:
          bottom = _np_minimum(bottom, part_bottom)
      for q in range(spheres):
        part_top, part_bottom = _sphere_slopes(
            sphere_centres[q, m, 0], sphere_centres[q, m, 1], sphere_centres[q, m, 2],
            sphere_radii[q], growth_top, growth_bottom, growth_side, a, a2p1, focal, w)
        top_nan |= part_top != part_top
        top = _np_maximum(top, part_top)
        if part_top > -np.inf:
          bottom = _np_minimum(bottom, part_bottom)
      if top_nan:
        top = np.nan
      first = _clip_row(row_offset - focal * top, height)
      stop = _clip_row(row_offset - focal * bottom, height)
      masks[m, w] = _rows_mask(first, stop, table)
  return masks


# --- The goal's face -------------------------------------------------------------


@_jit
def _second_smallest(a, b, c, d):
  """`goal_raster._second_smallest` of four floats."""
  return _np_minimum(_np_maximum(_np_minimum(a, b), _np_minimum(c, d)),
                     _np_minimum(_np_maximum(a, b), _np_maximum(c, d)))


@_jit
def quad_masks(u, v, left_shift, right_shift, pixel_centres, sample_dx, sample_dy,
               height, row_rounding, table, with_crossbar, line_u, line_v, inside_left,
               inside_right):
  """(S, W) column masks of flat quads (`GoalRaster._quad_samples` then
  `ColumnView.row_masks`), with `GoalRaster._crossbar_row` where
  ``with_crossbar``.

  ``u``, ``v`` (S, 4): the image corners (two top, then the two below them);
  ``left_shift``, ``right_shift`` (S,). The crossbar's inputs: ``line_u``,
  ``line_v`` (S, 6) the crossbar's and the two panels' line ends, and whether
  each camera is inside the mouth's left and right (S,) bools.
  """
  s_count, width = u.shape[0], pixel_centres.shape[0]
  samples = sample_dx.shape[0]
  masks = np.zeros((s_count, width), np.uint64)
  tops = np.empty(samples)
  bottoms = np.empty(samples)
  outsides = np.empty(samples, np.bool_)
  for s in range(s_count):
    swap = u[s, 1] < u[s, 0]
    if swap:
      u_tl, u_tr, u_bl, u_br = u[s, 1], u[s, 0], u[s, 3], u[s, 2]
      v_tl, v_tr, v_bl, v_br = v[s, 1], v[s, 0], v[s, 3], v[s, 2]
    else:
      u_tl, u_tr, u_bl, u_br = u[s, 0], u[s, 1], u[s, 2], u[s, 3]
      v_tl, v_tr, v_bl, v_br = v[s, 0], v[s, 1], v[s, 2], v[s, 3]
    top_slope = (v_tr - v_tl) / (u_tr - u_tl)
    bottom_slope = (v_br - v_bl) / (u_br - u_bl)
    u_left = (u_tl + u_bl) / 2 + (right_shift[s] if swap else left_shift[s])
    u_right = (u_tr + u_br) / 2 - (left_shift[s] if swap else right_shift[s])
    if with_crossbar:
      bar_slope = (line_v[s, 1] - line_v[s, 0]) / (line_u[s, 1] - line_u[s, 0])
      left_slope = (line_v[s, 3] - line_v[s, 2]) / (line_u[s, 3] - line_u[s, 2])
      right_slope = (line_v[s, 5] - line_v[s, 4]) / (line_u[s, 5] - line_u[s, 4])
    for w in range(width):
      for k in range(samples):
        x = pixel_centres[w] + sample_dx[k]
        outside = x < u_left or x > u_right
        outsides[k] = outside
        tops[k] = np.inf if outside else v_tl + (x - u_tl) * top_slope - sample_dy[k]
        bottoms[k] = -np.inf if outside else v_bl + (x - u_bl) * bottom_slope - sample_dy[k]
      first = _second_smallest(tops[0], tops[1], tops[2], tops[3])
      stop = -_second_smallest(-bottoms[0], -bottoms[1], -bottoms[2], -bottoms[3])
      mask = _rows_mask(_clip_row(first + row_rounding, height),
                        _clip_row(stop + row_rounding, height), table)
      if with_crossbar:
        row = np.floor(first + row_rounding) - 1
        centre = row + 0.5
        blue = 0
        for k in range(samples):
          blue += tops[k] <= centre
        if blue == 1 and row >= 0:
          white = 0
          for k in range(samples):
            x = pixel_centres[w] + sample_dx[k]
            y = centre + sample_dy[k]
            if x < line_u[s, 2]:
              panel = (not inside_left[s]) or (
                  y >= line_v[s, 2] + (x - line_u[s, 2]) * left_slope)
            else:
              panel = (not inside_right[s]) or (
                  y >= line_v[s, 4] + (x - line_u[s, 4]) * right_slope)
            white += (outsides[k] and panel) or (
                y < line_v[s, 0] + (x - line_u[s, 0]) * bar_slope)
          if white == 1 and row < 64:  # numpy's shift by 64 or more gives 0.
            mask |= np.uint64(1) << np.uint64(row)
      masks[s, w] = mask
  return masks


@_jit
def _project_into(u, v, s, k, x, y, z, camera_pos, camera_mat, width, height, focal):
  """`ColumnView.project` of world point (x, y, z) seen from camera ``s``,
  into ``u[s, k]``, ``v[s, k]`` (the einsum's sums in its order)."""
  dx, dy, dz = x - camera_pos[s, 0], y - camera_pos[s, 1], z - camera_pos[s, 2]
  local_x = camera_mat[s, 0, 0] * dx + camera_mat[s, 1, 0] * dy + camera_mat[s, 2, 0] * dz
  local_y = camera_mat[s, 0, 1] * dx + camera_mat[s, 1, 1] * dy + camera_mat[s, 2, 1] * dz
  local_z = camera_mat[s, 0, 2] * dx + camera_mat[s, 1, 2] * dy + camera_mat[s, 2, 2] * dz
  depth = -local_z
  u[s, k] = width / 2 + focal * local_x / depth
  v[s, k] = height / 2 - focal * local_y / depth


@_jit
def _to_camera_into(out, s, x, y, z, camera_pos, camera_mat):
  """`ColumnView.to_camera` of world point (x, y, z) from camera ``s`` into
  ``out[s]`` (the einsum's sums in its order)."""
  dx, dy, dz = x - camera_pos[s, 0], y - camera_pos[s, 1], z - camera_pos[s, 2]
  for i in range(3):
    out[s, i] = camera_mat[s, 0, i] * dx + camera_mat[s, 1, i] * dy + camera_mat[s, 2, i] * dz


@_jit
def goal_culling(camera_pos, camera_mat, face_y, face_x_min, face_x_max, face_z_min,
                 face_z_max, mouth_x_min, mouth_x_max, frame_front_y, face_back_y, wall_top_z,
                 wall_back_y, min_face_depth):
  """What `GoalRaster.__call__` and `_add_end_strips` compute of N cameras
  before their views' culling: the face's visible span ``left, right`` and
  whether it is in front (before the view test), the sphere around it
  (camera centres (N, 3), radii); the end strips' ``end_x``, ``low``, whether
  a strip can show, and their spheres. The view test (a matrix product)
  stays in numpy."""
  n = camera_pos.shape[0]
  left, right = np.empty(n), np.empty(n)
  face_seen = np.empty(n, np.bool_)
  face_centre, face_radius = np.empty((n, 3)), np.empty(n)
  end_x, low = np.empty(n), np.empty(n)
  end_seen = np.empty(n, np.bool_)
  end_centre, end_radius = np.empty((n, 3)), np.empty(n)
  middle_z = (face_z_min + face_z_max) / 2
  depth_point = np.empty((n, 3))
  beyond_x = max(face_x_max, -face_x_min)
  strip_y = (face_y + face_back_y) / 2
  for s in range(n):
    cx, cy, cz = camera_pos[s, 0], camera_pos[s, 1], camera_pos[s, 2]
    depth_ratio = (face_y - cy) / (frame_front_y - cy)
    span_right = cx + (mouth_x_max - cx) * depth_ratio if cx > mouth_x_max else mouth_x_max
    span_left = cx + (mouth_x_min - cx) * depth_ratio if cx < mouth_x_min else mouth_x_min
    span_left = _np_maximum(span_left, face_x_min)
    span_right = _np_minimum(span_right, face_x_max)
    _to_camera_into(depth_point, s, 0.0, face_y, middle_z, camera_pos, camera_mat)
    depth_at_0 = -depth_point[s, 2]
    depth_per_x = -camera_mat[s, 0, 2]
    limit = (min_face_depth - depth_at_0) / depth_per_x
    if depth_per_x > 0:
      span_left = _np_maximum(span_left, limit)
    if depth_per_x < 0:
      span_right = _np_minimum(span_right, limit)
    left[s], right[s] = span_left, span_right
    face_seen[s] = span_right > span_left and depth_at_0 + _np_minimum(
        span_left * depth_per_x, span_right * depth_per_x) > 0
    _to_camera_into(face_centre, s, (span_left + span_right) / 2, face_y, middle_z, camera_pos,
                    camera_mat)
    face_radius[s] = math.hypot((span_right - span_left) / 2, (face_z_max - face_z_min) / 2)
    end_x[s] = face_x_max if cx > 0 else face_x_min
    low[s] = cz + (wall_top_z - cz) * (face_y - cy) / (wall_back_y - cy)
    end_seen[s] = abs(cx) > beyond_x and low[s] < face_z_max
    _to_camera_into(end_centre, s, end_x[s], strip_y, (low[s] + face_z_max) / 2, camera_pos,
                    camera_mat)
    end_radius[s] = math.hypot(face_back_y - face_y, face_z_max - low[s])
  return (left, right, face_seen, face_centre, face_radius, end_x, low, end_seen, end_centre,
          end_radius)


@_jit
def goal_face_masks(camera_pos, camera_mat, left, right, face_y, face_z_min, face_z_max,
                    crossbar_back_y, crossbar_z, mouth_x_min, mouth_x_max, frame_front_y,
                    ambient, diffuse, half_blue_ratio, third_sample_shift, width, focal,
                    pixel_centres, sample_dx, sample_dy, height, row_rounding, table):
  """(S, W) masks of the goal's visible face seen from S cameras, the span
  ``left .. right`` (S,) of each (`GoalRaster.__call__` after its culling):
  the quad's corners and the crossbar's lines projected, the frame's edge
  shifts (`GoalRaster._frame_edge_shifts`), then `quad_masks`."""
  s_count = camera_pos.shape[0]
  u, v = np.empty((s_count, 4)), np.empty((s_count, 4))
  line_u, line_v = np.empty((s_count, 6)), np.empty((s_count, 6))
  left_shift, right_shift = np.empty(s_count), np.empty(s_count)
  inside_left, inside_right = np.empty(s_count, np.bool_), np.empty(s_count, np.bool_)
  for s in range(s_count):
    for k, (x, z) in enumerate(((left[s], face_z_max), (right[s], face_z_max),
                                (left[s], face_z_min), (right[s], face_z_min))):
      _project_into(u, v, s, k, x, face_y, z, camera_pos, camera_mat, width, height, focal)
    _project_into(line_u, line_v, s, 0, left[s], crossbar_back_y, crossbar_z, camera_pos,
                  camera_mat, width, height, focal)
    _project_into(line_u, line_v, s, 1, right[s], crossbar_back_y, crossbar_z, camera_pos,
                  camera_mat, width, height, focal)
    for k, (x, y) in enumerate(((mouth_x_min, face_y), (mouth_x_min, frame_front_y),
                                (mouth_x_max, face_y), (mouth_x_max, frame_front_y))):
      _project_into(line_u, line_v, s, k + 2, x, y, face_z_max, camera_pos, camera_mat,
                    width, height, focal)
    forward_x, forward_y = -camera_mat[s, 0, 2], -camera_mat[s, 1, 2]
    face = ambient + diffuse * _np_maximum(forward_y, 0.0)
    left_panel = ambient + diffuse * _np_maximum(-forward_x, 0.0)
    right_panel = ambient + diffuse * _np_maximum(forward_x, 0.0)
    inside_left[s] = camera_pos[s, 0] > mouth_x_min
    inside_right[s] = camera_pos[s, 0] < mouth_x_max
    beside_left = left_panel if inside_left[s] else face
    beside_right = right_panel if inside_right[s] else face
    left_shift[s] = (face < half_blue_ratio * beside_left) * third_sample_shift
    right_shift[s] = (face < half_blue_ratio * beside_right) * third_sample_shift
  return quad_masks(u, v, left_shift, right_shift, pixel_centres, sample_dx, sample_dy,
                    height, row_rounding, table, True, line_u, line_v, inside_left,
                    inside_right)


@_jit
def end_strip_masks(camera_pos, camera_mat, end_x, low, face_y, face_back_y, face_z_max,
                    width, focal, pixel_centres, sample_dx, sample_dy, height, row_rounding,
                    table):
  """(S, W) masks of the back panel's end at ``end_x`` (S,), above ``low``
  (S,) (`GoalRaster._add_end_strips` after its culling)."""
  s_count = camera_pos.shape[0]
  u, v = np.empty((s_count, 4)), np.empty((s_count, 4))
  for s in range(s_count):
    for k, (y, z) in enumerate(((face_y, face_z_max), (face_back_y, face_z_max),
                                (face_y, low[s]), (face_back_y, low[s]))):
      _project_into(u, v, s, k, end_x[s], y, z, camera_pos, camera_mat, width, height, focal)
  no_shift = np.zeros(s_count)
  no_lines = np.zeros((0, 6))
  no_flags = np.zeros(0, np.bool_)
  return quad_masks(u, v, no_shift, no_shift, pixel_centres, sample_dx, sample_dy, height,
                    row_rounding, table, False, no_lines, no_lines, no_flags, no_flags)


# --- Blobs -----------------------------------------------------------------------


@_jit
def _popcount(mask):
  count = 0
  while mask:
    mask &= mask - np.uint64(1)
    count += 1
  return count


@_jit
def measure_blobs(masks, min_pixels, edge_window, edge_min_fraction, pixel_centre):
  """The largest blob of each row of ``masks`` (R, W) and its features
  (`BlobMeasure.__call__` with ``goal=True``): visible, centroid_x, area, bbox
  (R, 4) and the left and right edge heights. Rows without a pixel get the
  empty features (not visible, NaN centroid, zeros)."""
  rows, width = masks.shape
  visible = np.zeros(rows, np.bool_)
  centroid_x = np.full(rows, np.nan)
  area = np.zeros(rows, np.int64)
  bbox = np.zeros((rows, 4), np.int64)
  left_edge = np.zeros(rows, np.int64)
  right_edge = np.zeros(rows, np.int64)
  counts = np.zeros(width, np.int64)
  run = np.zeros(width, np.int64)
  for r in range(rows):
    any_pixel = False
    for w in range(width):
      counts[w] = _popcount(masks[r, w])
      any_pixel |= counts[w] > 0
    if not any_pixel:
      continue
    # Runs of connected filled columns; the largest (the first of equals).
    runs = 0
    best, best_area, current = 0, -1, 0
    for w in range(width):
      if counts[w] == 0:
        run[w] = 0
        continue
      mask = masks[r, w]
      starts = True
      if w > 0:
        before = masks[r, w - 1]
        grown = before | (before << np.uint64(1)) | (before >> np.uint64(1))
        starts = (mask & grown) == 0
      if starts:
        if runs and current > best_area:
          best, best_area = runs, current
        runs += 1
        current = 0
      run[w] = runs
      current += counts[w]
    if current > best_area:
      best, best_area = runs, current
    blob_area = best_area
    visible[r] = blob_area >= min_pixels
    area[r] = blob_area
    x0, x1 = -1, 0
    weighted = 0.0
    row_bits = np.uint64(0)
    for w in range(width):
      if run[w] == best:
        if x0 < 0:
          x0 = w
        x1 = w + 1
        weighted += counts[w] * (w + pixel_centre)
        row_bits |= masks[r, w]
    centroid_x[r] = weighted / blob_area
    if not visible[r]:
      continue
    lowest = 0
    while not (row_bits >> np.uint64(lowest)) & np.uint64(1):
      lowest += 1
    highest = 64
    while not (row_bits >> np.uint64(highest - 1)) & np.uint64(1):
      highest -= 1
    bbox[r, 0], bbox[r, 1], bbox[r, 2], bbox[r, 3] = x0, lowest, x1, highest
    for side in range(2):
      first, stop, step = (x0, x1, 1) if side == 0 else (x1 - 1, x0 - 1, -1)
      tallest = 0
      for k in range(edge_window):
        column = first + k * step
        if (column - stop) * step < 0 and run[column] == best:
          tallest = max(tallest, counts[column])
      height = 0
      for k in range(edge_window):
        column = first + k * step
        value = counts[column] if (column - stop) * step < 0 and run[column] == best else 0
        if value >= edge_min_fraction * tallest:
          height = value
          break
      if side == 0:
        left_edge[r] = height
      else:
        right_edge[r] = height
  return visible, centroid_x, area, bbox, left_edge, right_edge
