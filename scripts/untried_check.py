"""Where R-MAX's "untried pair" rule fires on the right action, by state: on V's latents of
the bank's images and on the latents M dreams one step from the recorded ones, under the
`pair` rule and the `state` rule (`wmhri.imagination.untried_pairs`), and where it fires on
M's smallest-margin wrong pair (`model_policy` in its mdn.json). A diagnostic: the true
states only sort the figures.

    OMP_NUM_THREADS=1 .venv/bin/python scripts/untried_check.py OUT.json VAE IMAGES M_DIR ...

Each M_DIR holds a collect's `transitions.h5` and train-mdn's `mdn.h5` and `mdn.json`, made
with that VAE and bank. Every M is stepped 4 times from each recorded (latent, action)
(torch seed 0); a state's dreamt latents are those whose nearest state centroid is it.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import torch

from stages._shared import latent_landmarks, load_vae_and_bank
from wmhri import artefacts
from wmhri.known import OPTIMISM_WHERE, untried_pairs
from wmhri.model import load_mdn
from wmhri.runtime import set_threads
from wmhri.tasks import get_task
from wmhri.vision import encode, nearest


def fractions(known, acts, z: torch.Tensor, action: int) -> dict[str, float]:
    """Share of inputs z where `action` counts as untried, under each rule."""
    a = torch.full((len(z),), action)
    return {
        w: float(untried_pairs(known, acts, z, a, where=w).float().mean()) for w in OPTIMISM_WHERE
    }


def check(folder: Path, bank_mu: np.ndarray, bank, centroids, task) -> dict:
    """One M's figures."""
    tr = artefacts.read(folder / "transitions.h5", "transitions")
    model, _ = load_mdn(folder / "mdn.h5")
    policy = json.loads((folder / "mdn.json").read_text())["model_policy"]
    known = torch.from_numpy(tr["mu"])
    acts = torch.from_numpy(tr["action"].astype(np.int64))
    out = model.step(known.repeat(4, 1), acts.repeat(4), 1.0, torch.Generator().manual_seed(0))
    dreamt = out.z[~out.done]
    dreamt_state = nearest(dreamt.numpy(), centroids)
    right = {}
    for s, name in enumerate(task.state_names):
        a = task.optimal_action(s)
        at_bank = torch.from_numpy(bank_mu[bank.states == s])
        at_dream = dreamt[torch.from_numpy(dreamt_state == s)]
        right[name] = {
            "action": task.action_names[a],
            "bank": fractions(known, acts, at_bank, a),
            "dreamt": fractions(known, acts, at_dream, a) if len(at_dream) else None,
            "dreamt_latents": len(at_dream),
        }
    s = task.state_names.index(policy["margin_state"])
    wrong = task.action_names.index(policy["margin_action"])
    at_bank = torch.from_numpy(bank_mu[bank.states == s])
    return {
        "m": str(folder),
        "right_action": right,
        "margin_pair": f"{policy['margin_state']}/{policy['margin_action']}",
        "margin": policy["margin"],
        "margin_pair_bank": fractions(known, acts, at_bank, wrong),
        "margin_pair_tried": int(((tr["state"] == s) & (tr["action"] == wrong)).sum()),
    }


def main() -> None:
    out, vae, images, *folders = sys.argv[1:]
    set_threads()
    v, bank = load_vae_and_bank(Path(vae), Path(images))
    mu, centroids = encode(v, bank.images)[0], latent_landmarks(bank, v)[0]
    task = get_task(bank.task)
    rows = [check(Path(f), mu, bank, centroids, task) for f in folders]
    Path(out).write_text(json.dumps({"vae": vae, "images": images, "ms": rows}, indent=2) + "\n")
    for r in rows:
        worst = {
            w: max((x["dreamt"] or {}).get(w, 0.0) for x in r["right_action"].values())
            for w in OPTIMISM_WHERE
        }
        print(
            f"{r['m']}: right action untried on dreamt latents, worst state: pair "
            f"{worst['pair']:.1%}, state {worst['state']:.1%}; {r['margin_pair']} untried on "
            f"{r['margin_pair_bank']['pair']:.1%} / {r['margin_pair_bank']['state']:.1%} of "
            f"its bank images (tried {r['margin_pair_tried']} times)"
        )


if __name__ == "__main__":
    main()
