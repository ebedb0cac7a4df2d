"""Memory designs: the paper's states with a little of what the robot remembers.

With a 30-degree camera the robot has to orbit the ball to get behind it, and
the orbit has a blind leg (docs/learning.md, section 14): "ball lost to the
left" must mean "drive on" just after the ball left the view and "turn back"
later. The paper's states cannot tell the two apart. A memory design adds a
small value ``m`` (``0 <= m < size``) that can, computed from what the robot
has and nothing else: the S^g codes of each control step (so the quantised
percepts and their history) and its own past actions, never poses. The real
robot computes it the same way.

A state ``s`` of S^g or S^c becomes ``s * size + m`` (`extend`); S^r stays as
it is (the reflexive behaviour needs no memory). The paper's design,
``"paper"``, has ``size`` 1: its states are the paper's, 319 / 11 / 3770.

The designs (`DESIGNS`; ``--states`` chooses them):

* ``paper``: no memory.
* ``clock``: how long the ball has been lost, in control steps, quantised:
  ``0`` while it is seen or lost for fewer than `CLOCK_EDGE_STEPS` steps,
  ``1`` after that. Beside the side it left by (already in S^g), the learner
  can drive on first and turn back later; the change of ``m`` ends a hold.
* ``clock_near``: the ball's clock while it is lost; while it is seen, whether
  it looked large within the last `NEAR_STEPS` steps: "near" after backing
  off a large ball, when the orbit turns away, "far" on an approach (2 values).
* ``clock_near3``: ``clock_near``, and a ball lost for less than the edge
  also says whether it was near when it left the view (3 values).
* ``clock3``: the ball's clock with two edges (`CLOCK3_EDGES`): just lost, lost a
  while, lost long.
* ``clocks``: a clock each for the ball and the goal (4 values).
* ``turn``: the turning sense of the last action (left, none, right).
* ``bit``: an external memory bit that the policy sets as part of its action
  (Peshkin, Meuleau & Kaelbling 1999): 18 actions, each of the nine motor
  pairs with "set the bit to 0" or "to 1" (action ``motor + 9 * bit``), and
  ``m`` the bit last set (0 at a trial's start). The bit changes only when
  a decision sets it, and a change ends the hold after one step, so it can
  carry a phase (orbiting or not) but cannot time a hold: a blind pass held to
  the cap meets the same state again at the cap. Only Q^g learns on it
  (`mjsoccer.studies.memory_designs`); the coordination methods combine
  9-action tables, so ``--states`` refuses it.

At a trial's start nothing has been seen yet: an unseen object counts as lost
for a long time (the top clock value), as if the robot had just searched.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from mjsoccer.checks import check_choice
from mjsoccer.paper import NUM_ACTIONS
from mjsoccer.perception import states

CLOCK_EDGE_STEPS = 30
"""``clock``: the ball counts as "lost a while" from this many control steps
(1/30 s each) after it left the view: one capped hold (0.26 m at the robot's
top speed), the length of the orbit policy's blind pass, which drives
forward for lost-steps 1-30 and turns back from 31 in every won trial
counted (docs/learning.md, section 15)."""
NEAR_STEPS = 30
"""``clock_near``: while seen, the ball counts as "near" for this many control
steps after it last looked large."""
CLOCK3_EDGES = (10, 30)
"""``clock3``'s edges (control steps)."""
LONG_AGO = 1 << 30
"""The clock of an object not seen since the trial began."""

_TURN_LABELS = ("turning-left", "straight", "turning-right")


