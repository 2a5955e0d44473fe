"""Multi-layer perceptrons for MushroomRL's ``TorchApproximator`` (``network(input_shape, output_shape, **params)``)."""
from __future__ import annotations

from typing import Sequence

import torch
import torch.nn as nn

ACTIVATIONS = {"elu": nn.ELU, "relu": nn.ReLU, "tanh": nn.Tanh}


class MLP(nn.Module):
    """``input -> hidden... -> output``; the last layer's weights are scaled by ``output_gain``."""

    def __init__(self, input_shape, output_shape, hidden: Sequence[int] = (256, 256),
                 activation: str = "elu", output_gain: float = 1.0, squeeze_output: bool = False,
                 **kwargs):
        super().__init__()
        if activation not in ACTIVATIONS:
            raise ValueError(f"activation={activation!r} unknown; allowed: {sorted(ACTIVATIONS)}")
        sizes = [input_shape[-1], *hidden]
        layers: list[nn.Module] = []
        for a, b in zip(sizes[:-1], sizes[1:]):
            layers += [nn.Linear(a, b), ACTIVATIONS[activation]()]
        self.body = nn.Sequential(*layers)
        self.out = nn.Linear(sizes[-1], output_shape[0])
        with torch.no_grad():
            self.out.weight.mul_(output_gain)
            self.out.bias.zero_()
        self.squeeze_output = squeeze_output

    def forward(self, state, action=None):
        x = state.float()
        if action is not None:
            x = torch.cat([x, action.float()], dim=-1)
        y = self.out(self.body(x))
        return torch.squeeze(y, -1) if self.squeeze_output else y
