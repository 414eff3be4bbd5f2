"""`wmhri train-vae`: fit V on the image bank."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Annotated, NamedTuple

import numpy as np
import typer

from stages._options import DeviceOption, choice
from wmhri import artefacts, checkpoints
from wmhri.console import err, progress
from wmhri.env import ImageBank
from wmhri.errors import UsageError, WmhriError
from wmhri.explore import learned_transitions, random_transitions
from wmhri.params import check_options
from wmhri.plots import grid, save_csv, save_json, save_png, scatter
from wmhri.runtime import resolve_device, seed_everything, set_threads
from wmhri.scenes import refuse_test_bank
from wmhri.task import STATE_NAMES
from wmhri.training import FitConfig
from wmhri.vision import (
    MULTISTEP,
    OBJECTIVES,
    PREDICTIVE,
    VAEConfig,
    decode,
    encode,
    pca_2d,
    probe_confusions,
    probe_predictions,
    step_pairs,
    train_vae,
    validation_metrics,
)

D = VAEConfig()


def command(
    images: Annotated[Path, typer.Option(help="Image bank (generate-images).")] = Path(
        "data/images.h5"
    ),
    latent: Annotated[int, typer.Option(help="Latent dimensions.")] = D.latent,
    beta: Annotated[float, typer.Option(help="Weight of the KL term.")] = D.beta,
    objective: Annotated[
        choice(OBJECTIVES),
        typer.Option(
            help="reconstruct: the paper's VAE; augment: encode randomly shifted, zoomed and "
            "colour-jittered copies and reconstruct the originals; predictive: also predict, "
            "from (z, action), the reward, the episode's end and the next latent of --interact "
            "random-action episodes (rewards only, no state labels); predictive-augment: both; "
            "multistep: also the second step's reward and the last action, from pairs of "
            "steps; multistep-free: that, with the reconstruction kept out of the latent."
        ),
    ] = D.objective,
    interact: Annotated[
        int,
        typer.Option(
            help="predictive: real episodes of random actions to learn from (counted as real "
            "interaction in the metrics)."
        ),
    ] = 0,
    head_batch: Annotated[
        int,
        typer.Option(
            help="predictive: real transitions (and pairs of steps) the heads learn from per "
            "minibatch of images."
        ),
    ] = D.head_batch,
    balance: Annotated[
        float,
        typer.Option(
            help="predictive: weigh the heads' reward classes by frequency ** -BALANCE (0: as "
            "observed; 1: each class alike, so rare outcomes such as a handover's count)."
        ),
    ] = D.balance,
    rounds: Annotated[
        int,
        typer.Option(
            help="predictive: train V this many times, each round's V letting collect's "
            "label-free DQN play --round-episodes more episodes from its latents, and the "
            "next V learn from all the play so far (World Models' iteration, applied to V)."
        ),
    ] = 1,
    round_episodes: Annotated[
        int, typer.Option(help="--rounds: real episodes each later round plays.")
    ] = 1000,
    round_epsilon_floor: Annotated[
        float,
        typer.Option(
            help="--rounds: exploration the round's DQN keeps after its decay (collect's "
            "--epsilon-floor), so it still tries wrong actions in the rare states."
        ),
    ] = 0.3,
    copies: Annotated[
        int,
        typer.Option(
            help="Read every image (for the probe and every later stage) as the mean of V's "
            "latent over it and this many fixed jittered copies (augment.py's jitter, which the "
            "augmenting objectives train on); 0: the image alone. Training is unchanged."
        ),
    ] = D.copies,
    epochs: Annotated[int, typer.Option(help="Training epochs.")] = 60,
    batch_size: Annotated[int, typer.Option(help="Minibatch size.")] = 32,
    lr: Annotated[float, typer.Option(help="Adam learning rate.")] = 1e-3,
    seed: Annotated[int, typer.Option(help="Random seed.")] = 0,
    out: Annotated[Path, typer.Option(help="Output VAE artefact.")] = Path("data/vae.h5"),
    metrics: Annotated[Path, typer.Option(help="Metrics JSON.")] = Path("data/metrics/vae.json"),
    plots: Annotated[Path, typer.Option(help="Folder for the loss curve and recon PNG.")] = Path(
        "data/plots"
    ),
    min_probe: Annotated[
        float,
        typer.Option(
            help="Health check: warn when V's nearest-centroid state probe on the validation "
            "images is below this."
        ),
    ] = 0.99,
    strict: Annotated[
        bool, typer.Option(help="Make a failed health check an error (exit 1, nothing written).")
    ] = False,
    device: DeviceOption = "auto",
) -> None:
    """Train the convolutional VAE (V) that maps scenes to a small latent."""
    check_options("vae", latent=latent, beta=beta, epochs=epochs, batch_size=batch_size, lr=lr)
    check_options("vae", min_probe=min_probe, head_batch=head_batch, balance=balance, copies=copies)
    rounds_cfg = Rounds(rounds, round_episodes, round_epsilon_floor)
    _check_play(objective, interact, rounds_cfg, seed)
    dev = resolve_device(device)
    artefacts.prepare_outputs(out, metrics, plots / "vae_loss.csv", plots / "vae_latents.png")
    bank = _training_bank(images)
    train, val = bank["split"] == 0, bank["split"] == 1
    set_threads()
    gen = seed_everything(seed)
    shape = dict(beta=beta, objective=objective, head_batch=head_batch, balance=balance)
    cfg = VAEConfig(latent, bank["images"].shape[1], **shape)
    x, s = bank["images"], bank["state"]
    names, task = tuple(str(n) for n in bank["state_names"]), bank.attrs.get("task", "pickplace")
    train_bank = ImageBank(x[train], s[train], names=names, task=task)
    play = _play(objective, train_bank, interact, seed)
    fit_cfg = FitConfig(epochs, batch_size, lr)
    vae, curve, play, history = _fit_rounds(
        rounds_cfg, cfg, fit_cfg, train_bank, x[val], s[val], gen, dev, play, seed, copies
    )
    predicted = probe_predictions(vae, x[val], x[train], s[train])
    report = validation_metrics(vae, x[val], s[val], predicted)
    report |= _real_cost(play, interact + (rounds - 1) * round_episodes) | history
    confusions = probe_confusions(predicted, s[val], n_states=len(names))
    done_all = rounds > 1 and objective == "multistep-free"
    per_state = int(np.bincount(s, minlength=len(names)).min())  # fewest of any state
    remedy = after_rounds(per_state) if done_all else REMEDIES[objective]
    health = _health(remedy, report, min_probe, confusions, names)
    if health["warning"] and strict:
        raise WmhriError(f"train-vae --strict: {health['warning']}; nothing written")
    params = dict(latent=latent, interact=interact, epochs=epochs, batch_size=batch_size, lr=lr)
    params |= shape | rounds_cfg.params() | dict(copies=copies, seed=seed)
    inputs, attrs = {"images": images}, {"health": health, "task": task}
    checkpoints.save(
        out, "vae", vae, {"loss_curve": curve}, params=params, inputs=inputs, attrs=attrs
    )
    save_json(metrics, report)
    save_csv(plots / "vae_loss.csv", ["epoch", "train_loss", "val_loss"], curve)
    _save_pictures(plots, vae, x[val], s[val], report["probe_accuracy"], names)
    _announce(out, report, health["warning"])


def _announce(out: Path, report: dict, warning: str | None) -> None:
    err.print(
        f"wrote {out}: val recon MSE {report['recon_mse']:.4f}, "
        f"state probe {report['probe_accuracy']:.1%}"
    )
    if warning:
        err.print(f"[yellow]warning: {warning}", soft_wrap=True)


def _play(objective: str, bank: ImageBank, episodes: int, seed: int) -> dict | None:
    """The random-action transitions a predictive V learns from (None for the others)."""
    if objective not in PREDICTIVE:
        return None
    play = random_transitions(bank, episodes, seed)
    if objective in MULTISTEP and len(step_pairs(play)) == 0:
        raise UsageError(f"--interact {episodes}: no episode of two steps; --objective "
                         f"{objective} learns from pairs of steps: play more")  # fmt: skip
    return play


class Rounds(NamedTuple):
    """`--rounds`: how many Vs, and each later round's play."""

    n: int
    episodes: int
    epsilon_floor: float

    def params(self) -> dict:
        return {"rounds": self.n, "round_episodes": self.episodes,
                "round_epsilon_floor": self.epsilon_floor}  # fmt: skip


