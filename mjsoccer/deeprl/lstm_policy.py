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
"""

from __future__ import annotations

import torch
from sb3_contrib.common.recurrent.policies import RecurrentActorCriticCnnPolicy
from sb3_contrib.common.recurrent.policies import RecurrentActorCriticPolicy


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


class MlpLstmPolicy(RecurrentActorCriticPolicy):
  """sb3-contrib's ``MlpLstmPolicy`` with `process_sequence`."""

  _process_sequence = staticmethod(process_sequence)


class CnnLstmPolicy(RecurrentActorCriticCnnPolicy):
  """sb3-contrib's ``CnnLstmPolicy`` with `process_sequence`."""

  _process_sequence = staticmethod(process_sequence)
