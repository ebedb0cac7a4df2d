"""Coordinations learned in shoot_avoid with each module's own reward.

Two methods of the modular-RL literature keep the paper's two modules and
learn, in the combined task, something the paper's fixed rules only assume:

* W-learning (Humphrys 1996): each module i keeps its Q_i fixed and learns a
  weight W_i(s_i), how much it loses when it does not choose. The module
  with the greatest W chooses its own best action. After a decision won by
  module k, every loser i moves W_i(s_i) towards its loss
  ``Q_i(s_i, a_i*) - (r_i + beta_i * V_i(s_i'))``; the winner's W stays.
* GM-Sarsa (Russell & Zimdars 2003, Q-decomposition): the arbiter takes the
  greatest-mass action, argmax_a sum_i Q_i(s_i, a) (eq. 10), and each module
  learns its Q_i by Sarsa on the action the arbiter actually took next, so
  each Q_i becomes its reward's value under the joint policy (not under the
  module's own optimism, eq. 4, or pessimism, eq. 7).

Module i's reward and discount are its own: Q^g is paid 3 per goal and
discounted by gamma^g, Q^r -1 per collision step, gamma^r (`Module`). The
trial runner folds a single reward stream per hold, so these learners ask it
for the hold's collision count (`rewards.COLLISION_COUNT` weights, gamma 0,
"decision" discounting); a goal is the hold's terminal flag (a goal ends the
trial on the hold's last step). Each module's return and bootstrap discount
follow from (goal, collisions, hold length k) exactly, except Q^r under
"smdp" discounting, which needs where in the hold the collisions fell:
`Module` refuses it.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from mjsoccer.learners import exploration
from mjsoccer.learners import holding
from mjsoccer.learners import q_learning
from mjsoccer.learners import rewards
from mjsoccer.perception import memory
from mjsoccer.perception import states as state_spaces

BACKUP_MAX = "max"  # Goal-directed, eq. 4.
BACKUP_MIN = "min"  # Reflexive, eq. 7.
# The run's arbiters (`mjsoccer.training.config` takes its defaults from here).
ARBITER_ALPHA = 0.05
W_TEMPERATURE = (0.3, 0.01)  # Over the modules' W: which module chooses.
GM_SARSA_TEMPERATURE = (0.1, 0.02)  # Over Q^g + Q^r.


@dataclasses.dataclass(frozen=True)
class Module:
  """One module's reward, discount and backup (eq. 4: "max", eq. 7: "min")."""
  name: str
  reward_goal: float
  reward_collision: float
  gamma: float
  discounting: str
  backup: str

  def __post_init__(self):
    holding.check_gamma(self.gamma)
    holding.check_discounting(self.discounting)
    if self.backup not in (BACKUP_MAX, BACKUP_MIN):
      raise ValueError(f"module {self.name}: unknown backup {self.backup!r}; choose 'max' or 'min'")
    if self.discounting == holding.DISCOUNTING_SMDP and self.reward_collision != 0:
      raise ValueError(
          f"module {self.name} is paid per collision with 'smdp' discounting, which needs "
          "when in a hold each collision fell; learn it with 'decision' discounting "
          "(--qr-discounting decision)")

  def hold_return(self, goal: np.ndarray, collisions: np.ndarray,
                  steps: np.ndarray) -> np.ndarray:
    """The reward term of a hold of ``steps`` steps with these outcomes."""
    goal_weight = (np.power(self.gamma, steps - 1)
                   if self.discounting == holding.DISCOUNTING_SMDP else 1.0)
    return self.reward_goal * goal_weight * goal + self.reward_collision * collisions

  def bootstrap(self, steps: np.ndarray) -> np.ndarray:
    """The discount on the next state's value after a hold of ``steps``."""
    if self.discounting == holding.DISCOUNTING_SMDP:
      return np.power(self.gamma, steps)
    return np.full(steps.shape, self.gamma)

  def state_value(self, rows: np.ndarray) -> np.ndarray:
    """V_i(s) by the module's own backup."""
    return rows.max(axis=1) if self.backup == BACKUP_MAX else rows.min(axis=1)


