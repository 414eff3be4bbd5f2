"""Dream-only arms on the same Vs, V seeds as the unit: one record
(data/metrics/variants/photo-pessimism-state-prereg.md).

    .venv/bin/python scripts/arms_report.py OUT.json BASE \
        --arm NAME V_SEED 'EVAL_GLOB' ... [--note TEXT]

Each arm is one (name, V seed) with the `wmhri evaluate --json` outputs of its Cs
(EVAL_GLOB, quoted). Per name: each V's mean over its Cs, the mean ± std over V seeds and a
t 95% interval; against the BASE name, the paired difference per V seed with its mean and t
95% interval. A reporting script: it reads whatever bank the evaluations showed, so its
figures must never choose a setting.
"""

from __future__ import annotations

import argparse
import glob
import json
from pathlib import Path

import numpy as np

from wmhri.report import t_interval


def per_v(arms: list[list[str]]) -> dict[str, dict[int, dict]]:
    """{name: {v seed: {per_seed, mean, evaluations}}} from the --arm triples."""
    out: dict[str, dict[int, dict]] = {}
    for name, seed, pattern in arms:
        files = sorted(glob.glob(pattern))
        if not files:
            raise SystemExit(f"{name} {seed}: no evaluations match {pattern}")
        success = [json.loads(Path(f).read_text())["success_rate"] for f in files]
        row = {"per_seed": success, "mean": float(np.mean(success)), "evaluations": files}
        out.setdefault(name, {})[int(seed)] = row
    return out


def summary(table: dict[str, dict[int, dict]], base: str) -> dict:
    """Per name over V seeds, and each name's paired difference against `base`."""
    out = {}
    for name, by_v in table.items():
        means = np.array([by_v[v]["mean"] for v in sorted(by_v)])
        row = {"v_seeds": sorted(by_v), "v_means": means.tolist(), "mean": float(means.mean())}
        row |= {"std": float(means.std(ddof=1)) if len(means) > 1 else 0.0}
        row |= {"t95": t_interval(means), "worst_c": min(min(r["per_seed"]) for r in by_v.values())}
        if name != base:
            both = sorted(set(by_v) & set(table[base]))
            diffs = np.array([by_v[v]["mean"] - table[base][v]["mean"] for v in both])
            row["vs_" + base] = {
                "v_seeds": both,
                "diffs": diffs.tolist(),
                "mean": float(diffs.mean()),
                "t95": t_interval(diffs),
            }
        out[name] = row
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path)
    parser.add_argument("base")
    parser.add_argument("--arm", nargs=3, action="append", required=True, metavar="X")
    parser.add_argument("--note", default="")
    args = parser.parse_args()
    table = per_v(args.arm)
    if args.base not in table:
        raise SystemExit(f"no arm is called {args.base!r}")
    record = {"note": args.note, "base": args.base, "arms": table}
    record["summary"] = summary(table, args.base)
    args.out.write_text(json.dumps(record, indent=2) + "\n")
    print(json.dumps(record["summary"], indent=1))


if __name__ == "__main__":
    main()
