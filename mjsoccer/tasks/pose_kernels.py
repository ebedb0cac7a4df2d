"""Compiled pose arithmetic of the batched simulator, with its numpy twin.

`quat_to_mat` turns every free object's quaternion into its rotation matrix
once per control step, for the cameras and bodies that perception reads;
in numpy that is some thirty calls on (N, objects) arrays, here one. It is
`batched._quat_to_mat` operation for operation (the norm's squares summed
in numpy's order), so both give the same bits; ``tests/test_compiled_kernels.py``
holds them equal.
"""

from __future__ import annotations

import math

import numpy as np

from mjsoccer.compiled import AVAILABLE
from mjsoccer.compiled import jit

__all__ = ["AVAILABLE", "quat_to_mat"]


@jit
def quat_to_mat(quat):
  """(N, K, 3, 3) rotations of (N, K, 4) (w, x, y, z) quaternions, normalised."""
  n, k_count = quat.shape[0], quat.shape[1]
  mat = np.empty((n, k_count, 3, 3))
  for i in range(n):
    for k in range(k_count):
      w0, x0, y0, z0 = quat[i, k, 0], quat[i, k, 1], quat[i, k, 2], quat[i, k, 3]
      norm = math.sqrt(w0 * w0 + x0 * x0 + y0 * y0 + z0 * z0)
      w, x, y, z = w0 / norm, x0 / norm, y0 / norm, z0 / norm
      mat[i, k, 0, 0] = w * w + x * x - y * y - z * z
      mat[i, k, 0, 1] = 2 * (x * y - w * z)
      mat[i, k, 0, 2] = 2 * (x * z + w * y)
      mat[i, k, 1, 0] = 2 * (x * y + w * z)
      mat[i, k, 1, 1] = w * w - x * x + y * y - z * z
      mat[i, k, 1, 2] = 2 * (y * z - w * x)
      mat[i, k, 2, 0] = 2 * (x * z - w * y)
      mat[i, k, 2, 1] = 2 * (y * z + w * x)
      mat[i, k, 2, 2] = w * w - x * x - y * y + z * z
  return mat
