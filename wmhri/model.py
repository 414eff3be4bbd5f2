"""M: a mixture density network for P(z' | z, a), with reward and termination heads.

This module is the readable model: `WorldModel.mixture`, `heads` and `sample` define M.
`WorldModel.step`, which imagination calls, runs the same function on the fast path in
`wmhri/fast_step.py` (tested equal to `sample`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import torch
from torch import nn
from torch.nn import functional as F

from wmhri import checkpoints, fast_step
from wmhri.task import N_ACTIONS, REWARD_VALUES
from wmhri.training import Batch, FitConfig, fit

REWARDS = torch.tensor(REWARD_VALUES)
UNCERTAINTIES = ("ensemble", "dropout")  # where a multi-member M's disagreement comes from
# What an ensemble's members fit: each its own bootstrap resample, or all of the data in one
# minibatch order (as in deep ensembles: the members then differ by their initial weights and
# their own draws from V's posterior)
RESAMPLES = ("bootstrap", "none")
LOG_2PI = math.log(2 * math.pi)


@dataclass(frozen=True)
class MDNConfig:
    """Architecture of M."""

    latent: int = 4  # latent dimensions, as V's
    components: int = 48  # Gaussian mixture components (the paper's 48)
    hidden: int = 128  # hidden units of each MLP
    min_log_sigma: float = -4.0  # bounds on each component's log scale, so the NLL stays
    max_log_sigma: float = 1.0  # finite and cannot run off to -inf on repeated latents
    ensemble: int = 1  # members: 1 is the single M; more, an ensemble (wmhri/ensemble.py)
    # With ensemble > 1, where the disagreement comes from: "ensemble" (E members, each on
    # its own bootstrap resample, or on all of it: `resample`) or "dropout" (one M; E
    # MC-dropout masks per step)
    uncertainty: str = "ensemble"
    dropout: float = 0.1  # MC dropout: the probability that a hidden unit is dropped
    resample: str = "bootstrap"  # uncertainty "ensemble": what each member fits (RESAMPLES)


def mlp(inp: int, hidden: int, out: int) -> nn.Sequential:
    return nn.Sequential(
        nn.Linear(inp, hidden),
        nn.ReLU(),
        nn.Linear(hidden, hidden),
        nn.ReLU(),
        nn.Linear(hidden, out),
    )


class Mixture(NamedTuple):
    logits: torch.Tensor  # (B, K) mixing logits
    mu: torch.Tensor  # (B, K, D)
    log_sigma: torch.Tensor  # (B, K, D)


class Step(NamedTuple):
    z: torch.Tensor  # (B, D) next latent
    reward: torch.Tensor  # (B,) float
    done: torch.Tensor  # (B,) bool


class WorldModel(nn.Module):
    """The MDN over next latents, the r-model (reward classes) and the termination model."""

    def __init__(self, cfg: MDNConfig) -> None:
        super().__init__()
        self.cfg = cfg
        inp, k, d = cfg.latent + N_ACTIONS, cfg.components, cfg.latent
        self.mdn = mlp(inp, cfg.hidden, k * (1 + 2 * d))
        self.reward = mlp(inp, cfg.hidden, len(REWARD_VALUES))
        self.done = mlp(inp, cfg.hidden, 1)

    @staticmethod
    def _input(z: torch.Tensor, a: torch.Tensor) -> torch.Tensor:
        return torch.cat([z, F.one_hot(a.long(), N_ACTIONS).to(z.dtype)], dim=-1)

    def mixture(self, z: torch.Tensor, a: torch.Tensor) -> Mixture:
        """The next-latent mixture for latents z (B, D) and actions a (B,)."""
        return split_mixture(self.mdn(self._input(z, a)), self.cfg)

    def nll(self, z: torch.Tensor, a: torch.Tensor, z_next: torch.Tensor) -> torch.Tensor:
        """-log p(z_next | z, a) per sample (B,)."""
        return mixture_nll(self.mixture(z, a), z_next)

    def heads(self, z: torch.Tensor, a: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Reward-class logits (B, 4) and termination logit (B,)."""
        x = self._input(z, a)
        return self.reward(x), self.done(x).squeeze(-1)

    @torch.no_grad()
    def reward_probs(
        self, z: torch.Tensor, a: torch.Tensor, generator: torch.Generator | None = None
    ) -> torch.Tensor:
        """P(reward class) (B, 4) of action a at z (the planner's expected reward; one M
        draws nothing, so `generator` is unused)."""
        device = self.reward[0].weight.device
        return self.heads(z.to(device), a.to(device))[0].softmax(-1)

    @torch.inference_mode()
    def step(
        self,
        z: torch.Tensor,
        a: torch.Tensor,
        temperature: float = 1.0,
        generator: torch.Generator | None = None,
    ) -> Step:
        """One imagined transition for a batch: z (B, D), a (B,) -> z', reward, done.

        Computes `sample` (the definition) on `wmhri.fast_step`'s fast path. The random
        numbers are drawn first, on the CPU as `generator` is, so a seed gives the same
        draws on any device and however the fast path splits the batch.
        """
        u = torch.rand((len(z), 1), generator=generator, dtype=z.dtype)
        noise = torch.randn((len(z), self.cfg.latent), generator=generator, dtype=z.dtype)
        return fast_step.step(self, z, a, u, noise, temperature)

    @torch.inference_mode()
    def step_samples(
        self,
        z: torch.Tensor,
        a: torch.Tensor,
        samples: int,
        temperature: float = 1.0,
        generator: torch.Generator | None = None,
    ) -> Step:
        """`step` of every row of z (B, D), a (B,) repeated `samples` times (rows in
        `repeat_interleave` order: (B * samples,) results), with M's networks run once
        per distinct row: the planner's K next latents of each branch. Draws what `step`
        of the repeated batch draws, and returns what it returns: the same rewards and
        ends, and the same next latents to float rounding (bit for bit from 2 rows up on
        the Intel CPUs it was written on; elsewhere, and at 1 row, the matmul of the
        distinct rows may round differently in the last bit; tests/test_planning.py)."""
        n = len(z) * samples
        u = torch.rand((n, 1), generator=generator, dtype=z.dtype)
        noise = torch.randn((n, self.cfg.latent), generator=generator, dtype=z.dtype)
        return fast_step.step_samples(self, z, a, samples, u, noise, temperature)

    def sample(
        self,
        z: torch.Tensor,
        a: torch.Tensor,
        u: torch.Tensor,
        noise: torch.Tensor,
        temperature: float = 1.0,
    ) -> Step:
        """The imagined step given its random numbers: uniforms u (B, 1), noise (B, D)
        (temperature as `draw` says)."""
        reward_logits, done_logit = self.heads(z, a)
        return Step(
            draw(self.mixture(z, a), u, noise, temperature),
            REWARDS.to(z.device, z.dtype)[reward_logits.argmax(-1)],
            done_logit > 0,
        )


