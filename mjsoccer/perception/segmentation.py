"""Colour segmentation: one boolean mask per object from an RGB image.

The image is converted to HSV once and each object's `HSVRange` is applied
with `cv2.inRange` (twice, OR-ed, for a hue range that wraps through red).
There is no morphological cleanup: an opening costs ~11 us a mask at 160x120
here, and would erase a far ball at 80x60 (3 pixels across). Specks are
dropped later instead, by keeping the largest blob and a minimum blob area
(see `features`).
"""

from __future__ import annotations

import dataclasses

import cv2
import numpy as np

from mjsoccer.perception.thresholds import ColourThresholds
from mjsoccer.perception.thresholds import HSVRange

RGB_CHANNELS = 3


@dataclasses.dataclass(frozen=True, slots=True)
class Masks:
  """Boolean HxW masks of the pixels in each object's colour range."""

  ball: np.ndarray
  goal: np.ndarray
  enemy: np.ndarray


def check_image(image_rgb: object) -> np.ndarray:
  """``image_rgb`` if it is a non-empty HxWx3 uint8 array; else ValueError."""
  if not isinstance(image_rgb, np.ndarray):
    raise ValueError("expected an HxWx3 uint8 RGB numpy array; "
                     f"got {type(image_rgb).__name__}")
  if image_rgb.ndim != 3 or image_rgb.shape[2] != RGB_CHANNELS:
    raise ValueError("expected an HxWx3 uint8 RGB image; got shape "
                     f"{image_rgb.shape} (convert grey or RGBA images to RGB, "
                     "e.g. image[..., :3] for RGBA)")
  if image_rgb.dtype != np.uint8:
    raise ValueError("expected an HxWx3 uint8 RGB image; got dtype "
                     f"{image_rgb.dtype} (scale floats in [0, 1] with "
                     "(image * 255).round().astype(np.uint8))")
  if image_rgb.shape[0] == 0 or image_rgb.shape[1] == 0:
    raise ValueError(f"expected a non-empty image; got shape {image_rgb.shape}")
  return image_rgb


def _in_range(hsv: np.ndarray, colour: HSVRange) -> np.ndarray:
  bounds = colour.bounds()
  if len(bounds) == 1:
    return cv2.inRange(hsv, *bounds[0]).astype(bool)
  (lower_a, upper_a), (lower_b, upper_b) = bounds  # A wrapped hue range.
  return np.logical_or(cv2.inRange(hsv, lower_a, upper_a),
                       cv2.inRange(hsv, lower_b, upper_b))


def segment(image_rgb: np.ndarray, thresholds: ColourThresholds) -> Masks:
  """`Masks` of ``image_rgb`` (HxWx3 uint8 RGB) under ``thresholds``."""
  image_rgb = np.ascontiguousarray(check_image(image_rgb))
  hsv = cv2.cvtColor(image_rgb, cv2.COLOR_RGB2HSV)
  return Masks(ball=_in_range(hsv, thresholds.ball),
               goal=_in_range(hsv, thresholds.goal),
               enemy=_in_range(hsv, thresholds.enemy))
