"""One recorded step of an episode, and the pictures drawn from it.

`StepRecord` is what the training loop hands to the recorders. The helpers here
turn it into pixels: `segmentation_overlay` tints the robot camera's view with
the object masks, `class_id_image` turns the masks into one label image, and
`side_by_side` composes a video frame (overhead view | robot view, caption
below).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping

import cv2
import numpy as np

from mjsoccer import paper

# Object colours (RGB) of the paper's field: ball red, goal blue, enemy yellow.
OBJECT_COLOURS: Mapping[str, tuple[int, int, int]] = {
    "ball": (255, 0, 0),
    "goal": (0, 0, 255),
    "enemy": (255, 255, 0),
}
# Segmentation class ids; 0 is the background.
BACKGROUND_CLASS_ID = 0
OBJECT_CLASS_IDS: Mapping[str, int] = {"ball": 1, "goal": 2, "enemy": 3}
# Where masks overlap, later objects win: a ball in front of the goal stays a
# ball.
PAINT_ORDER = ("goal", "enemy", "ball")

TINT_ALPHA = 0.5  # Weight of the object colour in a tinted pixel.
OUTLINE_WIDTH_PX = 1  # Inner outline of each mask, drawn in full colour.

PANEL_GAP_PX = 2  # Column between the overhead and the robot view.
CAPTION_FONT = cv2.FONT_HERSHEY_SIMPLEX
CAPTION_FONT_SCALE = 0.4
CAPTION_LINE_HEIGHT_PX = 16
CAPTION_MARGIN_PX = 4
CAPTION_BACKGROUND = (24, 24, 24)
CAPTION_TEXT_COLOUR = (235, 235, 235)
ELLIPSIS = "..."

NUM_ACTIONS = paper.NUM_ACTIONS


@dataclasses.dataclass(frozen=True, eq=False)  # Arrays have no plain ==.
class StepRecord:
  """What one control step of an episode looked like, for the recorders."""

  step: int
  """Index of the control step within the episode, from 0."""
  sim_time: float
  """Simulation time at this step, in seconds."""
  image: np.ndarray
  """Robot camera's RGB view, (H, W, 3) uint8."""
  masks: Mapping[str, np.ndarray]
  """Segmentation masks, (H, W) bool, keyed "ball", "goal", "enemy"; a task
  without an object omits its key."""
  overhead: np.ndarray | None
  """Overhead camera frame, (H2, W2, 3) uint8, for videos; None to skip."""
  state_space: str
  """Quantised state space: "g", "r" or "c"."""
  state: int
  """Index of the quantised state in `state_space`."""
  state_label: str
  """Readable state, e.g. "ball:center/large goal:left/small/front"."""
  action: int
  """Index of the action taken, 0-8."""
  action_label: str
  """Readable action, e.g. "L:forward R:stop"."""
  q_values: np.ndarray
  """Q(state, a) for the 9 actions, (9,) float."""
  reward: float
  """Reward received for this step."""
  events: Mapping[str, bool]
  """Named events of this step, e.g. {"goal": False, "collision": True}."""
  poses: Mapping[str, tuple[float, float, float]]
  """(x, y, yaw) in metres and radians of "robot", "ball", "enemy" (those
  present); field frame: origin at the centre, +y toward the goal."""


def _check_image(image: np.ndarray, name: str) -> np.ndarray:
  image = np.asarray(image)
  if image.ndim != 3 or image.shape[2] != 3 or image.dtype != np.uint8:
    raise ValueError(
        f"{name} must be an (H, W, 3) uint8 RGB array; got shape "
        f"{image.shape} dtype {image.dtype}")
  return image


def _checked_masks(masks: Mapping[str, np.ndarray],
                   shape: tuple[int, int]) -> dict[str, np.ndarray]:
  """Masks as bool arrays, in paint order; errors on unknown names or shapes."""
  unknown = sorted(set(masks) - set(OBJECT_COLOURS))
  if unknown:
    raise ValueError(f"unknown mask name(s) {unknown}; choose from: "
                     f"{', '.join(OBJECT_COLOURS)}")
  checked = {}
  for name in PAINT_ORDER:
    if name not in masks:
      continue
    mask = np.asarray(masks[name])
    if mask.shape != shape:
      raise ValueError(f"mask '{name}' has shape {mask.shape}; it must match "
                       f"the image's (H, W) = {shape}")
    checked[name] = mask.astype(bool, copy=False)
  return checked


def segmentation_overlay(image: np.ndarray,
                         masks: Mapping[str, np.ndarray]) -> np.ndarray:
  """`image` with each mask tinted in its object colour and outlined.

  Pixels outside every mask are unchanged; the outline lies inside the mask.
  Returns a new array of the image's shape and dtype.
  """
  image = _check_image(image, "image")
  out = image.copy()
  kernel = np.ones((2 * OUTLINE_WIDTH_PX + 1,) * 2, np.uint8)
  for name, mask in _checked_masks(masks, image.shape[:2]).items():
    if not mask.any():
      continue
    colour = np.array(OBJECT_COLOURS[name], np.float32)
    tinted = (1.0 - TINT_ALPHA) * out[mask] + TINT_ALPHA * colour
    out[mask] = np.round(tinted).astype(np.uint8)
    eroded = cv2.erode(mask.astype(np.uint8), kernel, borderValue=0)
    out[mask & ~eroded.astype(bool)] = colour.astype(np.uint8)
  return out