def _check_play(objective: str, interact: int, rounds: Rounds, seed: int) -> None:
    """Refuse play options out of range or that the objective cannot use (a UsageError
    naming the option)."""
    check_options("vae", interact=interact, **rounds.params())
    check_options("", seed=seed)
    if objective in PREDICTIVE and interact < 1:
        raise UsageError(f"--objective {objective} needs --interact EPISODES (e.g. 2000)")
    if rounds.n > 1 and objective not in PREDICTIVE:
        raise UsageError(f"--rounds {rounds.n}: --objective {objective} learns from no play; "
                         "give a predictive one (e.g. --objective multistep-free)")  # fmt: skip


def _fit_rounds(
    rounds: Rounds, cfg, fit_cfg, bank: ImageBank, val_x, val_s, gen, dev, play, seed, copies=0
):
    """Train V `rounds.n` times, from scratch each time: after each round but the last, the
    round's V lets collect's DQN play `rounds.episodes` episodes on the training images
    (`learned_transitions`, label-free; round 2's is `collect --seed SEED`'s), added to the
    play the next V learns from. Returns the last V, its loss curve, all the play, and each
    round's validation metrics (the labels score the rounds, never train them). The last V
    reads images through `copies` jittered copies (vision.encode); the rounds' play reads
    each image alone, as V trained."""
    scores = []
    for r in range(rounds.n):
        vae, curve = train_vae(cfg, fit_cfg, bank.images, val_x, gen, dev, play)
        if rounds.n > 1:
            predicted = probe_predictions(vae, val_x, bank.images, bank.states)
            scores.append(validation_metrics(vae, val_x, val_s, predicted))
            err.print(
                f"round {r + 1} of {rounds.n}: state probe {scores[-1]['probe_accuracy']:.1%}"
            )
        if r < rounds.n - 1:
            bar = lambda it, n, r=r: progress(it, n, f"round {r + 2} play")  # noqa: E731
            more = learned_transitions(
                vae, bank, rounds.episodes, seed + r, rounds.epsilon_floor, dev, bar=bar
            )
            play = {k: np.concatenate([play[k], more[k]]) for k in play}
    vae.cfg = replace(vae.cfg, copies=copies)  # how V reads images from here on
    return vae, curve, play, ({"rounds": scores} if scores else {})


