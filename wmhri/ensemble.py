"""An ensemble M: E world models with stacked weights, and how much they disagree.

Each member is the MDN of `wmhri/model.py` (mixture over next latents, reward classes,
termination) trained on its own bootstrap resample of the transitions (or, with
`MDNConfig.resample` "none", on all of them), from its own initialisation. Every layer of
every member runs as one batched matmul (`torch.baddbmm` over stacked (E, in, out)
weights), never a Python loop over members.

`step` samples each row's next latent, reward and end from one member drawn at random
per row (as PETS and MBPO do) and returns the members' disagreement beside it: the
spread of their predicted next-latent means, and of their reward-class and termination
probabilities. Where the data were thick the members agree; where M is guessing they
do not, and imagination can be told to stop there (gated Dyna).
"""

from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

import numpy as np
import torch
from torch import nn
from torch.nn import functional as F

from wmhri import fast_members
from wmhri.fast_step import draw, run_blocks
from wmhri.model import (
    LOG_2PI,
    RESAMPLES,
    REWARDS,
    MDNConfig,
    Mixture,
    reward_class,
    split_mixture,
)
from wmhri.task import N_ACTIONS, REWARD_VALUES
from wmhri.training import Batch


class EnsembleStep(NamedTuple):
    z: torch.Tensor  # (B, D) next latent, from the row's drawn member
    reward: torch.Tensor  # (B,) float
    done: torch.Tensor  # (B,) bool
    latent_spread: torch.Tensor  # (B,) RMS over dims of the members' next-latent-mean std
    # (the means use the untempered mixture weights: the spread does not depend on tau)
    reward_spread: torch.Tensor  # (B,) largest std over members of a reward / end probability


class StackedLinear(nn.Module):
    """E independent linear layers, applied to (E, B, in) in one batched matmul."""

    def __init__(self, members: int, inp: int, out: int) -> None:
        super().__init__()
        bound = 1 / math.sqrt(inp)  # nn.Linear's default initialisation, per member
        self.weight = nn.Parameter(torch.empty(members, inp, out).uniform_(-bound, bound))
        self.bias = nn.Parameter(torch.empty(members, 1, out).uniform_(-bound, bound))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.baddbmm(self.bias, x, self.weight)  # (E, B, out)


def _spread(x: torch.Tensor) -> torch.Tensor:
    """The variance over members (axis 0) of x, dividing by E (two passes: on these small
    axes several times faster than `torch.var`)."""
    return (x - x.mean(0)).square_().mean(0)


def stacked_mlp(members: int, inp: int, hidden: int, out: int) -> nn.Sequential:
    return nn.Sequential(
        StackedLinear(members, inp, hidden),
        nn.ReLU(),
        StackedLinear(members, hidden, hidden),
        nn.ReLU(),
        StackedLinear(members, hidden, out),
    )


