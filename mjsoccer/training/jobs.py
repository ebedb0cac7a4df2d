"""The learning jobs of a run: which table each learns, in which task and
state space, and whether a job of a seed is done."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

from mjsoccer import run_folder
from mjsoccer.learners import coordination
from mjsoccer.learners import decisions
from mjsoccer.learners.decisions import split_job
from mjsoccer.learners.decisions import with_design
from mjsoccer.run_folder import done_path
from mjsoccer.run_folder import qtable_path

Progress = Callable[[int, dict], None]  # (steps done, live figures)


@dataclasses.dataclass(frozen=True)
class TableJob:
  """How one Q-table (or one modular learner's tables) is learned."""
  name: str  # qg, qr, or a learning method
  task: str
  space: str  # Its decision key (`loop.DECISION_KEYS`): a table's state space, or "gr".
  rewards: str  # A key of learners.rewards.REWARDS.


TABLE_JOBS = {
    "qg": TableJob("qg", "shoot", "g", "shoot"),
    "qr": TableJob("qr", "avoid", "r", "avoid"),
    "learn": TableJob("learn", "shoot_avoid", "c", "combined"),
    "scratch": TableJob("scratch", "shoot_avoid", "c", "combined"),
    "w_learning": TableJob("w_learning", "shoot_avoid", "gr", "collision_count"),
    "gm_sarsa": TableJob("gm_sarsa", "shoot_avoid", "gr", "collision_count"),
}
SELFPLAY_JOB = "selfplay"
"""Learns the enemy of ``--enemy-mode learned`` (`mjsoccer.training.selfplay`)."""
TAUGHT_AGENTS = ("teacher", "student")
"""The deep-RL jobs of a taught design (``--states <design>+teacher``), one run
folder each (`run_folder.taught_run_dir`), shared by every taught design."""
MODULAR_JOBS = ("w_learning", "gm_sarsa")
"""Jobs of `mjsoccer.learners.modular` learners: fixed or relearned Q^g, Q^r."""


def job_tables(name: str) -> tuple[str, ...]:
  """The tables that learning job ``name`` (of any design) writes."""
  base, design = split_job(name)
  if base in ("qg", "qr"):
    return (name,)
  if base == SELFPLAY_JOB:
    return tuple(t.name for t in coordination.SELFPLAY_TABLES)
  return tuple(with_design(t.name, design) for t in coordination.get_coordination(base).learned)


def table_job_done(out, name: str, seed: int) -> bool:
  """Whether learning job ``name`` of ``seed`` has finished and written its tables."""
  return done_path(out, name, seed).exists() and all(
      qtable_path(out, table, seed).exists() for table in job_tables(name))


_JOB_SALT = {"qg": 11, "qr": 12, "learn": 13, "scratch": 14, "w_learning": 15, "gm_sarsa": 16}


def taught_agent_done(out, agent: str, seed: int) -> bool:
  """Whether a taught design's ``agent`` of ``seed`` has finished training."""
  return (run_folder.deeprl_seed_dir(run_folder.taught_run_dir(out, agent), seed)
          / "done.json").exists()


def is_taught_table(name: str) -> bool:
  """Whether table job ``name`` is a taught design's Q^g (a teacher's student)."""
  base, design = split_job(name)
  return base == "qg" and decisions.is_taught(design)
