"""V: a convolutional VAE that compresses 64x64 RGB scenes into a few latent numbers."""

from __future__ import annotations

from dataclasses import dataclass
from itertools import pairwise

import numpy as np
import torch
from torch import nn
from torch.nn import functional as F

from wmhri import checkpoints
from wmhri.augment import apply_jitter, augment, fixed_views
from wmhri.runtime import device_of
from wmhri.task import N_ACTIONS, REWARD_VALUES
from wmhri.training import Batch, FitConfig, class_weights, fit

OBJECTIVES = (
    "reconstruct", "augment", "predictive", "predictive-augment", "multistep", "multistep-free"
)  # fmt: skip
MULTISTEP = ("multistep", "multistep-free")  # also the second step's reward, the last action
AUGMENTED = ("augment", "predictive-augment", *MULTISTEP)  # encode jittered copies (augment.py)
PREDICTIVE = ("predictive", "predictive-augment", *MULTISTEP)  # learn from rewards (explore.py)
FREE = ("multistep-free",)  # the decoder learns from the latent; the latent not from the decoder


@dataclass(frozen=True)
class VAEConfig:
    """Architecture and loss of V."""

    latent: int = 4  # latent dimensions (the paper's 4)
    size: int = 64  # input height and width; must be divisible by 16
    channels: tuple[int, ...] = (16, 32, 64, 128)  # conv channels, each layer halving the size
    beta: float = 1.0  # weight of the KL term against the summed reconstruction error
    objective: str = "reconstruct"  # the paper's; augment; predictive (see train_vae)
    predict_weight: float = 300.0  # predictive: weight of the reward and episode-end terms
    consistency_weight: float = 1.0  # predictive: weight of the next-latent term (larger diverges)
    head_hidden: int = 64  # predictive: hidden units of the heads on (z, action)
    head_batch: int = 128  # predictive: transitions (and step pairs) per minibatch of images
    balance: float = 0.0  # predictive: reward classes weighted by frequency ** -balance
    copies: int = 0  # reading: also encode this many fixed jittered copies and average (encode)


def _mlp(n_in: int, width: int, n_out: int) -> nn.Module:
    return nn.Sequential(
        nn.Linear(n_in, width),
        nn.ReLU(),
        nn.Linear(width, width),
        nn.ReLU(),
        nn.Linear(width, n_out),
    )


def _conv_block(cin: int, cout: int) -> nn.Module:
    return nn.Sequential(nn.Conv2d(cin, cout, 4, 2, 1), nn.ReLU())


def _deconv_block(cin: int, cout: int, last: bool) -> nn.Module:
    layer = nn.ConvTranspose2d(cin, cout, 4, 2, 1)
    return layer if last else nn.Sequential(layer, nn.ReLU())


