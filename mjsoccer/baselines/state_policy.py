"""Hand-written shooting policies that read only the quantised state S^g.

They are run like the learners: each decision reads one S^g index, and its
action is held until the state changes or for at most 30 control steps
(`mjsoccer.rollout.episodes.run_trial`). They never touch the physics.

* `MemorylessPolicy`: a pure S^g -> action table (`memoryless_table`), the
  kind of policy a tabular learner on S^g can express.
* `OrbitPolicy`: approach and kick like it, plus a small memory for a
  faster, blind orbit round the ball that a table cannot express (see its
  docstring).

Both orbit in the direction that brings the goal behind the ball: away from
the side of the ball the goal is on (`goal_side_of_ball`), which, for a lost
goal, is the side perception last saw it on.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from mjsoccer import paper
from mjsoccer.perception import states

SPIN_LEFT = paper.action_from_signs(-1, 1)
SPIN_RIGHT = paper.action_from_signs(1, -1)
ARC_LEFT = paper.action_from_signs(0, 1)  # Pivots on the left wheel.
ARC_RIGHT = paper.action_from_signs(1, 0)
FORWARD = paper.FORWARD_ACTION
BACKWARD = paper.action_from_signs(-1, -1)
LEFT, RIGHT = states.SIDE_LEFT, states.SIDE_RIGHT


@dataclasses.dataclass(frozen=True)
class View:
  """One S^g state, decoded: what the camera shows of the ball and the goal.

  ``*_position`` is `states.LEFT`, `CENTER` or `RIGHT` (image thirds) and
  ``*_size`` `states.SMALL`, `MEDIUM` or `LARGE` when the object is seen;
  ``*_side`` is the image half it was last seen in when it is lost.
  """
  ball_seen: bool
  ball_position: int | None
  ball_size: int | None
  ball_side: int | None
  goal_seen: bool
  goal_position: int | None
  goal_size: int | None
  goal_orientation: int | None
  goal_side: int | None

  @classmethod
  def of(cls, state_g: int) -> "View":
    ball, goal = states.decode_g(state_g)
    ball_seen = ball < states.N_BALL_VISIBLE
    goal_seen = goal < states.N_GOAL_VISIBLE
    ball_position, ball_size = divmod(ball, len(states.SIZES)) if ball_seen else (None, None)
    if goal_seen:
      rest, goal_orientation = divmod(goal, len(states.ORIENTATIONS))
      goal_position, goal_size = divmod(rest, len(states.SIZES))
    else:
      goal_position = goal_size = goal_orientation = None
    return cls(
        ball_seen=ball_seen, ball_position=ball_position, ball_size=ball_size,
        ball_side=None if ball_seen else ball - states.N_BALL_VISIBLE,
        goal_seen=goal_seen, goal_position=goal_position, goal_size=goal_size,
        goal_orientation=goal_orientation,
        goal_side=None if goal_seen else goal - states.N_GOAL_VISIBLE)


def spin_toward(side: int) -> int:
  return SPIN_LEFT if side == LEFT else SPIN_RIGHT


def steer_at(position: int) -> int:
  """Drive at an object in image third `position`, arcing toward it."""
  if position == states.LEFT:
    return ARC_LEFT
  if position == states.RIGHT:
    return ARC_RIGHT
  return FORWARD


def goal_side_of_ball(view: View) -> int | None:
  """Which side of the ball the goal lies, as seen from the robot, or None
  when they are lined up: in the same image third, or a near (large) ball
  anywhere in view with the goal straight ahead, where the flat bumper kicks
  the ball along the robot's heading, at the goal."""
  if view.goal_seen:
    if view.goal_position == view.ball_position or (
        view.ball_size == states.LARGE and view.goal_position == states.CENTER):
      return None
    return LEFT if view.goal_position < view.ball_position else RIGHT
  return view.goal_side


def approach_action(view: View) -> int:
  """Search for a lost ball, kick when lined up, else drive at the ball."""
  if not view.ball_seen:
    return spin_toward(view.ball_side)
  if goal_side_of_ball(view) is None:  # Lined up: kick, heading at the goal.
    return steer_at(view.goal_position)
  return steer_at(view.ball_position)


