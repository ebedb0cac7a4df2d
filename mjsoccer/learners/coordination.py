"""Coordinating Q^g (shooting) and Q^r (avoiding): sections 3 and 6.

Every method is one entry of `COORDINATIONS`:

=============  ======  ==================================================
name           learns  action values
=============  ======  ==================================================
``only_qg``    no      Q^g(s^g, a); ignores the enemy (Table 1's baseline)
``sum``        no      eq. 10: Q^g(s^g, a) + Q^r(s^r, a)
``switch``     no      eq. 11: Q^r(s^r, a) when a `SwitchRule` holds, else Q^g
``learn``      yes     Q^c on S^c, initialised by eq. 12 from Q^g + Q^r
``scratch``    yes     Q^c on S^c from zeros (ablation of ``learn``)
``top_q``      no      the module with the greatest max_a Q_i chooses
                       (Humphrys 1996, "maximize the best happiness")
``min_worst``  no      -max_i [Q_i(s_i, a_i*) - Q_i(s_i, a)]: the action whose
                       worst loss to any module is least (Humphrys 1996,
                       "minimize the worst unhappiness")
``soft_sum``   no      eq. 10's Q^g + Q^r, acted on by eq. 6 at a tuned
                       temperature instead of eq. 5 (after Haarnoja et al.
                       2018's composed soft Q-functions)
``w_learning`` yes     Q_k of the module k whose learned W_k(s_k) is
                       greatest (Humphrys 1996, W-learning)
``gm_sarsa``   yes     eq. 10 over Q^g and Q^r relearned by Sarsa on the
                       arbiter's actions (Russell & Zimdars 2003)
=============  ======  ==================================================

The paper's methods are `PAPER_METHODS`; the others go beyond it. Fixed
methods read plain perception, the pair (s^g, s^r) (``state_space`` "g");
``learn`` and ``scratch`` read the S^c index with occluded substates
(``state_space`` "c"); ``w_learning`` and ``gm_sarsa`` learn in shoot_avoid
on the pair, each module with its own reward (`mjsoccer.learners.modular`).
A policy acts greedily by eq. 5 with random ties (``soft_sum`` by eq. 6).
Each method's ``decision_key`` names the state whose change ends a held
action.

Learning a coordinated behaviour is assumed to use eq. 4 (max backup,
gamma 0.8) on the reward of both tasks, 3 per goal plus -1 per collision, the
reward whose return Q^g + Q^r approximates; the paper does not state it.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from collections.abc import Mapping
from typing import Any

import numpy as np

from mjsoccer import paper
from mjsoccer.checks import check_choice
from mjsoccer.learners import exploration
from mjsoccer.learners import holding
from mjsoccer.learners import modular
from mjsoccer.learners import q_learning
from mjsoccer.learners import qtable_io
from mjsoccer.perception import memory
from mjsoccer.perception import states

STATE_SPACE_PLAIN = "g"  # reads (s^g, s^r)
STATE_SPACE_COMBINED = "c"  # reads s^c

DECISION_G = "g"  # a hold lasts while s^g stays
DECISION_GR = "gr"  # ... while the pair (s^g, s^r) stays
DECISION_C = "c"  # ... while s^c stays

# Section 6(c): low (conservative) temperature at normal states, which start
# from the already good Q^g + Q^r, and high (random) at the new substates,
# whose initial values are only a guess. Q^c lies roughly in [-1, 3].
# The run's (`mjsoccer.training.config` takes its defaults from here).
NORMAL_TEMPERATURE_START = 0.05
NORMAL_TEMPERATURE_END = 0.01
SUBSTATE_TEMPERATURE_START = exploration.GOAL_DIRECTED_TEMPERATURE_START
SUBSTATE_TEMPERATURE_END = exploration.GOAL_DIRECTED_TEMPERATURE_END
# scratch: a fresh learner on S^c, explored as Q^g is.
SCRATCH_TEMPERATURE_START = 0.1
SCRATCH_TEMPERATURE_END = 0.02


def _check_table(name: str, q: np.ndarray, n_states: int) -> np.ndarray:
  q = np.asarray(q)
  if q.shape != (n_states, q_learning.N_ACTIONS):
    raise ValueError(f"{name} has shape {q.shape}, expected "
                     f"({n_states}, {q_learning.N_ACTIONS})")
  if not np.isfinite(q).all():
    raise ValueError(f"{name} holds NaN or infinite values; retrain it")
  table = np.array(q, dtype=np.float64)  # a private copy
  table.flags.writeable = False
  return table


def _check_state(name: str, value: int | None, upper: int) -> int:
  if value is None:
    raise ValueError(f"{name} is None, but this policy reads it; pass the "
                     "perceived state index")
  if int(value) != value or not 0 <= value < upper:
    raise ValueError(f"{name}={value!r} out of range; expected an integer "
                     f"0 <= {name} < {upper}")
  return int(value)


def _check_design_table(name: str, q: np.ndarray, n_paper: int) -> np.ndarray:
  """`_check_table` of a table over the paper's ``n_paper`` states or a
  memory design's multiple of them."""
  return _check_table(name, q, n_paper * memory.table_memory_size(name, q, n_paper))