def split_mixture(out: torch.Tensor, cfg) -> Mixture:
    """A head's raw output (..., K * (1 + 2D)) as a mixture (logits (..., K), mu and
    log_sigma (..., K, D)), scales bounded as `cfg` says; any leading axes (an ensemble's
    members (E, B), or rows (B,)) are kept."""
    k, d = cfg.components, cfg.latent
    logits, mu, raw = out.split([k, k * d, k * d], dim=-1)
    lo, hi = cfg.min_log_sigma, cfg.max_log_sigma
    log_sigma = lo + (hi - lo) * torch.sigmoid(raw)
    lead = out.shape[:-1]
    return Mixture(logits, mu.view(*lead, k, d), log_sigma.view(*lead, k, d))


def draw(mix: Mixture, u: torch.Tensor, noise: torch.Tensor, temperature: float) -> torch.Tensor:
    """A latent from each row's mixture (B, D), given uniforms u (B, 1) and noise (B, D).

    Temperature as in World Models: mixing logits divided by tau, scales times sqrt(tau).
    The component is the first whose cumulative mixing weight exceeds u.
    """
    weights = torch.softmax(mix.logits / temperature, -1)  # (B, K)
    cdf = weights.cumsum(-1)
    pick = torch.searchsorted(cdf, u * cdf[:, -1:], right=True).clamp(max=len(cdf[0]) - 1)
    rows = torch.arange(len(cdf), device=cdf.device)[:, None]
    mu, log_sigma = mix.mu[rows, pick, :][:, 0], mix.log_sigma[rows, pick, :][:, 0]  # (B, D)
    return mu + log_sigma.exp() * math.sqrt(temperature) * noise


def mixture_nll(mix: Mixture, x: torch.Tensor) -> torch.Tensor:
    """-log sum_k pi_k N(x; mu_k, sigma_k^2 I) per sample, via logsumexp (B,)."""
    z = (x.unsqueeze(1) - mix.mu) / mix.log_sigma.exp()  # (B, K, D)
    log_n = -0.5 * (z**2 + LOG_2PI).sum(-1) - mix.log_sigma.sum(-1)  # (B, K)
    return -torch.logsumexp(torch.log_softmax(mix.logits, -1) + log_n, dim=-1)


