"""Image features of each object: its largest blob's centroid, area and box.

Coordinates are continuous pixel coordinates: pixel column ``i`` covers
``[i, i + 1)``, the left border is ``x = 0`` and the right border ``x = width``
(likewise for ``y``, top to bottom). A centroid is the mean pixel centre, and a
bounding box ``(x0, y0, x1, y1)`` is *exclusive*: the blob fills columns
``x0 .. x1 - 1``, so ``x1 - x0`` is its width in pixels. With this convention a
scene drawn at twice the resolution has exactly twice the coordinates.

Each object is its mask's *largest 8-connected component*, not all its mask
pixels: a stray speck or a colour fringe elsewhere in the image then neither
drags the centroid nor stretches the box. Components are labelled only inside
the bounding rectangle of the mask's pixels, with 16-bit labels: this costs
~10-13 us an object at 160x120, 2-4 us more than moments of all mask pixels
(the whole perception is ~0.145 ms a frame; see `bench_perception`). The
object is visible when that component has at least the minimum blob area.
"""

from __future__ import annotations

import dataclasses
import math

import cv2
import numpy as np

from mjsoccer.perception.segmentation import Masks
from mjsoccer.perception.thresholds import DEFAULT_THRESHOLDS
from mjsoccer.perception.thresholds import min_blob_pixels

Box = tuple[int, int, int, int]
NO_BOX: Box = (0, 0, 0, 0)
PIXEL_CENTRE = 0.5  # Offset from a pixel's index to its centre.
CONNECTIVITY = 8
MAX_PIXELS_16BIT_LABELS = 4 * 65535
EDGE_WINDOW_FRACTION = 0.02
"""Width of the goal-edge window as a fraction of the image width (0.6 degrees
at a 30-degree field of view: 4 columns at 160 wide, 2 at 80 wide)."""
EDGE_MIN_FRACTION = 0.5
"""A column in the edge window shorter than this fraction of the window's
tallest is a sliver (rasterised slanted edge, stray pixel), not the edge."""


@dataclasses.dataclass(frozen=True, slots=True)
class ObjectFeatures:
  """One object's largest blob; the numbers are meaningless if not visible."""

  visible: bool
  centroid_x: float
  """Mean pixel centre, continuous pixel coordinates (0 = left border)."""
  centroid_y: float
  area: int
  """Pixels in the blob."""
  bbox: Box
  """``(x0, y0, x1, y1)``, exclusive: the blob spans ``x1 - x0`` columns."""

  @property
  def width(self) -> int:
    return self.bbox[2] - self.bbox[0]

  @property
  def height(self) -> int:
    return self.bbox[3] - self.bbox[1]


@dataclasses.dataclass(frozen=True, slots=True)
class GoalFeatures(ObjectFeatures):
  """The goal's blob plus the heights of its left and right edges."""

  left_edge_height: int
  """Blob pixels in its leftmost column, skipping sliver columns: the
  outermost of the leftmost few (`EDGE_WINDOW_FRACTION` of the image width)
  that is at least half as tall as the tallest of them."""
  right_edge_height: int
  """The same for the rightmost columns."""


@dataclasses.dataclass(frozen=True, slots=True)
class SceneFeatures:
  """Features of all three objects in an image of ``width`` x ``height``."""

  ball: ObjectFeatures
  goal: GoalFeatures
  enemy: ObjectFeatures
  width: int
  height: int


@dataclasses.dataclass(frozen=True, slots=True)
class ObjectFeatureBatch:
  """One object's features in each of N scenes, as in `ObjectFeatures`; the
  numbers of a scene are meaningless where it is not visible."""

  visible: np.ndarray
  """(N,) bool."""
  centroid_x: np.ndarray
  """(N,) float, continuous pixel coordinates."""
  area: np.ndarray
  """(N,) int, pixels in the blob."""
  bbox: np.ndarray
  """(N, 4) int, exclusive ``(x0, y0, x1, y1)``."""


@dataclasses.dataclass(frozen=True, slots=True)
class GoalFeatureBatch(ObjectFeatureBatch):
  """The goal's features in each of N scenes, as in `GoalFeatures`."""

  left_edge_height: np.ndarray
  """(N,) int."""
  right_edge_height: np.ndarray
  """(N,) int."""


