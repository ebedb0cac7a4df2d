"""The first layer of a network on a one-hot state, as a lookup.

Stable-Baselines3 one-hot encodes a `Discrete` observation (the quantised
states: 319 in shoot, 3770 in shoot_avoid) and multiplies it into the
first `nn.Linear` of each network. ``W x + b`` of a one-hot ``x`` is a
column of ``W`` plus ``b``: `OneHotLinear` looks it up, and its gradient
adds into that column, instead of a product over every input. It keeps
the layer's own parameters, so initialisation, optimiser and saved agent
are the library's and the outputs equal to rounding.
"""

from __future__ import annotations

import torch
from torch import nn


def is_one_hot(inputs: torch.Tensor) -> bool:
  """Whether every row of a 2-D ``inputs`` has a single 1 and zeros elsewhere."""
  if inputs.dim() != 2 or inputs.shape[0] == 0 or inputs.amin() < 0:
    return False
  ones = torch.ones_like(inputs[:, 0])
  return torch.equal(inputs.amax(dim=1), ones) and torch.equal(inputs.sum(dim=1), ones)


def indices(inputs: torch.Tensor) -> torch.Tensor:
  """The column of each row's 1, for one-hot ``inputs``: a product with
  0, 1, 2, ... (exact below 2**24 columns, and ten times faster than argmax
  on the CPU)."""
  if inputs.shape[1] >= 2**24:
    return inputs.argmax(dim=1)
  columns = torch.arange(inputs.shape[1], dtype=inputs.dtype, device=inputs.device)
  return torch.mv(inputs, columns).long()


class OneHotLinear(nn.Linear):
  """An `nn.Linear` that looks one-hot rows up; other inputs, and inputs that
  need their own gradient, are multiplied."""

  @classmethod
  def sharing(cls, linear: nn.Linear) -> OneHotLinear:
    """A lookup layer holding ``linear``'s weight and bias themselves."""
    layer = cls.__new__(cls)
    nn.Module.__init__(layer)
    layer.in_features, layer.out_features = linear.in_features, linear.out_features
    layer.weight, layer.bias = linear.weight, linear.bias
    return layer

  def forward(self, inputs: torch.Tensor) -> torch.Tensor:
    if inputs.requires_grad or not is_one_hot(inputs):
      return super().forward(inputs)
    rows = nn.functional.embedding(indices(inputs), self.weight.T)
    return rows if self.bias is None else rows + self.bias


def look_up_one_hot_inputs(network: nn.Module, n_inputs: int) -> int:
  """Replaces, in place, every `nn.Linear` of ``network`` reading ``n_inputs``
  inputs by a `OneHotLinear` on the same parameters; returns how many."""
  replaced = 0
  for parent in list(network.modules()):
    for name, child in list(parent.named_children()):
      if (type(child) is nn.Linear) and child.in_features == n_inputs:
        setattr(parent, name, OneHotLinear.sharing(child))
        replaced += 1
  return replaced