def reward_class(reward: torch.Tensor) -> torch.Tensor:
    """Index into REWARD_VALUES of each reward (B,)."""
    return (reward.unsqueeze(-1) - REWARDS.to(reward.device, reward.dtype)).abs().argmin(-1)


def reward_loss(
    logits: torch.Tensor, target: torch.Tensor, weight: torch.Tensor | None = None
) -> torch.Tensor:
    """Mean cross-entropy of the reward classes (B, 4) -> (); with `weight` (B,) (averaging
    1 over the data: `learn_model.weighted`) the mean of weight * cross-entropy."""
    if weight is None:
        return F.cross_entropy(logits, target)
    return (F.cross_entropy(logits, target, reduction="none") * weight).mean()


def world_model_loss(model: WorldModel, batch: Batch) -> torch.Tensor:
    """NLL of non-terminal next latents + reward cross-entropy + termination BCE."""
    z, a, live = batch["z"], batch["a"], ~batch["terminated"]
    if model.training and "z_logvar" in batch:  # inputs drawn from V's posterior: regularises
        z = z + torch.randn_like(z) * (0.5 * batch["z_logvar"]).exp()
    nll = model.nll(z[live], a[live], batch["z_next"][live])
    reward_logits, done_logit = model.heads(z, a)
    loss = reward_loss(reward_logits, reward_class(batch["reward"]), batch.get("reward_weight"))
    loss = loss + F.binary_cross_entropy_with_logits(done_logit, batch["terminated"].float())
    return loss + nll.sum() / max(1, int(live.sum())) / model.cfg.latent


def transition_batch(
    mu: np.ndarray,
    action: np.ndarray,
    reward: np.ndarray,
    next_mu: np.ndarray,
    terminated: np.ndarray,
    logvar: np.ndarray | None = None,
) -> Batch:
    extra = {} if logvar is None else {"z_logvar": torch.from_numpy(logvar)}
    return {
        **extra,
        "z": torch.from_numpy(mu),
        "a": torch.from_numpy(action),
        "reward": torch.from_numpy(reward),
        "z_next": torch.from_numpy(next_mu),
        "terminated": torch.from_numpy(terminated),
    }


def build_world_model(cfg: MDNConfig) -> nn.Module:
    """The single M, or one that measures its disagreement: an ensemble of `cfg.ensemble`
    members, or MC dropout with `cfg.ensemble` masks per step."""
    if cfg.uncertainty not in UNCERTAINTIES:
        raise ValueError(f"uncertainty must be one of {UNCERTAINTIES}, got {cfg.uncertainty!r}")
    if cfg.ensemble > 1 and cfg.uncertainty == "dropout":
        from wmhri.dropout import DropoutWorldModel

        return DropoutWorldModel(cfg)
    if cfg.ensemble > 1:
        from wmhri.ensemble import EnsembleWorldModel

        return EnsembleWorldModel(cfg)
    return WorldModel(cfg)


def train_world_model(
    cfg: MDNConfig,
    fit_cfg: FitConfig,
    train: Batch,
    val: Batch | None,
    gen: torch.Generator,
    model: WorldModel | None = None,
    show_progress: bool = True,
    device: torch.device | str = "cpu",
) -> tuple[WorldModel, np.ndarray]:
    """Fit M (new, or `model` further) on transitions; returns it and its loss curve.

    An ensemble's members each fit their own bootstrap resample of `train` (drawn from
    `gen`; all of it with resample "none") and are all scored on the whole of `val`
    (`ensemble.member_data`)."""
    model = model or build_world_model(cfg).to(device)
    loss = lambda b: world_model_loss(model, b)  # noqa: E731
    if cfg.ensemble > 1:
        from wmhri.ensemble import ensemble_loss, member_data

        train, val = member_data(cfg, train, val, gen)
        loss = lambda b: ensemble_loss(model, b)  # noqa: E731
    curve = fit(
        model,
        loss,
        train,
        val,
        fit_cfg,
        gen,
        "train-mdn",
        show_progress=show_progress,
        keep_best=True,
    )
    return model, curve


def load_mdn(path):
    """M from an `mdn` artefact (the MLP M, an ensemble, or the recurrent M of
    `wmhri/rnn.py`, as its config says), and the artefact (its data and attributes)."""
    return checkpoints.load(path, "mdn", MDNConfig, build_world_model, _classes_of)


def _classes_of(config: dict):
    if config.get("arch") == "rnn":
        from wmhri.rnn import RNNConfig, build_recurrent

        return RNNConfig, build_recurrent
    return MDNConfig, build_world_model
