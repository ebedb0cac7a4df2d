"""The robot camera's image, column by column, for projected perception.

`CameraModel` is a pinhole camera as MuJoCo renders it; `ColumnView` holds
what projecting into its image needs once: each pixel column's tangent, the
view's side planes for culling, and the table that turns row ranges into
column masks (uint64 bits, row 0 = bit 0; see `column_blobs`).

Camera convention (MuJoCo's): the camera looks along its -z axis, x is right
and y is up; a ``camera_mat``'s columns are these axes in world coordinates.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from mjsoccer.perception.column_blobs import MAX_ROWS
from mjsoccer.perception.column_blobs import row_masks_table

ROW_ROUNDING = 0.5  # A row is covered when its centre is.
CULL_MARGIN_PX = 2.0  # Objects this far outside the view are still projected.


@dataclasses.dataclass(frozen=True)
class CameraModel:
  """A pinhole camera as MuJoCo renders it."""

  width: int
  height: int
  """Rows; at most `column_blobs.MAX_ROWS` (one bit a row)."""
  fovy_deg: float
  """Vertical field of view (MuJoCo's ``fovy``)."""
  near: float
  """Near clip distance in metres (``znear`` x the model's extent)."""

  def __post_init__(self):
    if not (isinstance(self.width, (int, np.integer)) and self.width >= 1):
      raise ValueError(f"width must be a positive integer; got {self.width!r}")
    if not (isinstance(self.height, (int, np.integer))
            and 1 <= self.height <= MAX_ROWS):
      raise ValueError(f"height must be an integer in 1..{MAX_ROWS} for "
                       f"projected perception; got {self.height!r}")
    if not 0.0 < self.fovy_deg < 180.0:
      raise ValueError(f"fovy_deg = {self.fovy_deg} is out of range; "
                       "expected 0 < fovy_deg < 180")
    if not self.near > 0.0:
      raise ValueError(f"near = {self.near} must be a positive distance")

  @property
  def focal_px(self) -> float:
    """Pixels per unit of tangent (the same across and down: square pixels)."""
    return self.height / 2 / math.tan(math.radians(self.fovy_deg) / 2)


class ColumnView:
  """A `CameraModel`'s columns and rows, precomputed."""

  def __init__(self, camera: CameraModel):
    self.camera = camera
    self.width, self.height = width, height = camera.width, camera.height
    self.focal = focal = camera.focal_px
    self.row_offset = height / 2 + ROW_ROUNDING
    self.pixel_centres = np.arange(width) + 0.5
    self.a = (self.pixel_centres - width / 2) / focal
    """Tangent across of each column's centre: x_cam = a * depth."""
    self.a_squared_plus_1 = 1.0 + self.a**2
    self.table = row_masks_table(height)
    across = math.atan((width / 2 + CULL_MARGIN_PX) / focal)
    down = math.atan((height / 2 + CULL_MARGIN_PX) / focal)
    # Outward normals (camera coordinates) of the view's four side planes.
    self.view_planes = np.array([
        [math.cos(across), 0.0, math.sin(across)],
        [-math.cos(across), 0.0, math.sin(across)],
        [0.0, math.cos(down), math.sin(down)],
        [0.0, -math.cos(down), math.sin(down)]])

  def in_view(self, centres_cam, radius):
    """(M,) whether spheres (centres (M, 3), camera coordinates) meet the
    view: in front of the near plane and inside its four sides."""
    radius = np.asarray(radius)
    inside = (centres_cam @ self.view_planes.T
              <= radius[..., None]).all(axis=1)
    return inside & (-centres_cam[:, 2] > self.camera.near - radius)

  @staticmethod
  def to_camera(points, camera_pos, camera_mat):
    """(M, 3) world points in camera coordinates."""
    return np.einsum("nji,nj->ni", camera_mat, points - camera_pos)

  def slope_masks(self, top_b, bottom_b):
    """Column masks of the rows between slopes ``bottom_b .. top_b`` (up
    positive) whose centres are covered; none where ``top_b < bottom_b``."""
    height, focal = self.camera.height, self.focal
    first = np.clip(self.row_offset - focal * top_b, 0, height).astype(np.intp)
    stop = np.clip(self.row_offset - focal * bottom_b, 0,
                   height).astype(np.intp)
    np.maximum(stop, first, out=stop)
    return self.table[stop] ^ self.table[first]

  def row_masks(self, top_v, bottom_v):
    """Column masks of the rows whose centres lie in ``top_v .. bottom_v``
    (image rows, down positive); none where ``bottom_v < top_v``."""
    height = self.camera.height
    first = np.clip(top_v + ROW_ROUNDING, 0, height).astype(np.intp)
    stop = np.clip(bottom_v + ROW_ROUNDING, 0, height).astype(np.intp)
    np.maximum(stop, first, out=stop)
    return self.table[stop] ^ self.table[first]

  def project(self, points, camera_pos, camera_mat):
    """Image coordinates (u, v), each (M, K), of (M, K, 3) world points."""
    local = np.einsum("nji,nkj->nki", camera_mat,
                      points - camera_pos[:, None, :])
    depth = -local[..., 2]
    return (self.width / 2 + self.focal * local[..., 0] / depth,
            self.height / 2 - self.focal * local[..., 1] / depth)