def _check_pair(q_g, q_r) -> tuple[np.ndarray, np.ndarray]:
  """Q^g (the paper's S^g or a memory design's) and Q^r, checked."""
  return (_check_design_table("Q^g", q_g, states.N_STATES_G),
          _check_table("Q^r", q_r, states.N_STATES_R))


class CoordinatedPolicy:
  """A coordinated behaviour: action values per state, greedy action (eq. 5).

  ``state_space`` is "g" if the policy reads plain perception (state_g and
  state_r) and "c" if it reads the S^c index; the unused arguments may be
  None.
  """
  state_space: str = STATE_SPACE_PLAIN

  def action_values(self, state_g: int | None, state_r: int | None,
                    state_c: int | None) -> np.ndarray:
    """The 9 action values the policy maximises in this state."""
    raise NotImplementedError

  def act(self, state_g: int | None, state_r: int | None, state_c: int | None,
          rng: np.random.Generator) -> int:
    """Eq. 5: a best action, ties broken at random through ``rng``."""
    return q_learning.greedy_action(
        self.action_values(state_g, state_r, state_c), rng)

  def action_values_many(self, state_g: np.ndarray, state_r: np.ndarray,
                         state_c: np.ndarray) -> np.ndarray:
    """(k, 9): `action_values` of k states at once (arrays of k indices)."""
    return np.array([self.action_values(int(g), int(r), int(c))
                     for g, r, c in zip(state_g.tolist(), state_r.tolist(),
                                        state_c.tolist())]).reshape(-1, q_learning.N_ACTIONS)

  @property
  def greedy(self) -> bool:
    """Whether `act` is eq. 5 on `action_values` (a policy that samples is not)."""
    return type(self).act is CoordinatedPolicy.act

  def act_many(self, state_g: np.ndarray, state_r: np.ndarray, state_c: np.ndarray,
               rngs) -> np.ndarray:
    """`act` in k states at once, the ties of state i broken through
    ``rngs[i]``: the actions and draws of k calls of `act`."""
    if not self.greedy:
      return np.array([self.act(int(g), int(r), int(c), rng) for g, r, c, rng in
                       zip(state_g.tolist(), state_r.tolist(), state_c.tolist(), rngs)],
                      np.int64)
    return q_learning.greedy_actions_each(
        self.action_values_many(state_g, state_r, state_c), rngs)


def _check_states(name: str, values: np.ndarray, upper: int) -> np.ndarray:
  """`_check_state` of an array of state indices."""
  values = np.asarray(values)
  if values.size and (not np.issubdtype(values.dtype, np.integer) or values.min() < 0
                      or values.max() >= upper):
    bad = values[(values < 0) | (values >= upper)] if np.issubdtype(values.dtype, np.integer) \
        else values
    raise ValueError(f"{name} has {bad.ravel()[:3].tolist()} out of range; expected "
                     f"integers 0 <= {name} < {upper}")
  return values


class OnlyQgPolicy(CoordinatedPolicy):
  """Q^g alone: shoots and ignores the enemy."""

  def __init__(self, q_g: np.ndarray):
    self.q_g = _check_design_table("Q^g", q_g, states.N_STATES_G)

  def action_values(self, state_g, state_r, state_c):
    return self.q_g[_check_state("state_g", state_g, len(self.q_g))]

  def action_values_many(self, state_g, state_r, state_c):
    return self.q_g[_check_states("state_g", state_g, len(self.q_g))]