def class_id_image(masks: Mapping[str, np.ndarray],
                   shape: tuple[int, int]) -> np.ndarray:
  """(H, W) uint8 image of `OBJECT_CLASS_IDS`, 0 where no mask is set."""
  ids = np.full(shape, BACKGROUND_CLASS_ID, np.uint8)
  for name, mask in _checked_masks(masks, tuple(shape)).items():
    ids[mask] = OBJECT_CLASS_IDS[name]
  return ids


def pad_to_even(frame: np.ndarray) -> np.ndarray:
  """`frame` padded with black at the bottom/right to even height and width.

  H.264 in yuv420p needs even dimensions.
  """
  height, width = frame.shape[:2]
  if not (height % 2 or width % 2):
    return frame
  return cv2.copyMakeBorder(frame, 0, height % 2, 0, width % 2,
                            cv2.BORDER_CONSTANT, value=0)


def _resize_to_height(image: np.ndarray, height: int,
                      interpolation: int) -> np.ndarray:
  h, w = image.shape[:2]
  if h == height:
    return image
  width = max(1, round(w * height / h))
  return cv2.resize(image, (width, height), interpolation=interpolation)


def _fit_text(text: str, width_px: int) -> str:
  """`text`, cut with an ellipsis so that it fits in `width_px`."""
  def fits(s: str) -> bool:
    (w, _), _ = cv2.getTextSize(s, CAPTION_FONT, CAPTION_FONT_SCALE, 1)
    return w <= width_px
  if fits(text):
    return text
  while text and not fits(text + ELLIPSIS):
    text = text[:-1]
  return text + ELLIPSIS


def caption_lines(record: StepRecord) -> list[str]:
  """The caption of a video frame: time and reward, state, action."""
  events = [name for name, happened in record.events.items() if happened]
  first = (f"step {record.step}  t={record.sim_time:.2f}s  "
           f"reward {record.reward:+.3f}")
  if events:
    first += "  [" + ", ".join(events) + "]"
  return [
      first,
      f"state S^{record.state_space} {record.state}: {record.state_label}",
      f"action {record.action}: {record.action_label}  "
      f"Q={float(np.asarray(record.q_values)[record.action]):+.3f}",
  ]


def _caption_height(n_lines: int) -> int:
  return n_lines * CAPTION_LINE_HEIGHT_PX + CAPTION_MARGIN_PX if n_lines else 0


def _draw_caption(strip: np.ndarray, lines: list[str]) -> None:
  """Writes `lines` onto `strip`, a C-contiguous (h, w, 3) uint8 region."""
  text_width = strip.shape[1] - 2 * CAPTION_MARGIN_PX
  for i, line in enumerate(lines):
    baseline = (i + 1) * CAPTION_LINE_HEIGHT_PX - CAPTION_MARGIN_PX // 2
    cv2.putText(strip, _fit_text(line, text_width),
                (CAPTION_MARGIN_PX, baseline), CAPTION_FONT,
                CAPTION_FONT_SCALE, CAPTION_TEXT_COLOUR, 1, cv2.LINE_AA)


def side_by_side(overhead: np.ndarray | None,
                 robot_view: np.ndarray,
                 height: int | None = None,
                 *,
                 caption: list[str] | None = None) -> np.ndarray:
  """One video frame: overhead view | robot view, caption strip below.

  Args:
    overhead: (H2, W2, 3) uint8 overhead frame, or None for the robot view
      alone.
    robot_view: (H, W, 3) uint8 robot view (usually `segmentation_overlay`'s).
      It is scaled with nearest-neighbour so its pixels stay visible.
    height: height of the views in the frame; defaults to the overhead's
      height (or the robot view's, without an overhead).
    caption: lines of text under the views (see `caption_lines`); None for
      none.

  Returns:
    (h, w, 3) uint8 frame with even h and w, as H.264 needs.
  """
  robot_view = _check_image(robot_view, "robot_view")
  if overhead is not None:
    overhead = _check_image(overhead, "overhead")
  if height is None:
    height = (overhead if overhead is not None else robot_view).shape[0]
  if height <= 0:
    raise ValueError(f"height must be positive; got {height}")
  panels = []
  if overhead is not None:
    panels.append(_resize_to_height(overhead, height, cv2.INTER_AREA))
  panels.append(_resize_to_height(robot_view, height, cv2.INTER_NEAREST))
  lines = list(caption or [])
  width = sum(p.shape[1] for p in panels) + PANEL_GAP_PX * (len(panels) - 1)
  total_height = height + _caption_height(len(lines))
  # Round up to even sizes; the margins keep the background colour.
  frame = np.empty((total_height + total_height % 2, width + width % 2, 3),
                   np.uint8)
  frame[:] = CAPTION_BACKGROUND
  left = 0
  for panel in panels:
    frame[:height, left:left + panel.shape[1]] = panel
    left += panel.shape[1] + PANEL_GAP_PX
  if lines:
    _draw_caption(frame[height:], lines)
  return frame


def video_frame(record: StepRecord, height: int | None = None) -> np.ndarray:
  """The video frame of one step: overhead | overlaid robot view + caption."""
  overlay = segmentation_overlay(record.image, record.masks)
  return side_by_side(record.overhead, overlay, height,
                      caption=caption_lines(record))
