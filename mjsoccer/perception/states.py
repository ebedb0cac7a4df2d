"""The paper's quantised state spaces and their readable labels.

Section 5.1 defines the shooting space S^g (319 states), section 5.2 the enemy
space S^r (11 states), and section 6(c) the combined space S^c: the product
S^g x S^r (3509 states) plus new "occluded" substates for a ball hidden behind
the enemy.

Each object is first reduced to a small integer *code*:

=========  =======================================  ==========================
object     visible codes                            other codes
=========  =======================================  ==========================
ball       ``position * 3 + size``          (0-8)   9 lost-left, 10 lost-right,
                                                    11 occluded
goal       ``position * 9 + size * 3 + orientation``  27 lost-left, 28 lost-right
           (0-26)
enemy      ``position * 3 + size``          (0-8)   9 lost-left, 10 lost-right
=========  =======================================  ==========================

Positions, sizes and orientations are indices into `POSITIONS`, `SIZES` and
`ORIENTATIONS`. The state indices are laid out as follows.

S^g (``"g"``, 319 states):

* ``0-242``: ball visible x goal visible, ``ball * 27 + goal``;
* ``243-260``: ball visible x goal lost, ``243 + ball * 2 + side``;
* ``261-314``: ball lost x goal visible, ``261 + side * 27 + goal``;
* ``315-318``: both lost, ``315 + ball_side * 2 + goal_side``.

S^r (``"r"``, 11 states): the enemy code itself.

S^c (``"c"``, 3770 states):

* ``0-3508``: ``g * 11 + r``, the direct product;
* ``3509-3769``: ball occluded x goal (29 codes) x enemy visible (9 codes),
  ``3509 + goal * 9 + enemy``. The enemy is visible by definition: it is what
  hides the ball.
"""

from __future__ import annotations

import numpy as np

POSITIONS = ("left", "center", "right")
SIZES = ("small", "medium", "large")
ORIENTATIONS = ("left", "front", "right")
SIDES = ("left", "right")

LEFT, CENTER, RIGHT = 0, 1, 2
SMALL, MEDIUM, LARGE = 0, 1, 2
SIDE_LEFT, SIDE_RIGHT = 0, 1

N_BALL_VISIBLE = len(POSITIONS) * len(SIZES)  # 9
N_GOAL_VISIBLE = len(POSITIONS) * len(SIZES) * len(ORIENTATIONS)  # 27
N_ENEMY_VISIBLE = len(POSITIONS) * len(SIZES)  # 9

BALL_LOST_LEFT = N_BALL_VISIBLE  # 9
BALL_LOST_RIGHT = N_BALL_VISIBLE + 1  # 10
BALL_OCCLUDED = N_BALL_VISIBLE + 2  # 11
GOAL_LOST_LEFT = N_GOAL_VISIBLE  # 27
GOAL_LOST_RIGHT = N_GOAL_VISIBLE + 1  # 28
ENEMY_LOST_LEFT = N_ENEMY_VISIBLE  # 9
ENEMY_LOST_RIGHT = N_ENEMY_VISIBLE + 1  # 10

N_BALL_CODES = N_BALL_VISIBLE + 3
N_GOAL_CODES = N_GOAL_VISIBLE + 2
N_ENEMY_CODES = N_ENEMY_VISIBLE + 2

_G_BOTH_VISIBLE = 0
_G_GOAL_LOST = N_BALL_VISIBLE * N_GOAL_VISIBLE  # 243
_G_BALL_LOST = _G_GOAL_LOST + N_BALL_VISIBLE * len(SIDES)  # 261
_G_BOTH_LOST = _G_BALL_LOST + len(SIDES) * N_GOAL_VISIBLE  # 315

N_STATES_G = _G_BOTH_LOST + len(SIDES) * len(SIDES)  # 319
N_STATES_R = N_ENEMY_CODES  # 11
N_STATES_PRODUCT = N_STATES_G * N_STATES_R  # 3509
N_OCCLUDED_SUBSTATES = N_GOAL_CODES * N_ENEMY_VISIBLE  # 261
N_STATES_C = N_STATES_PRODUCT + N_OCCLUDED_SUBSTATES  # 3770

STATE_SPACE_SIZES = {"g": N_STATES_G, "r": N_STATES_R, "c": N_STATES_C}

assert N_STATES_G == 319 and N_STATES_R == 11 and N_STATES_PRODUCT == 3509


