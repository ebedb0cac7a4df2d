"""A network's first layer on a one-hot state looks it up and computes what the library does."""

import pytest
import torch
from torch import nn

from mjsoccer.deeprl import agents
from mjsoccer.deeprl import learn
from mjsoccer.deeprl import one_hot
from mjsoccer.deeprl.config import DeepArgs


def _layer_pass(layer_class, inputs):
  torch.manual_seed(0)
  linear = nn.Linear(inputs.shape[1], 8)
  layer = linear if layer_class is nn.Linear else one_hot.OneHotLinear.sharing(linear)
  inputs = inputs.detach().clone().requires_grad_(inputs.requires_grad)
  output = layer(inputs)
  output.square().sum().backward()
  return output, linear.weight.grad, linear.bias.grad, inputs.grad


@pytest.mark.parametrize("kind", ["one_hot", "dense", "a_row_of_zeros", "a_row_of_two_ones",
                                  "a_row_summing_to_one_with_a_negative",
                                  "one_hot_needing_its_gradient"])
def test_the_lookup_layer_computes_what_the_linear_layer_does(kind):
  generator = torch.Generator().manual_seed(1)
  inputs = nn.functional.one_hot(torch.randint(0, 300, (40,), generator=generator), 300).float()
  if kind == "dense":
    inputs = torch.randn(40, 300, generator=generator)
  elif kind == "a_row_of_zeros":
    inputs[3] = 0.0
  elif kind == "a_row_of_two_ones":
    inputs[3, :2] = 1.0
  elif kind == "a_row_summing_to_one_with_a_negative":
    inputs[3, :3] = torch.tensor([1.0, 1.0, -1.0])
  elif kind == "one_hot_needing_its_gradient":
    inputs.requires_grad_(True)
  assert one_hot.is_one_hot(inputs) == kind.startswith("one_hot")
  for theirs, ours in zip(_layer_pass(nn.Linear, inputs), _layer_pass(one_hot.OneHotLinear, inputs),
                          strict=True):
    torch.testing.assert_close(ours, theirs, rtol=1e-5, atol=1e-5)


def test_indices_are_the_columns_of_the_ones():
  columns = torch.tensor([0, 3769, 17, 17, 2048])
  assert torch.equal(one_hot.indices(nn.functional.one_hot(columns, 3770).float()), columns)


@pytest.mark.parametrize("algo", ["ppo", "dqn"])
def test_agents_on_the_states_look_their_first_layers_up_and_act_as_the_library_s(algo, tmp_path):
  args = DeepArgs(algo=algo, observation="state", task="shoot_avoid", num_envs=8)
  env = learn.make_train_env(args)
  ours = agents.make_model(args, env, seed=0)
  theirs = agents.algorithm_class(algo)(agents.policy(args), env, seed=0, device="cpu", verbose=0,
                                        **agents.HYPERPARAMETERS[algo])
  lookups = [m for m in ours.policy.modules() if isinstance(m, one_hot.OneHotLinear)]
  assert len(lookups) == 2  # Actor and critic (PPO), online and target networks (DQN).
  assert ours.policy.state_dict().keys() == theirs.policy.state_dict().keys()
  observations = torch.arange(0, 3770, 29).float().unsqueeze(1)
  if algo == "ppo":
    values = [m.policy.get_distribution(observations).distribution.logits for m in (ours, theirs)]
  else:
    values = [m.policy.q_net(observations) for m in (ours, theirs)]
  torch.testing.assert_close(*values)
  ours.save(tmp_path / "agent")
  loaded = agents.load_model(args, tmp_path / "agent.zip", env)
  assert sum(isinstance(m, one_hot.OneHotLinear) for m in loaded.policy.modules()) == 2


def test_agents_on_the_features_keep_their_layers():
  args = DeepArgs(algo="ppo", observation="features", num_envs=8)
  model = agents.make_model(args, learn.make_train_env(args), seed=0)
  assert not any(isinstance(m, one_hot.OneHotLinear) for m in model.policy.modules())
