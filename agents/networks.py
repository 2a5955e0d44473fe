"""Multi-layer perceptrons for MushroomRL's ``TorchApproximator`` (``network(input_shape, output_shape, **params)``)."""
from __future__ import annotations

from typing import List, Optional, Sequence

import torch
import torch.nn as nn
import torch.nn.functional as F

ACTIVATIONS = {"elu": nn.ELU, "relu": nn.ReLU, "tanh": nn.Tanh}


def _nn_op(name: str, public):
    """The aten op ``torch._C._nn.<name>`` (private) where this torch has it, else ``public``,
    the public function that calls it: the op itself skips the function's Python wrapper, a
    measurable part of a single-row pass (docs/performance.md)."""
    return getattr(getattr(torch._C, "_nn", None), name, None) or public


_ACTIVATION_OPS = {"elu": _nn_op("elu", F.elu), "relu": torch.relu, "tanh": torch.tanh}
"""The aten op each activation module calls (nn.ELU: ``F.elu`` with alpha 1, that is
``torch._C._nn.elu``; nn.ReLU: ``torch.relu``; nn.Tanh: ``torch.tanh``)."""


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
        self._activation = activation
        self._acting: tuple[tuple, list, list] | None = None  # see act()

    def forward(self, state, action=None):
        x = state.float()
        if action is not None:
            x = torch.cat([x, action.float()], dim=-1)
        y = self.out(self.body(x))
        return torch.squeeze(y, -1) if self.squeeze_output else y

    def infer(self, state: torch.Tensor) -> torch.Tensor:
        """:meth:`forward` for inference on a state batch, without ``nn.Module``'s call
        machinery: the same aten ops (``linear``, the activation) on the same parameters, so
        the same bits (tested); for the single rows the navigation level passes every step."""
        layers = self.__dict__.get("_infer_layers")
        if layers is None:  # the parameter objects themselves: updates in place, or through
            # ``.data`` (MushroomRL's set_weights), are seen; a copy or unpickling rebuilds it
            layers = self.__dict__["_infer_layers"] = [(m.weight, m.bias)
                                                       for m in self._linears()]
        activation = _ACTIVATION_OPS[self._activation]
        with torch.no_grad():
            x = state.float()
            for w, b in layers[:-1]:
                x = activation(F.linear(x, w, b))
            x = F.linear(x, *layers[-1])
        return torch.squeeze(x, -1) if self.squeeze_output else x

    def act(self, state: torch.Tensor, noise_log_std: torch.Tensor | None = None) -> torch.Tensor:
        """The forward pass of a collection loop (inference mode, state-only networks); with
        ``noise_log_std``, the output plus ``exp(noise_log_std) * N(0, 1)`` noise drawn from
        torch's generator (a Gaussian policy's sample, ``mu + sigma * randn_like(mu)``).

        The same layers as :meth:`forward` (:func:`_acting_pass`: the same aten ops, so the same
        bits, with less of the Python around each op than ``nn.Module``'s calls). A
        batch of rows goes through transposed, contiguous copies of the weights: MKL's GEMM on
        the (in, out) layout runs faster right after a physics step than nn.Linear's (out, in)
        one, which re-reads and packs its weights then (measurements: docs/performance.md). The copies are
        rebuilt whenever a parameter changed (its in-place version counter moved), so an
        optimiser step is never missed. A batch's outputs equal :meth:`forward`'s within float
        rounding: the GEMM on the other layout may round differently, depending on the CPU
        (docs/performance.md); a single unbatched state goes through forward's own pass, bit for
        bit.
        """
        linears = self._linears()
        params = [p for m in linears for p in (m.weight, m.bias)]
        key = tuple(p._version for p in params) + tuple(p.data_ptr() for p in params)
        if self._acting is None or self._acting[0] != key:
            with torch.no_grad():
                self._acting = (key, [m.weight.detach().t().contiguous() for m in linears],
                                [m.bias.detach() for m in linears])
        with torch.inference_mode():
            if state.dim() == 2:
                x = _acting_pass(state.float(), self._acting[1], self._acting[2],
                                 self._activation, noise_log_std)
            else:  # one unbatched state: forward's own pass
                x = self.forward(state)
                if noise_log_std is not None:
                    x = x + torch.exp(noise_log_std) * torch.randn_like(x)
        return torch.squeeze(x, -1) if self.squeeze_output else x

    def _linears(self) -> list[nn.Linear]:
        return [m for m in self.body if isinstance(m, nn.Linear)] + [self.out]

    def __getstate__(self):  # the acting weights are derived, never saved
        state = {**self.__dict__, "_acting": None}
        state.pop("_infer_layers", None)
        return state

    def __setstate__(self, state):
        state.setdefault("_acting", None)  # networks pickled before act() existed
        if "_activation" not in state:  # ... or before it was recorded: read off the layers
            kind = next(type(m) for m in state["_modules"]["body"] if not isinstance(m, nn.Linear))
            state["_activation"] = next(k for k, v in ACTIVATIONS.items() if v is kind)
        super().__setstate__(state)


def _acting_pass(x: torch.Tensor, weights: List[torch.Tensor], biases: List[torch.Tensor],
                 activation: str, noise_log_std: Optional[torch.Tensor]) -> torch.Tensor:
    """MLP.act's pass: ``b + x @ W`` through (in, out) weights, the activation after all but
    the last layer, then Gaussian noise if ``noise_log_std`` is given. ``mm`` then ``add``, as
    this pass has always computed it: a fused ``addmm`` rounds otherwise on a few rows, which
    would change trainings' results."""
    activation_op = _ACTIVATION_OPS[activation]
    n = len(weights)
    for i in range(n):
        x = biases[i] + torch.mm(x, weights[i])
        if i < n - 1:
            x = activation_op(x)
    if noise_log_std is not None:
        x = x + torch.exp(noise_log_std) * torch.randn_like(x)
    return x
