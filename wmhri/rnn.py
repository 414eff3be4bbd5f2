"""The recurrent M (World Models' MDN-RNN): a GRU over (z, a) with M's three heads.

h' = GRU([z, a], h) carries what earlier frames showed; the mixture over the next latent,
the reward class and the termination logit all read [h', z, a]. C reads [z, h] (h: the
state before this step's action), so a task whose current frame hides what to do (the
`memory` and `sequence` tasks) can still be solved from h. Trained on whole recorded
episodes, each from h = 0; `step` is the one recurrent step, batched over rows, that
training unrolls too, so imagination and training cannot disagree.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import torch
from torch import nn
from torch.nn import functional as F

from wmhri.model import REWARDS, Mixture, Step, draw, mixture_nll, mlp, reward_class, split_mixture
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

    def initial_state(self, rows: int) -> torch.Tensor:
        """h at the start of an episode (B, H): zeros."""
        return torch.zeros(rows, self.cfg.state, device=self.cell.weight_ih.device)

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

    @torch.inference_mode()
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
        u = torch.rand((len(z), 1), generator=generator, dtype=z.dtype).to(z.device)
        noise = torch.randn((len(z), self.cfg.latent), generator=generator, dtype=z.dtype)
        h_next, x = self.advance(z, a, h)
        mix, reward_logits, done_logit = self.outputs(x)
        return RecurrentStep(
            draw(mix, u, noise.to(z.device), temperature),
            REWARDS.to(z.device, z.dtype)[reward_logits.argmax(-1)],
            done_logit > 0,
            h_next,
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


def episode_batch(tr: dict[str, np.ndarray], keep: np.ndarray | None = None) -> Batch:
    """A transitions artefact's arrays as padded episodes: every tensor (E, T, ...) with
    `mask` (E, T) marking real steps. `keep` (T,) selects transitions (whole episodes)."""
    keep = np.ones(len(tr["action"]), bool) if keep is None else keep
    names = {"z": "mu", "z_logvar": "logvar", "a": "action", "reward": "reward"}
    names |= {"z_next": "next_mu", "terminated": "terminated"}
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
def inputs_along(model: RecurrentWorldModel, tr: dict[str, np.ndarray]) -> np.ndarray:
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
    loss = F.cross_entropy(reward_logits, reward_target)
    loss = loss + F.binary_cross_entropy_with_logits(done_logit, terminated.float())
    return loss + nll.sum() / max(1, len(nll)) / model.cfg.latent


@torch.no_grad()
def recurrent_heldout_metrics(model: RecurrentWorldModel, val: Batch) -> dict[str, float]:
    """Held-out NLL per latent dimension and reward / termination accuracy per step."""
    model.eval()
    nll, reward_logits, reward_target, done_logit, terminated = _terms(model, val)
    return {
        "nll_per_dim": float(nll.mean()) / model.cfg.latent if len(nll) else float("nan"),
        "reward_accuracy": float((reward_logits.argmax(-1) == reward_target).float().mean()),
        "termination_accuracy": float(((done_logit > 0) == terminated).float().mean()),
    }


class WithState:
    """A recurrent M as dynamics over C's input x = [z, h], so dream training, Dyna and
    the dream pictures step it as they step the MLP M."""

    def __init__(self, model: RecurrentWorldModel) -> None:
        self.model, self.latent = model, model.cfg.latent

    def start(self, z: np.ndarray) -> np.ndarray:
        """C's inputs at the start of episodes from latents z (B, D): h = 0."""
        return np.concatenate([z, np.zeros((len(z), self.model.cfg.state), z.dtype)], 1)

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