@dataclasses.dataclass(frozen=True, slots=True)
class FeatureBatch:
  """Features of all three objects in N images of ``width`` x ``height``:
  what `extract_features` gives for each image, as arrays over the scenes."""

  ball: ObjectFeatureBatch
  goal: GoalFeatureBatch
  enemy: ObjectFeatureBatch
  width: int
  height: int

  def __len__(self) -> int:
    return len(self.ball.visible)

  def scene(self, index: int) -> SceneFeatures:
    """Scene ``index`` as `SceneFeatures` (``centroid_y`` is not measured
    in a batch: NaN)."""
    def one(batch, goal=False):
      if not batch.visible[index]:
        return GOAL_NOT_VISIBLE if goal else NOT_VISIBLE
      fields = dict(visible=True, centroid_x=float(batch.centroid_x[index]),
                    centroid_y=math.nan, area=int(batch.area[index]),
                    bbox=tuple(int(v) for v in batch.bbox[index]))
      if not goal:
        return ObjectFeatures(**fields)
      return GoalFeatures(
          **fields, left_edge_height=int(batch.left_edge_height[index]),
          right_edge_height=int(batch.right_edge_height[index]))
    return SceneFeatures(ball=one(self.ball), goal=one(self.goal, goal=True),
                         enemy=one(self.enemy), width=self.width,
                         height=self.height)

  @classmethod
  def from_scenes(cls, scenes: list[SceneFeatures]) -> FeatureBatch:
    """A batch of ``scenes`` (all of one image size)."""
    def stack(objects, goal=False):
      fields = dict(
          visible=np.array([o.visible for o in objects], bool),
          centroid_x=np.array([o.centroid_x for o in objects], float),
          area=np.array([o.area for o in objects], np.int64),
          bbox=np.array([o.bbox for o in objects], np.int64).reshape(-1, 4))
      if not goal:
        return ObjectFeatureBatch(**fields)
      return GoalFeatureBatch(
          **fields,
          left_edge_height=np.array([o.left_edge_height for o in objects],
                                    np.int64),
          right_edge_height=np.array([o.right_edge_height for o in objects],
                                     np.int64))
    return cls(ball=stack([s.ball for s in scenes]),
               goal=stack([s.goal for s in scenes], goal=True),
               enemy=stack([s.enemy for s in scenes]),
               width=scenes[0].width, height=scenes[0].height)


NOT_VISIBLE = ObjectFeatures(False, math.nan, math.nan, 0, NO_BOX)
GOAL_NOT_VISIBLE = GoalFeatures(False, math.nan, math.nan, 0, NO_BOX, 0, 0)


def _largest_blob(mask: np.ndarray, min_pixels: int):
  """(features, labels inside its bbox, its label) of the largest component.

  None if the mask is empty or its largest component has < ``min_pixels``.
  """
  mask_u8 = mask.view(np.uint8)  # A bool array viewed as 0/1 bytes, no copy.
  x, y, w, h = cv2.boundingRect(mask_u8)
  if w == 0:
    return None
  roi = mask_u8[y:y + h, x:x + w]
  # 16-bit labels are twice as fast here; they fit while the count can't
  # exceed 65535 (8-connected components are at most ~1 in 4 pixels).
  label_type = cv2.CV_16U if w * h <= MAX_PIXELS_16BIT_LABELS else cv2.CV_32S
  count, labels, stats, centroids = cv2.connectedComponentsWithStats(
      roi, connectivity=CONNECTIVITY, ltype=label_type)
  if count == 2:
    label = 1
  else:
    areas = stats[1:, cv2.CC_STAT_AREA].tolist()
    label = 1 + areas.index(max(areas))
  left, top, width, height, area = stats[label].tolist()
  if area < min_pixels:
    return None
  centroid_x, centroid_y = centroids[label].tolist()
  features = ObjectFeatures(
      visible=True,
      centroid_x=x + centroid_x + PIXEL_CENTRE,
      centroid_y=y + centroid_y + PIXEL_CENTRE,
      area=area,
      bbox=(x + left, y + top, x + left + width, y + top + height))
  return features, labels[top:top + height, left:left + width], label


def _edge_height(outermost_first: list[int]) -> int:
  """Height of the outermost column at least `EDGE_MIN_FRACTION` as tall as
  the tallest in the window: a sliver column at the edge is skipped, and the
  edge is not biased inwards (taking the window's maximum would be, on the
  shorter side of a slanted goal)."""
  tallest = max(outermost_first)
  return next(height for height in outermost_first
              if height >= EDGE_MIN_FRACTION * tallest)