def paper_modules(*, gamma_g: float, discounting_g: str, gamma_r: float,
                  discounting_r: str) -> tuple[Module, Module]:
  """Q^g (3 per goal, eq. 4) and Q^r (-1 per collision, eq. 7)."""
  return (Module("g", *rewards.SHOOT, gamma_g, discounting_g, BACKUP_MAX),
          Module("r", *rewards.AVOID, gamma_r, discounting_r, BACKUP_MIN))


def _check_q_g(q_g: np.ndarray) -> np.ndarray:
  """Q^g over the paper's S^g or a memory design's multiple of it, checked."""
  g_states = state_spaces.N_STATES_G * memory.table_memory_size(
      "Q^g", q_g, state_spaces.N_STATES_G)
  return _check_table("Q^g", q_g, (g_states, q_learning.N_ACTIONS))


def split_states(decision: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
  """The (s^g, s^r) of "gr" decision states g * 11 + r."""
  return decision // state_spaces.N_STATES_R, decision % state_spaces.N_STATES_R


def _outcomes(held: holding.HeldBatch, terminal: np.ndarray):
  """(goal, collisions, steps) of each hold under `rewards.COLLISION_COUNT` rewards."""
  collisions = np.rint(-held.hold_return)
  if (collisions < 0).any() or (collisions > held.steps).any():
    raise ValueError("a hold's return is not minus its collision count: run these learners "
                     "with the runner's rewards set to rewards.COLLISION_COUNT")
  return terminal.astype(np.float64), collisions, held.steps


def _check_table(name: str, values: np.ndarray, shape: tuple[int, ...]) -> np.ndarray:
  values = np.array(values, dtype=np.float64)
  if values.shape != shape:
    raise ValueError(f"{name} has shape {values.shape}, expected {shape}")
  if not np.isfinite(values).all():
    raise ValueError(f"{name} holds NaN or infinite values; retrain it")
  return values


@dataclasses.dataclass(frozen=True)
class _ArbiterConfig:
  """A learning rate, and the eq. 6 temperature of the arbiter while learning."""
  alpha: float = ARBITER_ALPHA
  temperature: exploration.TemperatureSchedule = dataclasses.field(
      default_factory=lambda: exploration.TemperatureSchedule(
          *GM_SARSA_TEMPERATURE, exploration.DEFAULT_DECAY_STEPS))

  def __post_init__(self):
    q_learning.check_alpha(self.alpha)


@dataclasses.dataclass(frozen=True)
class WLearningConfig(_ArbiterConfig):
  """W-learning's rate, and the eq. 6 temperature over the modules' W
  (which module wins) while learning; at test the greatest W wins."""
  temperature: exploration.TemperatureSchedule = dataclasses.field(
      default_factory=lambda: exploration.TemperatureSchedule(
          *W_TEMPERATURE, exploration.DEFAULT_DECAY_STEPS))


@dataclasses.dataclass(frozen=True)
class GMSarsaConfig(_ArbiterConfig):
  """GM-Sarsa's rate, and the eq. 6 temperature over sum_i Q_i while learning."""


class WLearner:
  """Humphrys' W-learning over fixed Q^g and Q^r, for N environments.

  The runner's held actions use the "gr" decision state and `rewards.COLLISION_COUNT`
  rewards (``gamma`` 0, "decision" discounting: the hold's raw counts).
  """
  gamma = 0.0
  discounting = holding.DISCOUNTING_DECISION

  def __init__(self, q_g: np.ndarray, q_r: np.ndarray, modules: tuple[Module, Module],
               config: WLearningConfig, num_envs: int, w_g: np.ndarray | None = None,
               w_r: np.ndarray | None = None):
    self.q = (_check_q_g(q_g),
              _check_table("Q^r", q_r, (state_spaces.N_STATES_R, q_learning.N_ACTIONS)))
    self.w = (np.zeros(len(self.q[0])) if w_g is None else
              _check_table("W^g", w_g, (len(self.q[0]),)),
              np.zeros(state_spaces.N_STATES_R) if w_r is None else
              _check_table("W^r", w_r, (state_spaces.N_STATES_R,)))
    self.modules = modules
    self.config = config
    self.steps = 0
    self.winner = np.zeros(num_envs, np.int64)  # The module that chose each env's hold.

  def choose(self, states: np.ndarray, rng: np.random.Generator,
             envs: np.ndarray | None = None) -> np.ndarray:
    """Eq. 6 over the modules' W picks a winner, which takes its best action."""
    if envs is None:
      raise ValueError("WLearner.choose must be told the deciding environments (envs)")
    g, r = split_states(states)
    weights = np.stack([self.w[0][g], self.w[1][r]], axis=1)
    winners = exploration.boltzmann_actions(weights, self.config.temperature.value(self.steps), rng)
    rows = np.where(winners[:, None] == 0, self.q[0][g], self.q[1][r])
    self.winner[envs] = winners
    return exploration.greedy_actions(rows, rng)

  def update(self, held: holding.HeldBatch, next_states: np.ndarray,
             terminal: np.ndarray) -> None:
    """Each loser's W moves towards what it lost by not choosing."""
    if len(held) == 0:
      return
    goal, collisions, steps = _outcomes(held, terminal)
    winners = self.winner[held.env]
    for i, (module, q, w, s, s_next) in enumerate(zip(
        self.modules, self.q, self.w, split_states(held.state), split_states(next_states))):
      lost = winners != i
      if not lost.any():
        continue
      target = module.hold_return(goal, collisions, steps) + np.where(
          terminal, 0.0, module.bootstrap(steps) * module.state_value(q[s_next]))
      loss = q[s].max(axis=1) - target
      q_learning.grouped_update(w, s[lost], loss[lost], self.config.alpha)

  def tables(self) -> dict[str, np.ndarray]:
    """The learned W^g (319, 1) and W^r (11, 1)."""
    return {"wg": self.w[0][:, None].copy(), "wr": self.w[1][:, None].copy()}

  def arrays(self) -> dict[str, np.ndarray]:
    """Everything a checkpoint needs to continue."""
    return {"w_g": self.w[0].copy(), "w_r": self.w[1].copy(), "winner": self.winner.copy()}

  def restore(self, arrays) -> None:
    self.w[0][:], self.w[1][:] = arrays["w_g"], arrays["w_r"]
    self.winner[:] = arrays["winner"]


class GMSarsaLearner:
  """Russell & Zimdars' GM-Sarsa on Q^g and Q^r, for N environments.

  A finished hold waits until the arbiter's next action is known (the next
  ``choose`` of its environment); a hold that ends the trial by a goal is
  updated at once, one truncated by the time limit or the budget is
  bootstrapped by the arbiter's eq. 6 expectation (expected Sarsa).
  """
  gamma = 0.0
  discounting = holding.DISCOUNTING_DECISION

  def __init__(self, q_g: np.ndarray, q_r: np.ndarray, modules: tuple[Module, Module],
               config: GMSarsaConfig, num_envs: int):
    self.q = (_check_q_g(q_g),
              _check_table("Q^r", q_r, (state_spaces.N_STATES_R, q_learning.N_ACTIONS)))
    self.modules = modules
    self.config = config
    self.steps = 0
    n = int(num_envs)
    self.pending = np.zeros(n, bool)
    self.pending_state = np.zeros(n, np.int64)  # "gr" state of the held action.
    self.pending_action = np.zeros(n, np.int64)
    self.pending_next = np.zeros(n, np.int64)
    self.pending_return = np.zeros((n, 2))  # Per module.
    self.pending_bootstrap = np.zeros((n, 2))

  def _temperature(self) -> float:
    return self.config.temperature.value(self.steps)

  def summed(self, states: np.ndarray) -> np.ndarray:
    """Eq. 10's rows for "gr" states."""
    g, r = split_states(states)
    return self.q[0][g] + self.q[1][r]

  def choose(self, states: np.ndarray, rng: np.random.Generator,
             envs: np.ndarray | None = None) -> np.ndarray:
    """Eq. 6 over sum_i Q_i; the waiting holds of ``envs`` learn from it."""
    if envs is None:
      raise ValueError("GMSarsaLearner.choose must be told the deciding environments (envs)")
    actions = exploration.boltzmann_actions(self.summed(states), self._temperature(), rng)
    waiting = self.pending[envs]
    if waiting.any():
      ids = envs[waiting]
      self._learn(ids, self._next_values(ids, actions[waiting]))
    return actions

  def _next_values(self, ids: np.ndarray, actions: np.ndarray) -> np.ndarray:
    """Q_i(s_i', a') per module of the waiting holds of ``ids``."""
    g, r = split_states(self.pending_next[ids])
    return np.stack([self.q[0][g, actions], self.q[1][r, actions]], axis=1)

  def _learn(self, ids: np.ndarray, next_values: np.ndarray) -> None:
    target = self.pending_return[ids] + self.pending_bootstrap[ids] * next_values
    self._apply(self.pending_state[ids], self.pending_action[ids], target)
    self.pending[ids] = False

  def _apply(self, state: np.ndarray, action: np.ndarray, target: np.ndarray) -> None:
    for i, s in enumerate(split_states(state)):
      q_learning.grouped_update(self.q[i].reshape(-1), s * q_learning.N_ACTIONS + action,
                                target[:, i], self.config.alpha)

  def update(self, held: holding.HeldBatch, next_states: np.ndarray,
             terminal: np.ndarray) -> None:
    """A goal's hold learns now; the others wait for the next action."""
    if len(held) == 0:
      return
    goal, collisions, steps = _outcomes(held, terminal)
    returns = np.stack([m.hold_return(goal, collisions, steps) for m in self.modules], axis=1)
    if terminal.any():
      self._apply(held.state[terminal], held.action[terminal], returns[terminal])
    waits = ~terminal
    ids = held.env[waits]
    if self.pending[ids].any():
      raise RuntimeError("a hold finished while the previous one still waits for its next "
                         "action; the runner must choose after every non-terminal update")
    self.pending[ids] = True
    self.pending_state[ids] = held.state[waits]
    self.pending_action[ids] = held.action[waits]
    self.pending_next[ids] = next_states[waits]
    self.pending_return[ids] = returns[waits]
    self.pending_bootstrap[ids] = np.stack([m.bootstrap(steps[waits]) for m in self.modules],
                                           axis=1)

  def end_trials(self, envs: np.ndarray) -> None:
    """Truncated trials: their waiting holds bootstrap on eq. 6's expectation."""
    ids = envs[self.pending[envs]]
    if ids.size == 0:
      return
    rows = self.summed(self.pending_next[ids])
    probabilities = np.exp((rows - rows.max(axis=1, keepdims=True)) / self._temperature())
    probabilities /= probabilities.sum(axis=1, keepdims=True)
    g, r = split_states(self.pending_next[ids])
    expected = np.stack([(probabilities * self.q[0][g]).sum(axis=1),
                         (probabilities * self.q[1][r]).sum(axis=1)], axis=1)
    self._learn(ids, expected)

  def tables(self) -> dict[str, np.ndarray]:
    """The learned Q^g and Q^r."""
    return {"qg": self.q[0].copy(), "qr": self.q[1].copy()}

  _PENDING = ("pending", "pending_state", "pending_action", "pending_next", "pending_return",
              "pending_bootstrap")

  def arrays(self) -> dict[str, np.ndarray]:
    """Everything a checkpoint needs to continue."""
    return {"q_g": self.q[0].copy(), "q_r": self.q[1].copy()} | {
        name: getattr(self, name).copy() for name in self._PENDING}

  def restore(self, arrays) -> None:
    self.q[0][:], self.q[1][:] = arrays["q_g"], arrays["q_r"]
    for name in self._PENDING:
      getattr(self, name)[:] = arrays[name]
