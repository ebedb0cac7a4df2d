"""Colour thresholds: typed, validated HSV ranges and their JSON files.

Units are OpenCV's 8-bit HSV: hue 0-179 (degrees / 2), saturation and value
0-255. Red's hue wraps around 0/180, so a range with ``h_min > h_max`` means
the wrapped range ``h_min..179`` together with ``0..h_max``.

Why the defaults in ``default_thresholds.json`` are what they are. The
simulator renders (MuJoCo, headlight and top light, no shadows) the ball
rgba (0.9, 0.1, 0.1) at hue 0, the goal (0.1, 0.2, 0.9) at hue 116, the enemy
(0.95, 0.8, 0.1) at hue 25, each at saturation ~227. Shading scales all three
channels alike, so it changes V (from ~40 %, V ~92, to 100 %) but leaves H and
S where they are. The floor (0.25, 0.5, 0.25) is hue 60, S 128; the walls and
the robot's body are grey (S 0). Multisampling blends colours along edges. With
these bounds no blend of an object with the floor, a wall, a dark body or
another object, at any mix (checked in 1 % steps) and shade (40-100 %), falls
in a *third* object's mask; an object's own mask keeps its edge pixels from
~40-75 % coverage (15 % against a dark body):

* ``v_min`` 50 (20 %) for all: below the darkest rendered shade (V 92) with
  room for dim real lighting; darker pixels have a hue dominated by sensor
  noise and 8-bit rounding.
* ball hue 170..10 (wrapped, +-20 degrees around red): red paint lies there;
  a 50 % red/floor blend is hue 9 (kept, it is ball edge), 45 % is hue 12
  (dropped), so no red/green fringe reaches the enemy's hue range.
* ball and goal ``s_min`` 100 (~40 %): rejects grey walls and bodies (S 0) and
  their blends with less than ~45 % of the object's colour, yet keeps
  specular-whitened highlights and paint under whitish light.
* goal hue 100..130: blue paint; the rendered goal is 116, a 40 % blue/floor
  blend is 102, 35 % is 99 (dropped), the floor itself is 60.
* enemy hue 20..34 and ``s_min`` 150: the rendered enemy is 25 (S 228) and
  yellow paint is saturated. The narrow, saturated box keeps out the
  red/floor fringe around the ball, which passes hue 22 at S 138 and hue 18 at
  S 150, and the enemy/floor blends below 50 % (hue >= 35).
* ``min_blob_fraction`` 0.0005 of the image: 10 pixels at 160x120, 3 at
  80x60. A ball in the far corner of the field (0.06 m at 2.8 m, 1.2 degrees)
  is ~33 pixels at 160x120 and ~8 at 80x60, so it is still seen; isolated
  specks are not.
"""

from __future__ import annotations

import dataclasses
import json
import math
import numbers
import os
from importlib import resources
from typing import Any

from mjsoccer import atomic

HUE_MAX = 179  # OpenCV's 8-bit hue is degrees / 2.
CHANNEL_MAX = 255  # Saturation and value.

HSV = tuple[int, int, int]
_RANGE_FIELDS = ("h_min", "h_max", "s_min", "s_max", "v_min", "v_max")
_THRESHOLD_OBJECTS = ("ball", "goal", "enemy")
_THRESHOLD_KEYS = _THRESHOLD_OBJECTS + ("min_blob_fraction",)
DEFAULT_THRESHOLDS_FILE = "default_thresholds.json"


def _check_int(name: str, value: Any, upper: int) -> int:
  if isinstance(value, bool) or not isinstance(value, numbers.Integral):
    raise ValueError(f"{name} must be an integer in 0..{upper}; "
                     f"got {value!r} ({type(value).__name__})")
  value = int(value)
  if not 0 <= value <= upper:
    raise ValueError(f"{name} = {value} is out of range; expected 0..{upper} "
                     "(OpenCV 8-bit HSV: hue 0-179, saturation/value 0-255)")
  return value


@dataclasses.dataclass(frozen=True, slots=True)
class HSVRange:
  """An inclusive box in OpenCV HSV; ``h_min > h_max`` wraps through 0."""

  h_min: int
  h_max: int
  s_min: int
  s_max: int
  v_min: int
  v_max: int

  def __post_init__(self):
    for name in _RANGE_FIELDS:
      value = _check_int(name, getattr(self, name),
                         HUE_MAX if name.startswith("h") else CHANNEL_MAX)
      object.__setattr__(self, name, value)  # numpy integers become int.
    for channel in ("s", "v"):
      low = getattr(self, f"{channel}_min")
      high = getattr(self, f"{channel}_max")
      if low > high:
        raise ValueError(f"{channel}_min = {low} exceeds {channel}_max = {high}; "
                         f"only hue may wrap, so {channel}_min <= {channel}_max")

  @property
  def wraps(self) -> bool:
    """Whether the hue range wraps through 0 (``h_min..179`` and ``0..h_max``)."""
    return self.h_min > self.h_max

  def bounds(self) -> tuple[tuple[HSV, HSV], ...]:
    """``(lower, upper)`` pairs for `cv2.inRange`: one, or two if it wraps."""
    if self.wraps:
      return (((self.h_min, self.s_min, self.v_min),
               (HUE_MAX, self.s_max, self.v_max)),
              ((0, self.s_min, self.v_min),
               (self.h_max, self.s_max, self.v_max)))
    return (((self.h_min, self.s_min, self.v_min),
             (self.h_max, self.s_max, self.v_max)),)

  def to_dict(self) -> dict[str, int]:
    return {name: getattr(self, name) for name in _RANGE_FIELDS}

  @classmethod
  def from_dict(cls, data: Any, where: str = "HSV range") -> HSVRange:
    """An `HSVRange` from a dict with exactly the six fields."""
    if not isinstance(data, dict):
      raise ValueError(f"{where} must be an object with keys "
                       f"{', '.join(_RANGE_FIELDS)}; got {data!r}")
    _check_keys(data, _RANGE_FIELDS, where)
    try:
      return cls(**data)
    except ValueError as error:
      raise ValueError(f"{where}: {error}") from None


