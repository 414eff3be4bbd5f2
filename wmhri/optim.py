"""Adam, as torch.optim.Adam computes it, without torch.optim's start-up cost.

The first `torch.optim` optimiser a process builds imports `torch._dynamo` (its methods
are wrapped to keep the compiler out), which takes 1.2 s, longer than importing torch
itself; a 1,000-episode dream trains in about 3 s. This class runs the same update, in the
same order of operations as torch's multi-tensor Adam (no weight decay, no AMSGrad), so
its results are bit-identical to `torch.optim.Adam(params, lr)`; tests/test_optim.py
checks that.
"""

from __future__ import annotations

from collections.abc import Iterable

import torch


class Adam:
    """Adam with torch's defaults: betas (0.9, 0.999), eps 1e-8."""

    def __init__(
        self,
        params: Iterable[torch.nn.Parameter],
        lr: float,
        betas: tuple[float, float] = (0.9, 0.999),
        eps: float = 1e-8,
    ) -> None:
        self.params = [p for p in params if p.requires_grad]
        self.lr, self.betas, self.eps = lr, betas, eps
        self.exp_avg = [torch.zeros_like(p) for p in self.params]
        self.exp_avg_sq = [torch.zeros_like(p) for p in self.params]
        self.steps = [0] * len(self.params)  # per parameter, as torch counts them

    def zero_grad(self) -> None:
        for p in self.params:
            p.grad = None

    @torch.no_grad()
    def step(self) -> None:
        """One update of every parameter that has a gradient (all of them, in our use)."""
        live = [i for i, p in enumerate(self.params) if p.grad is not None]
        if not live:
            return
        params = [self.params[i] for i in live]
        grads = [self.params[i].grad for i in live]
        m = [self.exp_avg[i] for i in live]
        v = [self.exp_avg_sq[i] for i in live]
        beta1, beta2 = self.betas
        for i in live:
            self.steps[i] += 1
        steps = [self.steps[i] for i in live]
        torch._foreach_lerp_(m, grads, 1 - beta1)
        torch._foreach_mul_(v, beta2)
        torch._foreach_addcmul_(v, grads, grads, 1 - beta2)
        denom = torch._foreach_sqrt(v)
        torch._foreach_div_(denom, [(1 - beta2**t) ** 0.5 for t in steps])
        torch._foreach_add_(denom, self.eps)
        torch._foreach_addcdiv_(params, m, denom, [-self.lr / (1 - beta1**t) for t in steps])
