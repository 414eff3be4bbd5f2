"""The ensemble and MC-dropout Ms' imagined step against the matmul limit, beside the single M's.

`.venv/bin/python -m bench.ensemble` (also part of `make bench`). Both models are randomly
initialised at the default size (the cost does not depend on the weights); the limit is
the FLOPs of every linear layer a step runs (all E members for the ensemble; for MC
dropout, each first layer once and the MDN's scales for one mask, see `flops`) at the
rate of a 2048x2048 float32 matmul timed in the same rounds.
"""

from __future__ import annotations

import torch

from bench.__main__ import MATMUL, best_of
from wmhri.dropout import DropoutWorldModel
from wmhri.ensemble import EnsembleWorldModel, StackedLinear
from wmhri.model import MDNConfig, WorldModel

ROWS = 4096  # rows per imagined step (Dyna takes 256; dream training 32 x many)


def flops(model) -> int:
    """2 x multiply-adds of every linear layer one step runs, per row. MC dropout
    (`DropoutWorldModel.step_heads`) runs each MLP's first layer once, its other layers once
    per mask, except the MDN's scales, which it runs for the row's own mask only."""
    if isinstance(model, DropoutWorldModel):
        e, cfg = model.cfg.ensemble, model.cfg
        scales = cfg.components * cfg.latent
        total = 0
        for net in (model.mdn, model.reward, model.done):
            first, second, third = net[0], net[2], net[4]
            total += first.in_features * first.out_features
            total += e * second.in_features * second.out_features
            total += e * third.in_features * third.out_features
        total -= (e - 1) * model.mdn[4].in_features * scales
        return 2 * total
    total = 0
    for m in model.modules():
        if isinstance(m, torch.nn.Linear):
            total += 2 * m.in_features * m.out_features
        elif isinstance(m, StackedLinear):
            total += 2 * m.weight.numel()
    return total


def against_limit(steps: dict, rounds: int) -> dict:
    """Imagined steps/s of each `steps` entry (name -> (step function over ROWS rows, FLOPs
    per row)) and its share of the matmul limit, timed side by side: every case once per
    round, the best of each."""
    x, y = torch.randn(MATMUL, MATMUL), torch.randn(MATMUL, MATMUL)
    cases = {"matmul": lambda: torch.matmul(x, y)} | {k: fn for k, (fn, _) in steps.items()}
    for fn in cases.values():  # warm-up
        fn()
    best = dict.fromkeys(cases, float("inf"))
    for _ in range(rounds):
        for key, fn in cases.items():
            best[key] = min(best[key], best_of(fn, 1))
    peak = 2 * MATMUL**3 / best["matmul"]
    out = {"rows": ROWS, "matmul_gflops": peak / 1e9}
    for name, (_, per_row) in steps.items():
        rate = ROWS / best[name]
        out[name] = {
            "steps_per_s": rate,
            "flops_per_step": per_row,
            "fraction_of_limit": rate / (peak / per_row),
        }
    return out


def ensemble_vs_limit(members: int = 5, rounds: int = 10) -> dict:
    torch.manual_seed(0)
    models = {
        "single": WorldModel(MDNConfig(latent=4)),
        f"ensemble_{members}": EnsembleWorldModel(MDNConfig(latent=4, ensemble=members)),
        f"dropout_{members}": DropoutWorldModel(
            MDNConfig(latent=4, ensemble=members, uncertainty="dropout")
        ),
    }
    gen = torch.Generator().manual_seed(0)
    z, a = torch.randn(ROWS, 4, generator=gen), torch.randint(0, 4, (ROWS,), generator=gen)
    steps = {k: ((lambda m=m: m.step(z, a, 1.0, gen)), flops(m)) for k, m in models.items()}
    return against_limit(steps, rounds)


if __name__ == "__main__":
    import json

    from wmhri.runtime import set_threads

    set_threads()
    print(json.dumps(ensemble_vs_limit(), indent=2))
