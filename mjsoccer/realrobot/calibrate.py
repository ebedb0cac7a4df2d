"""Fits the colour thresholds of ball, goal and enemy to a real camera.

  python -m mjsoccer.realrobot.calibrate INPUT [INPUT ...] --out thresholds.json \\
      [--preview preview.png] [--ball-sample x,y,w,h] [--goal-sample x,y] ...

INPUT is an image file, a video file, a camera index or a stream URL; a video
or camera gives ``--frames`` frames. Each object's `HSVRange` comes from

* samples, if given: rectangles ``x,y,w,h`` or points ``x,y`` (a small square
  around it) on frame ``--sample-frame`` of the inputs, in its own pixels;
* otherwise a click-free search: the hue histogram of the saturated, lit
  pixels of all frames is searched near the object's nominal hue (red 0,
  blue 115, yellow 27) for its peak, and the blobs of that colour (at least
  3 pixels thick: not the colour fringe along another object's edge) give
  the object's pixels; calibrate on frames where each object is a few pixels
  across at least;
* otherwise (no such pixels) the starting thresholds (``--base``, default
  the simulator's) are kept, with a warning.

Either way the range is robust percentiles of the object's pixels with
margins: hue from the 1st to 99th percentile of the hue offsets around the
dominant hue, +-`HUE_MARGIN`; saturation and value from `S_MIN_FACTOR` and
`V_MIN_FACTOR` of their 2nd percentile (room for shading and dimmer light)
up to 255. The result is written atomically (`save_thresholds`) as the JSON
`Perception` loads (``run --thresholds``), with a preview PNG of each frame
beside its masks for a person to check, and a warning wherever two objects'
ranges overlap (hue ranges intersecting with overlapping S and V) or a pixel
falls in two masks.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import pathlib
import sys
from collections.abc import Iterable
from collections.abc import Mapping
from collections.abc import Sequence

import cv2
import numpy as np

from mjsoccer import atomic
from mjsoccer import cli
from mjsoccer.perception import DEFAULT_THRESHOLDS
from mjsoccer.perception import ColourThresholds
from mjsoccer.perception import HSVRange
from mjsoccer.perception import load_thresholds
from mjsoccer.perception import save_thresholds
from mjsoccer.perception import segment
from mjsoccer.perception.thresholds import CHANNEL_MAX
from mjsoccer.perception.thresholds import HUE_MAX
from mjsoccer.realrobot import video
from mjsoccer.recording.frames import segmentation_overlay

OBJECTS = ("ball", "goal", "enemy")
HUES = HUE_MAX + 1  # 180 OpenCV hue values.
NOMINAL_HUES = {"ball": 0, "goal": 115, "enemy": 27}
"""Where red, blue and yellow paint lie (OpenCV hue: degrees / 2)."""
SEARCH_HALF_WIDTHS = {"ball": 15, "goal": 20, "enemy": 11}
"""The automatic search looks this far either side of the nominal hue
(disjoint windows: red 165..15, yellow 16..38, blue 95..135)."""
SATURATED_MIN_S = 90  # Paint, not grey walls, floor lines or skin.
LIT_MIN_V = 50  # Darker pixels' hues are sensor noise.
CLUSTER_HALF_WIDTH = 20  # Pixels this far from the dominant hue belong to it.
HISTOGRAM_SMOOTHING_BINS = 5
HUE_PERCENTILES = (1.0, 99.0)
HUE_MARGIN = 4  # Hue units (8 degrees) added on each side.
LOW_PERCENTILE = 2.0
S_MIN_FACTOR = 0.55
V_MIN_FACTOR = 0.45
S_FLOOR = 60  # Never accept greyer pixels than this ...
V_FLOOR = 40  # ... or darker ones.
MIN_OBJECT_FRACTION = 0.0003  # Of all pixels: fewer and the object is absent.
OPENING_SIZE = 3  # A blob is at least this thick somewhere; a fringe is not.
MIN_OBJECT_PIXELS = 12
POINT_SAMPLE_HALF_SIZE = 2  # A point sample is a 5x5 square.
OVERLAP_WARN_FRACTION = 0.001  # Of the smaller mask's pixels.
DEFAULT_FRAMES = 10
MAX_READ_FAILURES = 30  # Failed reads in a row that end the input.
PREVIEW_MIN_WIDTH = 320
PREVIEW_MAX_FRAMES = 6
PREVIEW_GAP = 4
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".webp")

Rect = tuple[int, int, int, int]


# --- Fitting ---------------------------------------------------------------------


def hue_offset(hue: np.ndarray, centre: int) -> np.ndarray:
  """Signed circular distance from ``centre`` in OpenCV hue (-90..89)."""
  return (hue.astype(np.int32) - centre + HUES // 2) % HUES - HUES // 2


def _smoothed_histogram(hue: np.ndarray) -> np.ndarray:
  counts = np.bincount(hue.ravel(), minlength=HUES).astype(np.float64)
  kernel = np.ones(HISTOGRAM_SMOOTHING_BINS) / HISTOGRAM_SMOOTHING_BINS
  pad = HISTOGRAM_SMOOTHING_BINS // 2
  wrapped = np.concatenate([counts[-pad:], counts, counts[:pad]])
  return np.convolve(wrapped, kernel, mode="valid")  # Circular smoothing.


def _saturated(pixels: np.ndarray) -> np.ndarray:
  return pixels[(pixels[:, 1] >= SATURATED_MIN_S) & (pixels[:, 2] >= LIT_MIN_V)]


def fit_range(pixels: np.ndarray, centre: int | None = None) -> HSVRange | None:
  """An `HSVRange` for the object that dominates ``pixels`` ((N, 3) HSV).

  ``centre`` is the dominant hue if known; otherwise the peak of the
  smoothed hue histogram. None if too few saturated pixels remain.
  """
  pixels = _saturated(pixels)
  if len(pixels) < MIN_OBJECT_PIXELS:
    return None
  if centre is None:
    centre = int(np.argmax(_smoothed_histogram(pixels[:, 0])))
  offsets = hue_offset(pixels[:, 0], centre)
  members = np.abs(offsets) <= CLUSTER_HALF_WIDTH
  if np.count_nonzero(members) < MIN_OBJECT_PIXELS:
    return None
  offsets, member_pixels = offsets[members], pixels[members]
  low, high = np.percentile(offsets, HUE_PERCENTILES)
  h_min = (centre + math.floor(low) - HUE_MARGIN) % HUES
  h_max = (centre + math.ceil(high) + HUE_MARGIN) % HUES
  s_low = np.percentile(member_pixels[:, 1], LOW_PERCENTILE)
  v_low = np.percentile(member_pixels[:, 2], LOW_PERCENTILE)
  return HSVRange(
      h_min=int(h_min), h_max=int(h_max),
      s_min=int(max(S_FLOOR, round(s_low * S_MIN_FACTOR))), s_max=CHANNEL_MAX,
      v_min=int(max(V_FLOOR, round(v_low * V_MIN_FACTOR))), v_max=CHANNEL_MAX)


def _hsv(frames: Sequence[np.ndarray]) -> list[np.ndarray]:
  return [cv2.cvtColor(np.ascontiguousarray(f), cv2.COLOR_RGB2HSV)
          for f in frames]


def _blob_pixels(frame_hsv: np.ndarray, peak: int, nominal: int,
                 half: int) -> np.ndarray:
  """HSV pixels of the blobs of ``peak``'s colour in one frame.

  Candidates are saturated, lit pixels in the search window and near the
  peak. Only the connected parts that survive an opening (are at least
  `OPENING_SIZE` pixels thick somewhere) are kept: a colour fringe along
  another object's edge is a thin line, a painted object is a blob.
  """
  hue, sat, val = frame_hsv[..., 0], frame_hsv[..., 1], frame_hsv[..., 2]
  candidates = ((sat >= SATURATED_MIN_S) & (val >= LIT_MIN_V)
                & (np.abs(hue_offset(hue, nominal)) <= half)
                & (np.abs(hue_offset(hue, peak)) <= CLUSTER_HALF_WIDTH))
  mask = candidates.astype(np.uint8)
  kernel = np.ones((OPENING_SIZE, OPENING_SIZE), np.uint8)
  core = cv2.morphologyEx(mask, cv2.MORPH_OPEN, kernel)
  if not core.any():
    return frame_hsv[:0].reshape(0, 3)
  _, labels = cv2.connectedComponents(mask, connectivity=8)
  kept = np.unique(labels[core > 0])
  return frame_hsv[np.isin(labels, kept[kept > 0])]


def search_object(frames_hsv: Sequence[np.ndarray],
                  name: str) -> HSVRange | None:
  """The automatic search for ``name``'s colour (module doc), or None."""
  nominal, half = NOMINAL_HUES[name], SEARCH_HALF_WIDTHS[name]
  total = sum(f.shape[0] * f.shape[1] for f in frames_hsv)
  needed = max(MIN_OBJECT_PIXELS, math.ceil(MIN_OBJECT_FRACTION * total))
  saturated = _saturated(np.concatenate([f.reshape(-1, 3) for f in frames_hsv]))
  in_window = saturated[np.abs(hue_offset(saturated[:, 0], nominal)) <= half]
  if len(in_window) < needed:
    return None
  histogram = _smoothed_histogram(in_window[:, 0])
  window = (nominal + np.arange(-half, half + 1)) % HUES
  peak = int(window[np.argmax(histogram[window])])
  blobs = np.concatenate([_blob_pixels(f, peak, nominal, half)
                          for f in frames_hsv])
  if len(blobs) < needed:
    return None
  return fit_range(blobs, centre=peak)


