"""The recurrent M's imagined step against the machine's matmul limit, beside the MLP M's
and beside an ensemble of 5 recurrent M's (`--arch rnn --ensemble 5`).

`.venv/bin/python -m bench.rnn`. The models are randomly initialised at the default size
(the cost does not depend on the weights); the limit is the FLOPs of every linear layer
and GRU gate a step runs (all members' for the ensemble, whose step advances every
member's h and runs every member's heads before taking each row's drawn member) at the
rate of a 2048x2048 float32 matmul timed in the same rounds.
"""

from __future__ import annotations

import torch

from bench.ensemble import ROWS, against_limit
from bench.ensemble import flops as linear_flops
from wmhri.model import MDNConfig, WorldModel
from wmhri.rnn import RecurrentEnsemble, RecurrentWorldModel, RNNConfig, StackedGRUCell


def flops(model) -> int:
    """2 x multiply-adds of every linear layer, and of a GRU cell's 3 gates, per row (of
    every member's, stacked)."""
    total = linear_flops(model)
    for m in model.modules():
        if isinstance(m, torch.nn.GRUCell):
            total += 2 * 3 * m.hidden_size * (m.input_size + m.hidden_size)
        elif isinstance(m, StackedGRUCell):
            total += 2 * (m.weight_ih.numel() + m.weight_hh.numel())
    return total


def rnn_vs_limit(rounds: int = 10, members: int = 5) -> dict:
    torch.manual_seed(0)
    mlp, rnn = WorldModel(MDNConfig(latent=4)), RecurrentWorldModel(RNNConfig(latent=4))
    ens = RecurrentEnsemble(RNNConfig(latent=4, members=members))
    gen = torch.Generator().manual_seed(0)
    z, a = torch.randn(ROWS, 4, generator=gen), torch.randint(0, 4, (ROWS,), generator=gen)
    h = torch.randn(ROWS, rnn.memory, generator=gen)
    h_e = torch.randn(ROWS, ens.memory, generator=gen)
    steps = {
        "mlp": (lambda: mlp.step(z, a, 1.0, gen), flops(mlp)),
        "rnn": (lambda: rnn.step(z, a, h, 1.0, gen), flops(rnn)),
        f"rnn_ensemble_{members}": (lambda: ens.step(z, a, h_e, 1.0, gen), flops(ens)),
    }
    return against_limit(steps, rounds)


if __name__ == "__main__":
    import json

    from wmhri.runtime import set_threads

    set_threads()
    print(json.dumps(rnn_vs_limit(), indent=2))
