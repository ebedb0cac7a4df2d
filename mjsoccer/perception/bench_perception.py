"""Times the whole perception (segment + features + quantise) on one frame.

  python -m mjsoccer.perception.bench_perception
"""

from __future__ import annotations

import math
import time

import cv2
import numpy as np

from mjsoccer.perception.pipeline import Perception

FLOOR_RGB = (0.25, 0.5, 0.25)
WALL_RGB = (0.85, 0.85, 0.85)
BALL_RGB = (0.9, 0.1, 0.1)
GOAL_RGB = (0.1, 0.2, 0.9)
ENEMY_RGB = (0.95, 0.8, 0.1)
DARKEST_SHADE = 0.4  # Rendered shading spans ~40 % to 100 % brightness.
WARMUP_FRAMES = 50
TIMING_BATCHES = 5


def _rgb8(rgb: tuple[float, float, float]) -> tuple[int, int, int]:
  return tuple(int(round(255 * c)) for c in rgb)


def representative_frame(width: int = 160, height: int = 120) -> np.ndarray:
  """A shaded HxWx3 uint8 view with the ball, goal and enemy all visible.

  Shapes are placed in fractions of the image, so every resolution shows the
  same scene: the wall above the horizon (the image centre row; the camera is
  level), a medium ball at the lower left, the goal at the centre, the enemy
  at the right.
  """
  image = np.empty((height, width, 3), np.uint8)
  horizon = height // 2
  image[:horizon] = _rgb8(WALL_RGB)
  image[horizon:] = _rgb8(FLOOR_RGB)
  scale = width / 160
  cv2.rectangle(image, (int(60 * scale), int(52 * scale)),
                (int(100 * scale) - 1, int(68 * scale) - 1), _rgb8(GOAL_RGB), -1)
  cv2.rectangle(image, (int(116 * scale), int(36 * scale)),
                (int(146 * scale) - 1, int(76 * scale) - 1), _rgb8(ENEMY_RGB), -1)
  cv2.circle(image, (int(30 * scale), int(78 * scale)), max(1, int(14 * scale)),
             _rgb8(BALL_RGB), -1, lineType=cv2.LINE_AA)
  # Light from above: rows darken from 100 % to 40 % down the image.
  shade = np.linspace(1.0, DARKEST_SHADE, height, dtype=np.float32)
  return (image * shade[:, None, None]).round().astype(np.uint8)


def time_perception(width: int = 160, height: int = 120,
                    repeats: int = 2000) -> float:
  """Seconds per frame of `Perception` on `representative_frame`.

  The ``repeats`` frames run in `TIMING_BATCHES` batches and the fastest
  batch's mean is returned, as `timeit` advises: slower batches measure other
  processes on the machine, not perception.
  """
  if repeats < 1:
    raise ValueError(f"repeats must be >= 1; got {repeats}")
  image = representative_frame(width, height)
  perception = Perception()
  percept = perception(image)
  if not (percept.features.ball.visible and percept.features.goal.visible
          and percept.features.enemy.visible):
    raise RuntimeError("the benchmark frame must show all three objects; "
                       f"perceived {percept.label('c')}")
  for _ in range(WARMUP_FRAMES):
    perception(image)
  batch = max(1, repeats // TIMING_BATCHES)
  best = math.inf
  for _ in range(max(1, repeats // batch)):
    start = time.perf_counter()
    for _ in range(batch):
      perception(image)
    best = min(best, (time.perf_counter() - start) / batch)
  return best


def main() -> None:
  for width, height in ((80, 60), (160, 120)):
    seconds = time_perception(width, height)
    print(f"perception {width}x{height}: {seconds * 1e3:.3f} ms per frame")


if __name__ == "__main__":
  main()