def sample_pixels(frame_hsv: np.ndarray, samples: Iterable[Rect]) -> np.ndarray:
  """HSV pixels inside the sample rectangles, clipped to the frame."""
  height, width = frame_hsv.shape[:2]
  chunks = []
  for x, y, w, h in samples:
    x0, y0 = max(0, x), max(0, y)
    x1, y1 = min(width, x + w), min(height, y + h)
    if x1 <= x0 or y1 <= y0:
      raise ValueError(f"sample {x},{y},{w},{h} lies outside the {width}x"
                       f"{height} frame; give x,y,w,h in that frame's pixels")
    chunks.append(frame_hsv[y0:y1, x0:x1].reshape(-1, 3))
  return np.concatenate(chunks)


def parse_sample(text: str) -> Rect:
  """``x,y,w,h`` (a rectangle) or ``x,y`` (a point) in pixels."""
  try:
    values = [int(round(float(v))) for v in text.split(",")]
  except ValueError:
    values = []
  if len(values) == 2:
    x, y = values
    size = 2 * POINT_SAMPLE_HALF_SIZE + 1
    return (x - POINT_SAMPLE_HALF_SIZE, y - POINT_SAMPLE_HALF_SIZE, size, size)
  if len(values) == 4 and values[2] > 0 and values[3] > 0:
    return tuple(values)
  raise ValueError(f"sample {text!r} must be x,y,w,h (a rectangle, w and h > 0)"
                   " or x,y (a point), in pixels of the sample frame")


