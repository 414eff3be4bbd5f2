"""The fast path of the ensemble's and MC dropout's imagined step.

`EnsembleWorldModel.step_heads` and `DropoutWorldModel.step_heads` are the readable
definitions of what a step needs of the members' networks; `heads` here computes the same
function (a test holds them equal to float rounding) in fewer passes over memory, the cost
that dominates these small layers on a CPU:

- every bias rides on a constant hidden unit, as in `wmhri.fast_step`, so no matmul needs
  a bias pass over its output, and the one-hot action carries the first layer's bias;
- the first layers of every member and of all three MLPs run as one matmul;
- the ensemble's second layers run as one batched matmul over the 3E (MLP, member)
  blocks, read in place from the first layer's output;
- MC dropout's first masks are folded into the second layer's weights (mask e scales the
  rows of its copy), so each second layer is one matmul of the B rows against the E masked
  copies side by side, with no (E, B, H) masked copy of its input; the second masks are
  applied as the activations are written member-major, so each third layer, whose weights
  every mask shares, is one matmul.

`step_samples` of either M runs here on row blocks of `BLOCK` rows, each in a core's
cache (one per thread of `wmhri.fast_step`'s pool); the draws of every row are made once,
before the blocks, so the block size does not change what a seed gives.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

import torch

from wmhri.fast_step import fused_weights, one_hot_input
from wmhri.task import N_ACTIONS

if TYPE_CHECKING:
    from wmhri.ensemble import EnsembleWorldModel

BLOCK = 512  # rows per block of the ensemble's step (E x 3 hidden blocks of each row)


class MemberWeights(NamedTuple):
    """The members' three MLPs laid out for inference (`fuse_members`). Hidden blocks are
    `width` = H + 1 units rounded up to a multiple of 16: H units, a constant 1, zeros.
    The MDN's output columns are in `dimension_major` order."""

    width: int
    first: torch.Tensor  # (D + A, G width): G = 3E blocks (ensemble) or 3 (dropout)
    second: torch.Tensor  # (3E, width, width) ensemble; (3, width, width) dropout
    mdn: torch.Tensor  # (E, width, K(1 + 2D)) ensemble; (width, K(1 + 2D)) dropout
    reward: torch.Tensor  # (E, width, 4); (width, 4)
    done: torch.Tensor  # (E, width, 4); (width, 4): column 0, and zero columns that give
    # the matmul the reward's shape (an (N, 1) output takes another MKL path, whose last
    # bit depends on the number of rows)


