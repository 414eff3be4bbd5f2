"""Reproduce the README's Results table: every controller source over several seeds.

Uses the pipeline's V and M (`dvc repro` first), trains controllers with seeds 0..N-1 into
data/results/, evaluates each with the paper's 10 x 100 protocol, and prints a Markdown
table (mean +/- std over seeds). Run: `.venv/bin/python scripts/results.py --seeds 3`.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

import numpy as np

OUT = Path("data/results")


def wmhri(*args: str) -> None:
    cmd = [str(Path(sys.executable).with_name("wmhri")), *args]
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def run(source: str, seed: int, temperature: float = 1.0) -> dict:
    tag = f"{source}-t{temperature}-s{seed}"
    ctrl, train_m, eval_m = (
        OUT / f"controller-{tag}.h5",
        OUT / f"train-{tag}.json",
        OUT / f"evaluate-{tag}.json",
    )
    wmhri(
        "train-controller",
        "--source",
        source,
        "--seed",
        str(seed),
        "--temperature",
        str(temperature),
        "--out",
        str(ctrl),
        "--metrics",
        str(train_m),
        "--plots",
        str(OUT / "plots" / tag),
    )
    wmhri("evaluate", "--controller", str(ctrl), "--out", str(eval_m))
    return {**json.loads(train_m.read_text()), **json.loads(eval_m.read_text())}


def fmt(values: list, pct: bool = True) -> str:
    v = [x for x in values if x is not None]
    if not v:
        return "never"
    scale = 100 if pct else 1
    text = f"{np.mean(v) * scale:.1f} ± {np.std(v) * scale:.1f}" + ("%" if pct else "")
    return text + (
        f" ({len(values) - len(v)} of {len(values)} never)" if len(v) < len(values) else ""
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--only", nargs="*", help="rerun only these rows, keep the others")
    args = parser.parse_args()
    seeds = range(args.seeds)
    rows = {
        "real": ("real", 1.0),
        "dream": ("dream", 1.0),
        "mixed": ("mixed", 1.0),
        "dream-t0.5": ("dream", 0.5),
        "dream-t1.5": ("dream", 1.5),
    }
    saved = OUT / "results.json"
    results = json.loads(saved.read_text()) if args.only and saved.exists() else {}
    for name, (source, t) in rows.items():
        if not args.only or name in args.only:
            results[name] = [run(source, s, t) for s in seeds]
    saved.write_text(json.dumps(results, indent=2))
    print(
        "| source | success (10 x 100) | episodes until 20 successes in a row | "
        "real env steps used |"
    )
    print("| --- | --- | --- | --- |")
    for name, rows in results.items():
        print(
            f"| {name} | {fmt([r['success_rate'] for r in rows])} | "
            f"{fmt([r['episodes_to_solve'] for r in rows], pct=False)} | "
            f"{fmt([r['real_steps'] for r in rows], pct=False)} |"
        )
    print(
        "per seed:",
        json.dumps(
            {
                k: [(r["success_rate"], r["episodes_to_solve"]) for r in v]
                for k, v in results.items()
            }
        ),
    )


if __name__ == "__main__":
    main()
