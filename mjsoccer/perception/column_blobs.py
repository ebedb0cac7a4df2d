"""Blob features of masks stored one image column at a time, as row bits.

A column mask is a uint64 whose bit ``j`` is set when row ``j`` (top = 0) of
that column belongs to the object, so an image of up to 64 rows is one
``(N, W)`` array for N scenes. `blob_features` gives what `features` measures
on a full mask: the largest 8-connected blob's area, centroid, box and, for
the goal, edge heights.

Blobs are found column by column: two neighbouring columns are connected when
one's rows touch the other's (8-connectivity: the same row or a diagonal), and
a blob is a run of connected columns. Two separate pieces in one column count
as one blob, which is exact for the convex objects and the ball / enemy /
goal occlusions of the soccer scenes up to single-pixel slivers.
"""

from __future__ import annotations

import math

import numpy as np

from mjsoccer.perception import projection_kernels as kernels
from mjsoccer.perception.features import EDGE_MIN_FRACTION
from mjsoccer.perception.features import EDGE_WINDOW_FRACTION
from mjsoccer.perception.features import PIXEL_CENTRE
from mjsoccer.perception.features import GoalFeatureBatch
from mjsoccer.perception.features import ObjectFeatureBatch

MAX_ROWS = 64  # Bits in a column mask.
_SMEAR_SHIFTS = (1, 2, 4, 8, 16, 32)


def row_masks_table(height: int) -> np.ndarray:
  """``table[k]`` has the top ``k`` rows set, for ``k = 0 .. height``."""
  if not 1 <= height <= MAX_ROWS:
    raise ValueError(f"image height {height} is out of range for column "
                     f"masks; expected 1..{MAX_ROWS} rows")
  return np.array([(1 << k) - 1 for k in range(height + 1)], np.uint64)


def _lowest_bit(masks: np.ndarray) -> np.ndarray:
  """Index of the lowest set bit (64 for an empty mask)."""
  return np.bitwise_count((masks & (~masks + np.uint64(1))) - np.uint64(1))


def _bit_length(masks: np.ndarray) -> np.ndarray:
  """One past the index of the highest set bit (0 for an empty mask)."""
  smeared = masks.copy()
  for shift in _SMEAR_SHIFTS:
    smeared |= smeared >> np.uint64(shift)
  return np.bitwise_count(smeared)