@torch.no_grad()
def fuse_members(model: EnsembleWorldModel) -> MemberWeights:
    """`MemberWeights` of an ensemble (stacked (E, in, out) weights) or of MC dropout (one
    set of `nn.Linear` weights, which every mask shares): exactly the same functions."""
    from wmhri.dropout import DropoutWorldModel

    shared = isinstance(model, DropoutWorldModel)
    d, h = model.cfg.latent, model.cfg.hidden
    e = 1 if shared else model.cfg.ensemble
    p = -(-(h + 1) // 16) * 16  # a multiple of AVX-512's 16 floats: 144 for H = 128
    nets = (model.mdn, model.reward, model.done)
    device, dtype = model.reward[0].weight.device, model.reward[0].weight.dtype

    def layer(lin, m):  # (in, out) weight and (out,) bias of member m
        if shared:
            return lin.weight.t(), lin.bias
        return lin.weight[m], lin.bias[m, 0]

    first = torch.zeros(d + N_ACTIONS, 3 * e * p, device=device, dtype=dtype)
    second = torch.zeros(3 * e, p, p, device=device, dtype=dtype)
    thirds = []
    for j, net in enumerate(nets):
        third = torch.zeros(e, p, max(_out(net[4]), 4), device=device, dtype=dtype)
        for m in range(e):
            g = j * e + m  # the (MLP, member) block
            w1, b1 = layer(net[0], m)
            first[:, g * p : g * p + h] = w1
            first[d:, g * p : g * p + h] += b1  # exactly one action input is 1
            first[d:, g * p + h] = 1.0  # the constant unit
            w2, b2 = layer(net[2], m)
            second[g, :h, :h], second[g, h, :h], second[g, h, h] = w2, b2, 1.0
            w3, b3 = layer(net[4], m)
            third[m, :h, : w3.shape[1]], third[m, h, : w3.shape[1]] = w3, b3
        thirds.append(third[0] if shared else third)
    thirds[0] = thirds[0][..., dimension_major(model.cfg)]
    return MemberWeights(p, first, second, *thirds)


def dimension_major(cfg) -> torch.Tensor:
    """The MDN head's columns in the order `heads` returns them: the K mixing logits, then
    the means and then the scales each dimension by dimension (column k + j K + c holds
    component c's mean in dimension j), so every member's mean next latent is a sum along
    contiguous memory. `draw(..., order="dk")` reads this layout."""
    k, d = cfg.components, cfg.latent
    by_dim = torch.arange(k * d).view(k, d).t().reshape(-1)  # new column -> old, per block
    return torch.cat([torch.arange(k), k + by_dim, k + k * d + by_dim])


def _out(lin) -> int:
    return lin.out_features if hasattr(lin, "out_features") else lin.weight.shape[-1]


def dropout_masks(model, generator: torch.Generator | None) -> list[torch.Tensor]:
    """The step's 6 masks (E, H), kept units scaled by 1 / (1 - p), drawn in the order of
    `DropoutWorldModel.step_heads` (MDN first and second layer, reward's, done's)."""
    e, p, h = model.cfg.ensemble, model.cfg.dropout, model.cfg.hidden
    keep = [torch.rand((e, 1, h), generator=generator) >= p for _ in range(6)]
    return [k[:, 0].float() / (1 - p) for k in keep]


class MaskedLayers(NamedTuple):
    """One step's dropout masks laid into MC dropout's fused layers (`masked_layers`), made
    once a step and shared by its row blocks."""

    sides: tuple[torch.Tensor, ...]  # 3 x (P, E P): each second layer's E masked copies
    after: tuple[torch.Tensor, ...]  # 3 x (E, 1, P): the masks on each second layer's units


def masked_layers(model, masks: list[torch.Tensor]) -> MaskedLayers:
    """`MaskedLayers` of the 6 masks from `dropout_masks`: mask 2j scales the input rows of
    MLP j's second layer, mask 2j + 1 its output units (the constant unit and the padding
    stay 1), on the fused weights' device and dtype."""
    w = weights(model)
    e, p, h = model.cfg.ensemble, w.width, model.cfg.hidden
    masks = [m.to(w.first.device, w.first.dtype) for m in masks]
    sides, after = [], []
    for j in range(3):
        second = _scaled(w.second[j], masks[2 * j], h)  # (E, P, P)
        sides.append(second.transpose(0, 1).reshape(p, e * p))  # side by side
        unit = torch.ones(e, 1, p, dtype=w.first.dtype, device=w.first.device)
        unit[:, 0, :h] = masks[2 * j + 1]
        after.append(unit)
    return MaskedLayers(tuple(sides), tuple(after))


def weights(model: EnsembleWorldModel) -> MemberWeights:
    """The members' `MemberWeights`, rebuilt only when a parameter has changed."""
    return fused_weights(model, fuse_members)


def heads(
    model: EnsembleWorldModel,
    z: torch.Tensor,
    a: torch.Tensor,
    member: torch.Tensor,
    rows: torch.Tensor,
    masks: MaskedLayers | None,
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
    """`model.step_heads(z, a, member, rows)`, fast (MC dropout: with its step's
    `masked_layers`), the mixture's columns in `dimension_major` order: draw i's member's
    mixture head (N, K(1 + 2D)), every member's mixing logits and means (E, B, K(1 + D)),
    reward logits (E, B, 4), termination logit (E, B)."""
    w = weights(model)
    x = one_hot_input(z, a, model.cfg.latent)
    hidden = torch.mm(x, w.first).relu_()  # (B, G P)
    if masks is None:
        return _ensemble(model, w, hidden, member, rows)
    return _dropout(model, w, hidden, member, rows, masks)


def _ensemble(model, w: MemberWeights, hidden, member, rows):
    b, e, p = len(hidden), model.cfg.ensemble, w.width
    blocks = hidden.view(b, 3 * e, p).transpose(0, 1)  # (3E, B, P), read in place
    h2 = torch.bmm(blocks, w.second).relu_()  # (3E, B, P)
    head = torch.bmm(h2[:e], w.mdn)  # (E, B, K(1 + 2D))
    reward = torch.bmm(h2[e : 2 * e], w.reward)
    done = torch.bmm(h2[2 * e :], w.done)[..., 0]
    cols = model.cfg.components * (1 + model.cfg.latent)
    return head[member, rows], head[..., :cols], reward, done


def _scaled(weight: torch.Tensor, mask: torch.Tensor, h: int) -> torch.Tensor:
    """(E, P, out): the E copies of `weight` (P, out) whose first h input rows mask e
    scales (the constant unit's row and the padding stay as they are)."""
    scale = torch.ones(len(mask), weight.shape[0], 1, dtype=weight.dtype, device=weight.device)
    scale[:, :h, 0] = mask
    return weight * scale


def _dropout(model, w: MemberWeights, hidden, member, rows, masks: MaskedLayers):
    b, e, p = len(hidden), model.cfg.ensemble, w.width
    outs = []
    for j in range(3):
        h2 = torch.mm(hidden[:, j * p : (j + 1) * p], masks.sides[j]).relu_()  # (B, E P)
        # the third layer's mask on the activations, written member-major (E B, P), so
        # the third layer, whose weights every mask shares, is one matmul
        out = torch.empty(e, b, p, dtype=h2.dtype, device=h2.device)
        view = h2.view(b, e, p).transpose(0, 1)
        outs.append(torch.mul(view, masks.after[j], out=out).view(e * b, p))
    cols = model.cfg.components * (1 + model.cfg.latent)
    logits_mu = torch.mm(outs[0], w.mdn[:, :cols]).view(e, b, cols)
    own = outs[0].view(e, b, p)[member, rows]  # (N, P): each draw's own mask's units
    scales = torch.mm(own, w.mdn[:, cols:])  # (N, K D): its own mask only
    drawn = torch.cat([logits_mu[member, rows], scales], -1)
    reward = torch.mm(outs[1], w.reward).view(e, b, w.reward.shape[-1])
    done = torch.mm(outs[2], w.done)[:, 0].view(e, b)
    return drawn, logits_mu, reward, done
