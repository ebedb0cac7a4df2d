"""The reference agents: Stable-Baselines3's PPO and DQN, sb3-contrib's RecurrentPPO.

Each is the library's implementation with its documented defaults, except
where this table says; the settings are written into every results.json.
One setting serves every observation, task and budget, so the agents are
compared, not tuned to each cell.

* PPO (Schulman et al. 2017): rollouts of 128 steps per simulation, 4
  epochs of minibatches of 1024, entropy bonus 0.01, gamma 0.99 per decision.
* RecurrentPPO: the same, with an LSTM of 128 units before the heads, so
  that it can carry the orbit's memory itself (its sequences through the
  LSTM in one call: `mjsoccer.deeprl.lstm_policy`).
* DQN (Mnih et al. 2015): a replay of 100k transitions, learning from 10k,
  a gradient step per 4 steps of every simulation, target update every 10k
  steps, exploration from 1 to 0.05 over the first 30 % of the budget. On
  ``state`` observations the network reads the one-hot state (SB3's
  preprocessing of a `Discrete` observation): the deep counterpart of eq. 4.
  Its first layer looks the state's column up (`mjsoccer.deeprl.one_hot`,
  as PPO's do): the same arithmetic, faster.

Pixels use the libraries' CNN policies (Nature CNN), vectors their MLPs.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from mjsoccer.deeprl.config import DeepArgs

HYPERPARAMETERS: dict[str, dict[str, Any]] = {
    "ppo": dict(n_steps=128, batch_size=1024, n_epochs=4, ent_coef=0.01, gamma=0.99),
    "recurrent_ppo": dict(n_steps=128, batch_size=1024, n_epochs=4, ent_coef=0.01, gamma=0.99,
                          policy_kwargs=dict(lstm_hidden_size=128)),
    "dqn": dict(buffer_size=100_000, learning_starts=10_000, train_freq=4, gradient_steps=1,
                target_update_interval=10_000, exploration_fraction=0.3,
                exploration_final_eps=0.05, gamma=0.99),
}


def algorithm_class(algo: str):
  """The SB3 class of ``algo``."""
  if algo == "recurrent_ppo":
    from sb3_contrib import RecurrentPPO
    return RecurrentPPO
  from stable_baselines3 import DQN
  from stable_baselines3 import PPO
  return {"ppo": PPO, "dqn": DQN}[algo]


def policy_name(args: DeepArgs) -> str:
  cnn = args.observation == "pixels"
  if args.algo == "recurrent_ppo":
    return "CnnLstmPolicy" if cnn else "MlpLstmPolicy"
  return "CnnPolicy" if cnn else "MlpPolicy"


def rollout_steps(args: DeepArgs) -> int:
  """Control steps (of all simulations) between two learning phases: a
  checkpoint falls only on such a boundary."""
  if args.algo == "dqn":
    return HYPERPARAMETERS["dqn"]["train_freq"] * args.num_envs
  return HYPERPARAMETERS[args.algo]["n_steps"] * args.num_envs


def policy(args: DeepArgs):
  """The policy ``make_model`` builds: the library's, by name, except that
  RecurrentPPO's runs each sequence through its LSTM in one call
  (`mjsoccer.deeprl.lstm_policy`: the same arithmetic, faster), and that a
  privileged critic's is asymmetric (`mjsoccer.deeprl.asymmetric`)."""
  if args.critic == "privileged":
    from mjsoccer.deeprl import asymmetric
    return (asymmetric.AsymmetricMlpLstmPolicy if args.algo == "recurrent_ppo"
            else asymmetric.AsymmetricMlpPolicy)
  if args.algo == "recurrent_ppo":
    from mjsoccer.deeprl import lstm_policy
    return getattr(lstm_policy, policy_name(args))
  return policy_name(args)