class SumPolicy(CoordinatedPolicy):
  """Eq. 10: Q^g(s^g, a) + Q^r(s^r, a)."""

  def __init__(self, q_g: np.ndarray, q_r: np.ndarray):
    self.q_g, self.q_r = _check_pair(q_g, q_r)

  def action_values(self, state_g, state_r, state_c):
    g = _check_state("state_g", state_g, len(self.q_g))
    r = _check_state("state_r", state_r, states.N_STATES_R)
    return self.q_g[g] + self.q_r[r]  # eq. 10

  def action_values_many(self, state_g, state_r, state_c):
    return (self.q_g[_check_states("state_g", state_g, len(self.q_g))]
            + self.q_r[_check_states("state_r", state_r, states.N_STATES_R)])  # eq. 10


def summed_table(q_g: np.ndarray, q_r: np.ndarray) -> np.ndarray:
  """Eq. 10 over S^g x S^r: a (3509, 9) table indexed g * 11 + r (g of a
  memory design's S^g: (3509 size, 9))."""
  q_g, q_r = _check_pair(q_g, q_r)
  product = q_g[:, None, :] + q_r[None, :, :]  # eq. 10
  return product.reshape(len(q_g) * states.N_STATES_R, q_learning.N_ACTIONS)


@dataclasses.dataclass(frozen=True)
class SwitchRule:
  """When eq. 11 switches from Q^g to Q^r.

  Attributes:
    only_enemy_seen: also require the ball and the goal to be lost.
    min_enemy_size: smallest enemy image size that switches (`states.SMALL`:
      any visible enemy; `states.LARGE`: only a very near one).
  """
  only_enemy_seen: bool = True
  min_enemy_size: int = states.LARGE

  def __post_init__(self):
    if self.min_enemy_size not in range(len(states.SIZES)):
      raise ValueError(f"min_enemy_size={self.min_enemy_size!r}; choose one "
                       "of states.SMALL, MEDIUM, LARGE (0, 1, 2)")

  def uses_reflexive(self, state_g: int, state_r: int, memory_size: int = 1) -> bool:
    """Whether eq. 11 takes Q^r in this plain-perception state (``state_g`` of
    a memory design of ``memory_size``: its percept is ``state_g // size``)."""
    state_g = _check_state("state_g", state_g, states.N_STATES_G * memory_size) // memory_size
    state_r = _check_state("state_r", state_r, states.N_STATES_R)
    if state_r >= states.ENEMY_LOST_LEFT:
      return False
    enemy_size = state_r % len(states.SIZES)
    if enemy_size < self.min_enemy_size:
      return False
    if not self.only_enemy_seen:
      return True
    ball, goal = states.decode_g(state_g)
    return ball >= states.BALL_LOST_LEFT and goal >= states.GOAL_LOST_LEFT


SWITCH_RULES = {
    # Section 7.1: Q^g "unless only the enemy can be observed very largely".
    "only_enemy_large": SwitchRule(only_enemy_seen=True,
                                   min_enemy_size=states.LARGE),
    # Section 6(b)'s two simple rules, and a large-enemy variant.
    "only_enemy": SwitchRule(only_enemy_seen=True, min_enemy_size=states.SMALL),
    "enemy_seen": SwitchRule(only_enemy_seen=False,
                             min_enemy_size=states.SMALL),
    "enemy_large": SwitchRule(only_enemy_seen=False,
                              min_enemy_size=states.LARGE),
}
DEFAULT_SWITCH_RULE = "only_enemy_large"


def get_switch_rule(name: str) -> SwitchRule:
  """The named `SwitchRule`."""
  check_choice("switch rule", name, SWITCH_RULES)
  return SWITCH_RULES[name]