def memoryless_action(view: View) -> int:
  """The table's action for one decoded state: `approach_action`, except
  that within medium range of a ball with the goal to one side it edges
  round the ball.

  Driving forward with the ball in the image third on the goal's side heads
  the robot past the ball on the side away from the goal: it drifts round
  the ball (5-15 degrees of heading offset: a sixth of its speed is
  sideways) while closing in. When the ball looks large and central it
  backs straight out (no sideways drift), and at medium range it spins the
  ball back to that third. Nothing here needs memory, but the drift is
  slow, a few degrees round the ball per second, and the ball often gets
  bumped on the way.
  """
  goal_side = goal_side_of_ball(view) if view.ball_seen else None
  if goal_side is None or view.ball_size == states.SMALL:
    return approach_action(view)
  goal_side_third = states.LEFT if goal_side == LEFT else states.RIGHT
  if view.ball_size == states.LARGE:
    if view.ball_position == states.CENTER:
      return BACKWARD
    return spin_toward(LEFT if view.ball_position == states.LEFT else RIGHT)
  if view.ball_position == goal_side_third:
    return FORWARD
  return spin_toward(1 - goal_side)


def memoryless_table() -> np.ndarray:
  """(N_STATES_G,) int array: `memoryless_action` of every S^g state."""
  return np.array([memoryless_action(View.of(s)) for s in range(states.N_STATES_G)],
                  dtype=np.int64)


class MemorylessPolicy:
  """A pure S^g -> action table; `reset` does nothing (no memory)."""

  def __init__(self, table: np.ndarray | None = None):
    self.table = memoryless_table() if table is None else np.asarray(table, np.int64)
    if self.table.shape != (states.N_STATES_G,):
      raise ValueError(f"a memoryless S^g policy is a ({states.N_STATES_G},) table; "
                       f"got shape {self.table.shape}")

  def reset(self) -> None:
    pass

  def __call__(self, state_g: int) -> int:
    return int(self.table[state_g])


REACT, BACKOFF, AWAY, PASS, BACK = "react", "backoff", "away", "pass", "back"


class OrbitPolicy:
  """`approach_action`'s reactions, and an orbit round a near ball.

  Near the ball (it looks large) with the goal to one side of it, the robot
  must get round the ball until the goal shows behind it. A differential
  drive cannot circle the ball while facing it, and the 30 degree view loses
  the ball as soon as the robot turns off it, so the orbit runs blind, in
  four phases, each one or more held actions:

  1. ``backoff``: back up until the ball no longer looks large (about 0.35 m
     away), so the pass clears it;
  2. ``away``: spin away from the goal's side until the ball is lost (about
     20 degrees off it);
  3. ``pass``: drive forward for one hold (at most 30 steps, 0.26 m), past
     the ball's side: about 40 degrees round it;
  4. ``back``: spin toward the side the ball was lost to until it is seen;
     if the goal is still not behind it, orbit again from 1 (no approach).

  Whenever ball and goal are lined up it drives through the ball (a kick).
  Memory: the phase and the side it turns away to. In every phase the state
  alone is ambiguous: e.g. "ball lost-left, goal lost-left" needs forward in
  ``pass`` and a left spin in ``back``; "ball medium, goal lost" needs an
  approach at first and a turn away in an orbit.
  """

  def __init__(self):
    self.reset()

  def reset(self) -> None:
    self.phase = REACT
    self.away_side = LEFT

  def __call__(self, state_g: int) -> int:
    return self._decide(View.of(state_g))

  def _decide(self, view: View) -> int:
    lined_up = view.ball_seen and goal_side_of_ball(view) is None
    if lined_up:
      self.phase = REACT
    if self.phase == AWAY:
      if view.ball_seen:
        return spin_toward(self.away_side)
      self.phase = PASS
      return FORWARD
    if self.phase == PASS:
      self.phase = BACK
    if self.phase == BACK:
      if not view.ball_seen:
        return spin_toward(view.ball_side)
      if view.ball_size != states.SMALL:
        return self._start_orbit(view)  # Not round yet: go on, no approach.
      self.phase = REACT
    if self.phase == BACKOFF:
      if view.ball_seen:
        if view.ball_size == states.LARGE:
          return BACKWARD
        self.phase = AWAY
        return self._decide(view)
      self.phase = REACT
    if lined_up or not view.ball_seen or view.ball_size != states.LARGE:
      return approach_action(view)
    return self._start_orbit(view)

  def _start_orbit(self, view: View) -> int:
    """Backs off to the ball's "large" border, then turns away from the goal."""
    self.phase, self.away_side = BACKOFF, 1 - goal_side_of_ball(view)
    return self._decide(view)