# --- Checks ------------------------------------------------------------------------


def _hue_set(colour: HSVRange) -> set[int]:
  if colour.wraps:
    return set(range(colour.h_min, HUES)) | set(range(0, colour.h_max + 1))
  return set(range(colour.h_min, colour.h_max + 1))


def range_overlaps(thresholds: ColourThresholds) -> list[str]:
  """Warnings for pairs of objects whose HSV boxes intersect."""
  warnings = []
  for i, first in enumerate(OBJECTS):
    for second in OBJECTS[i + 1:]:
      a, b = getattr(thresholds, first), getattr(thresholds, second)
      hues = sorted(_hue_set(a) & _hue_set(b))
      s_overlap = max(a.s_min, b.s_min) <= min(a.s_max, b.s_max)
      v_overlap = max(a.v_min, b.v_min) <= min(a.v_max, b.v_max)
      if hues and s_overlap and v_overlap:
        warnings.append(
            f"{first} and {second} ranges overlap at hue {hues[0]}..{hues[-1]}"
            f", S >= {max(a.s_min, b.s_min)}, V >= {max(a.v_min, b.v_min)}: "
            "a pixel there counts as both; narrow them (samples, or edit the "
            "JSON) or repaint one object")
  return warnings


def mask_overlaps(frames: Sequence[np.ndarray],
                  thresholds: ColourThresholds) -> list[str]:
  """Warnings where the frames have pixels in two objects' masks."""
  counts = {name: 0 for name in OBJECTS}
  shared = {}
  for frame in frames:
    masks = segment(frame, thresholds)
    for i, first in enumerate(OBJECTS):
      counts[first] += int(np.count_nonzero(getattr(masks, first)))
      for second in OBJECTS[i + 1:]:
        both = np.count_nonzero(getattr(masks, first) & getattr(masks, second))
        shared[first, second] = shared.get((first, second), 0) + int(both)
  warnings = []
  for (first, second), both in shared.items():
    smaller = max(1, min(counts[first], counts[second]))
    if both and both >= OVERLAP_WARN_FRACTION * smaller:
      warnings.append(f"{both} pixels of the calibration frames are in both "
                      f"the {first} and the {second} mask")
  return warnings