def _with_lookups(model):
  """``model``, its MLPs' first layers on a one-hot state looked up
  (`mjsoccer.deeprl.one_hot`; RecurrentPPO's LSTM does its own)."""
  from gymnasium import spaces
  if isinstance(model.observation_space, spaces.Discrete) and not hasattr(model.policy,
                                                                          "lstm_actor"):
    from mjsoccer.deeprl import one_hot
    one_hot.look_up_one_hot_inputs(model.policy, int(model.observation_space.n))
  return model


def hyperparameters(args: DeepArgs) -> dict[str, Any]:
  """``HYPERPARAMETERS`` of the run's agent, with the ``gamma``,
  ``learning_rate``, PPO's ``n_epochs`` and ``batch_size`` and the ``hidden``
  layers it sets, and a privileged critic's ``actor_inputs``."""
  found = dict(HYPERPARAMETERS[args.algo])
  for name in ("gamma", "learning_rate", "n_epochs", "batch_size"):
    if getattr(args, name) is not None:
      found[name] = getattr(args, name)
  if args.hidden or args.table_actor:
    critic = list(args.hidden) or [64, 64]  # The library's MLP.
    found["policy_kwargs"] = dict(found.get("policy_kwargs", {}),
                                  net_arch=dict(pi=[] if args.table_actor else critic, vf=critic)
                                  if args.algo != "dqn" else list(args.hidden))
  if args.critic == "privileged":
    found["policy_kwargs"] = dict(found.get("policy_kwargs", {}), actor_inputs=actor_inputs(args))
  return found


def actor_inputs(args: DeepArgs) -> int:
  """The columns of a privileged critic's observation that its actor reads."""
  from mjsoccer.adapters.config import AdapterConfig
  from mjsoccer.adapters.gym_vector import actor_inputs as columns
  return columns(AdapterConfig(task=args.task, observation=args.observation, design=args.design))


def make_model(args: DeepArgs, env, seed: int):
  """A fresh agent for ``seed`` on ``env`` (an SB3 VecEnv); a table actor
  started from ``args.table_start``'s greedy actions, if given."""
  model = _with_lookups(algorithm_class(args.algo)(
      policy(args), env, seed=seed, device="cpu", verbose=0, **hyperparameters(args)))
  if args.table_start:
    start_table_actor(model, table_start_actions(args))
  return model


TABLE_START_PROBABILITY = 0.8
"""A started table actor's probability of its start action in each state."""


def table_start_actions(args: DeepArgs) -> np.ndarray:
  """The greedy action of each state of ``args.table_start`` (first of ties)."""
  from mjsoccer.adapters.config import AdapterConfig
  from mjsoccer.learners import qtable_io
  space = AdapterConfig(task=args.task, observation=args.observation, design=args.design).space
  try:
    values = qtable_io.load_qtable(args.table_start, expected_space=space).values
  except qtable_io.QTableError as error:
    raise ValueError(f"table_start: {error}") from None
  return values.argmax(axis=1)


def start_table_actor(model, actions: np.ndarray) -> None:
  """Sets a table actor's rows (its action net over the one-hot state) so
  that state s takes ``actions[s]`` with `TABLE_START_PROBABILITY`."""
  import torch
  net = model.policy.action_net
  n_actions = net.out_features
  if net.in_features != len(actions):
    raise ValueError(f"the table actor has {net.in_features} states; the start table "
                     f"{len(actions)}")
  rest = (1.0 - TABLE_START_PROBABILITY) / (n_actions - 1)
  logits = np.full((len(actions), n_actions), np.log(rest))
  logits[np.arange(len(actions)), actions] = np.log(TABLE_START_PROBABILITY)
  with torch.no_grad():
    net.weight.copy_(torch.as_tensor(logits.T, dtype=net.weight.dtype))
    net.bias.zero_()


def load_model(args: DeepArgs, path, env):
  """An agent saved by `model.save`, on ``env``."""
  return _with_lookups(algorithm_class(args.algo).load(path, env=env, device="cpu"))
