"""Learning from easy missions ([8]): the mission distance and its promotions."""

from __future__ import annotations

import dataclasses

import numpy as np

from mjsoccer.training.config import TrainArgs


@dataclasses.dataclass
class Curriculum:
  """Learning from easy missions [8]: the start moves out as the robot succeeds.

  Promotions are judged on cohorts: the first ``mission_window`` trials
  started at the current distance, once every one of them has ended. With
  many environments in parallel, judging trials in the order they end would
  see the quick successes first and promote on them alone.
  """
  distance: float | None
  started: int = 0  # Cohort trials started at this distance.
  results: list = dataclasses.field(default_factory=list)  # Outcomes of cohort trials ended.
  members: list = dataclasses.field(default_factory=list)  # Envs running a cohort trial.

  def start(self, env_index: int, args: TrainArgs) -> float | None:
    """The distance of ``env_index``'s next trial (None: a random start)."""
    if self.distance is not None and self.started < args.mission_window:
      self.started += 1
      self.members.append(int(env_index))
    return self.distance

  def record(self, env_index: int, success: bool, args: TrainArgs) -> None:
    if int(env_index) not in self.members:
      return  # Not a cohort trial: started at an older distance, or after the cohort.
    self.members.remove(int(env_index))
    self.results.append(bool(success))
    if len(self.results) < args.mission_window:
      return
    rate = float(np.mean(self.results))
    self.started, self.results, self.members = 0, [], []
    if rate >= args.mission_threshold:
      self.distance += args.mission_step
      if self.distance > MISSION_FULL_FIELD:
        self.distance = None  # Graduated: placements anywhere on the field.

  def abandon(self) -> None:
    """The running cohort trials were cut short, unrecorded (a reset of the
    environments): they leave the cohort, which fills with new ones."""
    self.started -= len(self.members)
    self.members = []

  def state(self) -> dict:
    return dict(distance=self.distance, started=self.started, results=self.results,
                members=self.members)


# Beyond this ball-to-goal distance (m) an easy mission is no easier than a
# random start, so the curriculum hands over to random placements.
MISSION_FULL_FIELD = 2.0
