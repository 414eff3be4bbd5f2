"""How well M fits its data: held-out NLL and accuracy, and its transitions against the task's.

`heldout_metrics` scores M on held-out transitions (an ensemble's with the calibration of
its disagreement); `transition_fidelity` steps M from real latents of each (state,
action) pair and compares where its samples land with the task's own transition table
(the states only score it: no learner reads them). `wmhri/learn_model.py` writes both into
`mdn.json`.
"""

from __future__ import annotations

import numpy as np
import torch

from wmhri.model import WorldModel, reward_class
from wmhri.runtime import device_of
from wmhri.training import Batch


@torch.no_grad()
def heldout_metrics(model: WorldModel, val: Batch) -> dict[str, float]:
    """Held-out NLL per latent dimension and reward / termination accuracy (for an
    ensemble: of the uniform mixture of its members, and of their mean probabilities, with
    the calibration of its disagreement)."""
    if model.cfg.ensemble > 1:
        from wmhri.ensemble import ensemble_heldout_metrics

        return ensemble_heldout_metrics(model, val)
    model.eval()
    val = {k: v.to(device_of(model)) for k, v in val.items()}
    live = ~val["terminated"]
    nll = model.nll(val["z"][live], val["a"][live], val["z_next"][live])
    reward_logits, done_logit = model.heads(val["z"], val["a"])
    return {
        "nll_per_dim": float(nll.mean()) / model.cfg.latent if live.any() else float("nan"),
        "reward_accuracy": float(
            (reward_logits.argmax(-1) == reward_class(val["reward"])).float().mean()
        ),
        "termination_accuracy": float(((done_logit > 0) == val["terminated"]).float().mean()),
    }


def transition_fidelity(
    model: WorldModel,
    mu: np.ndarray,
    state: np.ndarray,
    action: np.ndarray,
    centroids: np.ndarray,
    table: np.ndarray,
    gen: torch.Generator,
    samples: int = 2000,
    data_next: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
) -> dict[str, object]:
    """Total-variation distance between M's and the true next-state distribution.

    For each non-terminal (state, action) pair present in the data, M is stepped `samples`
    times from that pair's real latents; each sampled latent is mapped to its nearest
    state centroid. Returns per-pair TV, the mean, and the worst pair. Given `data_next`
    (state, action, next state of M's training data), also `tv_data_mean`: how far the
    data's own empirical distribution is from the truth, the floor M can reach from it.
    """
    from wmhri.task import ACTION_NAMES, STATE_NAMES
    from wmhri.vision import nearest

    per_pair, spread = {}, {}
    for s, a in sorted({(int(s), int(a)) for s, a in zip(state, action, strict=True)}):
        if table[s, a].sum() == 0:
            continue
        z = torch.from_numpy(mu[(state == s) & (action == a)])
        z = z[torch.randint(len(z), (samples,), generator=gen)]
        out = model.step(z, torch.full((samples,), a), 1.0, gen)
        q = np.bincount(nearest(out.z.numpy(), centroids), minlength=len(table)) / samples
        name = f"{STATE_NAMES[s]}/{ACTION_NAMES[a]}"
        per_pair[name] = 0.5 * float(np.abs(q - table[s, a]).sum())
        if hasattr(out, "latent_spread"):  # an ensemble: how much its members disagreed
            spread[name] = float(out.latent_spread.mean())
    if not per_pair:
        return {
            "tv_mean": float("nan"),
            "tv_worst": float("nan"),
            "worst_pair": None,
            "tv_per_pair": {},
        }
    worst = max(per_pair, key=per_pair.get)
    report = {
        "tv_mean": float(np.mean(list(per_pair.values()))),
        "tv_worst": per_pair[worst],
        "worst_pair": worst,
        "tv_per_pair": per_pair,
    }
    if spread:  # does the disagreement rank the pairs by how wrong M is about them?
        from wmhri.ensemble import spearman

        names = list(per_pair)
        report["spread_tv_spearman"] = spearman(
            np.array([spread[k] for k in names]), np.array([per_pair[k] for k in names])
        )
    if data_next is not None:
        ds, da, dn = data_next
        floors = []
        for s, a in {(int(s), int(a)) for s, a in zip(state, action, strict=True)}:
            seen = dn[(ds == s) & (da == a)]
            if table[s, a].sum() > 0 and len(seen):
                q = np.bincount(seen, minlength=len(table)) / len(seen)
                floors.append(0.5 * float(np.abs(q - table[s, a]).sum()))
        report["tv_data_mean"] = float(np.mean(floors)) if floors else float("nan")
    return report
