"""Versions of the software a run used, recorded with its results."""

from __future__ import annotations

import importlib.metadata
import platform

_PACKAGES = ("mjsoccer", "mujoco", "dm-control", "numpy", "opencv-python-headless",
             "rerun-sdk", "av", "gymnasium")


def versions() -> dict:
  found = {"python": platform.python_version(), "platform": platform.platform()}
  for package in _PACKAGES:
    try:
      found[package] = importlib.metadata.version(package)
    except importlib.metadata.PackageNotFoundError:
      found[package] = None
  return found