@dataclasses.dataclass(frozen=True, slots=True)
class ColourThresholds:
  """One `HSVRange` per object and the smallest blob that counts as seen."""

  ball: HSVRange
  goal: HSVRange
  enemy: HSVRange
  min_blob_fraction: float
  """Smallest blob, as a fraction of the image area, that makes its object
  visible; a fraction so that it means the same at every resolution."""

  def __post_init__(self):
    for name in _THRESHOLD_OBJECTS:
      value = getattr(self, name)
      if not isinstance(value, HSVRange):
        raise ValueError(f"{name} must be an HSVRange; "
                         f"got {type(value).__name__}")
    fraction = self.min_blob_fraction
    if (isinstance(fraction, bool) or not isinstance(fraction, (int, float))
        or not math.isfinite(fraction) or not 0.0 <= fraction < 1.0):
      raise ValueError(f"min_blob_fraction = {fraction!r} is out of range; "
                       "expected a number with 0 <= min_blob_fraction < 1 "
                       "(a fraction of the image area, e.g. 0.0005)")

  def to_dict(self) -> dict[str, Any]:
    data: dict[str, Any] = {name: getattr(self, name).to_dict()
                            for name in _THRESHOLD_OBJECTS}
    data["min_blob_fraction"] = self.min_blob_fraction
    return data

  @classmethod
  def from_dict(cls, data: Any, where: str = "thresholds") -> ColourThresholds:
    """`ColourThresholds` from a dict shaped like `to_dict`'s result."""
    if not isinstance(data, dict):
      raise ValueError(f"{where} must be a JSON object with keys "
                       f"{', '.join(_THRESHOLD_KEYS)}; "
                       f"got {type(data).__name__}")
    _check_keys(data, _THRESHOLD_KEYS, where)
    ranges = {name: HSVRange.from_dict(data[name], f"{where}: {name}")
              for name in _THRESHOLD_OBJECTS}
    try:
      return cls(min_blob_fraction=data["min_blob_fraction"], **ranges)
    except ValueError as error:
      raise ValueError(f"{where}: {error}") from None


def min_blob_pixels(fraction: float, width: int, height: int) -> int:
  """A minimum blob ``fraction`` of a ``width`` x ``height`` image, in pixels
  (at least 1)."""
  return max(1, math.ceil(fraction * width * height))


def _check_keys(data: dict, expected: tuple[str, ...], where: str) -> None:
  missing = [key for key in expected if key not in data]
  unknown = sorted(str(key) for key in data if key not in expected)
  problems = []
  if missing:
    problems.append(f"missing key(s) {', '.join(missing)}")
  if unknown:
    problems.append(f"unknown key(s) {', '.join(unknown)}")
  if problems:
    raise ValueError(f"{where}: {'; '.join(problems)}; "
                     f"expected exactly: {', '.join(expected)}")


def load_thresholds(path: str | os.PathLike) -> ColourThresholds:
  """Reads and validates thresholds written by `save_thresholds`."""
  path = os.fspath(path)
  try:
    with open(path, encoding="utf-8") as file:
      text = file.read()
  except FileNotFoundError:
    raise FileNotFoundError(
        f"threshold file {path!r} does not exist; write one with "
        "save_thresholds(DEFAULT_THRESHOLDS, path) and edit it") from None
  try:
    data = json.loads(text)
  except json.JSONDecodeError as error:
    raise ValueError(
        f"threshold file {path!r} is not valid JSON: {error}") from None
  return ColourThresholds.from_dict(data, where=f"threshold file {path!r}")


def save_thresholds(thresholds: ColourThresholds,
                    path: str | os.PathLike) -> None:
  """Writes ``thresholds`` as JSON atomically (temporary file, then rename)."""
  if not isinstance(thresholds, ColourThresholds):
    raise ValueError("save_thresholds needs ColourThresholds; "
                     f"got {type(thresholds).__name__}")
  text = json.dumps(thresholds.to_dict(), indent=2) + "\n"
  atomic.write_bytes(path, text.encode("utf-8"), make_parents=False)


def _load_default_thresholds() -> ColourThresholds:
  resource = resources.files(__package__) / DEFAULT_THRESHOLDS_FILE
  with resources.as_file(resource) as path:
    return load_thresholds(path)


DEFAULT_THRESHOLDS = _load_default_thresholds()