def visible_code(position: int, size: int) -> int:
  """Code of a visible ball or enemy."""
  return position * len(SIZES) + size


def goal_visible_code(position: int, size: int, orientation: int) -> int:
  """Code of a visible goal."""
  return (position * len(SIZES) + size) * len(ORIENTATIONS) + orientation


def lost_code(n_visible: int, side: int) -> int:
  """Code of an object lost to ``side`` (`SIDE_LEFT` or `SIDE_RIGHT`)."""
  return n_visible + side


def _check(name: str, value: int, upper: int) -> int:
  value = int(value)
  if not 0 <= value < upper:
    raise ValueError(f"{name} {value} out of range; expected 0 <= {name} < {upper}")
  return value


def encode_g(ball_code: int, goal_code: int) -> int:
  """S^g index of a ball code (not occluded) and a goal code."""
  ball_code = _check("ball code", ball_code, BALL_OCCLUDED)
  goal_code = _check("goal code", goal_code, N_GOAL_CODES)
  return int(encode_g_batch(ball_code, goal_code))


def encode_g_batch(ball_code, goal_code):
  """`encode_g` of arrays of codes (not checked: the hot path of batches).

  One lookup in a table of every (ball, goal) code pair, built once from
  `_encode_g_formula`.
  """
  return _G_TABLE[ball_code, goal_code]


def _encode_g_formula(ball_code, goal_code):
  ball_code, goal_code = np.asarray(ball_code), np.asarray(goal_code)
  ball_seen = ball_code < N_BALL_VISIBLE
  goal_seen = goal_code < N_GOAL_VISIBLE
  ball_side = ball_code - N_BALL_VISIBLE
  goal_side = goal_code - N_GOAL_VISIBLE
  return np.where(
      ball_seen,
      np.where(goal_seen, _G_BOTH_VISIBLE + ball_code * N_GOAL_VISIBLE + goal_code,
               _G_GOAL_LOST + ball_code * len(SIDES) + goal_side),
      np.where(goal_seen, _G_BALL_LOST + ball_side * N_GOAL_VISIBLE + goal_code,
               _G_BOTH_LOST + ball_side * len(SIDES) + goal_side))


def decode_g(index: int) -> tuple[int, int]:
  """(ball code, goal code) of an S^g index."""
  index = _check("state_g", index, N_STATES_G)
  if index < _G_GOAL_LOST:
    return divmod(index - _G_BOTH_VISIBLE, N_GOAL_VISIBLE)
  if index < _G_BALL_LOST:
    ball, side = divmod(index - _G_GOAL_LOST, len(SIDES))
    return ball, N_GOAL_VISIBLE + side
  if index < _G_BOTH_LOST:
    side, goal = divmod(index - _G_BALL_LOST, N_GOAL_VISIBLE)
    return N_BALL_VISIBLE + side, goal
  ball_side, goal_side = divmod(index - _G_BOTH_LOST, len(SIDES))
  return N_BALL_VISIBLE + ball_side, N_GOAL_VISIBLE + goal_side


def encode_c(ball_code: int, goal_code: int, enemy_code: int) -> int:
  """S^c index; an occluded ball needs a visible enemy."""
  ball_code = _check("ball code", ball_code, N_BALL_CODES)
  goal_code = _check("goal code", goal_code, N_GOAL_CODES)
  enemy_code = _check("enemy code", enemy_code, N_ENEMY_CODES)
  if ball_code == BALL_OCCLUDED and enemy_code >= N_ENEMY_VISIBLE:
    raise ValueError("an occluded ball needs a visible enemy; "
                     f"got enemy code {enemy_code}")
  return int(encode_c_batch(ball_code, goal_code, enemy_code))


def encode_c_batch(ball_code, goal_code, enemy_code):
  """`encode_c` of arrays of codes (not checked: the hot path of batches);
  a lookup in a table of every code triple (`_encode_c_formula`)."""
  return _C_TABLE[ball_code, goal_code, enemy_code]


def _encode_c_formula(ball_code, goal_code, enemy_code):
  ball_code = np.asarray(ball_code)
  occluded = ball_code == BALL_OCCLUDED
  product = _encode_g_formula(np.where(occluded, 0, ball_code),
                              goal_code) * N_STATES_R + enemy_code
  return np.where(occluded,
                  N_STATES_PRODUCT + np.asarray(goal_code) * N_ENEMY_VISIBLE
                  + enemy_code, product)