class BlobMeasure:
  """Measures the largest blob of (N, W) column masks; sizes fixed once.

  ``compiled``: measure in `projection_kernels.measure_blobs` (the same
  numbers; None: where numba is installed).
  """

  def __init__(self, width: int, min_pixels: int, compiled: bool | None = None):
    self._compiled = kernels.AVAILABLE if compiled is None else bool(compiled)
    self._width = width
    self._min_pixels = min_pixels
    self._centres = np.arange(width) + PIXEL_CENTRE
    self._columns = np.arange(width)
    self._edge_window = max(1, math.ceil(EDGE_WINDOW_FRACTION * width))

  def _largest_run(self, masks: np.ndarray, counts: np.ndarray):
    n, width = masks.shape
    filled = counts > 0
    grown = masks | (masks << np.uint64(1)) | (masks >> np.uint64(1))
    starts = filled.copy()
    starts[:, 1:] &= (masks[:, 1:] & grown[:, :-1]) == 0
    if not starts[:, 1:].any() or (starts.sum(axis=1) <= 1).all():
      return filled, counts.sum(axis=1, dtype=np.int64)  # One run a scene.
    run = np.cumsum(starts, axis=1)
    run *= filled
    offsets = np.arange(n)[:, None] * (width + 1)
    areas = np.bincount((run + offsets).ravel(), weights=counts.ravel(),
                        minlength=n * (width + 1)).reshape(n, width + 1)
    areas[:, 0] = -1.0
    best = areas.argmax(axis=1)
    return run == best[:, None], areas[np.arange(n), best].astype(np.int64)

  def __call__(self, masks: np.ndarray, goal: bool = False):
    """`ObjectFeatureBatch` (or `GoalFeatureBatch`) of (N, W) column masks
    (only scenes with any pixel are measured)."""
    n = masks.shape[0]
    if self._compiled:
      visible, centroid_x, area, bbox, left, right = kernels.measure_blobs(
          np.ascontiguousarray(masks), self._min_pixels, self._edge_window,
          EDGE_MIN_FRACTION, PIXEL_CENTRE)
      fields = dict(visible=visible, centroid_x=centroid_x, area=area, bbox=bbox)
      if not goal:
        return ObjectFeatureBatch(**fields)
      return GoalFeatureBatch(**fields, left_edge_height=left, right_edge_height=right)
    scenes = np.flatnonzero(masks.any(axis=1))
    if scenes.size == n:
      return self._measure(masks, goal)
    fields = dict(visible=np.zeros(n, bool), centroid_x=np.full(n, np.nan),
                  area=np.zeros(n, np.int64), bbox=np.zeros((n, 4), np.int64))
    if goal:
      fields.update(left_edge_height=np.zeros(n, np.int64),
                    right_edge_height=np.zeros(n, np.int64))
    if scenes.size:
      found = self._measure(masks[scenes], goal)
      for name, values in fields.items():
        values[scenes] = getattr(found, name)
    return (GoalFeatureBatch if goal else ObjectFeatureBatch)(**fields)

  def scene_objects(self, ball: np.ndarray, goal: np.ndarray, enemy: np.ndarray):
    """(ball, goal, enemy) feature batches of three (N, W) column masks,
    measured in one pass over their 3N rows (the same numbers as three
    calls, at about the cost of one)."""
    n = len(goal)
    found = self(np.concatenate([ball, goal, enemy]), goal=True)
    def rows(k: int) -> dict:
      return {name: getattr(found, name)[k * n:(k + 1) * n]
              for name in ("visible", "centroid_x", "area", "bbox")}
    return (ObjectFeatureBatch(**rows(0)),
            GoalFeatureBatch(**rows(1), left_edge_height=found.left_edge_height[n:2 * n],
                             right_edge_height=found.right_edge_height[n:2 * n]),
            ObjectFeatureBatch(**rows(2)))

  def _measure(self, masks: np.ndarray, goal: bool):
    counts = np.bitwise_count(masks)
    in_blob, area = self._largest_run(masks, counts)
    blob_counts = counts * in_blob
    area = area.astype(np.int64)
    visible = area >= self._min_pixels
    with np.errstate(divide="ignore", invalid="ignore"):
      centroid_x = (blob_counts @ self._centres) / area
    x0 = in_blob.argmax(axis=1)
    x1 = self._width - in_blob[:, ::-1].argmax(axis=1)
    rows = np.bitwise_or.reduce(np.where(in_blob, masks, np.uint64(0)), axis=1)
    bbox = np.stack([x0, _lowest_bit(rows), x1, _bit_length(rows)],
                    axis=1).astype(np.int64)
    bbox[~visible] = 0
    fields = dict(visible=visible, centroid_x=centroid_x, area=area, bbox=bbox)
    if not goal:
      return ObjectFeatureBatch(**fields)
    left = self._edge_height(blob_counts, x0, x1, +1)
    right = self._edge_height(blob_counts, x1 - 1, x0 - 1, -1)
    return GoalFeatureBatch(**fields, left_edge_height=left * visible,
                            right_edge_height=right * visible)

  def _edge_height(self, blob_counts, first, stop, step):
    """`features`' edge height: the outermost of the `EDGE_WINDOW_FRACTION`
    columns from ``first`` inwards (not past ``stop``) that is at least
    `EDGE_MIN_FRACTION` as tall as the tallest of them."""
    steps = np.arange(self._edge_window) * step
    columns = first[:, None] + steps
    inside = (columns - stop[:, None]) * step < 0
    columns = np.clip(columns, 0, self._width - 1)
    heights = np.take_along_axis(blob_counts, columns, axis=1) * inside
    tallest = heights.max(axis=1, keepdims=True)
    outermost = (heights >= EDGE_MIN_FRACTION * tallest).argmax(axis=1)
    return heights[np.arange(len(first)), outermost].astype(np.int64)
