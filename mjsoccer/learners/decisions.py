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


TAUGHT = "teacher"
"""The source of a taught design's Q^g, ``<design>+teacher``: a camera-only
student of a teacher that read the true poses in simulation
(`mjsoccer.deeprl.taught`), not eq. 4. Its states are the design's."""
SOURCES = (TAUGHT,)


def check_variant(variant: str) -> str:
  """``variant``, a state design or ``<design>+<source>``, checked; the
  error names the designs and sources."""
  design, mark, source = variant.partition(memory.SOURCE_MARK)
  memory.get_design(design)
  if mark and source not in SOURCES:
    raise ValueError(f"state design {variant!r}: the part after {mark!r} names where its Q^g "
                     f"comes from and must be one of: {', '.join(SOURCES)} (e.g. "
                     f"{design}+{TAUGHT}); got {source!r}")
  return variant


def is_taught(variant: str) -> bool:
  """Whether ``variant``'s Q^g is a teacher's student (``<design>+teacher``)."""
  return variant.endswith(memory.SOURCE_MARK + TAUGHT)


def split_job(name: str) -> tuple[str, str]:
  """(paper job, state design) of a job, table or method name: "qg" -> ("qg",
  "paper"), "qg@clock" -> ("qg", "clock") (`mjsoccer.perception.memory`),
  "only_qg@clock_near+teacher" -> ("only_qg", "clock_near+teacher")."""
  base, _, design = name.partition("@")
  return base, check_variant(design or memory.PAPER)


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