_G_TABLE = _encode_g_formula(*np.meshgrid(np.arange(N_BALL_CODES), np.arange(N_GOAL_CODES),
                                          indexing="ij"))
_C_TABLE = _encode_c_formula(*np.meshgrid(np.arange(N_BALL_CODES), np.arange(N_GOAL_CODES),
                                          np.arange(N_ENEMY_CODES), indexing="ij"))
_G_TABLE.setflags(write=False)
_C_TABLE.setflags(write=False)
G_TABLE, C_TABLE = _G_TABLE, _C_TABLE
"""Every code pair's S^g state and every code triple's S^c state (read-only)."""


def decode_c(index: int) -> tuple[int, int, int]:
  """(ball code, goal code, enemy code) of an S^c index."""
  index = _check("state_c", index, N_STATES_C)
  if index >= N_STATES_PRODUCT:
    goal, enemy = divmod(index - N_STATES_PRODUCT, N_ENEMY_VISIBLE)
    return BALL_OCCLUDED, goal, enemy
  g, r = divmod(index, N_STATES_R)
  ball, goal = decode_g(g)
  return ball, goal, r


def is_occluded_substate(index: int) -> bool:
  """Whether an S^c index is one of section 6(c)'s new substates."""
  return _check("state_c", index, N_STATES_C) >= N_STATES_PRODUCT


def substate_origins(index: int) -> tuple[tuple[int, int], ...]:
  """The product states (g, r) an S^c state stood for before substates existed.

  A product state stands for itself. An occluded substate stands for the
  ball-lost states on the side of the enemy that hides it: one state for an
  enemy on the left or right, both lost sides for a centred enemy. Eq. 12
  initialises a substate from these ("the original value of Q_ss").
  """
  ball, goal, enemy = decode_c(index)
  if ball != BALL_OCCLUDED:
    return ((encode_g(ball, goal), enemy),)
  enemy_position = enemy // len(SIZES)
  if enemy_position == LEFT:
    sides = (SIDE_LEFT,)
  elif enemy_position == RIGHT:
    sides = (SIDE_RIGHT,)
  else:
    sides = (SIDE_LEFT, SIDE_RIGHT)
  return tuple((encode_g(N_BALL_VISIBLE + side, goal), enemy) for side in sides)


def ball_label(code: int) -> str:
  code = _check("ball code", code, N_BALL_CODES)
  if code == BALL_OCCLUDED:
    return "ball:occluded"
  if code >= N_BALL_VISIBLE:
    return f"ball:lost-{SIDES[code - N_BALL_VISIBLE]}"
  position, size = divmod(code, len(SIZES))
  return f"ball:{POSITIONS[position]}/{SIZES[size]}"


def goal_label(code: int) -> str:
  code = _check("goal code", code, N_GOAL_CODES)
  if code >= N_GOAL_VISIBLE:
    return f"goal:lost-{SIDES[code - N_GOAL_VISIBLE]}"
  rest, orientation = divmod(code, len(ORIENTATIONS))
  position, size = divmod(rest, len(SIZES))
  return (f"goal:{POSITIONS[position]}/{SIZES[size]}/"
          f"{ORIENTATIONS[orientation]}")


def enemy_label(code: int) -> str:
  code = _check("enemy code", code, N_ENEMY_CODES)
  if code >= N_ENEMY_VISIBLE:
    return f"enemy:lost-{SIDES[code - N_ENEMY_VISIBLE]}"
  position, size = divmod(code, len(SIZES))
  return f"enemy:{POSITIONS[position]}/{SIZES[size]}"


def state_label(space: str, index: int) -> str:
  """Readable label of a state index in space ``"g"``, ``"r"`` or ``"c"``.

  >>> state_label("g", 0)
  'ball:left/small goal:left/small/left'
  >>> state_label("r", 10)
  'enemy:lost-right'
  """
  if space == "g":
    ball, goal = decode_g(index)
    return f"{ball_label(ball)} {goal_label(goal)}"
  if space == "r":
    return enemy_label(_check("state_r", index, N_STATES_R))
  if space == "c":
    ball, goal, enemy = decode_c(index)
    return f"{ball_label(ball)} {goal_label(goal)} {enemy_label(enemy)}"
  raise ValueError(f"unknown state space {space!r}; choose one of: g, r, c")
