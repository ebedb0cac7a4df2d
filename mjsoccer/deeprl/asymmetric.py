"""Asymmetric actor-critic policies: the critic reads the true poses, the actor does not.

Pinto et al. 2018: in simulation the value function may read what the robot
cannot sense, since only the actor runs on the robot. The agent's
observation is the actor's (the camera's features or one-hot states) with
the true poses (`mjsoccer.tasks.privileged.FIELDS`) appended
(`mjsoccer.adapters.config.AdapterConfig.with_privileged`); the policy's
``actor_inputs`` first columns are the actor's.

* `AsymmetricMlpPolicy`: SB3's ``MlpPolicy`` whose policy network reads the
  first ``actor_inputs`` columns and whose value network reads them all.
  With ``net_arch=dict(pi=[], vf=[...])`` on one-hot states the actor is a
  table of action preferences, one row per state.
* `AsymmetricMlpLstmPolicy`: the recurrent policy (`mjsoccer.deeprl.lstm_policy`)
  whose actor LSTM reads the first ``actor_inputs`` columns and whose
  critic LSTM reads them all.

At test time the robot has no true poses: `student_observations` pads the
actor's observation with NaN where they would be, so that an actor that read
them would act on NaN.
"""

from __future__ import annotations

import numpy as np
import torch
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.common.torch_layers import MlpExtractor

from mjsoccer.deeprl import lstm_policy


class AsymmetricMlpExtractor(torch.nn.Module):
  """SB3's `MlpExtractor` with a policy network over the first
  ``actor_inputs`` features and a value network over all ``feature_dim``."""

  def __init__(self, feature_dim: int, actor_inputs: int, net_arch, activation_fn, device):
    super().__init__()
    if not 0 < actor_inputs < feature_dim:
      raise ValueError(f"actor_inputs={actor_inputs} must be in 1..{feature_dim - 1}: the "
                       "actor reads a part of the observation, the critic all of it")
    actor = MlpExtractor(actor_inputs, net_arch, activation_fn, device)
    critic = MlpExtractor(feature_dim, net_arch, activation_fn, device)
    self.actor_inputs = actor_inputs
    self.policy_net, self.value_net = actor.policy_net, critic.value_net
    self.latent_dim_pi, self.latent_dim_vf = actor.latent_dim_pi, critic.latent_dim_vf

  def forward(self, features: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    return self.forward_actor(features), self.forward_critic(features)

  def forward_actor(self, features: torch.Tensor) -> torch.Tensor:
    return self.policy_net(features[..., :self.actor_inputs])

  def forward_critic(self, features: torch.Tensor) -> torch.Tensor:
    return self.value_net(features)


class AsymmetricMlpPolicy(ActorCriticPolicy):
  """``MlpPolicy`` whose actor reads the first ``actor_inputs`` columns (module doc)."""

  def __init__(self, *args, actor_inputs: int, **kwargs):
    self.actor_inputs = int(actor_inputs)
    super().__init__(*args, **kwargs)

  def _build_mlp_extractor(self) -> None:
    self.mlp_extractor = AsymmetricMlpExtractor(self.features_dim, self.actor_inputs,
                                                self.net_arch, self.activation_fn, self.device)

  def _get_constructor_parameters(self) -> dict:
    return dict(super()._get_constructor_parameters(), actor_inputs=self.actor_inputs)


class AsymmetricMlpLstmPolicy(lstm_policy.MlpLstmPolicy):
  """The recurrent policy whose actor LSTM reads the first ``actor_inputs``
  columns and whose critic LSTM reads them all (module doc)."""

  def __init__(self, observation_space, action_space, lr_schedule, *args, actor_inputs: int,
               **kwargs):
    self.actor_inputs = int(actor_inputs)
    super().__init__(observation_space, action_space, lr_schedule, *args, **kwargs)
    if self.shared_lstm or not self.enable_critic_lstm:
      raise ValueError("the asymmetric policy keeps a critic LSTM of its own "
                       "(shared_lstm false, enable_critic_lstm true)")
    if not 0 < self.actor_inputs < self.features_dim:
      raise ValueError(f"actor_inputs={self.actor_inputs} must be in 1..{self.features_dim - 1}")
    self.lstm_actor = torch.nn.LSTM(self.actor_inputs, self.lstm_actor.hidden_size,
                                    num_layers=self.lstm_actor.num_layers, **self.lstm_kwargs)
    self.optimizer = self.optimizer_class(self.parameters(), lr=lr_schedule(1),
                                          **self.optimizer_kwargs)

  def _process_sequence(self, features, lstm_states, episode_starts, lstm):
    if lstm is self.lstm_actor:
      features = features[..., :self.actor_inputs]
    return lstm_policy.process_sequence(features, lstm_states, episode_starts, lstm)

  def _get_constructor_parameters(self) -> dict:
    return dict(super()._get_constructor_parameters(), actor_inputs=self.actor_inputs)


def student_observations(actor_observations: np.ndarray, privileged_fields: int) -> np.ndarray:
  """The asymmetric policy's input at test time: the actor's observations,
  then NaN where the true poses would be (the robot has none)."""
  pad = np.full((actor_observations.shape[0], privileged_fields), np.nan, np.float32)
  return np.concatenate([actor_observations.astype(np.float32), pad], axis=1)