def _real_cost(play: dict | None, episodes: int) -> dict[str, int]:
    """The real interaction V's training took: the predictive objectives' random play."""
    steps = 0 if play is None else len(play["action"])
    return {"real_episodes": episodes if play is not None else 0, "real_steps": steps}


_FALLBACK = "more images per state, or --latent 8 (a fallback: the paper's V has 4)"
_ROUNDS = (
    "a second V that also learns from a DQN's play on the first V's latents; its closest "
    "measured recipe reached 93-98% on photo tuning seeds, README"
)
_TO_MULTISTEP = (
    "try --objective multistep --interact 2000 (learns what the next two steps pay and what "
    f"was just done), more --epochs, {_FALLBACK}"
)
REMEDIES = {  # what to try next, by the objective that fell short
    "reconstruct": _TO_MULTISTEP,
    "augment": _TO_MULTISTEP,
    "predictive": _TO_MULTISTEP,
    "predictive-augment": _TO_MULTISTEP,
    # Random play barely helps a multistep V on the photo style (README: 6,000 episodes,
    # +0.8 points) nor did 150 epochs or --latent 8; a multistep-free V that also learnt
    # from a DQN's play on a first V's latents did (scripts/vae_play.py, photo tuning seeds
    # 0-2: 93-98%, +3.3 to +17.0 points over the first V)
    "multistep": f"try --objective multistep-free --rounds 2 ({_ROUNDS}), or --latent 8 (did "
    "not help multistep on photo: 90.0 against 92.1%, one seed)",
    "multistep-free": f"try --rounds 2 ({_ROUNDS}), --objective multistep (keeps what the "
    f"decoder draws), {_FALLBACK}",
}
MORE_IMAGES = 1000  # images a state that gave a V in rounds a better probe (a lead, README)
MORE_STEPS = "--epochs 30 --interact 6000"  # what those Vs trained with (at 1,000 a state,
#   30 epochs are 9,000 minibatch steps a round: 5x the 300-a-state runs' steps)


