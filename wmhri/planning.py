"""Decision-time planning in M: an expectimax lookahead, bootstrapped from C's Q-values.

For latents z, action a and depth d >= 1,

    Q_plan(z, a, d) = mean over K samples z' ~ M(z, a) of [r + gamma (1 - done) V(z', d - 1)]
    V(z, d) = max_a Q_plan(z, a, d) for d > 0;  V(z, 0) = max_a q(z), or 0 without a q.

The tree is expanded breadth-first: one batched step of M per depth level over every
(node, action, sample) row, then the leaves are valued and backed up level by level. A
decision therefore costs (4K)^depth leaf evaluations, and M draws 4K + (4K)^2 + ... +
(4K)^depth rows (1,056 at the default depth 2, K = 8); where M has `step_samples` (the
MLP M, its ensembles and MC dropout, an rnn M through `WithState`) its networks run once
per (node, action) pair, a K-th of the rows, and only the draws run on all of them.
Branches that M ends are still expanded, so that every level stays one rectangular
batch; their values are masked out.

r is M's most likely reward class (`reward="class"`, what imagination pays C), or its
expected reward under the reward head's probabilities (`reward="expected"`). The second
tells apart two branches whose likeliest class is the same but whose odds are not: on the
sequence task M's head can name +5 as the likeliest class of two handover orders after one
showing, at 0.99 for the one shown and less for another, and the class alone then ties
them (README: "Who loses the order"). A temperature near 0 makes each sample the
likeliest component's mean.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

from wmhri.imagination import Dynamics, check_reward_kind, expected_reward
from wmhri.model import Step
from wmhri.runtime import device_of
from wmhri.task import N_ACTIONS

QFunction = Callable[[torch.Tensor], torch.Tensor]  # latents (B, D) -> Q-values (B, 4)


@dataclass(frozen=True)
class PlanConfig:
    """The expectimax lookahead."""

    depth: int = 2  # M steps looked ahead before the leaves take C's values
    samples: int = 8  # K next latents drawn from M per (node, action) branch
    gamma: float = 0.9  # discount, as C's
    temperature: float = 1.0  # M's sampling temperature
    reward: str = "class"  # class: M's likeliest reward class; expected: its mean under M

    def __post_init__(self) -> None:
        if self.depth < 1 or self.samples < 1:
            raise ValueError(f"depth and samples must be >= 1, got {self.depth}, {self.samples}")
        check_reward_kind(self.reward)
        if not math.isfinite(self.temperature) or self.temperature <= 0:
            raise ValueError(f"temperature must be finite and > 0, got {self.temperature}")


@torch.inference_mode()
def expectimax_values(
    model: Dynamics,
    z: torch.Tensor,
    q: QFunction | None,
    cfg: PlanConfig,
    generator: torch.Generator | None = None,
) -> torch.Tensor:
    """Planned action values Q_plan (N, 4) of latents z (N, D); see the module docstring."""
    k = cfg.samples
    levels = []  # each level's (reward, done) per row, the root's first
    nodes = z  # (M, D), M = N (4K)^l at level l
    for _ in range(cfg.depth):
        out, reward = _expand(model, nodes, k, cfg, generator)
        levels.append((reward, out.done))
        nodes = out.z  # (M 4 K, D)
    value = leaf_values(q, nodes)  # (N (4K)^depth,)
    for reward, done in reversed(levels):
        # `where`, not a product with (1 - done): an ended branch's next latent is M's
        # arbitrary guess, and its value, even if infinite, must not leak into the sum.
        target = reward + cfg.gamma * torch.where(done, 0.0, value)  # (M 4 K,)
        q_plan = target.view(-1, N_ACTIONS, k).mean(-1)  # (M, 4)
        value = q_plan.max(-1).values  # (M,)
    return q_plan


def _expand(
    model: Dynamics,
    nodes: torch.Tensor,
    k: int,
    cfg: PlanConfig,
    generator: torch.Generator | None,
) -> tuple[Step, torch.Tensor]:
    """One level: M's step of every (node, action, sample) row (M 4 K: node-major, then
    action, then sample) and each row's reward (M 4 K,). An M with `step_samples` (the MLP
    M, its ensembles and MC dropout, an rnn M through `WithState`) runs its networks once
    per (node, action) pair and draws the K samples from that; any other steps the K
    copies of each pair. Both draw the same numbers, so they plan alike (the contract:
    `wmhri.imagination.SampledDynamics`; MC dropout's masks are per member, not per row,
    so its `reward_probs` keeps it)."""
    pairs = nodes.repeat_interleave(N_ACTIONS, 0)  # (M 4, D)
    acts = torch.arange(N_ACTIONS, device=nodes.device).repeat(len(nodes))  # (M 4,)
    if hasattr(model, "step_samples"):
        out = model.step_samples(pairs, acts, k, cfg.temperature, generator)
        if cfg.reward == "class":
            return out, out.reward
        return out, expected_reward(model, pairs, acts, generator).repeat_interleave(k, 0)
    rows, acts = pairs.repeat_interleave(k, 0), acts.repeat_interleave(k, 0)
    out = model.step(rows, acts, cfg.temperature, generator)
    reward = out.reward if cfg.reward == "class" else expected_reward(model, rows, acts, generator)
    return out, reward


def leaf_values(q: QFunction | None, z: torch.Tensor) -> torch.Tensor:
    """V at the leaves: max_a q(z) (B,), on z's device; zeros without a q."""
    if q is None:
        return z.new_zeros(len(z))
    device = device_of(q) if isinstance(q, nn.Module) else z.device
    return q(z.to(device)).max(-1).values.to(z.device)


def planning_policy(
    model: Dynamics,
    q: QFunction | None,
    cfg: PlanConfig,
    generator: torch.Generator | None = None,
) -> Callable[[np.ndarray], int]:
    """latent (D,) -> the action of highest planned value (ties: the lowest index).

    An `evaluation.Policy`. Each decision draws M's samples from `generator`, so a run of
    decisions is reproducible from the generator's seed.
    """

    def act(x: np.ndarray) -> int:
        z = torch.from_numpy(np.asarray(x, np.float32)[None])  # (1, D)
        return int(expectimax_values(model, z, q, cfg, generator)[0].argmax())

    return act