@dataclasses.dataclass(frozen=True)
class MemoryDesign:
  """A named way to compute the memory value from the percept history."""

  name: str
  size: int
  """Values of ``m``: the factor by which S^g and S^c grow."""
  labels: tuple[str, ...]
  """A readable label of each value (empty for the paper's design)."""
  description: str
  ball_edges: tuple[int, ...] = ()
  """Clock edges of the ball (control steps lost), if it has a ball clock."""
  goal_edges: tuple[int, ...] = ()
  """... and of the goal."""
  turn: bool = False
  """Whether ``m`` is the last action's turning sense."""
  near_steps: int = 0
  """If > 0, while the ball is seen ``m`` says instead whether it looked large
  within the last ``near_steps`` control steps (1) or not (0): a size-2 design
  that is the ball's clock while it is lost and this "near" flag while seen."""
  near_when_lost: bool = False
  """With ``near_steps``: a ball lost for less than the clock's edge also
  says whether it was near when it left the view (size 3: 0 far, 1 near, 2
  lost long)."""
  action_bit: bool = False
  """Whether ``m`` is a bit the action sets (Peshkin et al. 1999): the
  design's actions are the nine motor pairs times the bit's two values."""

  @property
  def n_actions(self) -> int:
    """The actions of a table on this design: 9, or 18 with an action bit."""
    return NUM_ACTIONS * (2 if self.action_bit else 1)

  def split_actions(self, actions):
    """(motor actions, bits set) of this design's actions (bits 0 without one)."""
    actions = np.asarray(actions)
    if not self.action_bit:
      return actions, np.zeros_like(actions)
    return np.mod(actions, NUM_ACTIONS), np.floor_divide(actions, NUM_ACTIONS)

  def value(self, tracker: "PerceptHistory") -> np.ndarray:
    """``m`` of every scene of ``tracker``."""
    if self.action_bit:
      return tracker.bit.copy()
    if self.turn:
      return tracker.turn_sense()
    m = np.zeros(len(tracker), np.int64)
    if self.ball_edges:
      m = np.searchsorted(np.asarray(self.ball_edges), tracker.ball_lost_steps, side="right")
    if self.near_steps:
      near = tracker.ball_large_steps < self.near_steps
      if self.near_when_lost:  # Near within near_steps before it was lost.
        left_near = tracker.ball_large_steps < tracker.ball_lost_steps + self.near_steps
        m = np.where(m == 0, left_near, 2)
      m = np.where(tracker.ball_lost_steps == 0, near, m)
    if self.goal_edges:
      goal = np.searchsorted(np.asarray(self.goal_edges), tracker.goal_lost_steps, side="right")
      m = m * (len(self.goal_edges) + 1) + goal
    return m.astype(np.int64)

  def label(self, m: int) -> str:
    """Readable label of memory value ``m``."""
    m = int(m)
    if not 0 <= m < self.size:
      raise ValueError(f"memory value {m} out of range for design {self.name!r} "
                       f"(0 <= m < {self.size})")
    return self.labels[m] if self.labels else ""


def _clock_labels(object_name: str, edges: tuple[int, ...]) -> tuple[str, ...]:
  bounds = (0,) + edges
  return tuple(f"{object_name}-lost:<{edges[0]}" if i == 0 else
               f"{object_name}-lost:{bounds[i]}+" if i == len(edges) else
               f"{object_name}-lost:{bounds[i]}-{bounds[i + 1] - 1}"
               for i in range(len(edges) + 1))


def _design(name: str, description: str, ball_edges=(), goal_edges=(), turn=False,
            near_steps=0, near_when_lost=False, action_bit=False):
  if action_bit:
    labels = ("bit:0", "bit:1")
  elif near_steps:
    if len(ball_edges) != 1 or goal_edges:
      raise ValueError("a near flag pairs with one ball-clock edge and no goal clock")
    edge = ball_edges[0]
    labels = ((f"far|lost<{edge}-far", f"near|lost<{edge}-near", f"lost{edge}+")
              if near_when_lost else (f"lost<{edge}|far", f"lost{edge}+|near"))
  elif turn:
    labels = _TURN_LABELS
  else:
    ball = _clock_labels("ball", ball_edges) if ball_edges else ("",)
    goal = _clock_labels("goal", goal_edges) if goal_edges else ("",)
    labels = tuple(" ".join(part for part in (b, g) if part) for b in ball for g in goal)
    labels = () if labels == ("",) else labels
  return MemoryDesign(name=name, size=max(len(labels), 1), labels=labels,
                      description=description, ball_edges=tuple(ball_edges),
                      goal_edges=tuple(goal_edges), turn=turn, near_steps=int(near_steps),
                      near_when_lost=bool(near_when_lost), action_bit=bool(action_bit))


