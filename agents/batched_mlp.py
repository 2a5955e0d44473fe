"""``n`` independent ReLU MLPs as one batched network, with its backward pass written out.

FastSAC (:mod:`agents.fast_sac`) keeps its twin critics in one :class:`BatchedMLP` and its actor's
mean and log-std networks in another: weights ``(n, in, out)`` and ``torch.baddbmm``, so one
call evaluates all members, and since they share no parameters this equals ``n`` separate
networks. :meth:`BatchedMLP.gradients` is the backward pass of a training step written out
(matrix products and the ReLU's mask, no autograd graph; tests check it against autograd), and
with :meth:`BatchedMLP.set_bf16` the hidden layers run on bfloat16 copies of the fp32 weights.
"""
from __future__ import annotations

import math

import torch
import torch.nn as nn


class BatchedMLP(nn.Module):
    """``n`` independent ReLU MLPs evaluated as one: input (B, in) or (n, B, in) -> (n, B, out).

    The parameters are fp32 masters. With :meth:`set_bf16`, the hidden layers run on bfloat16
    copies of them (refreshed by :meth:`refresh` after every optimiser step), so the matrix
    products use the CPU's bf16 units without a cast per call; the last layer always runs in fp32
    on its master weights. :meth:`forward_cached` and :meth:`backward` are the forward and the
    written-out backward pass of a training step; the gradients land on the fp32 masters.
    """

    def __init__(self, n: int, sizes: list[int]):
        super().__init__()
        self.n = n
        self.weights = nn.ParameterList()
        self.biases = nn.ParameterList()
        for a, b in zip(sizes[:-1], sizes[1:]):
            w = torch.empty(n, a, b)
            for i in range(n):  # nn.Linear's default initialisation, per member
                nn.init.kaiming_uniform_(w[i].T, a=math.sqrt(5))
            bound = 1 / math.sqrt(a)
            self.weights.append(nn.Parameter(w))
            self.biases.append(nn.Parameter(torch.empty(n, 1, b).uniform_(-bound, bound)))
        self.bf16 = False
        self._shadow: list[tuple[torch.Tensor, torch.Tensor]] = []

    def set_bf16(self, enabled: bool) -> None:
        self.bf16 = bool(enabled)
        self.__dict__.pop("_infer_layers", None)
        self.refresh()

    def refresh(self) -> None:
        """Copy the hidden layers' fp32 masters into their bf16 shadows."""
        if not self.bf16:
            self._shadow = []
            return
        masters = [t for w, b in zip(self.weights[:-1], self.biases[:-1]) for t in (w, b)]
        with torch.no_grad():
            if not self._shadow:
                self._shadow = [(w.to(torch.bfloat16), b.to(torch.bfloat16))
                                for w, b in zip(self.weights[:-1], self.biases[:-1])]
            else:
                for shadow, master in zip((t for pair in self._shadow for t in pair), masters):
                    shadow.copy_(master)

    def _hidden(self) -> list[tuple[torch.Tensor, torch.Tensor]]:
        return self._shadow if self.bf16 else list(zip(self.weights[:-1], self.biases[:-1]))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """The networks' output (differentiable by autograd in fp32; training steps use
        :meth:`forward_cached` and :meth:`backward` instead)."""
        return self.forward_cached(x)[0]

    def infer(self, x: torch.Tensor) -> torch.Tensor:
        """:meth:`forward` without ``nn.Module``'s call machinery or the cached layer inputs:
        the same ops, so the same bits (for the single rows an agent acts on; call it under
        ``torch.no_grad``)."""
        layers = self.__dict__.get("_infer_layers")
        if layers is None:  # the parameter and shadow objects, updated in place
            layers = self.__dict__["_infer_layers"] = (
                self._hidden(), (self.weights[-1], self.biases[-1]))
        hidden, (w_out, b_out) = layers
        x = x.unsqueeze(0).expand(self.n, -1, -1)
        if self.bf16:
            x = x.to(torch.bfloat16)
        for w, b in hidden:
            x = torch.relu_(torch.baddbmm(b, x, w))
        return torch.baddbmm(b_out, x.float() if self.bf16 else x, w_out)

    def __getstate__(self):  # the inference layers are derived, never saved
        state = dict(self.__dict__)
        state.pop("_infer_layers", None)
        return state

    def forward_cached(self, x: torch.Tensor) -> tuple[torch.Tensor, list[torch.Tensor]]:
        """Output and the input of every layer (what :meth:`backward` needs)."""
        if x.dim() == 2:
            x = x.unsqueeze(0).expand(self.n, -1, -1)
        if self.bf16:
            x = x.to(torch.bfloat16)
        inputs = []
        for w, b in self._hidden():
            inputs.append(x)
            x = torch.relu_(torch.baddbmm(b, x, w))
        x = x.float() if self.bf16 else x
        inputs.append(x)
        return torch.baddbmm(self.biases[-1], x, self.weights[-1]), inputs  # fp32 last layer

    def backward(self, inputs: list[torch.Tensor], grad_out: torch.Tensor,
                 weight_grads: bool = True, input_columns: slice | None = None
                 ) -> torch.Tensor | None:
        """Backpropagate ``grad_out`` (n, B, out) through the layers whose ``inputs``
        :meth:`forward_cached` returned: with ``weight_grads`` set the fp32 masters' ``.grad``;
        with ``input_columns`` return the gradient in those input columns, summed over the
        members (B, cols)."""
        grads, g_input = self.gradients(inputs, grad_out, weight_grads, input_columns)
        if grads is not None:
            self.set_grads(grads)
        return g_input

    def gradients(self, inputs: list[torch.Tensor], grad_out: torch.Tensor,
                  weight_grads: bool = True, input_columns: slice | None = None):
        """:meth:`backward` without side effects: the fp32 (weight, bias) gradient of every
        layer (or None) and the input-column gradient (or None)."""
        weights = [w for w, _ in self._hidden()] + [self.weights[-1]]
        grads: list[tuple[torch.Tensor, torch.Tensor]] = []
        grad = grad_out
        for layer in range(len(weights) - 1, -1, -1):
            x = inputs[layer]
            if grad.dtype != x.dtype:
                grad = grad.to(x.dtype)  # from the fp32 last layer into the bf16 hidden layers
            if weight_grads:
                grads.append((torch.bmm(x.transpose(1, 2), grad).float(),  # a no-op in fp32
                              grad.sum(dim=1, keepdim=True).float()))
            if layer == 0:
                break
            grad = torch.bmm(grad, weights[layer].transpose(1, 2))  # d input of this layer
            grad = torch.ops.aten.threshold_backward(grad, x, 0.0)  # x: the ReLU's output
        g_input = None
        if input_columns is not None:
            w = weights[0][:, input_columns, :]
            g_input = torch.bmm(grad, w.transpose(1, 2)).float().sum(dim=0)
        return (grads[::-1] if weight_grads else None), g_input

    def set_grads(self, grads: list[tuple[torch.Tensor, torch.Tensor]]) -> None:
        """Write :meth:`gradients`' output into the fp32 masters' ``.grad``."""
        for w, b, (g_w, g_b) in zip(self.weights, self.biases, grads):
            w.grad, b.grad = g_w, g_b
