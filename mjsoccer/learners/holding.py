"""Held actions and how a held action's rewards are discounted.

Asada et al.'s shooting robot [8] does not decide at every camera frame: an
*action* is one motor command held until the quantised state changes (this
paper only cites [8] for it). `ActionHold` keeps that bookkeeping, and caps
the hold so a robot that sees nothing (both ball and goal lost) or that chose
"stop" in a static scene still decides again.

Discounting a held action
-------------------------
A hold of ``k`` control steps with rewards ``r_0 .. r_{k-1}`` ends in ``s'``.
Eq. 4's target ``r + gamma * max Q(s', .)`` is read in one of two ways, and
the run uses both (`mjsoccer.training.config`: ``--qg-discounting``,
``--qr-discounting``):

``"smdp"``, the run's for Q^g and for learn's and scratch's Q^c (`GOAL_DIRECTED_DISCOUNTING`)
  Semi-MDP Q-learning (Bradtke & Duff 1995): ``r = sum_i gamma^i r_i`` and the
  bootstrap is discounted by ``gamma^k``, so gamma is a per-control-step
  discount and long holds cost more. With gamma^g = 0.8 a goal ``n`` control
  steps ahead is worth ``3 * 0.8^(n-1)``, whatever the holds between.
``"decision"``, the run's for Q^r (`REFLEXIVE_DISCOUNTING`)
  One decision is one step of eq. 4: ``r = sum_i r_i`` and the bootstrap is
  discounted by ``gamma`` once. This is [8]'s reading, where gamma counts
  state-changing actions: gamma^r = 0.1 per decision makes the avoidance
  behaviour reactive, and a hold's reward term is minus its collision steps,
  the count the modular learners read (`mjsoccer.learners.modular`). For Q^g,
  gamma 0.8 per decision gained nothing in the ablation of docs/learning.md.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from mjsoccer.checks import check_choice

DISCOUNTING_DECISION = "decision"
DISCOUNTING_SMDP = "smdp"
DISCOUNTING_MODES = (DISCOUNTING_DECISION, DISCOUNTING_SMDP)
GOAL_DIRECTED_DISCOUNTING = DISCOUNTING_SMDP  # The run's Q^g and Q^c (learn, scratch).
REFLEXIVE_DISCOUNTING = DISCOUNTING_DECISION  # The run's Q^r.

# One second of control. Long enough for a wheel command to move the ball,
# goal or enemy across a quantisation boundary in the 30-degree view, short
# enough that a lost or stopped robot re-decides (and explores) every second.
DEFAULT_MAX_HOLD_STEPS = 30


def check_discounting(mode: str) -> str:
  """Returns ``mode`` if it is a known discounting mode, else raises."""
  check_choice("discounting mode", mode, DISCOUNTING_MODES)
  return mode


def check_gamma(gamma: float) -> float:
  """Returns the discount factor if 0 <= gamma < 1, else raises."""
  gamma = float(gamma)
  if not 0.0 <= gamma < 1.0:
    raise ValueError(f"discount factor gamma={gamma} out of range; "
                     "use 0 <= gamma < 1 (the paper: 0.8 for Q^g, 0.1 for Q^r)")
  return gamma


def _check_hold_steps(hold_steps: int) -> int:
  if int(hold_steps) != hold_steps or hold_steps < 1:
    raise ValueError(f"hold length {hold_steps!r} is not a positive integer; a "
                     "held action lasts at least one control step")
  return int(hold_steps)


def hold_return(rewards: Sequence[float], gamma: float, mode: str) -> float:
  """Reward term of eq. 4/7 for an action held over ``len(rewards)`` steps."""
  check_discounting(mode)
  gamma = check_gamma(gamma)
  _check_hold_steps(len(rewards))
  if mode == DISCOUNTING_DECISION:
    return float(sum(float(r) for r in rewards))
  return float(sum(gamma**i * float(r) for i, r in enumerate(rewards)))


def bootstrap_factor(gamma: float, hold_steps: int, mode: str) -> float:
  """Discount on eq. 4/7's bootstrap term after ``hold_steps`` steps."""
  check_discounting(mode)
  gamma = check_gamma(gamma)
  hold_steps = _check_hold_steps(hold_steps)
  return gamma if mode == DISCOUNTING_DECISION else gamma**hold_steps


