"""Two arms of scripts/gated_mixed.py side by side, paired by seed (README: "The MC-dropout
gate paid M's expected reward"): each arm's per-seed test-bank success, mean, std, 95% t
interval, worst seed, seeds at 100%, episodes to solve and training wall time, and the
paired difference (second arm minus first) with its 95% t interval.

    .venv/bin/python scripts/gated_arms.py A.json B.json OUT.json [--names G GE] [--note TEXT]

A.json and B.json are `gated_mixed.py --out` records over the same seeds; OUT.json also
keeps both records' commit and thread count (which must agree) and every run. Prints the
README's table rows.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from wmhri.report import t_interval


def arm(record: dict) -> dict:
    """One arm's figures from its `gated_mixed.py` record."""
    success = np.array([r["success"] for r in record["runs"]])
    return {
        "settings": record["settings"],
        "per_seed": [round(float(s), 4) for s in success],
        "mean": round(float(success.mean()), 5),
        "std": round(float(success.std(ddof=1)), 5),
        "t95": [round(min(1.0, x), 5) for x in t_interval(success)],
        "worst": round(float(success.min()), 4),
        "seeds_at_100": int((success == 1.0).sum()),
        "episodes_to_solve_per_seed": [r["episodes_to_solve"] for r in record["runs"]],
        "train_wall_s_per_seed": [r["train_wall_s"] for r in record["runs"]],
        "runs": record["runs"],
    }


def paired(first: dict, second: dict) -> dict:
    """Second minus first, seed by seed, with the 95% t interval of the mean."""
    seeds = [[r["seed"] for r in arm["runs"]] for arm in (first, second)]
    if seeds[0] != seeds[1]:
        raise SystemExit(f"the two arms' runs are not the same seeds in order: {seeds}")
    diff = np.array(second["per_seed"]) - np.array(first["per_seed"])
    lo, hi = t_interval(diff)
    return {
        "per_seed": [round(float(x), 4) for x in diff],
        "mean": round(float(diff.mean()), 5),
        "t95": [round(lo, 5), round(hi, 5)],
    }


def summary(a: dict, b: dict, names: tuple[str, str]) -> dict:
    for key in ("seeds", "commit", "omp_num_threads"):
        if a[key] != b[key]:
            raise SystemExit(f"the two records differ in {key}: {a[key]!r} and {b[key]!r}")
    arms = {names[0]: arm(a), names[1]: arm(b)}
    return {
        "code": a["commit"],
        "omp_num_threads": a["omp_num_threads"],
        "seeds": a["seeds"],
        "arms": arms,
        f"paired_{names[1]}_minus_{names[0]}": paired(*arms.values()),
    }


def table_row(name: str, figures: dict) -> str:
    per = ", ".join(_percent(s) for s in figures["per_seed"])
    lo, hi = figures["t95"]
    solve = ", ".join(str(e or "never") for e in figures["episodes_to_solve_per_seed"])
    return (
        f"| {name} | {per} | {100 * figures['mean']:.2f}% | [{100 * lo:.1f}, {100 * hi:.1f}]% "
        f"| {100 * figures['worst']:.1f}% | {solve} |"
    )


def _percent(share: float) -> str:
    """ "100" only for 100%; a share short of it keeps enough digits to show it is short."""
    if share == 1.0:
        return "100"
    text = f"{100 * share:.1f}"
    return f"{100 * share:.2f}" if text == "100.0" else text


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("a", type=Path)
    parser.add_argument("b", type=Path)
    parser.add_argument("out", type=Path)
    parser.add_argument("--names", nargs=2, default=("G", "GE"))
    parser.add_argument("--note", default="")
    args = parser.parse_args()
    records = [json.loads(p.read_text()) for p in (args.a, args.b)]
    out = {"what": args.note} | summary(*records, tuple(args.names))
    args.out.write_text(json.dumps(out, indent=2) + "\n")
    for name in args.names:
        print(table_row(name, out["arms"][name]))
    key = f"paired_{args.names[1]}_minus_{args.names[0]}"
    print(f"paired {key}: {out[key]}")
