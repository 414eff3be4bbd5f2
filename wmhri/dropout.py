"""An MC-dropout M: one world model whose disagreement comes from dropout masks.

The alternative to the ensemble that the paper's authors used in their follow-up (Gal and
Ghahramani's Monte-Carlo dropout). One set of weights, the MDN of `wmhri/model.py` with
dropout after every hidden layer, is trained once on all the transitions (no bootstrap).
To measure what it does not know, each imagined step draws `cfg.ensemble` masks per hidden
layer, that many sub-networks, and runs them all on the batch in one matmul per layer;
their spread is the disagreement. It subclasses the ensemble for everything downstream of
the members' raw outputs (`step`, the loss, calibration), so the gate, the audit and the
planner serve both, and costs one M to train where the ensemble costs E.
"""

from __future__ import annotations

import torch
from torch import nn
from torch.nn import functional as F

from wmhri import fast_members
from wmhri.ensemble import EnsembleWorldModel
from wmhri.model import MDNConfig, Mixture, mlp, split_mixture
from wmhri.task import N_ACTIONS, REWARD_VALUES


def through(net: nn.Sequential, x: torch.Tensor, masks: list[torch.Tensor] | None, p: float):
    """`net` on x, each hidden activation multiplied by its mask in `masks` (one per ReLU,
    already scaled by 1 / (1 - p)), or without masks dropped at rate p unit by unit."""
    hidden = 0
    for layer in net:
        x = layer(x)
        if isinstance(layer, nn.ReLU):
            x = x * masks[hidden] if masks is not None else F.dropout(x, p, training=p > 0)
            hidden += 1
    return x


class DropoutWorldModel(EnsembleWorldModel):
    """One MDN world model with dropout; its members are `cfg.ensemble` dropout masks."""

    def __init__(self, cfg: MDNConfig) -> None:
        nn.Module.__init__(self)
        if cfg.ensemble < 2:
            raise ValueError("MC dropout needs at least 2 masks per step (ensemble >= 2)")
        if not 0.0 < cfg.dropout < 1.0:
            raise ValueError(f"dropout must be in (0, 1), got {cfg.dropout}")
        self.cfg = cfg
        inp, k, d = cfg.latent + N_ACTIONS, cfg.components, cfg.latent
        self.mdn = mlp(inp, cfg.hidden, k * (1 + 2 * d))
        self.reward = mlp(inp, cfg.hidden, len(REWARD_VALUES))
        self.done = mlp(inp, cfg.hidden, 1)

    def forward(
        self, z: torch.Tensor, a: torch.Tensor
    ) -> tuple[Mixture, torch.Tensor, torch.Tensor]:
        """What the loss sees: in training, dropout unit by unit (a fresh mask per row, from
        torch's seeded global generator, as V's posterior noise is); in eval mode the mean
        network (no units dropped, the weights already scaled), so held-out losses and
        keeping the best epoch are deterministic. Shapes as `EnsembleWorldModel.forward`,
        with E the first axis of the input (1 from `member_data`'s one column)."""
        x = self._input(z, a)
        p = self.cfg.dropout if self.training else 0.0
        heads = [through(net, x, None, p) for net in (self.mdn, self.reward, self.done)]
        return split_mixture(heads[0], self.cfg), heads[1], heads[2].squeeze(-1)

    def raw(
        self, x: torch.Tensor, generator: torch.Generator | None = None
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """The E sub-networks' raw outputs for x (E, B, D + A): member e keeps the same
        units for every row (mask e of each hidden layer, drawn afresh on every call from
        `generator` on the CPU, or without one from torch's seeded global generator, as
        the ensemble's `step` draws its members)."""
        e, p, h = x.shape[0], self.cfg.dropout, self.cfg.hidden
        out = []
        for net in (self.mdn, self.reward, self.done):
            keep = [torch.rand((e, 1, h), generator=generator) >= p for _ in range(2)]
            masks = [m.to(x.device, x.dtype) / (1 - p) for m in keep]  # (E, 1, H)
            out.append(through(net, x, masks, p))
        return out[0], out[1], out[2].squeeze(-1)

    def step_masks(self, generator: torch.Generator | None) -> fast_members.MaskedLayers:
        """The step's masks, drawn as `step_heads` draws them, laid into the fused layers
        once for all of the step's row blocks (`fast_members.heads`)."""
        return fast_members.masked_layers(self, fast_members.dropout_masks(self, generator))

    def step_heads(
        self,
        z: torch.Tensor,
        a: torch.Tensor,
        member: torch.Tensor,
        rows: torch.Tensor,
        generator: torch.Generator | None = None,
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
        """`EnsembleWorldModel.step_heads` (`raw`'s masks, drawn in its order) in fewer
        FLOPs, for `step`: the first layer runs once on the B rows (every sub-network
        shares its weights and input; masks come after the ReLU), and the MDN's scales
        only for each row's own mask, as only its draw reads them. On the CPU it equals
        slicing `raw` bit for bit from 3 rows up; at 1-2 rows MKL takes another path and
        the last bit may differ (tests/test_dropout.py)."""
        e, p, h, k = self.cfg.ensemble, self.cfg.dropout, self.cfg.hidden, self.cfg.components
        keep = [torch.rand((e, 1, h), generator=generator) >= p for _ in range(6)]
        masks = [m.to(z.device, z.dtype) / (1 - p) for m in keep]  # (E, 1, H) each
        x = self._input(z, a)[0]  # (B, D + A): every member's input is the same
        outs = []
        for j, net in enumerate((self.mdn, self.reward, self.done)):
            first, second, third = net[0], net[2], net[4]
            hidden = torch.relu(F.linear(x, first.weight, first.bias))  # (B, H)
            hidden = hidden * masks[2 * j]  # (E, B, H): each mask's sub-network
            hidden = torch.relu_(F.linear(hidden, second.weight, second.bias)) * masks[2 * j + 1]
            outs.append((hidden, third))
        (hidden, third), cols = outs[0], k * (1 + self.cfg.latent)  # logits and means
        logits_mu = F.linear(hidden, third.weight[:cols], third.bias[:cols])  # (E, B, cols)
        scales = F.linear(hidden[member, rows], third.weight[cols:], third.bias[cols:])
        drawn = torch.cat([logits_mu[member, rows], scales], -1)  # (B, K(1 + 2D))
        reward_logits, done_logit = (layer(hid) for hid, layer in outs[1:])
        return drawn, logits_mu, reward_logits, done_logit.squeeze(-1)
