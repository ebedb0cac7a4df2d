"""The state each coordination method decides in, and the names of tables and
methods under a state design.

A held action lasts until the method's decision state changes, or up to the
hold cap (`mjsoccer.learners.holding`); the registry's entry of a method
(`coordination.COORDINATIONS`) names that state's key: ``"g"``, ``"r"``,
``"c"`` or ``"gr"`` (the pair of S^g and S^r). Training, the tests and the
real robot all read the keys here, so they hold actions alike.
"""

from __future__ import annotations

import numpy as np

from mjsoccer.learners import coordination
from mjsoccer.perception import memory
from mjsoccer.perception import states as state_spaces

KEYS = ("g", "r", "c", "gr", "p")
"""The decision keys: a camera state space, the (S^g, S^r) pair, or "p", a
privileged teacher's state (`mjsoccer.tasks.privileged`: simulation only; no
observation of the real robot has it)."""
OBSERVATION_KEYS = {"g": "state_g", "r": "state_r", "c": "state_c"}
"""An observation's entry of each state space."""


def decision_states(states: dict[str, np.ndarray], key: str) -> np.ndarray:
  """The decision state of every environment under ``key``, from its states
  ``{"g": ..., "r": ..., "c": ...}`` ((N,) arrays)."""
  if key == "gr":
    return states["g"] * state_spaces.N_STATES_R + states["r"]
  return states[key]


DECISION_SPACES = {name: spec.decision_key for name, spec in coordination.COORDINATIONS.items()}
"""Each method's decision key: its held action ends when this state changes."""


def _observation_key(space: str):
  def key(observation) -> int:
    states = {s: np.array([int(observation[k])]) for s, k in OBSERVATION_KEYS.items()
              if k in observation}
    return int(decision_states(states, space)[0])
  return key


DECISION_KEYS = {method: _observation_key(space) for method, space in DECISION_SPACES.items()}
"""The same decision states as functions of one observation (the real robot's)."""


def split_job(name: str) -> tuple[str, str]:
  """(paper job, state design) of a job, table or method name: "qg" -> ("qg",
  "paper"), "qg@clock" -> ("qg", "clock") (`mjsoccer.perception.memory`)."""
  base, _, design = name.partition("@")
  return base, memory.get_design(design or memory.PAPER).name


def with_design(name: str, design: str) -> str:
  """The name of job, table or method ``name`` under ``design``: itself for the
  paper's design and for Q^r (S^r takes no memory, so every design shares it),
  else ``name@design``."""
  if design == memory.PAPER or name == "qr":
    return name
  return f"{name}@{design}"


def decision_space(method: str) -> str:
  """The decision key of ``method`` (``<method>@<design>`` too)."""
  return DECISION_SPACES[split_job(method)[0]]
