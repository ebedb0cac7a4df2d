"""Versions of the software a run used, recorded with its results."""

from __future__ import annotations

import importlib.metadata
import platform

_PACKAGES = ("mjsoccer", "mujoco", "dm-control", "numpy", "opencv-python-headless",
             "rerun-sdk", "av", "gymnasium")


def versions(extra_packages: tuple[str, ...] = ()) -> dict:
  """Python's, the platform's and each package's version (None: not installed),
  the run's own packages and ``extra_packages``."""
  found = {"python": platform.python_version(), "platform": platform.platform()}
  for package in _PACKAGES + tuple(extra_packages):
    try:
      found[package] = importlib.metadata.version(package)
    except importlib.metadata.PackageNotFoundError:
      found[package] = None
  return found
