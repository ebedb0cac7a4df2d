"""Shared test settings: headless rendering before mujoco is imported, and
the markers.

* ``slow``: a test over a few seconds (a real command, a subprocess, a tiny
  run). ``pytest -m "not slow"`` is the everyday loop; CI runs everything.
* ``rates``: the reference policies' shooting rates on 100 trials each
  (minutes), kept out of every run unless asked for: ``pytest --rates``.
"""

import os

import pytest

os.environ.setdefault("MUJOCO_GL", "egl")


def pytest_addoption(parser):
  parser.addoption("--rates", action="store_true",
                   help="also run the tests marked rates (the reference policies' rates)")


def pytest_collection_modifyitems(config, items):
  if config.getoption("--rates"):
    return
  skip = pytest.mark.skip(reason="a rates test: run with --rates")
  for item in items:
    if "rates" in item.keywords:
      item.add_marker(skip)
