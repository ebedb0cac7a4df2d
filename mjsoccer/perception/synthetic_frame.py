"""A synthetic camera frame in the simulator's colours: ball, goal and enemy
on floor and wall, with the rendered shading's range of brightness. The
perception benchmark times it; the robot's dry run shows it."""

from __future__ import annotations

import cv2
import numpy as np

FLOOR_RGB = (0.25, 0.5, 0.25)
WALL_RGB = (0.85, 0.85, 0.85)
BALL_RGB = (0.9, 0.1, 0.1)
GOAL_RGB = (0.1, 0.2, 0.9)
ENEMY_RGB = (0.95, 0.8, 0.1)
DARKEST_SHADE = 0.4  # Rendered shading spans ~40 % to 100 % brightness.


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
