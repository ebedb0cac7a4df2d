"""RecurrentPPO's one-call LSTM pass computes what sb3-contrib's step loop does."""

import pytest
import torch
from sb3_contrib.common.recurrent.policies import RecurrentActorCriticPolicy

from mjsoccer.deeprl import agents
from mjsoccer.deeprl import lstm_policy
from mjsoccer.deeprl.config import DeepArgs

N_SEQ, LENGTH, INPUTS, HIDDEN = 6, 11, 7, 16


def _pass(process, starts):
  """Output, final states and gradients of ``process`` on fixed inputs."""
  torch.manual_seed(0)
  lstm = torch.nn.LSTM(INPUTS, HIDDEN)
  features = torch.randn(N_SEQ * LENGTH, INPUTS, requires_grad=True)
  states = (torch.randn(1, N_SEQ, HIDDEN), torch.randn(1, N_SEQ, HIDDEN))
  output, (hidden, cell) = process(features, states, starts.flatten(), lstm)
  (output.square().sum() + hidden.sum() + cell.sum()).backward()
  return [output, hidden, cell, features.grad, *(p.grad for p in lstm.parameters())]


def _starts(*cells):
  starts = torch.zeros(N_SEQ, LENGTH)
  for sequence, step in cells:
    starts[sequence, step] = 1.0
  return starts


@pytest.mark.parametrize("starts", [_starts(), _starts((0, 0), (2, 0), (5, 0)),
                                    _starts(*((s, 0) for s in range(N_SEQ)))],
                         ids=["none", "some_first_steps", "every_first_step"])
def test_sequences_that_start_episodes_only_at_their_first_step_match_the_library(starts):
  library = _pass(RecurrentActorCriticPolicy._process_sequence, starts)
  ours = _pass(lstm_policy.process_sequence, starts)
  for theirs, mine in zip(library, ours, strict=True):
    torch.testing.assert_close(mine, theirs, rtol=1e-5, atol=1e-6)


def test_a_start_inside_a_sequence_takes_the_library_loop():
  starts = _starts((1, 0), (3, 4))
  library = _pass(RecurrentActorCriticPolicy._process_sequence, starts)
  ours = _pass(lstm_policy.process_sequence, starts)
  for theirs, mine in zip(library, ours, strict=True):
    assert torch.equal(mine, theirs)


def test_a_reset_state_forgets_what_came_before():
  """The first step's reset is applied: a reset sequence ignores its initial state."""
  torch.manual_seed(1)
  lstm = torch.nn.LSTM(INPUTS, HIDDEN)
  features = torch.randn(N_SEQ * LENGTH, INPUTS)
  starts = _starts(*((s, 0) for s in range(N_SEQ))).flatten()
  zeros = (torch.zeros(1, N_SEQ, HIDDEN),) * 2
  noise = (torch.randn(1, N_SEQ, HIDDEN), torch.randn(1, N_SEQ, HIDDEN))
  torch.testing.assert_close(lstm_policy.process_sequence(features, noise, starts, lstm)[0],
                             lstm_policy.process_sequence(features, zeros, starts, lstm)[0])


@pytest.mark.parametrize("observation, name", [("features", "MlpLstmPolicy"),
                                               ("pixels", "CnnLstmPolicy")])
def test_recurrent_ppo_is_built_on_the_one_call_policies(observation, name):
  args = DeepArgs(algo="recurrent_ppo", observation=observation)
  policy = agents.policy(args)
  assert policy.__name__ == name and policy._process_sequence is lstm_policy.process_sequence
  assert agents.policy(DeepArgs(algo="ppo", observation=observation)) == agents.policy_name(
      DeepArgs(algo="ppo", observation=observation))
