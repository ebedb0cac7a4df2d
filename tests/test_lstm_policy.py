"""RecurrentPPO's one-call LSTM pass (and its one-hot lookup) computes what
sb3-contrib's step loop does."""

import pytest
import torch
from sb3_contrib.common.recurrent.policies import RecurrentActorCriticPolicy

from mjsoccer.deeprl import agents
from mjsoccer.deeprl import lstm_policy
from mjsoccer.deeprl.config import DeepArgs

N_SEQ, LENGTH, INPUTS, HIDDEN = 6, 11, 7, 16


def _pass(process, starts, inputs=INPUTS, one_hot=False):
  """Output, final states and gradients of ``process`` on fixed inputs."""
  torch.manual_seed(0)
  lstm = torch.nn.LSTM(inputs, HIDDEN)
  if one_hot:  # Observations, as the library one-hot encodes a Discrete one: no gradient.
    features = torch.nn.functional.one_hot(torch.randint(0, inputs, (N_SEQ * LENGTH,)),
                                           inputs).float()
  else:
    features = torch.randn(N_SEQ * LENGTH, inputs, requires_grad=True)
  states = (torch.randn(1, N_SEQ, HIDDEN), torch.randn(1, N_SEQ, HIDDEN))
  output, (hidden, cell) = process(features, states, starts.flatten(), lstm)
  (output.square().sum() + hidden.sum() + cell.sum()).backward()
  grads = [] if one_hot else [features.grad]
  return [output, hidden, cell, *grads, *(p.grad for p in lstm.parameters())]


def _one_hot_process(*arguments):
  return lstm_policy.process_one_hot_sequence(*arguments, torch.nn.LSTM(4 * HIDDEN, HIDDEN))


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


@pytest.mark.parametrize("starts", [_starts(), _starts((0, 0), (2, 0), (5, 0)),
                                    _starts((1, 0), (3, 4))],
                         ids=["none", "some_first_steps", "inside"])
def test_one_hot_inputs_looked_up_match_the_library(starts):
  library = _pass(RecurrentActorCriticPolicy._process_sequence, starts, 300, one_hot=True)
  ours = _pass(_one_hot_process, starts, 300, one_hot=True)
  for theirs, mine in zip(library, ours, strict=True):
    torch.testing.assert_close(mine, theirs, rtol=1e-5, atol=1e-6)


def test_inputs_that_are_not_one_hot_take_the_product():
  starts = _starts((0, 0))
  library = _pass(RecurrentActorCriticPolicy._process_sequence, starts, 300)
  ours = _pass(_one_hot_process, starts, 300)
  for theirs, mine in zip(library, ours, strict=True):  # Sums of 300 inputs: rounding.
    torch.testing.assert_close(mine, theirs, rtol=1e-4, atol=5e-5)


def test_the_one_hot_lookup_serves_large_state_spaces_and_saves_the_library_s_parameters():
  from gymnasium import spaces
  from sb3_contrib.ppo_recurrent.policies import MlpLstmPolicy

  def build(policy_class, n_states):
    torch.manual_seed(0)
    return policy_class(spaces.Discrete(n_states), spaces.Discrete(9), lambda _: 3e-4,
                        lstm_hidden_size=HIDDEN)

  calls = []
  process = lstm_policy.process_one_hot_sequence
  try:
    lstm_policy.process_one_hot_sequence = lambda *a: calls.append(a) or process(*a)
    for n_states, looked_up in ((3770, True), (40, False)):
      ours, theirs = build(lstm_policy.MlpLstmPolicy, n_states), build(MlpLstmPolicy, n_states)
      observations = torch.tensor([[3.0], [7.0]])
      states = (torch.zeros(1, 2, HIDDEN),) * 2
      calls.clear()
      actions_ours = ours.get_distribution(observations, states, torch.ones(2))[0].distribution
      actions_theirs = theirs.get_distribution(observations, states, torch.ones(2))[0].distribution
      assert bool(calls) == looked_up
      torch.testing.assert_close(actions_ours.logits, actions_theirs.logits)
      assert ours.state_dict().keys() == theirs.state_dict().keys()
  finally:
    lstm_policy.process_one_hot_sequence = process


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
  assert policy.__name__ == name and issubclass(policy, RecurrentActorCriticPolicy)
  assert policy._process_sequence is not RecurrentActorCriticPolicy._process_sequence
  assert agents.policy(DeepArgs(algo="ppo", observation=observation)) == agents.policy_name(
      DeepArgs(algo="ppo", observation=observation))
