"""M from recorded transitions in one call: the episode split, the fit, the diagnostics.

The stage `train-mdn` reads the transitions, calls `learn_world_model`, and writes what it
returns. The true states in the transitions serve the fidelity diagnostic only.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import torch

from wmhri.ensemble import ensemble_columns
from wmhri.fidelity import heldout_metrics, transition_fidelity
from wmhri.model import (
    MDNConfig,
    WorldModel,
    reward_class,
    train_world_model,
    transition_batch,
)
from wmhri.model_policy import model_policy
from wmhri.rnn import (
    RECURRENT,
    RNNConfig,
    build_recurrent,
    ensemble_recurrent_loss,
    episode_batch,
    pad,
    recurrent_heldout_metrics,
    recurrent_loss,
)
from wmhri.task import REWARD_VALUES, TaskConfig, transition_table
from wmhri.tasks import Task, pickplace_task
from wmhri.training import FitConfig, class_weights, fit

# What the written M fits: the training episodes, keeping its best epoch on the held-out
# ones; or then all the episodes, held-out ones too, afresh for that many epochs (a rare
# episode's few examples are not lost to the split, which M's seed draws).
FITS_ON = ("train", "all")


def held_out_episodes(episode: np.ndarray, fraction: float, rng: np.random.Generator):
    """(T,) True for the transitions of `fraction` of the episodes (at least one, never all)."""
    episodes = np.unique(episode)
    n_held = min(len(episodes) - 1, max(1, int(round(fraction * len(episodes)))))
    return np.isin(episode, rng.permutation(episodes)[:n_held])


@dataclass
class LearntModel:
    """A trained M, its loss curve, its held-out report and its dream start latents (with
    `fit_on` "all" the curve and report are those of the fit that chose the epochs)."""

    model: WorldModel
    curve: np.ndarray  # (epochs, 3): epoch, train loss, held-out loss
    report: dict[str, Any]  # held-out NLL, reward / termination accuracy, fidelity
    initial: np.ndarray  # (episodes, D): every recorded episode's first latent


def learn_world_model(
    tr: dict[str, np.ndarray],
    cfg: MDNConfig | RNNConfig,
    fit_cfg: FitConfig,
    val_fraction: float,
    centroids: np.ndarray,
    gen: torch.Generator,
    rng: np.random.Generator,
    device: torch.device | str = "cpu",
    task: Task | None = None,
    fit_on: str = "train",
    balance: float = 0.0,
) -> LearntModel:
    """Fit M (the MLP, or with an `RNNConfig` the recurrent M on whole episodes) on the
    training episodes of `tr` (a transitions artefact's arrays), keeping the epoch best on
    the held-out ones, and measure it there. `centroids` (V, D), V's centroid of each view,
    map sampled latents to states for the fidelity diagnostic (pickplace's, where every
    state is its own view; None elsewhere). Where the task hides its state
    (`task.observable` false), `reward_accuracy_hidden` is the reward head's accuracy on
    the steps from a view several states share: what only a memory can get right.

    With `fit_on` "all" the M returned is trained again, from new initial weights, on every
    episode for the epochs the held-out split chose (`refit_on_all`); the report and curve
    stay the held-out fit's, the only figures measured on episodes M had not seen; its
    `model_policy` (what it would teach a dream-trained C, `wmhri.model_policy`, from
    every recorded step) is the returned M's.

    With `balance` above 0 each step's reward cross-entropy is weighted by its class's
    frequency ** -balance among the steps fitted (`weighted`), so the rare +5
    of a finished task is not drowned by the steps that pay nothing."""
    task = task or pickplace_task()
    if fit_on not in FITS_ON:
        raise ValueError(f"fit_on must be one of {FITS_ON}, got {fit_on!r}")
    is_val = held_out_episodes(tr["episode"], val_fraction, rng)
    split = weighted(tr, ~is_val, balance)  # weights from the training episodes' steps
    hidden = _hidden_view(task, tr["state"])
    if isinstance(cfg, RNNConfig):
        model, curve, report = _learn_recurrent(split, cfg, fit_cfg, is_val, hidden, gen, device)
        report["reward_any_action"] = reward_any_action(model, tr, is_val, task)
    else:
        args = (split, cfg, fit_cfg, is_val, hidden, centroids, gen, task, device)
        model, curve, report = _learn_mlp(*args)
    report["refit"] = None
    if fit_on == "all":
        every = weighted(tr, np.ones(len(is_val), bool), balance)  # from every step
        model, report["refit"] = refit_on_all(every, cfg, fit_cfg, curve, gen, device)
    report["model_policy"] = _model_policy(model, tr, centroids, task, gen)
    # dreams start where recorded episodes started: no label picks the start latents
    return LearntModel(model, curve, report, tr["mu"][tr["step"] == 0])


def _learn_mlp(tr, cfg: MDNConfig, fit_cfg, is_val, hidden, centroids, gen, task, device):
    """The MLP M (or its ensemble) on the training transitions: its fit, curve and report."""
    batch = _transitions(tr)
    train = {k: t[torch.from_numpy(~is_val)] for k, t in batch.items()}
    val = {k: t[torch.from_numpy(is_val)] for k, t in batch.items()}
    model, curve = train_world_model(cfg, fit_cfg, train, val, gen, device=device)
    report = heldout_metrics(model, val)
    if not task.observable and (is_val & hidden).any():
        held = {k: t[torch.from_numpy(is_val & hidden)] for k, t in batch.items()}
        report["reward_accuracy_hidden"] = heldout_metrics(model, held)["reward_accuracy"]
    report["fidelity"] = _fidelity(model, tr, is_val, centroids, task, gen)
    report["reward_any_action"] = reward_any_action(model, tr, is_val, task)
    return model, curve, report


def _model_policy(model, tr: dict[str, np.ndarray], centroids, task: Task, gen) -> dict | None:
    """What the written M (the one a dream-trained C meets) would teach, from every
    recorded step (`wmhri.model_policy`; a recurrent M at its h from its own run over
    each episode so far)."""
    if not task.observable:
        return None  # the frame does not show the state: no MDP over what M reads
    if not isinstance(model, RECURRENT):
        return model_policy(model, tr["mu"], tr["state"], centroids, task, gen)
    h, order = episode_states(model, tr, np.ones(len(tr["state"]), bool))
    mu, state = tr["mu"][order], tr["state"][order]
    return model_policy(model, mu, state, centroids, task, gen, h=h)


def weighted(tr: dict[str, np.ndarray], fitted: np.ndarray, balance: float):
    """`tr` with `reward_weight` (T,): each step's reward class weighted by its frequency **
    -balance among the `fitted` steps (`class_weights`; held-out steps weighted alike, so
    the epoch is chosen on the loss being fitted); `tr` itself at balance 0."""
    if balance == 0:
        return tr
    classes = reward_class(torch.from_numpy(tr["reward"].astype(np.float32)))
    per_class = class_weights(classes[torch.from_numpy(fitted)], len(REWARD_VALUES), balance)
    return tr | {"reward_weight": per_class[classes].numpy()}


def _transitions(tr: dict[str, np.ndarray]):
    """The MLP M's training tensors from a transitions artefact's arrays (with the reward
    weights, where there are some)."""
    names = ("mu", "action", "reward", "next_mu", "terminated", "logvar")
    batch = transition_batch(*(tr[k] for k in names))
    if "reward_weight" in tr:
        batch["reward_weight"] = torch.from_numpy(tr["reward_weight"])
    return batch


def best_epoch(curve: np.ndarray) -> int:
    """The epoch (1-based) `fit(keep_best=True)` kept: the last with the lowest finite
    held-out loss (the last epoch where none is finite: nothing was held out)."""
    val = curve[:, 2]
    finite = np.isfinite(val)
    if not finite.any():
        return len(curve)
    return int(np.flatnonzero(finite & (val <= val[finite].min()))[-1]) + 1


def refit_on_all(tr, cfg, fit_cfg: FitConfig, curve: np.ndarray, gen, device):
    """M trained afresh on every episode, held-out ones included, for the epochs the
    held-out split chose; returns it and what it fitted (the `refit` entry of the report).
    An ensemble's members draw their resamples from all the episodes."""
    epochs = best_epoch(curve)
    again = replace(fit_cfg, epochs=epochs)
    if isinstance(cfg, RNNConfig):
        model = _fit_recurrent(cfg, again, episode_batch(tr), None, gen, device)[0]
    else:
        model = train_world_model(cfg, again, _transitions(tr), None, gen, device=device)[0]
    episodes = len(np.unique(tr["episode"]))
    return model, {"epochs": epochs, "episodes": episodes, "transitions": len(tr["episode"])}


def _hidden_view(task: Task, state: np.ndarray) -> np.ndarray:
    """(T,) True where the state's view is shared with another state (diagnostics only)."""
    counts = np.bincount(task.view_of, minlength=len(task.views))
    return counts[np.asarray(task.view_of)[state]] > 1


def _fidelity(model, tr, is_val, centroids, task: Task, gen) -> dict | None:
    """M's transition TV against the true table, where states are views (pickplace)."""
    if not task.observable:
        return None
    return transition_fidelity(
        model,
        tr["mu"][is_val],
        tr["state"][is_val],
        tr["action"][is_val],
        centroids,
        transition_table(TaskConfig()),
        gen,
        data_next=(tr["state"][~is_val], tr["action"][~is_val], tr["next_state"][~is_val]),
    )


def _learn_recurrent(tr, cfg: RNNConfig, fit_cfg, is_val, hidden, gen, device):
    """The recurrent M on whole episodes: its fit, curve and held-out report."""
    train, val = episode_batch(tr, ~is_val), episode_batch(tr, is_val)
    model, curve = _fit_recurrent(cfg, fit_cfg, train, val, gen, device)
    report = recurrent_heldout_metrics(model, val)
    held = val | {"mask": val["mask"] & pad(tr, hidden, is_val)}  # views several states share
    if held["mask"].any():
        report["reward_accuracy_hidden"] = recurrent_heldout_metrics(model, held)["reward_accuracy"]
    report["fidelity"] = None  # the TV diagnostic is the MLP M's, over pickplace's states
    return model, curve, report


def _fit_recurrent(cfg: RNNConfig, fit_cfg, train, val, gen, device):
    """A new recurrent M fitted on padded episodes (keeping its best epoch on `val`, if
    any) and its curve; an ensemble's members each on their bootstrap (or all) episodes."""
    model = build_recurrent(cfg).to(device)
    if cfg.members > 1:  # each member on its bootstrap (or all) episodes, scored on all of val
        columns = ensemble_columns(train, val, cfg.members, gen, cfg.resample)
        loss = lambda b: ensemble_recurrent_loss(model, b)  # noqa: E731
        what = f"train-mdn (rnn, {cfg.members} members)"
    else:
        columns = (train, val)
        loss = lambda b: recurrent_loss(model, b)  # noqa: E731
        what = "train-mdn (rnn)"
    curve = fit(model, loss, *columns, fit_cfg, gen, what, keep_best=True)
    return model, curve


@torch.no_grad()
def episode_states(model, tr: dict[str, np.ndarray], keep: np.ndarray):
    """A recurrent M's h before each kept step (N, H), from its own run over each kept
    episode so far, and the order (N,) that sorts the kept rows of `tr` like h: by
    (episode, step), as `pad` lays the episodes out."""
    device = next(model.parameters()).device
    z_e, a_e = pad(tr, tr["mu"], keep), pad(tr, tr["action"], keep)
    mask = pad(tr, np.ones(len(keep), bool), keep)
    h = model.states(z_e.to(device), a_e.to(device))[mask.to(device)]
    return h, np.lexsort((tr["step"][keep], tr["episode"][keep]))


@torch.no_grad()
def reward_any_action(model, tr: dict[str, np.ndarray], is_val: np.ndarray, task: Task) -> dict:
    """M's reward head on every action, not only the recorded one (a diagnostic: the true
    states say what each action would have paid).

    The held-out accuracy scores M where the collector acted; a controller trained in M
    asks it about every action, and a collector that learnt to avoid the wrong ones leaves
    those pairs nearly unseen. At each held-out step (for the rnn M with h from its own
    run over the episode so far) the head's most likely reward class for each of the four
    actions is compared with the task's. `mean`: accuracy averaged over the (state,
    action) pairs present, each alike; `worst` and `worst_pair`: the least accurate pair;
    `per_pair`: each pair's accuracy and count.
    """
    names, acts = task.state_names, task.action_names
    state, z, logits = tr["state"][is_val], tr["mu"][is_val], []
    if len(state) == 0:
        return {"mean": float("nan"), "worst": float("nan"), "worst_pair": None, "per_pair": {}}
    model.eval()
    device = next(model.parameters()).device
    z_t = torch.from_numpy(z).to(device)
    if isinstance(model, RECURRENT):
        h, order = episode_states(model, tr, is_val)
        state, z_t = state[order], z_t[torch.from_numpy(order).to(device)]
    for a in range(len(acts)):
        act = torch.full((len(z_t),), a, device=device)
        if isinstance(model, RECURRENT):
            logits.append(model.reward_probs(z_t, act, h))
        elif getattr(model.cfg, "ensemble", 1) > 1:
            logits.append(model.members(z_t, act)[1].softmax(-1).mean(0))
        else:
            logits.append(model.heads(z_t, act)[0])
    guess = torch.stack(logits, 1).argmax(-1).cpu().numpy()  # (N, A)
    per_pair = {}
    for s in np.unique(state):
        rows = guess[state == s]
        for a in range(len(acts)):
            true = int(reward_class(torch.tensor(task.outcome(int(s), a).reward)))
            per_pair[f"{names[s]}/{acts[a]}"] = {
                "accuracy": float((rows[:, a] == true).mean()),
                "steps": len(rows),
            }
    worst = min(per_pair, key=lambda k: per_pair[k]["accuracy"])
    return {
        "mean": float(np.mean([p["accuracy"] for p in per_pair.values()])),
        "worst": per_pair[worst]["accuracy"],
        "worst_pair": worst,
        "per_pair": per_pair,
    }
