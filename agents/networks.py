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
        self._acting: tuple[tuple[int, ...], list] | None = None  # see act()

    def forward(self, state, action=None):
        x = state.float()
        if action is not None:
            x = torch.cat([x, action.float()], dim=-1)
        y = self.out(self.body(x))
        return torch.squeeze(y, -1) if self.squeeze_output else y

    def act(self, state: torch.Tensor) -> torch.Tensor:
        """The forward pass of a collection loop (inference mode, state-only networks).

        The same layers as :meth:`forward`, but each weight is used through a transposed,
        contiguous copy: MKL's GEMM on the (in, out) layout runs ~1.7x faster right after a
        physics step than nn.Linear's (out, in) one, which re-reads and packs its weights then
        (measured: 112 vs 186 us warm, penalties 74 vs 202 us after a step, 64 x 57 input). The
        copies are rebuilt whenever a parameter changed (its in-place version counter moved), so
        an optimiser step is never missed. Outputs equal :meth:`forward` bit for bit at batches
        of 11 rows and more here (MKL's small-matrix kernels round differently below).
        """
        params = [p for m in self._linears() for p in (m.weight, m.bias)]
        key = tuple(p._version for p in params) + tuple(p.data_ptr() for p in params)
        if self._acting is None or self._acting[0] != key:
            activations = [m for m in self.body if not isinstance(m, nn.Linear)] + [None]
            with torch.no_grad():
                layers = [(m.weight.detach().t().contiguous(), m.bias.detach(), activation)
                          for m, activation in zip(self._linears(), activations)]
            self._acting = (key, layers)
        with torch.inference_mode():
            x = state.float()
            for weight_t, bias, activation in self._acting[1]:
                x = torch.addmm(bias, x, weight_t)
                if activation is not None:
                    x = activation(x)
        return torch.squeeze(x, -1) if self.squeeze_output else x

    def _linears(self) -> list[nn.Linear]:
        return [m for m in self.body if isinstance(m, nn.Linear)] + [self.out]

    def __getstate__(self):
        return {**self.__dict__, "_acting": None}  # the acting copies are derived, never saved

    def __setstate__(self, state):
        state.setdefault("_acting", None)  # networks pickled before act() existed
        super().__setstate__(state)