# --- Calibration -------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class Calibration:
  """Fitted thresholds, how each range was found, and what to check."""

  thresholds: ColourThresholds
  sources: Mapping[str, str]
  """Per object: "samples", "search" or "kept"."""
  warnings: tuple[str, ...]
  mask_pixels: Mapping[str, int]
  """Per object: its mask's pixels over the calibration frames."""


def calibrate(frames: Sequence[np.ndarray],
              samples: Mapping[str, Sequence[Rect]] | None = None, *,
              sample_frame: int = 0,
              base: ColourThresholds = DEFAULT_THRESHOLDS,
              min_blob_fraction: float | None = None) -> Calibration:
  """Fits thresholds to RGB ``frames`` (module doc)."""
  if not frames:
    raise ValueError("no frames to calibrate on; check the inputs")
  samples = samples or {}
  unknown = sorted(set(samples) - set(OBJECTS))
  if unknown:
    raise ValueError(f"samples for unknown object(s) {unknown}; choose from: "
                     f"{', '.join(OBJECTS)}")
  if not 0 <= sample_frame < len(frames):
    raise ValueError(f"sample frame {sample_frame} does not exist; there are "
                     f"{len(frames)} frames (0..{len(frames) - 1})")
  frames_hsv = _hsv(frames)
  ranges, sources, warnings = {}, {}, []
  for name in OBJECTS:
    fitted, source = None, "kept"
    if samples.get(name):
      fitted = fit_range(sample_pixels(frames_hsv[sample_frame], samples[name]))
      source = "samples"
      if fitted is None:
        raise ValueError(
            f"the {name} samples hold fewer than {MIN_OBJECT_PIXELS} saturated "
            f"(S >= {SATURATED_MIN_S}), lit (V >= {LIT_MIN_V}) pixels; put "
            "them on the painted object in frame "
            f"{sample_frame}")
    else:
      fitted = search_object(frames_hsv, name)
      source = "search" if fitted is not None else "kept"
    if fitted is None:
      fitted = getattr(base, name)
      warnings.append(
          f"no {name} colour found near hue {NOMINAL_HUES[name]} in "
          f"{len(frames)} frames; kept {fitted.to_dict()}: put the {name} in "
          f"view, or give --{name}-sample")
    ranges[name] = fitted
    sources[name] = source
  thresholds = ColourThresholds(
      min_blob_fraction=(base.min_blob_fraction if min_blob_fraction is None
                         else min_blob_fraction), **ranges)
  warnings += range_overlaps(thresholds) + mask_overlaps(frames, thresholds)
  pixels = {name: 0 for name in OBJECTS}
  for frame in frames:
    masks = segment(frame, thresholds)
    for name in OBJECTS:
      pixels[name] += int(np.count_nonzero(getattr(masks, name)))
  return Calibration(thresholds, sources, tuple(warnings), pixels)


# --- Inputs and outputs ------------------------------------------------------------