def _goal_features(mask: np.ndarray, min_pixels: int) -> GoalFeatures:
  found = _largest_blob(mask, min_pixels)
  if found is None:
    return GOAL_NOT_VISIBLE
  blob, labels, label = found
  window = min(labels.shape[1],
               max(1, math.ceil(EDGE_WINDOW_FRACTION * mask.shape[1])))
  heights = np.count_nonzero(labels == label, axis=0).tolist()
  return GoalFeatures(blob.visible, blob.centroid_x, blob.centroid_y,
                      blob.area, blob.bbox,
                      left_edge_height=_edge_height(heights[:window]),
                      right_edge_height=_edge_height(heights[::-1][:window]))


def _object_features(mask: np.ndarray, min_pixels: int) -> ObjectFeatures:
  found = _largest_blob(mask, min_pixels)
  return NOT_VISIBLE if found is None else found[0]


def _check_masks(masks: Masks) -> tuple[int, int]:
  if not isinstance(masks, Masks):
    raise ValueError("expected Masks (from segment); "
                     f"got {type(masks).__name__}")
  shape = masks.ball.shape
  for name in ("ball", "goal", "enemy"):
    mask = getattr(masks, name)
    if mask.dtype != np.bool_ or mask.ndim != 2 or mask.shape != shape:
      raise ValueError(f"mask {name} must be a 2-D bool array of shape "
                       f"{shape}; got {mask.dtype} of shape {mask.shape}")
  return shape


def extract_features(masks: Masks,
                     min_blob_fraction: float | None = None) -> SceneFeatures:
  """`SceneFeatures` of ``masks``; blobs smaller than ``min_blob_fraction`` of
  the image (default: `DEFAULT_THRESHOLDS`'s) count as not visible."""
  if min_blob_fraction is None:
    min_blob_fraction = DEFAULT_THRESHOLDS.min_blob_fraction
  height, width = _check_masks(masks)
  min_pixels = min_blob_pixels(min_blob_fraction, width, height)
  return SceneFeatures(ball=_object_features(masks.ball, min_pixels),
                       goal=_goal_features(masks.goal, min_pixels),
                       enemy=_object_features(masks.enemy, min_pixels),
                       width=width, height=height)


# --- A fixed-length vector, for function approximators ---------------------------

OBJECT_VECTOR_FIELDS = ("visible", "centroid_x", "area", "x0", "y0", "x1", "y1")
GOAL_VECTOR_FIELDS = OBJECT_VECTOR_FIELDS + ("left_edge_height", "right_edge_height")
VECTOR_FIELDS = (tuple(f"ball_{f}" for f in OBJECT_VECTOR_FIELDS)
                 + tuple(f"goal_{f}" for f in GOAL_VECTOR_FIELDS)
                 + tuple(f"enemy_{f}" for f in OBJECT_VECTOR_FIELDS))
"""The names of `feature_vectors`' columns, in order."""


def feature_vectors(batch: FeatureBatch) -> np.ndarray:
  """(N, 23) float32: each scene's features, per colour, scaled to [0, 1].

  Per object (ball, goal, enemy): visible (0 or 1), the centroid's x over the
  image width, the area over the image's pixels, and the bounding box
  ``x0, y0, x1, y1`` over width and height; the goal adds its left and right
  edge heights over the image height (`VECTOR_FIELDS`). An object out of view
  has every number 0. What the deep-RL agents read instead of the quantised
  states (docs/comparison in docs/results).
  """
  width, height = float(batch.width), float(batch.height)
  columns = []
  for name in ("ball", "goal", "enemy"):
    objects = getattr(batch, name)
    seen = np.asarray(objects.visible, bool)
    box = np.asarray(objects.bbox, np.float64).reshape(-1, 4)
    parts = [seen.astype(np.float64), np.asarray(objects.centroid_x, np.float64) / width,
             np.asarray(objects.area, np.float64) / (width * height),
             box[:, 0] / width, box[:, 1] / height, box[:, 2] / width, box[:, 3] / height]
    if name == "goal":
      parts += [np.asarray(objects.left_edge_height, np.float64) / height,
                np.asarray(objects.right_edge_height, np.float64) / height]
    block = np.stack(parts, axis=1)
    block[~seen] = 0.0
    columns.append(block)
  return np.clip(np.concatenate(columns, axis=1), 0.0, 1.0).astype(np.float32)