PAPER = "paper"
DESIGNS = {design.name: design for design in (
    _design(PAPER, "the paper's states, no memory"),
    _design("clock", "how long the ball has been lost: under or over "
            f"{CLOCK_EDGE_STEPS} control steps", ball_edges=(CLOCK_EDGE_STEPS,)),
    _design("clock_near", "the ball's clock while it is lost; while it is seen, whether "
            f"it looked large in the last {NEAR_STEPS} control steps",
            ball_edges=(CLOCK_EDGE_STEPS,), near_steps=NEAR_STEPS),
    _design("clock_near3", "clock_near, and a ball lost for less than "
            f"{CLOCK_EDGE_STEPS} steps also says whether it was near when it left",
            ball_edges=(CLOCK_EDGE_STEPS,), near_steps=NEAR_STEPS, near_when_lost=True),
    _design("clock3", f"the ball's clock with edges {CLOCK3_EDGES} control steps",
            ball_edges=CLOCK3_EDGES),
    _design("clocks", "a clock each for the ball and the goal, edge "
            f"{CLOCK_EDGE_STEPS} control steps", ball_edges=(CLOCK_EDGE_STEPS,),
            goal_edges=(CLOCK_EDGE_STEPS,)),
    _design("turn", "the turning sense of the last action", turn=True),
    _design("bit", "a memory bit the action sets (Peshkin et al. 1999): 18 actions",
            action_bit=True),
)}


SOURCE_MARK = "+"
"""``<design>+<source>`` names tables on a design's states learned another way
(the main command's ``clock_near+teacher``); their states are the design's."""


def get_design(name: str) -> MemoryDesign:
  """The design called ``name`` (of ``<design>+<source>``: ``<design>``)."""
  name = name.partition(SOURCE_MARK)[0]
  check_choice("state design", name, DESIGNS)
  return DESIGNS[name]


def clock_design(edges: tuple[int, ...], near_steps: int = 0,
                 name: str | None = None) -> MemoryDesign:
  """A ball-clock design with other ``edges`` (and a near flag of
  ``near_steps``), for studies of the parameters; not in `DESIGNS`."""
  edges = tuple(int(edge) for edge in edges)
  if not edges or any(e < 1 for e in edges) or list(edges) != sorted(set(edges)):
    raise ValueError(f"clock edges {edges} must be increasing positive step counts")
  name = name or f"clock_{'_'.join(map(str, edges))}" + (f"_near{near_steps}" if near_steps else "")
  return _design(name, f"the ball's clock with edges {edges} control steps"
                 + (f", near flag {near_steps}" if near_steps else ""),
                 ball_edges=edges, near_steps=near_steps)


# --- State spaces -------------------------------------------------------------

def split_space(space: str) -> tuple[str, MemoryDesign]:
  """(paper space, design) of a space name: "g", "c@clock", ..."""
  base, _, design = space.partition("@")
  if base not in states.STATE_SPACE_SIZES:
    raise ValueError(f"unknown state space {space!r}; its part before '@' must be one of: "
                     f"{', '.join(states.STATE_SPACE_SIZES)}")
  design = get_design(design or PAPER)
  if base == "r" and design.size > 1:
    raise ValueError(f"state space {space!r}: S^r takes no memory (the reflexive behaviour "
                     "needs none); use 'r'")
  return base, design


def space_name(base: str, design: str | MemoryDesign) -> str:
  """The name of paper space ``base`` under ``design``: "g" or "g@clock"."""
  design = get_design(design) if isinstance(design, str) else design
  if design.name == PAPER or base == "r":
    return base
  return f"{base}@{design.name}"


def space_actions(space: str) -> int:
  """Number of actions of a table over a space name: its design's `n_actions`."""
  return split_space(space)[1].n_actions


def space_size(space: str) -> int:
  """Number of states of a space name (see `split_space`)."""
  base, design = split_space(space)  # S^r's design is always of size 1.
  return states.STATE_SPACE_SIZES[base] * design.size


def table_memory_size(name: str, table, n_paper: int) -> int:
  """The design size of a table over a paper space of ``n_paper`` states: 1
  for the paper's states, ``size`` for a design's ``n_paper * size`` rows."""
  rows = int(np.shape(table)[0]) if np.ndim(table) >= 1 else 0
  if rows < n_paper or rows % n_paper:
    raise ValueError(f"{name} has {rows} states: neither the paper's {n_paper} nor a "
                     "memory design's multiple of them (mjsoccer.perception.memory)")
  return rows // n_paper


def extend(paper_states, memory, design: MemoryDesign):
  """``s * size + m``: paper states (S^g or S^c) with their memory values."""
  return np.asarray(paper_states) * design.size + np.asarray(memory)


