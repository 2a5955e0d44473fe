"""FastSAC's optimiser steps: Adam's step as one call of its fused kernel, and an optimiser
pointed at the parameters of a loaded agent.

Both act on ordinary ``torch.optim.Adam`` optimisers (``fused=True``, one parameter group), whose
state MushroomRL saves and loads with the agent.
"""
from __future__ import annotations

import torch
from torch.optim.adam import adam


def adam_step(optimizer: torch.optim.Adam) -> None:
    """``optimizer.step()`` for a one-group, fused, plain Adam: torch's functional Adam
    (``torch.optim.adam.adam``, which ``Adam.step`` calls) on the optimiser's own state, so the
    same fused kernel with the same arguments, without ``Optimizer.step``'s per-call bookkeeping
    (hooks, the state lists rebuilt at every step). Its first step, which creates the state, is
    the optimiser's own."""
    group = optimizer.param_groups[0]
    params = group["params"]
    plain = len(optimizer.param_groups) == 1 and group.get("fused") and not (
        group["amsgrad"] or group["maximize"] or group.get("decoupled_weight_decay"))
    if not (plain and optimizer.state):
        optimizer.step()
        return
    states = [optimizer.state[p] for p in params]
    beta1, beta2 = group["betas"]
    adam(params, [p.grad for p in params], [st["exp_avg"] for st in states],
         [st["exp_avg_sq"] for st in states], [], [st["step"] for st in states], fused=True,
         amsgrad=False, lr=group["lr"], beta1=beta1, beta2=beta2,
         weight_decay=group["weight_decay"], eps=group["eps"], maximize=False)


def rebind(optimizer: torch.optim.Optimizer, params: list[torch.Tensor]) -> None:
    """Make a one-group optimiser update ``params``, carrying each old parameter's state over
    to the new one in the same position."""
    group = optimizer.param_groups[0]
    old = group["params"]
    if len(optimizer.param_groups) != 1 or len(old) != len(params):
        raise ValueError(f"cannot rebind an optimiser of {len(old)} parameters to {len(params)}")
    state = {new: optimizer.state[p] for p, new in zip(old, params) if p in optimizer.state}
    group["params"] = params
    optimizer.state.clear()
    optimizer.state.update(state)
