"""Compiled quantisation of a batch: codes, states and the memory, in one call.

The twin of `pipeline.BatchPerception.__call__` (`quantise.quantise_batch`,
`ObjectMemory.update` and the state tables of `states`), scene by scene in
the order of `quantise.quantise_scene`, the plain-Python twin of the batch
code: the same comparisons of the same floats, so the same codes
(``tests/test_compiled_kernels.py`` holds it equal to the numpy code).
"""

from __future__ import annotations

import numpy as np

from mjsoccer.compiled import AVAILABLE
from mjsoccer.compiled import jit

__all__ = ["AVAILABLE", "perceive"]


@jit
def _size(angle_deg, small_below_deg, large_from_deg):
  return (angle_deg >= small_below_deg) + (angle_deg >= large_from_deg)


@jit
def _position(x, width):
  return (x >= width / 3) + (x >= 2 * width / 3)


@jit
def perceive(ids, ball_visible, ball_x, ball_bbox, goal_visible, goal_x, goal_left, goal_right,
             enemy_visible, enemy_x, enemy_bbox, ball_side, goal_side, enemy_side,
             last_ball_bbox, ball_seen, width, deg_per_pixel, ball_small, ball_large,
             goal_small, goal_large, enemy_small, enemy_large, tolerance, margin,
             n_ball_visible, n_goal_visible,
             n_enemy_visible, ball_occluded, n_sizes, n_orientations, g_table, c_table):
  """Codes and states (ball, goal, enemy, g, r, c: (n,) each) of n scenes,
  scene i in memory entry ``ids[i]``; then that memory records what scene i
  shows."""
  n = ids.shape[0]
  ball_code = np.empty(n, np.int64)
  goal_code = np.empty(n, np.int64)
  enemy_code = np.empty(n, np.int64)
  state_g = np.empty(n, np.int64)
  state_c = np.empty(n, np.int64)
  for i in range(n):
    k = ids[i]
    if ball_visible[i]:
      box = max(ball_bbox[i, 2] - ball_bbox[i, 0], ball_bbox[i, 3] - ball_bbox[i, 1])
      ball_g = _position(ball_x[i], width) * n_sizes + _size(
          box * deg_per_pixel, ball_small, ball_large)
    else:
      ball_g = n_ball_visible + ball_side[k]
    ball_c = ball_g
    if (not ball_visible[i] and enemy_visible[i] and ball_seen[k]
        and last_ball_bbox[k, 0] < enemy_bbox[i, 2] + margin
        and enemy_bbox[i, 0] - margin < last_ball_bbox[k, 2]
        and last_ball_bbox[k, 1] < enemy_bbox[i, 3] + margin
        and enemy_bbox[i, 1] - margin < last_ball_bbox[k, 3]):
      ball_c = ball_occluded
    if goal_visible[i]:
      left, right = goal_left[i], goal_right[i]
      ratio = left / right if right != 0 else (np.inf if left > 0 else np.nan)
      orientation = 1 - (ratio > 1 + tolerance) + (ratio < 1 / (1 + tolerance))
      size = _size((left + right) / 2 * deg_per_pixel, goal_small, goal_large)
      goal = (_position(goal_x[i], width) * n_sizes + size) * n_orientations + orientation
    else:
      goal = n_goal_visible + goal_side[k]
    if enemy_visible[i]:
      enemy = _position(enemy_x[i], width) * n_sizes + _size(
          (enemy_bbox[i, 3] - enemy_bbox[i, 1]) * deg_per_pixel, enemy_small, enemy_large)
    else:
      enemy = n_enemy_visible + enemy_side[k]
    ball_code[i], goal_code[i], enemy_code[i] = ball_c, goal, enemy
    state_g[i] = g_table[ball_g, goal]
    state_c[i] = c_table[ball_c, goal, enemy]
  for i in range(n):  # The memory after every scene's codes (one entry a scene).
    k = ids[i]
    half = width / 2
    if ball_visible[i]:
      ball_side[k] = ball_x[i] >= half
      for j in range(4):
        last_ball_bbox[k, j] = ball_bbox[i, j]
      ball_seen[k] = True
    if goal_visible[i]:
      goal_side[k] = goal_x[i] >= half
    if enemy_visible[i]:
      enemy_side[k] = enemy_x[i] >= half
  return ball_code, goal_code, enemy_code, state_g, enemy_code.copy(), state_c
