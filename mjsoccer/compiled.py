"""Compiled kernels: numba where it is installed, the numpy twins where not.

`jit` compiles a kernel once per machine (cached beside its module, so a
fresh process loads it in milliseconds) with numpy's error model: ``x / 0``
gives inf or nan, as numpy does, instead of raising. Every kernel of
mjsoccer has a numpy twin that computes the same bits, and the tests hold
them equal; without numba (`AVAILABLE` False) the twins run.
"""

from __future__ import annotations

try:
  import numba
except ImportError:  # pragma: no cover - numba is a dependency; the twins stay.
  numba = None

AVAILABLE = numba is not None
"""Whether the compiled kernels can run (numba is importable)."""


def jit(function):
  """``function`` compiled by numba (nopython, cached, GIL released), or as it
  is without numba."""
  if numba is None:
    return function
  return numba.njit(cache=True, error_model="numpy", nogil=True)(function)
