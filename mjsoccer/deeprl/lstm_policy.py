"""sb3-contrib's LSTM policies, with each sequence run through the LSTM in one call.

`RecurrentActorCriticPolicy._process_sequence` steps the LSTM one time
step at a time in Python whenever any sequence of a batch has an episode
start, to zero the state there. In its training batches a sequence never
has a start past its first step (its buffer cuts sequences at episode
starts and pads them with zeros), and while collecting rollouts a
sequence is one step long, so the loop only ever resets the initial
state. Doing that reset first and running the whole sequence in one
`nn.LSTM` call is the same arithmetic, up to rounding (6e-8 in the
weights after two updates), and on a 2-core CPU makes an update of 8192
steps about 5x faster (8.1 -> 1.7 s) and training about 2.5x. A batch
with a start past the first step still takes the library's loop.

On a `Discrete` observation (the quantised states, one-hot encoded by
the library) the LSTM's input projection ``W_ih x`` of a one-hot ``x`` is
a column of ``W_ih``: `process_one_hot_sequence` looks the columns up
and runs the recurrence on them, which for shoot_avoid's 3770 states
avoids a product with 3770 inputs per step and per LSTM (equal to
rounding; RecurrentPPO on those states trains about 1.8x faster on top
of the one call, 88 -> 48 s for two updates beside two other runs). The
parameters, their initialisation and what is saved are the library's.
"""

from __future__ import annotations

import torch
from gymnasium import spaces
from sb3_contrib.common.recurrent.policies import RecurrentActorCriticCnnPolicy
from sb3_contrib.common.recurrent.policies import RecurrentActorCriticPolicy

from mjsoccer.deeprl import one_hot


def process_sequence(features: torch.Tensor, lstm_states: tuple[torch.Tensor, torch.Tensor],
                     episode_starts: torch.Tensor,
                     lstm: torch.nn.LSTM) -> tuple[torch.Tensor, tuple[torch.Tensor, torch.Tensor]]:
  """`RecurrentActorCriticPolicy._process_sequence`'s result, in one LSTM
  call when only first steps start episodes."""
  n_seq = lstm_states[0].shape[1]
  starts = episode_starts.reshape((n_seq, -1)).swapaxes(0, 1)
  if torch.any(starts[1:] != 0.0):
    return RecurrentActorCriticPolicy._process_sequence(features, lstm_states, episode_starts, lstm)
  keep = (1.0 - starts[0]).view(1, n_seq, 1)
  sequence = features.reshape((n_seq, -1, lstm.input_size)).swapaxes(0, 1)
  output, states = lstm(sequence, (keep * lstm_states[0], keep * lstm_states[1]))
  return torch.flatten(output.transpose(0, 1), start_dim=0, end_dim=1), states


def process_one_hot_sequence(features: torch.Tensor, lstm_states: tuple[torch.Tensor, torch.Tensor],
                             episode_starts: torch.Tensor, lstm: torch.nn.LSTM,
                             recurrence: torch.nn.LSTM):
  """`process_sequence` of one-hot ``features``: ``lstm``'s input projection
  looked up by index, the recurrence run by ``recurrence`` (an LSTM over
  the projected gates, its input weights the identity) with ``lstm``'s own
  recurrent weights. Rows that are not one-hot, or need their own gradient,
  take `process_sequence`."""
  n_seq = lstm_states[0].shape[1]
  starts = episode_starts.reshape((n_seq, -1)).swapaxes(0, 1)
  if (torch.any(starts[1:] != 0.0) or lstm.num_layers != 1 or features.requires_grad
      or not one_hot.is_one_hot(features)):
    return process_sequence(features, lstm_states, episode_starts, lstm)
  gates = torch.nn.functional.embedding(one_hot.indices(features), lstm.weight_ih_l0.T)
  gates = (gates + lstm.bias_ih_l0).reshape((n_seq, -1, gates.shape[1])).swapaxes(0, 1)
  keep = (1.0 - starts[0]).view(1, n_seq, 1)
  like = dict(dtype=gates.dtype, device=gates.device)
  weights = {"weight_ih_l0": torch.eye(gates.shape[2], **like),
             "bias_ih_l0": torch.zeros(gates.shape[2], **like),
             "weight_hh_l0": lstm.weight_hh_l0, "bias_hh_l0": lstm.bias_hh_l0}
  output, states = torch.func.functional_call(
      recurrence, weights, (gates, (keep * lstm_states[0], keep * lstm_states[1])))
  return torch.flatten(output.transpose(0, 1), start_dim=0, end_dim=1), states


def _one_hot_worth_it(lstm: torch.nn.LSTM) -> bool:
  """A lookup beats the product when there are more inputs than gates."""
  return lstm.num_layers == 1 and lstm.input_size > 4 * lstm.hidden_size


class MlpLstmPolicy(RecurrentActorCriticPolicy):
  """sb3-contrib's ``MlpLstmPolicy`` with `process_sequence`, and
  `process_one_hot_sequence` on a large `Discrete` observation."""

  def _process_sequence(self, features, lstm_states, episode_starts, lstm):
    if isinstance(self.observation_space, spaces.Discrete) and _one_hot_worth_it(lstm):
      recurrences = self.__dict__.setdefault("_recurrences", {})  # Not a submodule: not saved.
      if id(lstm) not in recurrences:
        recurrences[id(lstm)] = torch.nn.LSTM(4 * lstm.hidden_size, lstm.hidden_size)
      return process_one_hot_sequence(features, lstm_states, episode_starts, lstm,
                                      recurrences[id(lstm)])
    return process_sequence(features, lstm_states, episode_starts, lstm)


class CnnLstmPolicy(RecurrentActorCriticCnnPolicy):
  """sb3-contrib's ``CnnLstmPolicy`` with `process_sequence`."""

  _process_sequence = staticmethod(process_sequence)