def read_frames(spec: str, n_frames: int = DEFAULT_FRAMES) -> list[np.ndarray]:
  """RGB frames of an image, a video (spread over it), a camera or a stream."""
  if n_frames < 1:
    raise ValueError(f"--frames {n_frames} must be >= 1")
  if str(spec).lower().endswith(IMAGE_SUFFIXES):
    image = cv2.imread(str(spec), cv2.IMREAD_COLOR)
    if image is None:
      raise video.CameraOpenError(
          f"cannot read image {spec!r}: no such file or not an image")
    return [video.to_rgb(image)]
  source = video.OpenCVSource(spec)
  try:
    step = max(1, source.frame_count // n_frames) if source.frame_count else 1
    frames, index, failures = [], 0, 0
    while len(frames) < n_frames and failures < MAX_READ_FAILURES:
      frame = source.read()
      if frame is None:
        if source.ended:
          break
        failures += 1
        continue
      failures = 0
      if index % step == 0:
        frames.append(frame)
      index += 1
  finally:
    source.close()
  if not frames:
    raise video.CameraLostError(
        f"{source.description} gave no frames ({failures} failed reads); "
        "check that it shows a picture (e.g. with ffplay)")
  return frames


def preview_image(frames: Sequence[np.ndarray],
                  thresholds: ColourThresholds) -> np.ndarray:
  """Rows of (frame | frame with its masks tinted), RGB, for a person."""
  rows = []
  for frame in frames[:PREVIEW_MAX_FRAMES]:
    masks = segment(frame, thresholds)
    overlay = segmentation_overlay(frame, {name: getattr(masks, name)
                                           for name in OBJECTS})
    scale = max(1, math.ceil(PREVIEW_MIN_WIDTH / frame.shape[1]))
    size = (frame.shape[1] * scale, frame.shape[0] * scale)
    big = [cv2.resize(image, size, interpolation=cv2.INTER_NEAREST)
           for image in (frame, overlay)]
    gap = np.zeros((size[1], PREVIEW_GAP, 3), np.uint8)
    rows.append(np.concatenate([big[0], gap, big[1]], axis=1))
  width = max(row.shape[1] for row in rows)
  padded = [np.pad(row, ((0, PREVIEW_GAP), (0, width - row.shape[1]), (0, 0)))
            for row in rows]
  return np.concatenate(padded, axis=0)


def write_png(path: str | os.PathLike, image_rgb: np.ndarray) -> None:
  """Writes an RGB image as PNG atomically."""
  path = pathlib.Path(path)
  ok, data = cv2.imencode(".png", cv2.cvtColor(image_rgb, cv2.COLOR_RGB2BGR))
  if not ok:
    raise RuntimeError(f"could not encode the preview {path}")
  atomic.write_bytes(path, data.tobytes(), make_parents=False)


def parse_args(argv: Sequence[str] | None = None) -> argparse.Namespace:
  parser = cli.Parser(
      prog="python -m mjsoccer.realrobot.calibrate", renders=False,
      description="Fit the ball (red), goal (blue) and enemy (yellow) colour "
                  "thresholds to your camera and lighting.")
  parser.add_argument("inputs", nargs="+", metavar="INPUT",
                      help="image, video file, camera index or stream URL")
  parser.add_argument("--out", required=True, help="threshold JSON to write")
  parser.add_argument("--preview", help="PNG of each frame beside its masks "
                                        "(default: OUT with .png)")
  for name in OBJECTS:
    parser.add_argument(f"--{name}-sample", action="append", default=[],
                        metavar="X,Y[,W,H]", help=f"a {name} pixel or "
                        "rectangle in the sample frame (repeatable)")
  parser.add_argument("--sample-frame", type=int, default=0,
                      help="frame the samples refer to (0: the first)")
  parser.add_argument("--frames", type=int, default=DEFAULT_FRAMES,
                      help="frames read from each video or camera")
  parser.add_argument("--base", help="thresholds kept for objects not found "
                                     "(default: the simulator's)")
  parser.add_argument("--min-blob-fraction", type=float, default=None,
                      help="smallest blob, as a fraction of the image")
  return parser.parse_args(argv)


def main(argv: Sequence[str] | None = None) -> int:
  args = parse_args(argv)
  try:
    frames = [frame for spec in args.inputs
              for frame in read_frames(spec, args.frames)]
    samples = {name: [parse_sample(text) for text in getattr(args, f"{name}_sample")]
               for name in OBJECTS}
    base = load_thresholds(args.base) if args.base else DEFAULT_THRESHOLDS
    result = calibrate(frames, samples, sample_frame=args.sample_frame,
                       base=base, min_blob_fraction=args.min_blob_fraction)
  except (ValueError, FileNotFoundError, video.CameraError) as error:
    print(f"error: {error}", file=sys.stderr)
    return 2
  save_thresholds(result.thresholds, args.out)
  preview = args.preview or str(pathlib.Path(args.out).with_suffix(".png"))
  write_png(preview, preview_image(frames, result.thresholds))
  print(f"calibrated on {len(frames)} frames:")
  for name in OBJECTS:
    colour = getattr(result.thresholds, name)
    print(f"  {name:5s} ({result.sources[name]}): hue {colour.h_min}..{colour.h_max}"
          f", S >= {colour.s_min}, V >= {colour.v_min}; "
          f"{result.mask_pixels[name]} mask pixels")
  for warning in result.warnings:
    print(f"warning: {warning}")
  print(f"wrote {args.out} and the preview {preview}; check the preview, then "
        f"run with --thresholds {args.out}")
  return 0


if __name__ == "__main__":
  sys.exit(main())