@dataclasses.dataclass(frozen=True)
class HeldAction:
  """One decision: ``action`` taken in ``state`` and held ``steps`` steps."""
  state: int
  action: int
  rewards: tuple[float, ...]

  @property
  def steps(self) -> int:
    """The hold length k."""
    return len(self.rewards)


class ActionHold:
  """Holds an action until the quantised state changes or the cap is reached.

  The training loop, once per control step::

    if hold.needs_decision(state):
      if hold.active:
        held = hold.finish()  # update Q: held.state/action/rewards -> state
      hold.start(state, choose_action(state))
    reward = env.step(hold.action)
    hold.tick(reward)

  At a terminal step call `finish` right after `tick` and update with
  ``terminal=True``.
  """

  def __init__(self, max_hold_steps: int = DEFAULT_MAX_HOLD_STEPS):
    if int(max_hold_steps) != max_hold_steps or max_hold_steps < 1:
      raise ValueError(f"max_hold_steps={max_hold_steps!r} must be a positive "
                       f"integer (default {DEFAULT_MAX_HOLD_STEPS} = 1 s)")
    self.max_hold_steps = int(max_hold_steps)
    self._state: int | None = None
    self._action: int | None = None
    self._rewards: list[float] = []

  @property
  def active(self) -> bool:
    """Whether an action is being held."""
    return self._action is not None

  @property
  def state(self) -> int:
    """The state in which the held action was chosen."""
    self._require_active("state")
    return self._state

  @property
  def action(self) -> int:
    """The held action, to send to the motors this control step."""
    self._require_active("action")
    return self._action

  @property
  def steps(self) -> int:
    """Control steps the action has been held so far (k)."""
    return len(self._rewards)

  @property
  def rewards(self) -> tuple[float, ...]:
    """Rewards received so far during the hold."""
    return tuple(self._rewards)

  def needs_decision(self, state: int) -> bool:
    """True if nothing is held, ``state`` differs, or the cap is reached."""
    if not self.active:
      return True
    return state != self._state or self.steps >= self.max_hold_steps

  def start(self, state: int, action: int) -> None:
    """Begins holding ``action`` chosen in ``state``."""
    if self.active:
      raise RuntimeError(
          f"action {self._action} from state {self._state} is still held; "
          "call finish() (or reset()) before start()")
    self._state, self._action, self._rewards = int(state), int(action), []

  def tick(self, reward: float) -> None:
    """Records the reward of one control step of the held action."""
    self._require_active("tick")
    self._rewards.append(float(reward))

  def finish(self) -> HeldAction:
    """Ends the hold and returns its transition (state, action, rewards)."""
    self._require_active("finish")
    if not self._rewards:
      raise RuntimeError("finish() called before any tick(); hold the action "
                         "for at least one control step")
    held = HeldAction(self._state, self._action, tuple(self._rewards))
    self.reset()
    return held

  def reset(self) -> None:
    """Drops the hold without a transition (e.g. a discarded episode)."""
    self._state, self._action, self._rewards = None, None, []

  def _require_active(self, what: str) -> None:
    if not self.active:
      raise RuntimeError(f"{what}: no action is held; call "
                         "start(state, action) first")


@dataclasses.dataclass(frozen=True)
class HeldBatch:
  """Finished holds of several environments, as arrays of equal length."""
  env: np.ndarray
  """Which environment each hold belongs to."""
  state: np.ndarray
  action: np.ndarray
  hold_return: np.ndarray
  """Eq. 4/7's reward term of each hold (`hold_return` of its rewards)."""
  steps: np.ndarray
  """The hold length k of each."""
  bootstrap: np.ndarray
  """Eq. 4/7's discount on the bootstrap term (`bootstrap_factor`)."""

  def __len__(self) -> int:
    return int(self.env.size)