class EnsembleWorldModel(nn.Module):
    """`cfg.ensemble` MDN world models in stacked weights."""

    def __init__(self, cfg: MDNConfig) -> None:
        super().__init__()
        if cfg.ensemble < 2:
            raise ValueError("an ensemble needs at least 2 members")
        self.cfg = cfg
        e, inp, k, d = cfg.ensemble, cfg.latent + N_ACTIONS, cfg.components, cfg.latent
        self.mdn = stacked_mlp(e, inp, cfg.hidden, k * (1 + 2 * d))
        self.reward = stacked_mlp(e, inp, cfg.hidden, len(REWARD_VALUES))
        self.done = stacked_mlp(e, inp, cfg.hidden, 1)

    def _input(self, z: torch.Tensor, a: torch.Tensor) -> torch.Tensor:
        """(E, B, D + A) from z (E, B, D) or (B, D) and a (E, B) or (B,)."""
        x = torch.cat([z, F.one_hot(a.long(), N_ACTIONS).to(z.dtype)], dim=-1)
        return x if x.dim() == 3 else x.expand(self.cfg.ensemble, *x.shape)

    def forward(
        self, z: torch.Tensor, a: torch.Tensor
    ) -> tuple[Mixture, torch.Tensor, torch.Tensor]:
        """Every member's mixture (logits (E, B, K), mu and log_sigma (E, B, K, D)),
        reward-class logits (E, B, 4) and termination logit (E, B)."""
        return self.members(z, a)

    def step(
        self,
        z: torch.Tensor,
        a: torch.Tensor,
        temperature: float = 1.0,
        generator: torch.Generator | None = None,
    ) -> EnsembleStep:
        """One imagined transition for a batch, z (B, D), a (B,), with the disagreement.

        Each row's member, its component (inverse CDF of one uniform) and its noise are
        drawn first, on the CPU, so a seed gives the same draws on any device.
        """
        return self.step_samples(z, a, 1, temperature, generator)

    @torch.inference_mode()
    def step_samples(
        self,
        z: torch.Tensor,
        a: torch.Tensor,
        samples: int,
        temperature: float = 1.0,
        generator: torch.Generator | None = None,
    ) -> EnsembleStep:
        """`step` of every row repeated `samples` times (`repeat_interleave` order: the
        planner's K draws of a branch), the members run once per distinct row: each copy
        draws its own member, component and noise, as `step` of the repeated rows would,
        and shares its row's disagreement (tests/test_planning.py).

        Every draw is made first, on the CPU, so a seed gives the same draws on any device
        and any block size; the members' networks then run by `wmhri.fast_members`, on
        blocks of rows on the CPU (one step at a time: `samples` 1)."""
        b, n = len(z), len(z) * samples
        member, u, noise = self._draws(n, temperature, generator, z.dtype)
        masks = self.step_masks(generator)
        device = self.reward[0].weight.device
        member, u, noise, zd, ad = (t.to(device) for t in (member, u, noise, z, a))
        if samples > 1 or n <= fast_members.BLOCK or device.type != "cpu":
            pair = torch.arange(b, device=device).repeat_interleave(samples)  # each copy's row
            out = self._step_block(zd, ad, member, pair, u, noise, temperature, masks)
        else:
            fast_members.weights(self)  # built once, before the threads read them

            def block(i: int) -> EnsembleStep:
                rows = slice(i, i + fast_members.BLOCK)
                with torch.inference_mode():  # inference mode is per thread
                    pair = torch.arange(len(zd[rows]), device=device)
                    part = (zd[rows], ad[rows], member[rows], pair, u[rows], noise[rows])
                    return self._step_block(*part, temperature, masks)

            parts = run_blocks(block, b, fast_members.BLOCK)
            out = EnsembleStep(*(torch.cat(t) for t in zip(*parts, strict=True)))
        return EnsembleStep(*(t.to(z.device) for t in out))

    @torch.inference_mode()
    def reference_step_samples(
        self,
        z: torch.Tensor,
        a: torch.Tensor,
        samples: int,
        temperature: float = 1.0,
        generator: torch.Generator | None = None,
    ) -> EnsembleStep:
        """The readable definition of `step_samples` (the same draws, in the same order;
        every member's raw heads by `step_heads`, no fused weights or blocks): the tests
        hold the fast step equal to it, to float rounding."""
        b, d, e, k = len(z), self.cfg.latent, self.cfg.ensemble, self.cfg.components
        member, u, noise = self._draws(b * samples, temperature, generator, z.dtype)
        device, back = self.reward[0].weight.device, z.device
        member, u, noise, z, a = (t.to(device) for t in (member, u, noise, z, a))
        pair = torch.arange(b, device=device).repeat_interleave(samples)
        drawn, logits_mu, reward_logits, done_logit = self.step_heads(z, a, member, pair, generator)
        z_next = draw(drawn, u, noise, temperature, self.cfg)
        pi = torch.softmax(logits_mu[..., :k], -1).unsqueeze(-1)  # (E, B, K, 1)
        mean = (pi * logits_mu[..., k:].reshape(e, b, k, d)).sum(-2)  # (E, B, D)
        probs = torch.cat([reward_logits.softmax(-1), done_logit.sigmoid()[..., None]], -1)
        out = EnsembleStep(
            z_next,
            REWARDS.to(device, z.dtype)[reward_logits[member, pair].argmax(-1)],
            done_logit[member, pair] > 0,
            mean.var(0, unbiased=False).mean(-1).sqrt()[pair],
            probs.std(0, unbiased=False).amax(-1)[pair],
        )
        return EnsembleStep(*(t.to(back) for t in out))

    def _draws(self, n: int, temperature: float, generator, dtype):
        """Each of n draws' member (n,), uniform (n, 1) and noise (n, D) scaled by
        sqrt(temperature), in this order from `generator`, on the CPU."""
        member = torch.randint(self.cfg.ensemble, (n,), generator=generator)
        u = torch.rand((n, 1), generator=generator, dtype=dtype)
        noise = torch.randn((n, self.cfg.latent), generator=generator, dtype=dtype)
        return member, u, noise * math.sqrt(temperature)

    def step_masks(self, generator: torch.Generator | None) -> fast_members.MaskedLayers | None:
        """What a step draws beside each row's member, component and noise: nothing for
        an ensemble (MC dropout: its masks)."""
        return None

    def _step_block(self, z, a, member, pair, u, noise, temperature, masks) -> EnsembleStep:
        """`step_samples` of rows z (B, D), a (B,), given every draw's member, row `pair`,
        uniform u and noise scaled by sqrt(temperature)."""
        b, d, e, k = len(z), self.cfg.latent, self.cfg.ensemble, self.cfg.components
        drawn, logits_mu, reward_logits, done_logit = fast_members.heads(
            self, z, a, member, pair, masks
        )
        # each row's next latent from its own member's mixture, as the single M draws it
        z_next = draw(drawn, u, noise, temperature, self.cfg, order="dk")
        # every member's mean next latent, sum_k pi_k mu_k (the means dimension-major)
        pi = torch.softmax(logits_mu[..., :k], -1)  # (E, B, K)
        mean = (logits_mu[..., k:].view(e, b, d, k) * pi.unsqueeze(-2)).sum(-1)  # (E, B, D)
        probs = torch.cat([reward_logits.softmax(-1), done_logit.sigmoid()[..., None]], -1)
        return EnsembleStep(
            z_next,
            REWARDS.to(z.device, z.dtype)[reward_logits[member, pair].argmax(-1)],
            done_logit[member, pair] > 0,
            _spread(mean).mean(-1).sqrt()[pair],  # (N,)
            _spread(probs).sqrt().amax(-1)[pair],  # (N,)
        )

    def step_heads(
        self,
        z: torch.Tensor,
        a: torch.Tensor,
        member: torch.Tensor,
        rows: torch.Tensor,
        generator: torch.Generator | None = None,
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
        """What `step` needs of the members' raw outputs for z (B, D), a (B,): each draw's
        own member's whole mixture head, row `rows[i]` of member `member[i]` (N,
        K(1 + 2D)), every member's mixing logits and means (E, B, K(1 + D)), reward-class
        logits (E, B, 4) and termination logit (E, B). Here `raw` and slices of it; MC
        dropout computes the same in fewer FLOPs."""
        head, reward_logits, done_logit = self.raw(self._input(z, a), generator)
        logits_mu = head[..., : self.cfg.components * (1 + self.cfg.latent)]
        return head[member, rows], logits_mu, reward_logits, done_logit

    @torch.no_grad()
    def reward_probs(
        self, z: torch.Tensor, a: torch.Tensor, generator: torch.Generator | None = None
    ) -> torch.Tensor:
        """The members' mean P(reward class) (B, 4) of action a at z (the planner's
        expected reward; MC dropout: over masks drawn from `generator`, as `step`'s)."""
        device = self.reward[0].weight.device
        return self.raw(self._input(z.to(device), a.to(device)), generator)[1].softmax(-1).mean(0)

    def raw(
        self, x: torch.Tensor, generator: torch.Generator | None = None
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Every member's raw mixture head (E, B, K(1 + 2D)), reward-class logits (E, B, 4)
        and termination logit (E, B), for inputs x (E, B, D + A)."""
        return self.mdn(x), self.reward(x), self.done(x).squeeze(-1)

    def members(
        self, z: torch.Tensor, a: torch.Tensor
    ) -> tuple[Mixture, torch.Tensor, torch.Tensor]:
        """What the E members predict, the view calibration and the held-out figures
        score (members that draw, as MC dropout's masks, draw from seed 0: they repeat)."""
        x = self._input(z, a)
        head, reward_logits, done_logit = self.raw(x, torch.Generator().manual_seed(0))
        return split_mixture(head, self.cfg), reward_logits, done_logit


def member(model: EnsembleWorldModel, e: int):
    """Member `e` as a single `WorldModel` (the same function, its own weights)."""
    from wmhri.model import WorldModel

    single = WorldModel(dataclasses.replace(model.cfg, ensemble=1))
    with torch.no_grad():
        for name in ("mdn", "reward", "done"):
            for mine, theirs in zip(getattr(single, name), getattr(model, name), strict=True):
                if isinstance(mine, nn.Linear):
                    mine.weight.copy_(theirs.weight[e].t())
                    mine.bias.copy_(theirs.bias[e, 0])
    return single.to(model.reward[0].weight.device).eval()


def member_data(cfg: MDNConfig, train: Batch, val: Batch | None, gen: torch.Generator):
    """(N, E, ...) training and held-out columns: an ensemble's members each fit their own
    bootstrap resample of `train` (all of it with resample "none") and are all scored on the
    whole of `val`; MC dropout's one network fits all of `train` (one column of each)."""
    if cfg.uncertainty == "dropout":
        return repeat_members(train, 1), repeat_members(val, 1)
    return ensemble_columns(train, val, cfg.ensemble, gen, cfg.resample)


def ensemble_columns(
    train: Batch, val: Batch | None, members: int, gen: torch.Generator, resample: str
):
    """(N, E, ...) columns, rows being transitions or whole episodes: column e of the training
    data is member e's bootstrap resample (with replacement), or all of `train` with resample
    "none"; every member is scored on every held-out row (None: no held-out data)."""
    if resample not in RESAMPLES:
        raise ValueError(f"resample must be one of {RESAMPLES}, got {resample!r}")
    if resample == "none":
        return repeat_members(train, members), repeat_members(val, members)
    return bootstrap(train, members, gen), repeat_members(val, members)


def bootstrap(batch: Batch, members: int, gen: torch.Generator) -> Batch:
    """(N, E, ...) tensors: column e is member e's resample of `batch`, with replacement."""
    n = len(batch["a"])
    idx = torch.randint(n, (n, members), generator=gen)  # (N, E)
    return {k: v[idx] for k, v in batch.items()}


def repeat_members(batch: Batch | None, members: int) -> Batch | None:
    """(N, E, ...) tensors with every member seeing all of `batch` (held-out data)."""
    if batch is None:
        return None
    return {k: v.unsqueeze(1).expand(-1, members, *v.shape[1:]) for k, v in batch.items()}


def ensemble_loss(model: EnsembleWorldModel, batch: Batch) -> torch.Tensor:
    """`world_model_loss` of every member on its own column of (B, E, ...) data, averaged
    over members (each member's gradient is its own loss's, over E)."""
    cols = {k: v.transpose(0, 1) for k, v in batch.items()}  # (E, B, ...)
    z, a, live = cols["z"], cols["a"], ~cols["terminated"]
    if model.training and "z_logvar" in cols:  # inputs drawn from V's posterior
        z = z + torch.randn_like(z) * (0.5 * cols["z_logvar"]).exp()
    mix, reward_logits, done_logit = model(z, a)
    nll = member_nll(mix, cols["z_next"])  # (E, B)
    e = z.shape[0]  # members (MC dropout trains one column)
    ce = F.cross_entropy(
        reward_logits.reshape(-1, len(REWARD_VALUES)),
        reward_class(cols["reward"]).reshape(-1),
        reduction="none",
    ).view(e, -1)
    bce = F.binary_cross_entropy_with_logits(
        done_logit, cols["terminated"].float(), reduction="none"
    )
    if "reward_weight" in cols:  # the reward classes balanced (`learn_model.weighted`)
        ce = ce * cols["reward_weight"]
    live_nll = (nll * live).sum(-1) / live.sum(-1).clamp(min=1) / model.cfg.latent
    return (ce.mean(-1) + bce.mean(-1) + live_nll).mean()


def member_nll(mix: Mixture, x: torch.Tensor) -> torch.Tensor:
    """-log p(x) under every member's mixture: x (E, B, D) -> (E, B)."""
    zs = (x.unsqueeze(-2) - mix.mu) / mix.log_sigma.exp()  # (E, B, K, D)
    log_n = -0.5 * (zs**2 + LOG_2PI).sum(-1) - mix.log_sigma.sum(-1)  # (E, B, K)
    return -torch.logsumexp(torch.log_softmax(mix.logits, -1) + log_n, dim=-1)


def mixture_of_members_nll(mix: Mixture, x: torch.Tensor) -> torch.Tensor:
    """-log p(x) under the uniform mixture of the members: x (B, D) -> (B,)."""
    e = mix.mu.shape[0]
    log_p = -member_nll(mix, x.expand(e, *x.shape))  # (E, B)
    return -(torch.logsumexp(log_p, 0) - math.log(e))


@torch.no_grad()
def calibration(model: EnsembleWorldModel, val: Batch, bins: int = 10) -> dict[str, float]:
    """How well the disagreement predicts M's actual error on held-out transitions.

    `spread_nll_spearman`: rank correlation, over live held-out transitions, between the
    members' latent spread and M's error there, the ensemble's NLL of the true next latent
    (which also carries the task's own randomness: a spread that measures only what M does
    not know need not rank it well). `reward_ece`: expected calibration error
    of the ensemble's mean reward-class probabilities (confidence of the top class against
    how often it is right, in `bins` equal-width bins).
    """
    model.eval()
    mix, reward_logits, _ = model.members(val["z"], val["a"])
    mean = (torch.softmax(mix.logits, -1).unsqueeze(-1) * mix.mu).sum(-2)  # (E, B, D)
    spread = mean.var(0, unbiased=False).mean(-1).sqrt()  # (B,)
    error = mixture_of_members_nll(mix, val["z_next"])  # (B,)
    live = ~val["terminated"]
    probs = reward_logits.softmax(-1).mean(0)  # (B, 4)
    conf, guess = probs.max(-1)
    right = (guess == reward_class(val["reward"])).float()
    edges = torch.linspace(0, 1, bins + 1)
    ece = 0.0
    for lo, hi in zip(edges[:-1], edges[1:], strict=True):
        inside = (conf > lo) & (conf <= hi)
        if inside.any():
            ece += float(inside.float().mean() * (conf[inside].mean() - right[inside].mean()).abs())
    return {
        "spread_nll_spearman": spearman(spread[live].cpu().numpy(), error[live].cpu().numpy()),
        "reward_ece": ece,
    }


def spearman(x: np.ndarray, y: np.ndarray) -> float:
    """Spearman's rank correlation (average ranks for ties); NaN under 3 points."""
    if len(x) < 3:
        return float("nan")
    rx, ry = _ranks(x), _ranks(y)
    if rx.std() == 0 or ry.std() == 0:
        return float("nan")
    return float(np.corrcoef(rx, ry)[0, 1])


def _ranks(x: np.ndarray) -> np.ndarray:
    """0-based ranks of x, ties sharing their average rank."""
    _, inverse, counts = np.unique(x, return_inverse=True, return_counts=True)
    last = np.cumsum(counts) - 1  # each distinct value's last rank
    return (last - (counts - 1) / 2)[inverse]


@torch.no_grad()
def ensemble_heldout_metrics(model: EnsembleWorldModel, val: Batch) -> dict[str, float]:
    """`fidelity.heldout_metrics` for an ensemble, with the calibration of its disagreement."""
    model.eval()
    val = {k: v.to(model.reward[0].weight.device) for k, v in val.items()}
    mix, reward_logits, done_logit = model.members(val["z"], val["a"])
    live = ~val["terminated"]
    nll = mixture_of_members_nll(mix, val["z_next"])  # (B,)
    probs = reward_logits.softmax(-1).mean(0)
    return {
        "nll_per_dim": float(nll[live].mean()) / model.cfg.latent if live.any() else float("nan"),
        "reward_accuracy": float((probs.argmax(-1) == reward_class(val["reward"])).float().mean()),
        "termination_accuracy": float(
            ((done_logit.sigmoid().mean(0) > 0.5) == val["terminated"]).float().mean()
        ),
        **calibration(model, val),
    }
