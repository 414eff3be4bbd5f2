"""Collect's exploration floor against M's rare-pair errors: each arm's M and its dream-only
controllers, summed up as one record (data/metrics/variants/photo-floor-prereg.md).

    OMP_NUM_THREADS=1 .venv/bin/python scripts/floor_report.py OUT.json \
        --arm LABEL V_SEED FLOOR MDN TRANSITIONS VAE IMAGES 'EVAL_GLOB' ... [--note TEXT]

An arm is one V with one collect: its M (MDN), the transitions M learnt from, the V and
training bank they were made with (for V's state centroids), and the `wmhri evaluate --json`
outputs of its dream-only Cs (EVAL_GLOB, quoted). Per arm: how often collect tried each
(state, action) pair, M's reward head over every action (`reward_any_action`, from the
artefact), M's own greedy policy (`wmhri.model_policy`: its smallest margin and its exact
success, seed 0) and the Cs' success. Arms of one V seed at two floors are paired: the mean
difference over V seeds with a t 95% interval (floor minus the lowest floor of that V).
"""

from __future__ import annotations

import argparse
import glob
import json
from pathlib import Path

import numpy as np
import torch

from stages._shared import latent_landmarks, load_vae_and_bank
from wmhri import artefacts
from wmhri.model import load_mdn
from wmhri.model_policy import model_policy
from wmhri.report import t_interval
from wmhri.runtime import set_threads
from wmhri.tasks import get_task


def arm(label, v_seed, floor, mdn, transitions, vae, images, evals) -> dict:
    """One arm's figures."""
    v, bank = load_vae_and_bank(Path(vae), Path(images))
    tr = artefacts.read(transitions, "transitions")
    model, art = load_mdn(mdn)
    task = get_task(bank.task)
    gen = torch.Generator().manual_seed(0)
    policy = model_policy(model, tr["mu"], tr["state"], latent_landmarks(bank, v)[0], task, gen)
    files = sorted(glob.glob(evals))
    success = [json.loads(Path(f).read_text())["success_rate"] for f in files]
    if not success:
        raise SystemExit(f"{label}: no evaluations match {evals}")
    every = art.attrs["reward_any_action"]
    return {
        "label": label,
        "v_seed": int(v_seed),
        "epsilon_floor": float(floor),
        "collect_floor": tr.params.get("epsilon_floor"),
        "steps": int(len(tr["state"])),
        "pair_steps_min": int(_pair_counts(tr, task).min()),
        "pair_steps_median": float(np.median(_pair_counts(tr, task))),
        "mdn": str(mdn),
        "mdn_inputs": art.attrs.get("inputs", []),  # its transitions' and V's sha256
        "any_action_mean": every["mean"],
        "any_action_worst": every["worst"],
        "any_action_worst_pair": every["worst_pair"],
        "policy_margin": policy["margin"],
        "policy_margin_state": policy["margin_state"],
        "policy_margin_action": policy["margin_action"],
        "policy_success": policy["success"],
        "dream_success": success,
        "dream_mean": float(np.mean(success)),
        "evaluations": files,
    }


def _pair_counts(tr, task) -> np.ndarray:
    """(S * A,) steps collect took of each (state, action) pair."""
    n_act = len(task.action_names)
    pair = tr["state"].astype(np.int64) * n_act + tr["action"]
    return np.bincount(pair, minlength=task.n_states * n_act)


def paired(arms: list[dict]) -> dict:
    """Per higher floor: its dream mean minus the lowest floor's on the same V seed."""
    by_seed: dict[int, dict[float, float]] = {}
    for a in arms:
        by_seed.setdefault(a["v_seed"], {})[a["epsilon_floor"]] = a["dream_mean"]
    out = {}
    floors = sorted({a["epsilon_floor"] for a in arms})
    for f in floors[1:]:
        diffs = [s[f] - s[min(s)] for s in by_seed.values() if f in s and min(s) < f]
        if diffs:
            out[f"floor {f:g}"] = {
                "v_seeds": len(diffs),
                "diffs": diffs,
                "mean": float(np.mean(diffs)),
                "t95": t_interval(np.array(diffs)),
            }
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path)
    parser.add_argument("--arm", nargs=8, action="append", required=True, metavar="X")
    parser.add_argument("--note", default="")
    args = parser.parse_args()
    set_threads()
    arms = [arm(*a) for a in args.arm]
    record = {"note": args.note, "arms": arms, "paired": paired(arms)}
    args.out.write_text(json.dumps(record, indent=2) + "\n")
    for a in arms:
        print(
            f"{a['label']}: floor {a['epsilon_floor']:g}, fewest pair steps "
            f"{a['pair_steps_min']}, any-action {a['any_action_mean']:.1%} (worst "
            f"{a['any_action_worst']:.0%}), margin {a['policy_margin']:.2f} at "
            f"{a['policy_margin_state']}, dream {a['dream_mean']:.1%}"
        )
    print(json.dumps(record["paired"]))


if __name__ == "__main__":
    main()
