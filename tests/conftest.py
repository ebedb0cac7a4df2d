"""Shared test settings: headless rendering before mujoco is imported."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
