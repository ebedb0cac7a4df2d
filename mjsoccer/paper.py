"""The paper's constants, in one home at the bottom of the house: the robot's
nine actions (section 5.1), the rewards and discounts (sections 5.1 and 5.2)
and the control period.

The nine actions are a command for each of two motors:

======  ========  ========
action  left      right
======  ========  ========
0       backward  backward
1       backward  stop
2       backward  forward
3       stop      backward
4       stop      stop
5       stop      forward
6       forward   backward
7       forward   stop
8       forward   forward
======  ========  ========

Action ``a`` is ``left * 3 + right`` with each command 0 = backward, 1 = stop,
2 = forward. Forward spins the wheel to drive the robot ahead.
"""

from __future__ import annotations

import numpy as np

CONTROL_TIMESTEP = 1 / 30  # s: the paper's video rate; one action per frame.
REWARD_GOAL = 3.0  # Section 5.1: the ball entered the goal.
REWARD_COLLISION = -1.0  # Section 5.2: the robot touched the enemy.
GOAL_DIRECTED_GAMMA = 0.8  # gamma^g, section 5.1: "slightly less than 1".
REFLEXIVE_GAMMA = 0.1  # gamma^r, section 5.2: small, so avoiding is reactive.

MOTOR_COMMANDS = ("backward", "stop", "forward")
COMMAND_SIGNS = (-1, 0, 1)
NUM_ACTIONS = len(MOTOR_COMMANDS) ** 2
STOP_ACTION = 4
FORWARD_ACTION = 8

# (NUM_ACTIONS, 2) table of motor signs in {-1, 0, 1}: column 0 left, 1 right.
MOTOR_SIGNS = np.array([(COMMAND_SIGNS[a // 3], COMMAND_SIGNS[a % 3])
                        for a in range(NUM_ACTIONS)], dtype=np.int8)
MOTOR_SIGNS.setflags(write=False)


def action_label(action: int) -> str:
  """Readable label, e.g. ``"L:forward R:stop"``."""
  action = int(action)
  if not 0 <= action < NUM_ACTIONS:
    raise ValueError(f"action {action} out of range; expected 0 <= action < {NUM_ACTIONS}")
  return f"L:{MOTOR_COMMANDS[action // 3]} R:{MOTOR_COMMANDS[action % 3]}"


def action_from_signs(left: int, right: int) -> int:
  """The action whose motor signs are (left, right), each in {-1, 0, 1}."""
  return (int(left) + 1) * 3 + (int(right) + 1)
