"""Compiled kernels: numba where it is installed, the numpy twins where not.

`jit` compiles a kernel once per machine (cached beside its module, so a
fresh process loads it in milliseconds) with numpy's error model: ``x / 0``
gives inf or nan, as numpy does, instead of raising. Every kernel of
mjsoccer has a numpy twin that computes the same bits, and the tests hold
them equal; without numba, or with ``MJSOCCER_COMPILED=0`` in the environment
(`AVAILABLE` False), the twins run.
"""

from __future__ import annotations

import os

ENV_VAR = "MJSOCCER_COMPILED"
"""Set to 0 to run the numpy twins instead of the kernels (e.g. to time both)."""

if os.environ.get(ENV_VAR, "1").strip() == "0":
  numba = None
else:
  try:
    import numba
  except ImportError:  # pragma: no cover - numba is a dependency; the twins stay.
    numba = None

AVAILABLE = numba is not None
"""Whether the compiled kernels run (numba is importable and not switched off)."""


def jit(function):
  """``function`` compiled by numba (nopython, cached, GIL released), or as it
  is without numba."""
  if numba is None:
    return function
  return numba.njit(cache=True, error_model="numpy", nogil=True)(function)