class HeldActions:
  """`ActionHold` for N environments at once, all as arrays.

  Each environment holds its action until its decision state changes or the
  cap is reached. Rewards are folded into each hold's return as they come
  (``gamma`` and ``discounting`` as in `hold_return`), so a finished hold
  gives eq. 4/7 everything it needs. Once per control step::

    deciding = holds.needs_decision(states)
    finished = holds.finish(deciding & holds.active)  # update Q from these
    holds.start(deciding, states, choose(states[deciding]))
    rewards = env.step(holds.action)
    holds.tick(rewards)
  """

  def __init__(self, num_envs: int, max_hold_steps: int = DEFAULT_MAX_HOLD_STEPS,
               gamma: float = 0.0, discounting: str = DISCOUNTING_DECISION):
    if int(max_hold_steps) != max_hold_steps or max_hold_steps < 1:
      raise ValueError(f"max_hold_steps={max_hold_steps!r} must be a positive "
                       f"integer (default {DEFAULT_MAX_HOLD_STEPS} = 1 s)")
    if int(num_envs) != num_envs or num_envs < 1:
      raise ValueError(f"num_envs={num_envs!r} must be a positive integer")
    self.max_hold_steps = int(max_hold_steps)
    self.gamma = check_gamma(gamma)
    self.discounting = check_discounting(discounting)
    n = int(num_envs)
    self.active = np.zeros(n, bool)
    self.state = np.zeros(n, np.int64)
    self.action = np.zeros(n, np.int64)
    self.steps = np.zeros(n, np.int64)
    self.hold_return = np.zeros(n)
    self._weight = np.ones(n)  # gamma^k (smdp) or 1 (decision): the next reward's weight.

  @property
  def num_envs(self) -> int:
    return self.active.size

  def needs_decision(self, states: np.ndarray) -> np.ndarray:
    """Mask of environments that must choose: idle, state changed, or capped."""
    return ~self.active | (states != self.state) | (self.steps >= self.max_hold_steps)

  def start(self, mask: np.ndarray, states: np.ndarray, actions: np.ndarray) -> None:
    """Begins holding ``actions`` (one per True in ``mask``) in ``states[mask]``."""
    if (self.active & mask).any():
      raise RuntimeError("start() on environments that still hold an action; "
                         "finish() them first")
    self.active[mask] = True
    self.state[mask] = states[mask]
    self.action[mask] = actions
    self.steps[mask] = 0
    self.hold_return[mask] = 0.0
    self._weight[mask] = 1.0

  def tick(self, rewards: np.ndarray) -> None:
    """Adds one control step's rewards (N,) to the active holds."""
    active = self.active
    self.hold_return[active] += self._weight[active] * rewards[active]
    if self.discounting == DISCOUNTING_SMDP:
      self._weight[active] *= self.gamma
    self.steps[active] += 1

  def finish(self, mask: np.ndarray) -> HeldBatch:
    """Ends the holds in ``mask`` (which must be active and ticked)."""
    envs = np.flatnonzero(mask)
    if not self.active[envs].all() or (self.steps[envs] < 1).any():
      raise RuntimeError("finish() on environments with no ticked hold; hold an "
                         "action for at least one control step first")
    steps = self.steps[envs].copy()
    bootstrap = (np.power(self.gamma, steps) if self.discounting == DISCOUNTING_SMDP
                 else np.full(envs.size, self.gamma))
    held = HeldBatch(env=envs, state=self.state[envs].copy(), action=self.action[envs].copy(),
                     hold_return=self.hold_return[envs].copy(), steps=steps,
                     bootstrap=bootstrap)
    self.active[envs] = False
    return held

  def drop(self, mask: np.ndarray) -> None:
    """Forgets the holds in ``mask`` without a transition."""
    self.active[mask] = False

  def arrays(self) -> dict[str, np.ndarray]:
    """Everything needed to restore the holds (checkpoints)."""
    return {f"hold_{name}": getattr(self, name).copy()
            for name in ("active", "state", "action", "steps", "hold_return", "_weight")}

  def restore(self, arrays) -> None:
    for name in ("active", "state", "action", "steps", "hold_return", "_weight"):
      getattr(self, name)[:] = arrays[f"hold_{name}"]