class SwitchPolicy(CoordinatedPolicy):
  """Eq. 11: Q^r(s^r, a) when ``rule`` holds, Q^g(s^g, a) otherwise."""

  def __init__(self, q_g: np.ndarray, q_r: np.ndarray,
               rule: SwitchRule | str = DEFAULT_SWITCH_RULE):
    self.q_g, self.q_r = _check_pair(q_g, q_r)
    self.rule = get_switch_rule(rule) if isinstance(rule, str) else rule

  def action_values(self, state_g, state_r, state_c):
    g = _check_state("state_g", state_g, len(self.q_g))
    r = _check_state("state_r", state_r, states.N_STATES_R)
    if self.rule.uses_reflexive(g, r, len(self.q_g) // states.N_STATES_G):  # eq. 11
      return self.q_r[r]
    return self.q_g[g]  # eq. 11, "otherwise"


class TopQPolicy(CoordinatedPolicy):
  """Humphrys' "maximize the best happiness": the module whose best action
  value max_a Q_i(s_i, a) is greatest acts alone (ties: Q^g)."""

  def __init__(self, q_g: np.ndarray, q_r: np.ndarray):
    self.q_g, self.q_r = _check_pair(q_g, q_r)

  def chooser(self, state_g, state_r) -> str:
    """Which module acts here: "g" or "r"."""
    g = _check_state("state_g", state_g, len(self.q_g))
    r = _check_state("state_r", state_r, states.N_STATES_R)
    return "r" if self.q_r[r].max() > self.q_g[g].max() else "g"

  def action_values(self, state_g, state_r, state_c):
    if self.chooser(state_g, state_r) == "r":
      return self.q_r[int(state_r)]
    return self.q_g[int(state_g)]


class MinWorstPolicy(CoordinatedPolicy):
  """Humphrys' "minimize the worst unhappiness": the action whose largest
  loss max_i [Q_i(s_i, a_i*) - Q_i(s_i, a)] over the modules is smallest.

  Its action values are minus that loss, so eq. 5 picks the rule's action.
  """

  def __init__(self, q_g: np.ndarray, q_r: np.ndarray):
    self.q_g, self.q_r = _check_pair(q_g, q_r)

  def action_values(self, state_g, state_r, state_c):
    g = self.q_g[_check_state("state_g", state_g, len(self.q_g))]
    r = self.q_r[_check_state("state_r", state_r, states.N_STATES_R)]
    return -np.maximum(g.max() - g, r.max() - r)


DEFAULT_SOFT_SUM_TEMPERATURE = 0.1
"""Chosen on held-out placements (python -m mjsoccer.studies.soft_sum_temperature)."""


@dataclasses.dataclass(frozen=True)
class SoftSumConfig:
  """``soft_sum``'s eq. 6 temperature at test."""
  temperature: float = DEFAULT_SOFT_SUM_TEMPERATURE

  def __post_init__(self):
    if not (np.isfinite(self.temperature) and self.temperature > 0):
      raise ValueError(f"soft_sum temperature={self.temperature} must be finite and > 0 "
                       "(the greedy sum is the method 'sum')")


class SoftSumPolicy(SumPolicy):
  """Eq. 10's summed values, acted on by eq. 6 at ``temperature``: a
  stochastic policy, random through the generator it is given."""

  def __init__(self, q_g: np.ndarray, q_r: np.ndarray,
               config: SoftSumConfig = SoftSumConfig()):
    super().__init__(q_g, q_r)
    self.config = config

  def act(self, state_g, state_r, state_c, rng: np.random.Generator) -> int:
    return exploration.boltzmann_action(self.action_values(state_g, state_r, state_c),
                                        self.config.temperature, rng)


class WLearningPolicy(CoordinatedPolicy):
  """W-learning at test: the module with the greatest W_i(s_i) chooses its
  best action (ties: Q^g)."""

  def __init__(self, q_g: np.ndarray, q_r: np.ndarray, w_g: np.ndarray, w_r: np.ndarray):
    self.q_g, self.q_r = _check_pair(q_g, q_r)
    self.w_g = _check_weights("W^g", w_g, len(self.q_g))
    self.w_r = _check_weights("W^r", w_r, states.N_STATES_R)

  def chooser(self, state_g, state_r) -> str:
    """Which module acts here: "g" or "r"."""
    g = _check_state("state_g", state_g, len(self.q_g))
    r = _check_state("state_r", state_r, states.N_STATES_R)
    return "r" if self.w_r[r] > self.w_g[g] else "g"

  def action_values(self, state_g, state_r, state_c):
    if self.chooser(state_g, state_r) == "r":
      return self.q_r[int(state_r)]
    return self.q_g[int(state_g)]


def _check_weights(name: str, w: np.ndarray, n_states: int) -> np.ndarray:
  """A W-table, (n_states,) or as saved (n_states, 1), as a read-only vector."""
  w = np.asarray(w)
  if w.shape not in ((n_states,), (n_states, 1)):
    raise ValueError(f"{name} has shape {w.shape}, expected ({n_states},) or ({n_states}, 1)")
  if not np.isfinite(w).all():
    raise ValueError(f"{name} holds NaN or infinite values; retrain it")
  vector = np.array(w, dtype=np.float64).reshape(n_states)
  vector.flags.writeable = False
  return vector


class TablePolicy(CoordinatedPolicy):
  """Greedy on a learned Q^c over S^c (after ``learn`` or ``scratch``)."""
  state_space = STATE_SPACE_COMBINED

  def __init__(self, q_c: np.ndarray):
    self.q_c = _check_design_table("Q^c", q_c, states.N_STATES_C)

  def action_values(self, state_g, state_r, state_c):
    return self.q_c[_check_state("state_c", state_c, len(self.q_c))]

  def action_values_many(self, state_g, state_r, state_c):
    return self.q_c[_check_states("state_c", state_c, len(self.q_c))]


def learn_initial_table(q_g: np.ndarray, q_r: np.ndarray) -> np.ndarray:
  """Eq. 12: the initial Q^c_rl over S^c (3770 states).

  A product state starts at Q_ss = Q^g + Q^r. An occluded substate starts at
  "the original value of Q_ss": the mean of Q_ss over the ball-lost product
  states it used to be perceived as (`states.substate_origins`). On a memory
  design's tables (state ``s * size + m``) each memory value ``m`` is eq. 12
  of its own rows.
  """
  q_g, q_r = _check_pair(q_g, q_r)
  size = len(q_g) // states.N_STATES_G
  q_c = np.empty((states.N_STATES_C * size, q_learning.N_ACTIONS))
  for m in range(size):
    q_ss = summed_table(q_g[m::size], q_r)
    q_c[m:states.N_STATES_PRODUCT * size:size] = q_ss  # eq. 12, normal states
    for c in range(states.N_STATES_PRODUCT, states.N_STATES_C):
      origins = [g * states.N_STATES_R + r for g, r in states.substate_origins(c)]
      q_c[c * size + m] = q_ss[origins].mean(axis=0)  # eq. 12, new substates
  return q_c


def scratch_initial_table(q_g: np.ndarray | None = None,
                          q_r: np.ndarray | None = None) -> np.ndarray:
  """All-zero Q^c over S^c (a memory design's, sized like ``q_g``'s); the
  learned behaviours are not used."""
  size = 1 if q_g is None else memory.table_memory_size("Q^g", q_g, states.N_STATES_G)
  return np.zeros((states.N_STATES_C * size, q_learning.N_ACTIONS))


def _substate_mask(memory_size: int = 1) -> np.ndarray:
  """Which S^c states (of a design of ``memory_size``) are occluded substates."""
  return np.arange(states.N_STATES_C * memory_size) // memory_size >= states.N_STATES_PRODUCT


def _normal_schedule() -> exploration.TemperatureSchedule:
  return exploration.TemperatureSchedule(
      NORMAL_TEMPERATURE_START, NORMAL_TEMPERATURE_END,
      exploration.DEFAULT_DECAY_STEPS)


def _scratch_schedule() -> exploration.TemperatureSchedule:
  return exploration.TemperatureSchedule(
      SCRATCH_TEMPERATURE_START, SCRATCH_TEMPERATURE_END, exploration.DEFAULT_DECAY_STEPS)


def _substate_schedule() -> exploration.TemperatureSchedule:
  return exploration.TemperatureSchedule(
      SUBSTATE_TEMPERATURE_START, SUBSTATE_TEMPERATURE_END,
      exploration.DEFAULT_DECAY_STEPS)


@dataclasses.dataclass(frozen=True)
class _CoordinatedLearningConfig:
  """Shared hyperparameters of the learned coordinations (eq. 4 on S^c)."""
  alpha: float
  gamma: float = paper.GOAL_DIRECTED_GAMMA
  discounting: str = holding.GOAL_DIRECTED_DISCOUNTING
  memory_size: int = 1
  """The state design's size: S^c has 3770 x this states."""

  def __post_init__(self):
    if int(self.memory_size) != self.memory_size or self.memory_size < 1:
      raise ValueError(f"memory_size={self.memory_size!r} must be a positive integer")
    q_learning.check_alpha(self.alpha)
    q_learning.check_gamma(self.gamma)
    holding.check_discounting(self.discounting)

  def temperature(self, step: int, state_c: int) -> float:
    """Boltzmann temperature (eq. 6) at ``state_c`` after ``step`` decisions."""
    raise NotImplementedError

  def temperatures(self, step: int) -> np.ndarray:
    """Temperatures of all S^c states (3770 x memory_size) after ``step`` decisions."""
    raise NotImplementedError


@dataclasses.dataclass(frozen=True)
class LearnConfig(_CoordinatedLearningConfig):
  """Section 6(c): eq. 4 on S^c from eq. 12, with two temperatures.

  Attributes:
    normal_temperature: schedule at product states (low, conservative).
    substate_temperature: schedule at occluded substates (high, random).
  """
  normal_temperature: exploration.TemperatureSchedule = dataclasses.field(
      default_factory=_normal_schedule)
  substate_temperature: exploration.TemperatureSchedule = dataclasses.field(
      default_factory=_substate_schedule)

  def temperature(self, step: int, state_c: int) -> float:
    c = _check_state("state_c", state_c, states.N_STATES_C * self.memory_size)
    if c // self.memory_size >= states.N_STATES_PRODUCT:
      return self.substate_temperature.value(step)
    return self.normal_temperature.value(step)

  def temperatures(self, step: int) -> np.ndarray:
    return np.where(_substate_mask(self.memory_size), self.substate_temperature.value(step),
                    self.normal_temperature.value(step))


@dataclasses.dataclass(frozen=True)
class ScratchConfig(_CoordinatedLearningConfig):
  """Ablation: eq. 4 on S^c from zeros, one temperature everywhere.

  Attributes:
    temperature_schedule: the schedule of a fresh goal-directed learner.
  """
  temperature_schedule: exploration.TemperatureSchedule = dataclasses.field(
      default_factory=_scratch_schedule)

  def temperature(self, step: int, state_c: int) -> float:
    _check_state("state_c", state_c, states.N_STATES_C * self.memory_size)
    return self.temperature_schedule.value(step)

  def temperatures(self, step: int) -> np.ndarray:
    return np.full(states.N_STATES_C * self.memory_size, self.temperature_schedule.value(step))


def _build_only_qg(q_g, q_r, config=None) -> CoordinatedPolicy:
  _no_config("only_qg", config)
  return OnlyQgPolicy(q_g)


def _build_sum(q_g, q_r, config=None) -> CoordinatedPolicy:
  _no_config("sum", config)
  return SumPolicy(q_g, q_r)


def _build_switch(q_g, q_r, config=None) -> CoordinatedPolicy:
  return SwitchPolicy(q_g, q_r, DEFAULT_SWITCH_RULE if config is None else
                      config)


def _build_top_q(q_g, q_r, config=None) -> CoordinatedPolicy:
  _no_config("top_q", config)
  return TopQPolicy(q_g, q_r)


def _build_min_worst(q_g, q_r, config=None) -> CoordinatedPolicy:
  _no_config("min_worst", config)
  return MinWorstPolicy(q_g, q_r)


def _build_soft_sum(q_g, q_r, config=None) -> CoordinatedPolicy:
  return SoftSumPolicy(q_g, q_r, SoftSumConfig() if config is None else config)


def _no_config(name: str, config: Any) -> None:
  if config is not None:
    raise ValueError(f"coordination {name!r} takes no configuration, got "
                     f"{config!r}; pass None")


@dataclasses.dataclass(frozen=True)
class TableSpec:
  """One saved table: ``qtables/<name>_seed<k>.npz`` of state space ``space``,
  a Q-table (kind "q") or a W-table ("w")."""
  name: str
  space: str
  kind: str = qtable_io.KIND_Q


MODULE_TABLES = (TableSpec("qg", "g"), TableSpec("qr", "r"))
"""Q^g, learned in shoot, and Q^r, learned in avoid."""
SELFPLAY_TABLES = (TableSpec("enemy", "c"), TableSpec("selfplay_robot", "c"))
"""Self-play's (`mjsoccer.training.selfplay`): the learned enemy's Q^e over its
own camera's S^c, and the robot's last Q^c."""


@dataclasses.dataclass(frozen=True)
class CoordinationSpec:
  """One coordination method.

  Attributes:
    name: registry key.
    description: one line for help texts and reports.
    learns: whether the method learns tables of its own in shoot_avoid.
    state_space: "g" (reads s^g, s^r) or "c" (reads s^c).
    decision_key: the state whose change ends a held action: "g" (s^g),
      "gr" (the pair s^g, s^r) or "c" (s^c).
    config_type: its configuration dataclass (None if it takes none).
    build: fixed methods: ``build(q_g, q_r, config) -> CoordinatedPolicy``.
    learned: learning methods: the tables it learns (its job is its name).
    from_tables: learning methods: ``from_tables(tables)``, the policy after
      learning from {table name: values} of `tables`.
    initial_table: ``learn`` and ``scratch``: ``initial_table(q_g, q_r)``, a
      (3770, 9) table to learn from.
    starts_from_modules: a learning method whose learning starts from the
      learned Q^g and Q^r (so their learning is part of its cost).
    acts_on_modules: a learning method whose policy also reads Q^g and Q^r.
  """
  name: str
  description: str
  learns: bool
  state_space: str
  decision_key: str
  config_type: type | None = None
  build: Callable[..., CoordinatedPolicy] | None = None
  learned: tuple[TableSpec, ...] = ()
  from_tables: Callable[[Mapping[str, np.ndarray]], CoordinatedPolicy] | None = None
  initial_table: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None
  starts_from_modules: bool = False
  acts_on_modules: bool = False

  def __post_init__(self):
    expected = {STATE_SPACE_PLAIN: (DECISION_G, DECISION_GR),
                STATE_SPACE_COMBINED: (DECISION_C,)}[self.state_space]
    if self.decision_key not in expected:
      raise ValueError(f"coordination {self.name!r} reads state space "
                       f"{self.state_space!r}, so its decision_key must be one "
                       f"of {expected}, not {self.decision_key!r}")
    if self.learns != bool(self.learned) or self.learns != (self.from_tables is not None):
      raise ValueError(f"coordination {self.name!r}: a learning method names the tables it "
                       "learns and how its policy is built from them; a fixed one neither")

  @property
  def tables(self) -> tuple[str, ...]:
    """The tables its policy acts on: ("qg",), ("qg", "qr"), or its own
    (after Q^g and Q^r if it also reads them)."""
    if self.learns:
      own = tuple(t.name for t in self.learned)
      return ("qg", "qr") + own if self.acts_on_modules else own
    return ("qg",) if self.decision_key == DECISION_G else ("qg", "qr")

  @property
  def cost_tables(self) -> tuple[str, ...]:
    """The learning jobs its policy costs: its own for a learning method (and
    Q^g's, Q^r's when it starts from them), else those of the modules it reads."""
    if self.learns:
      return ("qg", "qr", self.name) if self.starts_from_modules else (self.name,)
    return self.tables

  @property
  def record_space(self) -> str:
    """The state recorded and shown for it: "g" (Q^g alone) or "c"."""
    return STATE_SPACE_PLAIN if self.decision_key == DECISION_G else STATE_SPACE_COMBINED

  def policy_from_tables(self, tables: Mapping[str, np.ndarray],
                         config: Any = None) -> CoordinatedPolicy:
    """The policy acting on {name: values} of `tables` (``config`` for a fixed
    method's ``build``)."""
    missing = [name for name in self.tables if name not in tables]
    if missing:
      raise ValueError(f"coordination {self.name!r} acts on tables {list(self.tables)}; "
                       f"{missing} not given")
    if self.learns:
      _no_config(self.name, config)
      return self.from_tables(tables)
    return self.build(tables["qg"], tables.get("qr"), config)


def _own_table(name: str) -> Callable[[Mapping[str, np.ndarray]], CoordinatedPolicy]:
  return lambda tables: TablePolicy(tables[name])


def _w_learning_policy(tables) -> CoordinatedPolicy:
  return WLearningPolicy(tables["qg"], tables["qr"], tables["w_learning_wg"],
                         tables["w_learning_wr"])


def _gm_sarsa_policy(tables) -> CoordinatedPolicy:
  return SumPolicy(tables["gm_sarsa_qg"], tables["gm_sarsa_qr"])


COORDINATIONS: dict[str, CoordinationSpec] = {
    spec.name: spec for spec in (
        CoordinationSpec(
            "only_qg", "Q^g alone, ignoring the enemy", learns=False,
            state_space=STATE_SPACE_PLAIN, decision_key=DECISION_G,
            build=_build_only_qg),
        CoordinationSpec(
            "sum", "eq. 10: Q^g + Q^r", learns=False,
            state_space=STATE_SPACE_PLAIN, decision_key=DECISION_GR,
            build=_build_sum),
        CoordinationSpec(
            "switch", "eq. 11: Q^r when a switch rule holds, else Q^g",
            learns=False, state_space=STATE_SPACE_PLAIN,
            decision_key=DECISION_GR, config_type=SwitchRule,
            build=_build_switch),
        CoordinationSpec(
            "learn", "section 3(c): learn Q^c on S^c from eq. 12",
            learns=True, state_space=STATE_SPACE_COMBINED,
            decision_key=DECISION_C, config_type=LearnConfig,
            learned=(TableSpec("learn", "c"),), from_tables=_own_table("learn"),
            initial_table=learn_initial_table, starts_from_modules=True),
        CoordinationSpec(
            "scratch", "ablation: learn Q^c on S^c from zeros", learns=True,
            state_space=STATE_SPACE_COMBINED, decision_key=DECISION_C,
            config_type=ScratchConfig, learned=(TableSpec("scratch", "c"),),
            from_tables=_own_table("scratch"), initial_table=scratch_initial_table),
        CoordinationSpec(
            "top_q", "Humphrys: the module with the greatest max_a Q_i "
            "chooses", learns=False, state_space=STATE_SPACE_PLAIN,
            decision_key=DECISION_GR, build=_build_top_q),
        CoordinationSpec(
            "min_worst", "Humphrys: argmin_a max_i [Q_i(s, a_i*) - "
            "Q_i(s, a)]", learns=False, state_space=STATE_SPACE_PLAIN,
            decision_key=DECISION_GR, build=_build_min_worst),
        CoordinationSpec(
            "soft_sum", "eq. 6 at a tuned temperature over eq. 10's Q^g + Q^r",
            learns=False, state_space=STATE_SPACE_PLAIN, decision_key=DECISION_GR,
            config_type=SoftSumConfig, build=_build_soft_sum),
        CoordinationSpec(
            "w_learning", "Humphrys: W-learning; the module with the greatest learned "
            "W_i(s_i) chooses", learns=True, state_space=STATE_SPACE_PLAIN,
            decision_key=DECISION_GR, config_type=modular.WLearningConfig,
            learned=(TableSpec("w_learning_wg", "g", qtable_io.KIND_W),
                     TableSpec("w_learning_wr", "r", qtable_io.KIND_W)),
            from_tables=_w_learning_policy, starts_from_modules=True, acts_on_modules=True),
        CoordinationSpec(
            "gm_sarsa", "Russell & Zimdars: eq. 10 with Q^g, Q^r relearned by Sarsa on "
            "the arbiter's actions", learns=True, state_space=STATE_SPACE_PLAIN,
            decision_key=DECISION_GR, config_type=modular.GMSarsaConfig,
            learned=(TableSpec("gm_sarsa_qg", "g"), TableSpec("gm_sarsa_qr", "r")),
            from_tables=_gm_sarsa_policy, starts_from_modules=True),
    )
}

PAPER_METHODS = ("only_qg", "sum", "switch", "learn", "scratch")
"""The paper's three coordinations, its only-Q^g baseline, and the
from-zeros ablation of its learning: the default run's methods."""


def fixed_method_config(name: str, *, switch_rule: str = DEFAULT_SWITCH_RULE,
                        soft_sum_temperature: float = DEFAULT_SOFT_SUM_TEMPERATURE):
  """The configuration ``build`` takes for fixed method ``name`` from the
  run's settings: a `SwitchRule`, a `SoftSumConfig`, or None (it takes none)."""
  config_type = get_coordination(name).config_type
  if config_type is SwitchRule:
    return get_switch_rule(switch_rule)
  if config_type is SoftSumConfig:
    return SoftSumConfig(soft_sum_temperature)
  return None


def table_spec(name: str) -> TableSpec:
  """The saved table ``name``: Q^g, Q^r, or one a learning method learns."""
  known = {t.name: t for t in MODULE_TABLES + SELFPLAY_TABLES} | {
      t.name: t for spec in COORDINATIONS.values() for t in spec.learned}
  check_choice("table", name, known)
  return known[name]


def get_coordination(name: str) -> CoordinationSpec:
  """The registered coordination method ``name``."""
  check_choice("coordination method", name, COORDINATIONS)
  return COORDINATIONS[name]