class VAE(nn.Module):
    """Encoder q(z|x) = N(mu, exp(logvar)) and decoder p(x|z) with Gaussian pixels."""

    def __init__(self, cfg: VAEConfig) -> None:
        super().__init__()
        self.cfg = cfg
        ch = (3, *cfg.channels)
        self.bottom = cfg.size // 2 ** len(cfg.channels)
        flat = ch[-1] * self.bottom**2
        self.encoder = nn.Sequential(*[_conv_block(a, b) for a, b in pairwise(ch)], nn.Flatten())
        self.to_stats = nn.Linear(flat, 2 * cfg.latent)
        self.from_latent = nn.Linear(cfg.latent, flat)
        rev = ch[::-1]
        self.decoder = nn.Sequential(
            *[_deconv_block(a, b, i == len(rev) - 2) for i, (a, b) in enumerate(pairwise(rev))]
        )
        if cfg.objective in PREDICTIVE:  # reward class (4), end (1) and next latent (D)
            out = len(REWARD_VALUES) + 1 + cfg.latent
            self.heads = _mlp(cfg.latent + N_ACTIONS, cfg.head_hidden, out)
        if cfg.objective in MULTISTEP:  # the second step's reward and end; the last action
            self.second = _mlp(cfg.latent + 2 * N_ACTIONS, cfg.head_hidden, len(REWARD_VALUES) + 1)
            self.recall = _mlp(cfg.latent, cfg.head_hidden, N_ACTIONS)

    def encode(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """x (B, 3, H, W) in [0, 1] -> mu, logvar (B, D)."""
        mu, logvar = self.to_stats(self.encoder(x)).chunk(2, dim=-1)
        return mu, logvar.clamp(-12.0, 6.0)

    def draw(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """A latent drawn from q(z|x) by the reparameterisation, and q's mu and logvar."""
        mu, logvar = self.encode(x)
        return mu + torch.randn_like(mu) * (0.5 * logvar).exp(), mu, logvar

    def decode(self, z: torch.Tensor) -> torch.Tensor:
        """z (B, D) -> reconstruction (B, 3, H, W) in [0, 1]."""
        h = self.from_latent(z).view(len(z), self.cfg.channels[-1], self.bottom, self.bottom)
        return torch.sigmoid(self.decoder(F.relu(h)))

    def loss(
        self, x: torch.Tensor, seen: torch.Tensor | None = None
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Per-sample (reconstruction of x summed over pixels, KL), each (B,), encoding
        `seen` (an augmented copy of x) when given, x itself otherwise."""
        z, mu, logvar = self.draw(x if seen is None else seen)
        drawn = z.detach() if self.cfg.objective in FREE else z
        recon = ((self.decode(drawn) - x) ** 2).flatten(1).sum(1)
        kl = 0.5 * (mu**2 + logvar.exp() - 1 - logvar).sum(1)
        return recon, kl

    def predictive_loss(
        self,
        x: torch.Tensor,
        action: torch.Tensor,
        reward_class: torch.Tensor,
        done: torch.Tensor,
        x_next: torch.Tensor,
        weight: torch.Tensor | None = None,
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Per-sample (B,) losses of the heads on a batch of real transitions: (cross-entropy
        of the observed reward class plus that of the episode's end given (z, action);
        where the episode went on, the squared distance of the predicted next latent from the
        next image's latent mean, held fixed as in TD-MPC's latent consistency). What a
        background or a light changes predicts none of these, so the latent has no reason to
        keep it. `weight` (one per reward class) weighs each transition's cross-entropy by
        its observed class (`class_weights`)."""
        z = self.draw(x)[0]  # (B, D)
        out = self.heads(torch.cat([z, F.one_hot(action, N_ACTIONS).to(z.dtype)], -1))
        k = len(REWARD_VALUES)
        ce = F.cross_entropy(out[:, :k], reward_class, weight=weight, reduction="none")
        end = F.binary_cross_entropy_with_logits(out[:, k], done, reduction="none")
        with torch.no_grad():
            target = self.encode(x_next)[0]
        consistency = ((out[:, k + 1 :] - target) ** 2).sum(-1) * (1 - done)
        return ce + end, consistency

    def multistep_loss(
        self,
        x: torch.Tensor,
        actions: torch.Tensor,
        second_reward: torch.Tensor,
        second_done: torch.Tensor,
        x_next: torch.Tensor,
        weight: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """Per-sample (B,) losses of what one step's reward cannot tell apart, on pairs of
        consecutive real steps: the cross-entropy of the second step's reward class and end
        given (z of the first image, both actions), and that of the first action given the
        second image's z alone (what the robot just did, such as the object it now holds).

        Two states that pay the same for every action (pointing at 1 or at 2 while holding
        3: put 3 back) differ in what the next action pays, and states after which every
        action pays the same (a handover asked while holding 1, 2 or 3) differ in what led
        there. Actions and rewards only: no state label."""
        z = self.draw(x)[0]
        both = F.one_hot(actions, N_ACTIONS).to(z.dtype).flatten(1)  # (B, 2 * A)
        out = self.second(torch.cat([z, both], -1))
        k = len(REWARD_VALUES)
        ce = F.cross_entropy(out[:, :k], second_reward, weight=weight, reduction="none")
        end = F.binary_cross_entropy_with_logits(out[:, k], second_done, reduction="none")
        recall = F.cross_entropy(self.recall(self.draw(x_next)[0]), actions[:, 0], reduction="none")
        return ce + end + recall


def to_tensor(images: np.ndarray) -> torch.Tensor:
    """uint8 (N, H, W, 3) -> float (N, 3, H, W) in [0, 1]."""
    return torch.from_numpy(np.ascontiguousarray(images)).permute(0, 3, 1, 2).float() / 255.0


def to_images(x: torch.Tensor) -> np.ndarray:
    """float (N, 3, H, W) in [0, 1] -> uint8 (N, H, W, 3)."""
    return (x.clamp(0, 1) * 255).round().byte().permute(0, 2, 3, 1).cpu().numpy()


@torch.inference_mode()
def encode(vae: VAE, images: np.ndarray, batch_size: int = 512) -> tuple[np.ndarray, np.ndarray]:
    """Batched, no-grad encoding: uint8 images (N, H, W, 3) -> mu, logvar (N, D) float32.

    A V with `copies: K` reads each image as the mean of its latent means (and log-variances)
    over the image and K jittered copies of it (test-time augmentation with augment.py's
    jitter, which the augmenting objectives train V on). The copies are augment.fixed_views,
    the same K changes for every image, so a latent never depends on the batch or a seed.
    """
    vae.eval()
    views = fixed_views(vae.cfg.copies) if vae.cfg.copies else None
    step = max(1, batch_size // (1 + vae.cfg.copies))
    mus, logvars = [], []
    for start in range(0, len(images), step):
        x = to_tensor(images[start : start + step]).to(device_of(vae))
        mu, logvar = (t.cpu() for t in _read(vae, x, views))
        mus.append(mu)
        logvars.append(logvar)
    if not mus:
        empty = np.zeros((0, vae.cfg.latent), np.float32)
        return empty, empty.copy()
    return torch.cat(mus).numpy(), torch.cat(logvars).numpy()


def _read(vae: VAE, x: torch.Tensor, views) -> tuple[torch.Tensor, torch.Tensor]:
    """V's mu and logvar of x (B, 3, H, W), averaged over x and its fixed `views` (Jitter)."""
    if views is None:
        return vae.encode(x)
    k, b = len(views.scale), len(x)
    copies = apply_jitter(x.repeat(k, 1, 1, 1), views.take(torch.arange(k).repeat_interleave(b)))
    mu, logvar = vae.encode(torch.cat([x, copies]))
    return mu.view(k + 1, b, -1).mean(0), logvar.view(k + 1, b, -1).mean(0)


@torch.inference_mode()
def decode(vae: VAE, z: np.ndarray, batch_size: int = 512) -> np.ndarray:
    """Batched, no-grad decoding: latents (..., D) -> uint8 images (..., H, W, 3)."""
    vae.eval()
    flat = torch.from_numpy(np.ascontiguousarray(z, np.float32)).reshape(-1, vae.cfg.latent)
    flat = flat.to(device_of(vae))
    out = [to_images(vae.decode(flat[s : s + batch_size])) for s in range(0, len(flat), batch_size)]
    images = np.concatenate(out) if out else np.zeros((0, vae.cfg.size, vae.cfg.size, 3), np.uint8)
    return images.reshape(*z.shape[:-1], *images.shape[1:])


def train_vae(
    cfg: VAEConfig,
    fit_cfg: FitConfig,
    train_images: np.ndarray,
    val_images: np.ndarray,
    gen: torch.Generator,
    device: torch.device | str = "cpu",
    transitions: dict[str, np.ndarray] | None = None,
) -> tuple[VAE, np.ndarray]:
    """Train V on uint8 images; returns the model and its (epochs, 3) loss curve.

    `reconstruct` is the paper's VAE. `augment` encodes a jittered copy of each image and
    reconstructs the original. `predictive` adds to the VAE's loss, for every minibatch of
    images, the heads' losses (`VAE.predictive_loss`, weighted by `predict_weight` and
    `consistency_weight`) on a random minibatch of `transitions`
    (explore.random_transitions; indices into `train_images`): rewards and episode ends,
    never state labels. `predictive-augment` does both, jittering the heads' images too.
    `multistep` adds `VAE.multistep_loss` (same weight) on a minibatch of consecutive step
    pairs; `multistep-free` also stops the reconstruction's gradient at the latent, so only
    the heads and the KL shape it and the decoder learns to draw what they kept.
    The validation loss is the VAE's alone.
    """
    vae = VAE(cfg).to(device)
    if cfg.objective in PREDICTIVE:
        if transitions is None or len(transitions["action"]) == 0:
            raise ValueError("the predictive objective needs real transitions")
        bank = to_tensor(train_images).to(device)
        play = {k: torch.from_numpy(v).to(device) for k, v in transitions.items()}
        pairs = torch.from_numpy(step_pairs(transitions)).to(device)
        if cfg.objective in MULTISTEP and len(pairs) == 0:
            raise ValueError("the multistep objectives need episodes of two steps or more")
        k = len(REWARD_VALUES)
        weight = class_weights(play["reward_class"].cpu(), k, cfg.balance).to(device)
        weight2 = class_weights(play["reward_class"][pairs + 1].cpu(), k, cfg.balance).to(device)

    def loss_fn(batch: Batch) -> torch.Tensor:
        x = batch["x"]
        jitter = cfg.objective in AUGMENTED and vae.training  # validation images stay clean
        seen = augment(x, gen) if jitter else None
        recon, kl = vae.loss(x, seen)
        loss = (recon + cfg.beta * kl).mean()
        if cfg.objective in PREDICTIVE and vae.training:
            n = cfg.head_batch
            i = torch.randint(len(play["action"]), (n,), generator=gen).to(bank.device)
            now = bank[play["image_index"][i]]
            outcome, consistency = vae.predictive_loss(
                augment(now, gen) if cfg.objective in AUGMENTED else now,
                play["action"][i],
                play["reward_class"][i],
                play["done"][i],
                bank[play["next_image_index"][i]],
                weight,
            )
            loss = loss + cfg.predict_weight * outcome.mean()
            loss = loss + cfg.consistency_weight * consistency.mean()
        if cfg.objective in MULTISTEP and vae.training:
            n = cfg.head_batch
            j = pairs[torch.randint(len(pairs), (n,), generator=gen).to(bank.device)]
            ahead = vae.multistep_loss(
                augment(bank[play["image_index"][j]], gen),
                torch.stack([play["action"][j], play["action"][j + 1]], -1),
                play["reward_class"][j + 1],
                play["done"][j + 1],
                augment(bank[play["next_image_index"][j]], gen),
                weight2,
            )
            loss = loss + cfg.predict_weight * ahead.mean()
        return loss

    curve = fit(
        vae,
        loss_fn,
        {"x": to_tensor(train_images)},
        {"x": to_tensor(val_images)},
        fit_cfg,
        gen,
        "train-vae",
    )
    return vae, curve


def step_pairs(transitions: dict[str, np.ndarray]) -> np.ndarray:
    """Indices i of `transitions` (explore.random_transitions, in episode order) whose row
    i + 1 is the next step of the same episode."""
    if len(transitions["action"]) < 2:
        return np.zeros(0, np.int64)
    went_on = transitions["done"][:-1] == 0
    joined = transitions["image_index"][1:] == transitions["next_image_index"][:-1]
    return np.flatnonzero(went_on & joined).astype(np.int64)


def probe_predictions(
    vae: VAE, images: np.ndarray, train_images: np.ndarray, train_states: np.ndarray
) -> np.ndarray:
    """The nearest-centroid probe: each image's state (N,) as the state whose mean training
    latent is nearest its latent mean."""
    centroids = state_centroids(encode(vae, train_images)[0], train_states)
    return nearest(encode(vae, images)[0], centroids)


@torch.no_grad()
def validation_metrics(
    vae: VAE, images: np.ndarray, states: np.ndarray, predicted: np.ndarray
) -> dict[str, float]:
    """Reconstruction MSE per pixel, KL per image, and the state probe's accuracy, from its
    `predicted` states (`probe_predictions`)."""
    mu, logvar = encode(vae, images)
    recon = decode(vae, mu).astype(np.float32) / 255.0
    mse = float(((recon - images.astype(np.float32) / 255.0) ** 2).mean())
    kl = float((0.5 * (mu**2 + np.exp(logvar) - 1 - logvar).sum(1)).mean())
    probe = float((predicted == states).mean())
    return {"recon_mse": mse, "kl": kl, "probe_accuracy": probe}


def probe_confusions(
    predicted: np.ndarray, states: np.ndarray, top: int = 3, n_states: int | None = None
) -> list[tuple[int, int, float]]:
    """The probe's most frequent mistakes: (true state, predicted state, fraction of the
    true state's images), largest first; empty when the probe makes none."""
    n_states = n_states or int(max(states.max(), predicted.max())) + 1
    counts = np.zeros((n_states, n_states), np.int64)
    np.add.at(counts, (states, predicted), 1)
    per_state = np.maximum(counts.sum(1, keepdims=True), 1)
    np.fill_diagonal(counts, 0)
    order = np.argsort(-counts, axis=None, kind="stable")[:top]
    pairs = [np.unravel_index(i, counts.shape) for i in order]
    return [
        (int(t), int(p), float(counts[t, p] / per_state[t, 0])) for t, p in pairs if counts[t, p]
    ]


def pca_2d(latents: np.ndarray) -> np.ndarray:
    """(N, D) latents projected onto their first two principal axes: (N, 2)."""
    centred = latents - latents.mean(0)
    _, _, vt = np.linalg.svd(centred, full_matrices=False)
    axes = vt[:2] if len(vt) >= 2 else np.vstack([vt, np.zeros_like(vt)])
    return (centred @ axes.T).astype(np.float32)


def state_centroids(
    latents: np.ndarray, states: np.ndarray, n_states: int | None = None
) -> np.ndarray:
    """(S, D) mean latent of each state (of each view, in a bank of another task)."""
    n_states = n_states or int(states.max()) + 1
    return np.stack([latents[states == s].mean(0) for s in range(n_states)]).astype(np.float32)


def nearest(latents: np.ndarray, centroids: np.ndarray) -> np.ndarray:
    """Index of the nearest centroid of each latent (N,)."""
    return ((latents[:, None, :] - centroids[None]) ** 2).sum(-1).argmin(1)


def load_vae(path):
    """V from a `vae` artefact, and the artefact (its data and attributes)."""
    return checkpoints.load(path, "vae", VAEConfig, VAE)
