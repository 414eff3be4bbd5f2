"""Hyperparameter sweeps on the tuning seeds, never on the reported ones.

Each setting trains a controller (the pipeline's V and M; `dvc repro` first) for every seed
in params.yaml's `tuning_seeds`, and evaluates it on the *training* bank's validation images
with evaluation seed 1000: neither the test bank nor the report's evaluation seed is ever
seen while choosing. Prints a Markdown table, mean over the tuning seeds.

    .venv/bin/python scripts/tune.py --source baseline --grid replay_ratio=1,2,4,7

`--eval-bank B` also evaluates every controller on all of bank B's images (a bank made for
tuning, with a seed of its own; a test bank is refused), so runs whose training banks differ
(in size, say) are compared on the same images.
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import json
import time
from pathlib import Path

import numpy as np
import yaml

from stages._mdn import known_pairs, load_mdn_for, recorded_transitions
from stages._shared import load_vae_and_bank
from wmhri.controller import greedy_policy
from wmhri.evaluation import evaluate_on_bank
from wmhri.learn import Settings, from_params, learn
from wmhri.rollout import Observer
from wmhri.runtime import resolve_device, seed_everything, set_threads

TUNING_EVAL_SEED = 1000
VAL = 1  # the training bank's validation split: images V did not train on


def _grid(specs: list[str]) -> list[dict]:
    axes = {}
    for spec in specs:
        name, values = spec.split("=")
        axes[name] = [yaml.safe_load(v) for v in values.split(",")]
    return [dict(zip(axes, combo, strict=True)) for combo in itertools.product(*axes.values())]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--source", default="baseline")
    parser.add_argument("--grid", nargs="+", required=True, help="name=v1,v2 ...")
    parser.add_argument("--params", default="params.yaml")
    parser.add_argument("--out", default="data/tuning")
    parser.add_argument("--eval-bank", type=Path, help="a tuning bank: also evaluate on it")
    args = parser.parse_args()
    params = yaml.safe_load(Path(args.params).read_text())
    base = Settings(source=args.source, **from_params(params, args.source))
    dev = resolve_device("cpu")
    v, bank = load_vae_and_bank(Path("data/vae.h5"), Path("data/images.h5"))
    _, val_bank = load_vae_and_bank(Path("data/vae.h5"), Path("data/images.h5"), VAL)
    model = initial = known = None
    if args.source == "dream":
        model, art = load_mdn_for(Path("data/mdn.h5"), Path("data/vae.h5"), v)
        initial = art["initial_latents"]
        # the dream default reads an untried action at a known input as a failure: the
        # pairs M's data tried, from the transitions M records it learnt from
        where = recorded_transitions(art, Path("data/mdn.h5"))
        known = known_pairs(where, art, Path("data/mdn.h5"), model, Path("data/vae.h5"), v)
    set_threads()
    val_observer = Observer(v, val_bank.images)
    extra = None
    if args.eval_bank:  # every image of a bank no stage trained on; load_ refuses a test bank
        _, extra_bank = load_vae_and_bank(Path("data/vae.h5"), args.eval_bank)
        extra = (Observer(v, extra_bank.images), extra_bank)
    rows = []
    for setting in _grid(args.grid):
        per_seed = []
        for seed in params["tuning_seeds"]:
            s = dataclasses.replace(base, seed=seed, **setting).resolved()
            gen = seed_everything(seed)
            start = time.perf_counter()
            run = learn(s, v, bank, gen, dev, model, initial, known=known if s.optimism else None)
            seconds = time.perf_counter() - start
            policy = greedy_policy(run.agent.q)
            ev = evaluate_on_bank(policy, val_observer, val_bank, 10, 100, TUNING_EVAL_SEED)
            summary = run.summary(s)
            solved = summary["episodes_to_solve"] or s.episodes
            other = None
            if extra:
                other = evaluate_on_bank(policy, *extra, 10, 100, TUNING_EVAL_SEED)
            per_seed.append(
                (ev["success_rate"], solved, summary["episodes_to_solve"], seconds, other)
            )
        success, solved = np.array([p[0] for p in per_seed]), [p[1] for p in per_seed]
        row = {
            "setting": setting,
            "success": success.tolist(),
            "to_solve": solved,
            "solved": [p[2] is not None for p in per_seed],
            "seconds": [round(p[3], 1) for p in per_seed],
        }
        if extra:
            row |= {
                "eval_bank": str(args.eval_bank),
                "eval_bank_success": [p[4]["success_rate"] for p in per_seed],
                # one decision per image of the bank; None where C reads a recurrent M's h
                "eval_bank_policy_accuracy": [p[4]["policy_accuracy"] for p in per_seed],
            }
        rows.append(row)
        print(
            f"{setting}: success {success.mean():.3f} (worst {success.min():.3f}), "
            f"episodes to solve {np.mean(solved):.0f} {solved}, "
            f"training {[round(p[3], 1) for p in per_seed]} s"
            + (
                f", on {args.eval_bank}: {row['eval_bank_success']} "
                f"(policy accuracy {row['eval_bank_policy_accuracy']})"
                if extra
                else ""
            ),
            flush=True,
        )
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    name = f"{args.source}-" + "-".join(sorted({k for s in _grid(args.grid) for k in s}))
    (out / f"{name}.json").write_text(json.dumps(rows, indent=2))
    print(f"\n| {args.source} setting | success (val bank) | worst | episodes to solve |")
    print("| --- | --- | --- | --- |")
    for r in rows:
        print(
            f"| {r['setting']} | {100 * np.mean(r['success']):.1f}% | "
            f"{100 * min(r['success']):.1f}% | {np.mean(r['to_solve']):.0f} {r['to_solve']} |"
        )


if __name__ == "__main__":
    main()