def reduce(extended_states, design: MemoryDesign):
  """(paper states, memory values) of extended states: `extend`'s inverse."""
  return np.divmod(np.asarray(extended_states), design.size)


def state_label(space: str, index: int) -> str:
  """Readable label of a state of any space, its memory included."""
  base, design = split_space(space)
  if base == "r" or design.size == 1:
    return states.state_label(base, index)
  paper, m = divmod(int(index), design.size)
  return f"{states.state_label(base, paper)} [{design.label(m)}]"


# --- The history ----------------------------------------------------------------

_G_BALL_CODE = np.array([states.decode_g(s)[0] for s in range(states.N_STATES_G)])
_G_GOAL_CODE = np.array([states.decode_g(s)[1] for s in range(states.N_STATES_G)])


def percept_flags(state_g):
  """(ball seen, goal seen, ball looks large) of paper S^g states, as arrays."""
  ball = _G_BALL_CODE[np.asarray(state_g)]
  ball_seen = ball < states.N_BALL_VISIBLE
  return (ball_seen, _G_GOAL_CODE[np.asarray(state_g)] < states.N_GOAL_VISIBLE,
          ball_seen & (ball % len(states.SIZES) == states.LARGE))


class PerceptHistory:
  """What every design reads, for N scenes: how long the ball and the goal
  have been out of view (control steps) and the last action.

  ``reset(ids, state_g)`` at a trial's start, ``record(ids, state_g,
  actions)`` after each control step with the S^g states it ended in and the
  actions it took. Pure numpy: the simulators and the real robot share it.
  """

  ARRAYS = ("ball_lost_steps", "goal_lost_steps", "ball_large_steps", "last_action", "bit")

  def __init__(self, n_scenes: int):
    self.ball_lost_steps = np.full(n_scenes, LONG_AGO, np.int64)
    self.goal_lost_steps = np.full(n_scenes, LONG_AGO, np.int64)
    self.ball_large_steps = np.full(n_scenes, LONG_AGO, np.int64)
    """Steps since the ball last looked large (0: it does now)."""
    self.last_action = np.full(n_scenes, -1, np.int64)
    self.bit = np.zeros(n_scenes, np.int64)
    """The memory bit the last action set (the ``bit`` design)."""

  def __len__(self) -> int:
    return len(self.last_action)

  def reset(self, ids, state_g) -> None:
    """New trials in scenes ``ids``, which now see ``state_g``."""
    ball_seen, goal_seen, ball_large = percept_flags(state_g)
    self.ball_lost_steps[ids] = np.where(ball_seen, 0, LONG_AGO)
    self.goal_lost_steps[ids] = np.where(goal_seen, 0, LONG_AGO)
    self.ball_large_steps[ids] = np.where(ball_large, 0, LONG_AGO)
    self.last_action[ids] = -1
    self.bit[ids] = 0

  def record(self, ids, state_g, actions, bits=None) -> None:
    """Scenes ``ids`` took motor ``actions`` (setting memory ``bits``, for the
    ``bit`` design) and now see ``state_g``."""
    ball_seen, goal_seen, ball_large = percept_flags(state_g)
    for since, now in ((self.ball_lost_steps, ball_seen), (self.goal_lost_steps, goal_seen),
                       (self.ball_large_steps, ball_large)):
      since[ids] = np.where(now, 0, np.minimum(since[ids] + 1, LONG_AGO))
    self.last_action[ids] = actions
    if bits is not None:
      self.bit[ids] = bits

  def turn_sense(self) -> np.ndarray:
    """0 turning left, 1 straight (or no action yet), 2 turning right, of the
    last action (section 5.1's ``left * 3 + right``, each 0 back, 1 stop, 2
    forward: the robot turns left when its right wheel is the faster)."""
    left, right = np.divmod(np.maximum(self.last_action, 0), 3)
    sense = 1 - np.sign(right - left)
    return np.where(self.last_action < 0, 1, sense).astype(np.int64)

  def arrays(self) -> dict[str, np.ndarray]:
    return {name: getattr(self, name).copy() for name in self.ARRAYS}

  def restore(self, arrays) -> None:
    for name in self.ARRAYS:
      if name == "bit" and name not in arrays:
        continue  # Saved before the bit design: no bit was ever set.
      getattr(self, name)[:] = arrays[name]
