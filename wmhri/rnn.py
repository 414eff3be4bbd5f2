"""The recurrent M (World Models' MDN-RNN): a GRU over (z, a) with M's three heads.

h' = GRU([z, a], h) carries what earlier frames showed; the mixture over the next latent,
the reward class and the termination logit all read [h', z, a]. C reads [z, h] (h: the
state before this step's action), so a task whose current frame hides what to do (the
`memory` and `sequence` tasks) can still be solved from h. Trained on whole recorded
episodes, each from h = 0; `step` is the one recurrent step, batched over rows, that
training unrolls too, so imagination and training cannot disagree.

`RecurrentEnsemble` (`RNNConfig.members` 2+) is E such M's, each fitted to its own
bootstrap resample of the episodes (or to all of them: `RNNConfig.resample`), in stacked
weights (every member's GRU step and heads as batched matmuls). All members advance on the
same (z, a), each keeping its own h; C reads [z, h_1 ... h_E], and each imagined row's next
latent, reward and end come from one member drawn at random per step (as PETS and MBPO
draw), so a guess one member makes where its data were thin is seen in 1 of E draws, not
every time.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import torch
from torch import nn
from torch.nn import functional as F

from wmhri.ensemble import member_nll, repeat_members, stacked_mlp
from wmhri.model import (
    REWARDS,
    Mixture,
    Step,
    draw,
    mixture_nll,
    mlp,
    reward_class,
    reward_loss,
    split_mixture,
)
from wmhri.task import N_ACTIONS, REWARD_VALUES
from wmhri.training import Batch

ARCHS = ("mlp", "rnn")  # as params.py's mdn.arch: the default first


@dataclass(frozen=True)
class RNNConfig:
    """Architecture of the recurrent M."""

    latent: int = 4  # latent dimensions, as V's
    components: int = 48  # Gaussian mixture components
    hidden: int = 128  # hidden units of each head's MLP
    state: int = 32  # GRU state size: the h that C reads beside z
    min_log_sigma: float = -4.0  # bounds on each component's log scale, as the MLP M's
    max_log_sigma: float = 1.0
    arch: str = "rnn"  # recorded in the artefact's config, so loaders can tell the archs apart
    members: int = 1  # 2+: an ensemble (`RecurrentEnsemble`), each on its own episodes
    resample: str = "bootstrap"  # members: what each fits, as the MLP ensemble's (RESAMPLES)


class RecurrentStep(NamedTuple):
    z: torch.Tensor  # (B, D) next latent
    reward: torch.Tensor  # (B,) float
    done: torch.Tensor  # (B,) bool
    h: torch.Tensor  # (B, H) the state after this step


class RecurrentWorldModel(nn.Module):
    """MDN-RNN: P(z' | z, a, h), reward and termination, and the next state h'."""

    def __init__(self, cfg: RNNConfig) -> None:
        super().__init__()
        self.cfg = cfg
        inp, k, d = cfg.latent + N_ACTIONS, cfg.components, cfg.latent
        self.cell = nn.GRUCell(inp, cfg.state)
        self.mdn = mlp(cfg.state + inp, cfg.hidden, k * (1 + 2 * d))
        self.reward = mlp(cfg.state + inp, cfg.hidden, len(REWARD_VALUES))
        self.done = mlp(cfg.state + inp, cfg.hidden, 1)

    @property
    def memory(self) -> int:
        """Size of the h that C reads beside z."""
        return self.cfg.state

    def initial_state(self, rows: int) -> torch.Tensor:
        """h at the start of an episode (B, H): zeros."""
        return torch.zeros(rows, self.cfg.state, device=self.cell.weight_ih.device)

    @torch.no_grad()
    def reward_probs(self, z: torch.Tensor, a: torch.Tensor, h: torch.Tensor) -> torch.Tensor:
        """P(reward class) (B, 4) of action a at (z, h): what the diagnostics read."""
        return self.outputs(self.advance(z, a, h)[1])[1].softmax(-1)

    def advance(
        self, z: torch.Tensor, a: torch.Tensor, h: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """The next state h' (B, H) and the heads' input [h', z, a] (B, H + D + A)."""
        x = torch.cat([z, F.one_hot(a.long(), N_ACTIONS).to(z.dtype)], dim=-1)
        h_next = self.cell(x, h)
        return h_next, torch.cat([h_next, x], dim=-1)

    def outputs(self, x: torch.Tensor) -> tuple[Mixture, torch.Tensor, torch.Tensor]:
        """From heads' inputs (B, F): the mixture, reward logits (B, 4), done logit (B,)."""
        return split_mixture(self.mdn(x), self.cfg), self.reward(x), self.done(x).squeeze(-1)

    def step(
        self,
        z: torch.Tensor,
        a: torch.Tensor,
        h: torch.Tensor,
        temperature: float = 1.0,
        generator: torch.Generator | None = None,
    ) -> RecurrentStep:
        """One imagined transition for a batch: z (B, D), a (B,), h (B, H) -> z', r, done, h'.
        The random numbers are drawn on the CPU, as `generator` is (the MLP M's order)."""
        return self.step_samples(z, a, h, 1, temperature, generator)

    @torch.inference_mode()
    def step_samples(
        self,
        z: torch.Tensor,
        a: torch.Tensor,
        h: torch.Tensor,
        samples: int,
        temperature: float = 1.0,
        generator: torch.Generator | None = None,
    ) -> RecurrentStep:
        """`step` of every row repeated `samples` times (`repeat_interleave` order), the GRU
        cell and heads run once per distinct row (the planner's K draws of a branch); draws
        what `step` of the repeated batch draws (tests/test_planning.py holds them equal)."""
        n = len(z) * samples
        u = torch.rand((n, 1), generator=generator, dtype=z.dtype).to(z.device)
        noise = torch.randn((n, self.cfg.latent), generator=generator, dtype=z.dtype)
        h_next, x = self.advance(z, a, h)
        mix, reward_logits, done_logit = self.outputs(x)
        pair = torch.arange(len(z), device=z.device).repeat_interleave(samples)  # (N,)
        reward = REWARDS.to(z.device, z.dtype)[reward_logits.argmax(-1)]
        return RecurrentStep(
            draw(Mixture(*(t[pair] for t in mix)), u, noise.to(z.device), temperature),
            reward[pair],
            (done_logit > 0)[pair],
            h_next[pair],
        )

    def unroll(self, z: torch.Tensor, a: torch.Tensor) -> torch.Tensor:
        """Heads' inputs (E, T, F) along whole episodes z (E, T, D), a (E, T), from h = 0."""
        h, xs = self.initial_state(len(z)), []
        for t in range(z.shape[1]):
            h, x = self.advance(z[:, t], a[:, t], h)
            xs.append(x)
        return torch.stack(xs, 1)

    def states(self, z: torch.Tensor, a: torch.Tensor) -> torch.Tensor:
        """h before each step of whole episodes (E, T, H): what C reads beside z_t."""
        x = self.unroll(z, a)[..., : self.cfg.state]
        return torch.cat([self.initial_state(len(z))[:, None], x[:, :-1]], 1)


class StackedGRUCell(nn.Module):
    """E independent GRU cells in stacked weights (nn.GRUCell's equations, gate order r,
    z, n, and initialisation): x (E, B, in), h (E, B, H) -> h' (E, B, H), each input's
    and state's three gates in one batched matmul."""

    def __init__(self, members: int, inp: int, state: int) -> None:
        super().__init__()
        bound = 1 / math.sqrt(state)

        def uniform(*shape: int) -> nn.Parameter:
            return nn.Parameter(torch.empty(*shape).uniform_(-bound, bound))

        self.weight_ih, self.weight_hh = (
            uniform(members, inp, 3 * state),
            uniform(members, state, 3 * state),
        )
        self.bias_ih, self.bias_hh = uniform(members, 1, 3 * state), uniform(members, 1, 3 * state)

    def forward(self, x: torch.Tensor, h: torch.Tensor) -> torch.Tensor:
        i_r, i_z, i_n = torch.baddbmm(self.bias_ih, x, self.weight_ih).chunk(3, -1)
        h_r, h_z, h_n = torch.baddbmm(self.bias_hh, h, self.weight_hh).chunk(3, -1)
        r, update = torch.sigmoid(i_r + h_r), torch.sigmoid(i_z + h_z)
        new = torch.tanh(i_n + r * h_n)
        return (1 - update) * new + update * h


class RecurrentEnsemble(nn.Module):
    """`cfg.members` recurrent M's in stacked weights, with `RecurrentWorldModel`'s
    interface over rows; h (B, E * H) is every member's state side by side."""

    def __init__(self, cfg: RNNConfig) -> None:
        super().__init__()
        if cfg.members < 2:
            raise ValueError("a recurrent ensemble needs at least 2 members")
        self.cfg = cfg
        e, inp, k, d = cfg.members, cfg.latent + N_ACTIONS, cfg.components, cfg.latent
        self.cell = StackedGRUCell(e, inp, cfg.state)
        self.mdn = stacked_mlp(e, cfg.state + inp, cfg.hidden, k * (1 + 2 * d))
        self.reward = stacked_mlp(e, cfg.state + inp, cfg.hidden, len(REWARD_VALUES))
        self.done = stacked_mlp(e, cfg.state + inp, cfg.hidden, 1)

    @property
    def memory(self) -> int:
        return self.cfg.members * self.cfg.state

    def initial_state(self, rows: int) -> torch.Tensor:
        return torch.zeros(rows, self.memory, device=self.cell.weight_ih.device)

    def _advance_members(
        self, x: torch.Tensor, h: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """x (E, B, D + A), h (E, B, H) -> h' (E, B, H) and the heads' inputs [h', x]."""
        h_next = self.cell(x, h)
        return h_next, torch.cat([h_next, x], -1)

    def advance(
        self, z: torch.Tensor, a: torch.Tensor, h: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """h' (B, E * H) and every member's heads' input (E, B, H + D + A)."""
        e, n = self.cfg.members, len(z)
        x = torch.cat([z, F.one_hot(a.long(), N_ACTIONS).to(z.dtype)], -1).expand(e, n, -1)
        h_next, feats = self._advance_members(x, h.view(n, e, -1).transpose(0, 1))
        return h_next.transpose(0, 1).reshape(n, -1), feats

    def outputs(self, x: torch.Tensor) -> tuple[Mixture, torch.Tensor, torch.Tensor]:
        """From heads' inputs (E, N, F): every member's mixture, reward logits (E, N, 4)
        and done logit (E, N)."""
        return split_mixture(self.mdn(x), self.cfg), self.reward(x), self.done(x).squeeze(-1)

    @torch.no_grad()
    def reward_probs(self, z: torch.Tensor, a: torch.Tensor, h: torch.Tensor) -> torch.Tensor:
        """The members' mean P(reward class) (B, 4)."""
        return self.outputs(self.advance(z, a, h)[1])[1].softmax(-1).mean(0)

    @torch.inference_mode()
    def step(
        self,
        z: torch.Tensor,
        a: torch.Tensor,
        h: torch.Tensor,
        temperature: float = 1.0,
        generator: torch.Generator | None = None,
    ) -> RecurrentStep:
        """As `RecurrentWorldModel.step`, each row's z', reward and end from one member
        drawn per row (drawn first, then the uniforms and noise, all on the CPU)."""
        n = len(z)
        member = torch.randint(self.cfg.members, (n,), generator=generator).to(z.device)
        u = torch.rand((n, 1), generator=generator, dtype=z.dtype).to(z.device)
        noise = torch.randn((n, self.cfg.latent), generator=generator, dtype=z.dtype)
        h_next, x = self.advance(z, a, h)
        mix, reward_logits, done_logit = self.outputs(x)
        rows = torch.arange(n, device=z.device)
        own = Mixture(*(m[member, rows] for m in mix))
        return RecurrentStep(
            draw(own, u, noise.to(z.device), temperature),
            REWARDS.to(z.device, z.dtype)[reward_logits[member, rows].argmax(-1)],
            done_logit[member, rows] > 0,
            h_next,
        )

    def unroll_members(self, z: torch.Tensor, a: torch.Tensor) -> torch.Tensor:
        """Heads' inputs (E, Ep, T, F) along episodes z (E, Ep, T, D), a (E, Ep, T): member
        e's column is its own (bootstrap, or all) episodes, from h = 0."""
        e, ep = z.shape[:2]
        h = torch.zeros(e, ep, self.cfg.state, device=z.device, dtype=z.dtype)
        xs = []
        for t in range(z.shape[2]):
            x = torch.cat([z[:, :, t], F.one_hot(a[:, :, t].long(), N_ACTIONS).to(z.dtype)], -1)
            h, feats = self._advance_members(x, h)
            xs.append(feats)
        return torch.stack(xs, 2)

    def states(self, z: torch.Tensor, a: torch.Tensor) -> torch.Tensor:
        """h before each step of whole episodes (Ep, T, E * H), every member on them all."""
        e, (ep, t) = self.cfg.members, z.shape[:2]
        wide = lambda v: v.unsqueeze(0).expand(e, *v.shape)  # noqa: E731
        h = self.unroll_members(wide(z), wide(a))[..., : self.cfg.state]  # (E, Ep, T, H)
        h = h.permute(1, 2, 0, 3).reshape(ep, t, self.memory)
        return torch.cat([self.initial_state(ep)[:, None], h[:, :-1]], 1)


RecurrentM = RecurrentWorldModel | RecurrentEnsemble
RECURRENT = (RecurrentWorldModel, RecurrentEnsemble)  # for isinstance


def build_recurrent(cfg: RNNConfig) -> RecurrentM:
    """The recurrent M a config describes: one, or an ensemble of `cfg.members`."""
    return RecurrentEnsemble(cfg) if cfg.members > 1 else RecurrentWorldModel(cfg)


def recurrent_member(model: RecurrentEnsemble, e: int) -> RecurrentWorldModel:
    """Member `e` as a single recurrent M (the same function, its own weights)."""
    single = RecurrentWorldModel(dataclasses.replace(model.cfg, members=1))
    with torch.no_grad():
        for name in ("weight_ih", "weight_hh"):
            getattr(single.cell, name).copy_(getattr(model.cell, name)[e].t())
        for name in ("bias_ih", "bias_hh"):
            getattr(single.cell, name).copy_(getattr(model.cell, name)[e, 0])
        for name in ("mdn", "reward", "done"):
            for mine, theirs in zip(getattr(single, name), getattr(model, name), strict=True):
                if isinstance(mine, nn.Linear):
                    mine.weight.copy_(theirs.weight[e].t())
                    mine.bias.copy_(theirs.bias[e, 0])
    return single.to(model.cell.weight_ih.device).eval()


def episode_batch(tr: dict[str, np.ndarray], keep: np.ndarray | None = None) -> Batch:
    """A transitions artefact's arrays as padded episodes: every tensor (E, T, ...) with
    `mask` (E, T) marking real steps. `keep` (T,) selects transitions (whole episodes)."""
    keep = np.ones(len(tr["action"]), bool) if keep is None else keep
    names = {"z": "mu", "z_logvar": "logvar", "a": "action", "reward": "reward"}
    names |= {"z_next": "next_mu", "terminated": "terminated"}
    if "reward_weight" in tr:  # the reward classes balanced (`learn_model.weighted`)
        names["reward_weight"] = "reward_weight"
    out = {k: pad(tr, tr[key], keep) for k, key in names.items()}
    return out | {"mask": pad(tr, np.ones(len(keep), bool), keep)}


def pad(tr: dict[str, np.ndarray], values: np.ndarray, keep: np.ndarray) -> torch.Tensor:
    """Per-transition `values` (T, ...) of the kept transitions as (E, T_max, ...) by their
    episode and step, zero (False) past each episode's end."""
    episode, step = tr["episode"][keep], tr["step"][keep]
    ids, row = np.unique(episode, return_inverse=True)
    length = int(step.max()) + 1 if len(step) else 1
    padded = np.zeros((len(ids), length, *values.shape[1:]), values.dtype)
    padded[row, step] = values[keep]
    return torch.from_numpy(padded)


@torch.no_grad()
def inputs_along(model: RecurrentM, tr: dict[str, np.ndarray]) -> np.ndarray:
    """C's input [z, h] at every recorded transition (T, D + H), in the artefact's order:
    h from running M over each whole episode from h = 0, as in the real env."""
    keep = np.ones(len(tr["action"]), bool)
    z, a = pad(tr, tr["mu"], keep), pad(tr, tr["action"].astype(np.int64), keep)
    h = model.states(z, a).numpy()
    _, row = np.unique(tr["episode"], return_inverse=True)
    return np.concatenate([tr["mu"], h[row, tr["step"]]], 1).astype(np.float32)


def _terms(model: RecurrentWorldModel, batch: Batch):
    """Per real step: mixture NLL of live next latents, reward logits and classes, done."""
    z, mask = batch["z"], batch["mask"]
    if model.training:  # inputs drawn from V's posterior, as the MLP M's training does
        z = z + torch.randn_like(z) * (0.5 * batch["z_logvar"]).exp()
    x = model.unroll(z, batch["a"])[mask]  # (N, F): the real steps only
    mix, reward_logits, done_logit = model.outputs(x)
    terminated = batch["terminated"][mask]
    live = ~terminated
    nll = mixture_nll(Mixture(*(m[live] for m in mix)), batch["z_next"][mask][live])
    return nll, reward_logits, reward_class(batch["reward"][mask]), done_logit, terminated


def recurrent_loss(model: RecurrentWorldModel, batch: Batch) -> torch.Tensor:
    """As the MLP M's loss, summed over every real step of the episodes in the batch."""
    nll, reward_logits, reward_target, done_logit, terminated = _terms(model, batch)
    weight = batch["reward_weight"][batch["mask"]] if "reward_weight" in batch else None
    loss = reward_loss(reward_logits, reward_target, weight)
    loss = loss + F.binary_cross_entropy_with_logits(done_logit, terminated.float())
    return loss + nll.sum() / max(1, len(nll)) / model.cfg.latent


def _ensemble_terms(model: RecurrentEnsemble, batch: Batch):
    """Per member and padded step (E, N): NLL of the next latent, reward logits (E, N, 4)
    and classes, done logit, terminated, the masks of real and of live steps, and the
    reward weights (None: unweighted)."""
    cols = {k: v.transpose(0, 1) for k, v in batch.items()}  # (E, Ep, T, ...)
    z = cols["z"]
    if model.training:  # inputs drawn from V's posterior, as the single M's training does
        z = z + torch.randn_like(z) * (0.5 * cols["z_logvar"]).exp()
    x = model.unroll_members(z, cols["a"])
    e, real = len(x), cols["mask"].reshape(len(x), -1)
    # the heads run on each member's real steps only, packed to the left (E, N, ...): N
    # the most any member has, so padding past an episode's end costs the heads nothing
    n = int(real.sum(-1).max())
    pick = torch.argsort((~real).to(torch.uint8), dim=1, stable=True)[:, :n]  # (E, N)

    def packed(v: torch.Tensor) -> torch.Tensor:
        flat = v.reshape(e, -1, *v.shape[3:])
        index = pick.view(e, n, *[1] * (flat.dim() - 2)).expand(e, n, *flat.shape[2:])
        return flat.gather(1, index)

    mix, reward_logits, done_logit = model.outputs(packed(x))
    mask, terminated = packed(cols["mask"]).float(), packed(cols["terminated"])
    nll = member_nll(mix, packed(cols["z_next"]))
    target = reward_class(packed(cols["reward"]))
    # each step's reward weight where the classes are balanced (`learn_model.weighted`), else None
    weight = packed(cols["reward_weight"]) if "reward_weight" in cols else None
    live = mask * ~terminated
    return nll, reward_logits, target, done_logit, terminated, mask, live, weight


def ensemble_recurrent_loss(model: RecurrentEnsemble, batch: Batch) -> torch.Tensor:
    """`recurrent_loss` of every member on its own column of (Ep, E, T, ...) episodes,
    averaged over members."""
    nll, logits, target, done, terminated, mask, live, weight = _ensemble_terms(model, batch)
    e = len(nll)
    ce = F.cross_entropy(
        logits.reshape(-1, len(REWARD_VALUES)), target.reshape(-1), reduction="none"
    ).view(e, -1)
    if weight is not None:
        ce = ce * weight
    bce = F.binary_cross_entropy_with_logits(done, terminated.float(), reduction="none")
    heads = ((ce + bce) * mask).sum(-1) / mask.sum(-1).clamp(min=1)
    latent = (nll * live).sum(-1) / live.sum(-1).clamp(min=1) / model.cfg.latent
    return (heads + latent).mean()


@torch.no_grad()
def _ensemble_heldout(model: RecurrentEnsemble, val: Batch) -> dict[str, float]:
    """As `recurrent_heldout_metrics`: NLL averaged over members, reward and end from the
    members' mean probabilities."""
    cols = repeat_members(val, model.cfg.members)
    nll, logits, target, done, terminated, mask, live, _ = _ensemble_terms(model, cols)
    real, alive = mask[0] > 0, live[0] > 0  # every member's column holds the same steps
    reward = logits.softmax(-1).mean(0)[real].argmax(-1) == target[0][real]
    end = (done.sigmoid().mean(0)[real] > 0.5) == terminated[0][real]
    nll_per_dim = float(nll[:, alive].mean()) / model.cfg.latent if alive.any() else math.nan
    return {
        "nll_per_dim": nll_per_dim,
        "reward_accuracy": float(reward.float().mean()),
        "termination_accuracy": float(end.float().mean()),
    }


@torch.no_grad()
def recurrent_heldout_metrics(model: RecurrentM, val: Batch) -> dict[str, float]:
    """Held-out NLL per latent dimension and reward / termination accuracy per step
    (`val`: padded episodes, (Ep, T, ...))."""
    model.eval()
    if isinstance(model, RecurrentEnsemble):
        return _ensemble_heldout(model, val)
    nll, reward_logits, reward_target, done_logit, terminated = _terms(model, val)
    return {
        "nll_per_dim": float(nll.mean()) / model.cfg.latent if len(nll) else float("nan"),
        "reward_accuracy": float((reward_logits.argmax(-1) == reward_target).float().mean()),
        "termination_accuracy": float(((done_logit > 0) == terminated).float().mean()),
    }


class WithState:
    """A recurrent M as dynamics over C's input x = [z, h], so dream training, Dyna and
    the dream pictures step it as they step the MLP M."""

    def __init__(self, model: RecurrentM) -> None:
        self.model, self.latent = model, model.cfg.latent

    def start(self, z: np.ndarray) -> np.ndarray:
        """C's inputs at the start of episodes from latents z (B, D): h = 0."""
        return np.concatenate([z, np.zeros((len(z), self.model.memory), z.dtype)], 1)

    def reward_probs(
        self, x: torch.Tensor, a: torch.Tensor, generator: torch.Generator | None = None
    ) -> torch.Tensor:
        """M's P(reward class) (B, 4) of action a at C's input x = [z, h] (an rnn M draws
        nothing here, so `generator` is unused)."""
        device = self.model.cell.weight_ih.device if hasattr(self.model, "cell") else x.device
        x, a = x.to(device), a.to(device)
        return self.model.reward_probs(x[:, : self.latent], a, x[:, self.latent :])

    def step(
        self,
        x: torch.Tensor,
        a: torch.Tensor,
        temperature: float = 1.0,
        generator: torch.Generator | None = None,
    ) -> Step:
        z, h = x[:, : self.latent], x[:, self.latent :]
        out = self.model.step(z, a, h, temperature, generator)
        return Step(torch.cat([out.z, out.h], -1), out.reward, out.done)

    def step_samples(
        self,
        x: torch.Tensor,
        a: torch.Tensor,
        samples: int,
        temperature: float = 1.0,
        generator: torch.Generator | None = None,
    ) -> Step:
        """`step` of every row repeated `samples` times (the planner's K draws of a
        branch): M's networks once per distinct row where M has `step_samples` (the rnn M;
        an ensemble of them steps every copy)."""
        if not hasattr(self.model, "step_samples"):
            x, a = x.repeat_interleave(samples, 0), a.repeat_interleave(samples, 0)
            return self.step(x, a, temperature, generator)
        z, h = x[:, : self.latent], x[:, self.latent :]
        out = self.model.step_samples(z, a, h, samples, temperature, generator)
        return Step(torch.cat([out.z, out.h], -1), out.reward, out.done)