def after_rounds(per_state: int) -> str:
    """What is left to try for a multistep-free V already in rounds, read from the bank's
    fewest images of any one state: more images (and gradient steps) while it has fewer than
    MORE_IMAGES (a lead: such Vs probed 98.7 and 98.0% on a held-out photo tuning bank, against
    98.2 and 97.2% for the same two seeds at 300 a state and a fifth of the steps, README),
    else the fallback."""
    fallback = "--latent 8 (a fallback: the paper's V has 4)"
    if per_state < MORE_IMAGES:
        return (
            f"try more images a state (this bank has {per_state}): generate-images "
            f"--per-state {MORE_IMAGES}, or more photos in --from-dir, with train-vae "
            f"{MORE_STEPS} (on a held-out photo bank two tuning seeds probed 98.7 and 98.0% at "
            f"{MORE_IMAGES} a state, against 98.2 and 97.2% at 300; a lead), or {fallback}"
        )
    return f"this bank already has {per_state} images a state; try {fallback}"


def _health(remedy: str, report: dict, min_probe: float, pairs: list, names=STATE_NAMES) -> dict:
    """The probe, its worst confusions (`probe_confusions`, by the bank's state `names`),
    and a one-line warning with a remedy when the probe is below `min_probe` (empty when V
    is healthy)."""
    named = [[names[t], names[p], round(f, 4)] for t, p, f in pairs]
    warning = ""
    if report["probe_accuracy"] < min_probe:
        worst = "; ".join(f"{t} read as {p} ({f:.0%})" for t, p, f in named) or "none"
        warning = (
            f"V's state probe is {report['probe_accuracy']:.1%}, below --min-probe "
            f"{min_probe:.0%} (most confused: {worst}); {remedy}"
        )
    return {
        "probe_accuracy": report["probe_accuracy"],
        "min_probe": min_probe,
        "confusions": named,
        "warning": warning,
    }


def _training_bank(images: Path) -> artefacts.Artefact:
    """A training bank V can learn from: square images of a side divisible by 16, and both
    training and validation images."""
    bank = artefacts.read(images, "images")
    refuse_test_bank(bank.attrs.get("role", "train"), images)
    size = bank["images"].shape[1]
    if size % 16 or bank["images"].shape[2] != size:
        raise WmhriError(
            f"{images}: images are {bank['images'].shape[1:3]}, V needs square "
            "images with a side divisible by 16 (e.g. --size 64)"
        )
    if not (bank["split"] == 1).any() or not (bank["split"] == 0).any():
        raise WmhriError(
            f"{images}: needs both training and validation images; "
            "regenerate with --val-fraction between 0 and 1"
        )
    return bank


def _save_pictures(plots: Path, vae, images, states, probe: float, names=STATE_NAMES):
    """vae_recon.png (originals over reconstructions) and vae_latents.png (a PCA scatter of
    the validation latents, coloured by state)."""
    save_png(plots / "vae_recon.png", _recon_sheet(vae, images, states))
    title = f"validation latents, PCA (state probe {probe:.1%})"
    points = pca_2d(encode(vae, images)[0])
    save_png(plots / "vae_latents.png", scatter(points, states, list(names), title))


def _recon_sheet(vae, images: np.ndarray, states: np.ndarray) -> np.ndarray:
    """One column per state: a validation image over its reconstruction."""
    first = [np.flatnonzero(states == k)[:1] for k in range(int(states.max()) + 1)]
    originals = images[np.concatenate(first)]  # states without a validation image are skipped
    recon = decode(vae, encode(vae, originals)[0])
    return grid([originals, recon], ["original", "reconstruction"], scale=2, label_width=110)
