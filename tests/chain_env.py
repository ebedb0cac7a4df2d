"""A corridor task whose answer is known, for the trial loop and the learners' tests."""

import numpy as np

from mjsoccer.tasks.vector import VectorStep

FORWARD = 8  # Both wheels forward.


class ChainEnv:
  """N corridors of `length` cells: FORWARD moves one cell on, the goal is at the end.

  The state (in space "g") is the cell; any other action stays put.
  """

  def __init__(self, num_envs, length=4):
    self.num_envs = num_envs
    self.task = "shoot"
    self.length = length
    self.cell = np.zeros(num_envs, np.int64)
    self.started = []

  def start_trials(self, ids, starts):
    self.cell[ids] = 0
    self.started.extend(ids.tolist())

  def observe(self):
    return {"g": self.cell.copy()}

  def step(self, actions, running):
    self.cell = np.where(running & (actions == FORWARD), self.cell + 1, self.cell)
    goal = self.cell >= self.length
    return VectorStep({"g": np.minimum(self.cell, self.length)}, goal,
                      np.zeros(self.num_envs, bool))

  def checkpointable(self, waiting):
    return True

  def get_state(self):
    return {"cell": self.cell.copy()}, {}

  def set_state(self, arrays, values):
    self.cell[:] = arrays["cell"]

  def close(self):
    pass
