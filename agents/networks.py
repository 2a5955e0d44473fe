"""Multi-layer perceptrons for MushroomRL's ``TorchApproximator`` (``network(input_shape, output_shape, **params)``)."""
from __future__ import annotations

import functools
from typing import Sequence

import torch
import torch.nn as nn
import torch.nn.functional as F

ACTIVATIONS = {"elu": nn.ELU, "relu": nn.ReLU, "tanh": nn.Tanh}


def _has_mkl_packed_gemm() -> bool:
    try:
        return (torch.backends.mkl.is_available()
                and torch.ops.mkl._mkl_reorder_linear_weight is not None
                and torch.ops.mkl._mkl_linear is not None)
    except (AttributeError, RuntimeError):  # a torch build without MKL's packed GEMM
        return False


MKL_PACKED_GEMM = _has_mkl_packed_gemm()
"""Whether :meth:`MLP.act` can use MKL's packed GEMM (torch's ``mkl::_mkl_linear``)."""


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
        self._acting: tuple[tuple, list] | None = None  # see act()
        self._params: list[torch.Tensor] | None = None

    def forward(self, state, action=None):
        x = state.float()
        if action is not None:
            x = torch.cat([x, action.float()], dim=-1)
        y = self.out(self.body(x))
        return torch.squeeze(y, -1) if self.squeeze_output else y

    def act(self, state: torch.Tensor) -> torch.Tensor:
        """The forward pass of a collection loop (inference mode, state-only networks).

        The same layers as :meth:`forward`, through weights prepared once per parameter version
        and batch size: packed for MKL's packed GEMM where torch has it (x86 builds), else
        transposed and contiguous for ``addmm``. Right after a physics step, with a 64 x 57
        input, the policy pass takes ~150 us packed, ~190 us transposed and ~205 us through
        nn.Linear, which re-reads and packs its weights at every call (measured here). The
        prepared weights are rebuilt whenever a parameter changed (its in-place version
        counter moved), so an optimiser step is never missed. Outputs equal :meth:`forward`
        bit for bit at batches of 11 rows and more here (MKL's small-matrix kernels round
        differently below).
        """
        params = self._parameters_list()
        rows = state.shape[0] if state.dim() == 2 else None
        key = (rows,) + tuple(p._version for p in params) + tuple(p.data_ptr() for p in params)
        if self._acting is None or self._acting[0] != key:
            self._acting = (key, self._acting_layers(rows))
        with torch.inference_mode():
            x = state.float()
            for linear, activation in self._acting[1]:
                x = linear(x)
                if activation is not None:
                    x = activation(x)
        return torch.squeeze(x, -1) if self.squeeze_output else x

    def _acting_layers(self, rows: int | None) -> list:
        """(linear, activation) pairs of :meth:`act` for inputs of ``rows`` rows."""
        activations = [m for m in self.body if not isinstance(m, nn.Linear)] + [None]
        layers = []
        with torch.no_grad():
            for m, activation in zip(self._linears(), activations):
                weight, bias = m.weight.detach(), m.bias.detach()
                if rows is None:  # not a batch of rows: forward's own pass
                    linear = functools.partial(F.linear, weight=weight, bias=bias)
                elif MKL_PACKED_GEMM:
                    packed = torch.ops.mkl._mkl_reorder_linear_weight(weight, rows)
                    linear = functools.partial(torch.ops.mkl._mkl_linear, MKL_W=packed,
                                               ORI_W=weight, B=bias, batch_size=rows)
                else:
                    linear = functools.partial(torch.addmm, bias, mat2=weight.t().contiguous())
                layers.append((linear, activation))
        return layers

    def _parameters_list(self) -> list[torch.Tensor]:
        if self._params is None:
            self._params = [p for m in self._linears() for p in (m.weight, m.bias)]
        return self._params

    def _linears(self) -> list[nn.Linear]:
        return [m for m in self.body if isinstance(m, nn.Linear)] + [self.out]

    def __getstate__(self):  # the acting weights are derived, never saved
        return {**self.__dict__, "_acting": None, "_params": None}

    def __setstate__(self, state):
        state.setdefault("_acting", None)  # networks pickled before act() existed
        state.setdefault("_params", None)
        super().__setstate__(state)
