"""Decision-time planning from a young M: C and M after only `--episodes` real episodes.

For each seed, through the CLI as a user would run it:

    wmhri train-controller --source real --episodes 25 --epsilon-decay 30 --train-model ...
    wmhri evaluate --controller C --json ...                      # C alone
    wmhri evaluate --controller C --plan 2 --mdn M --json ...     # C with depth-2 planning

on the test bank with the report's evaluation seed (params.yaml `evaluate.seed`), for the
reporting seeds (`seeds`) unless `--seeds` says otherwise. Needs the pipeline's V and banks
(`dvc repro` first). Prints a Markdown table: mean ± std, Student-t 95% interval, worst.

    .venv/bin/python scripts/plan_young.py --episodes 25 --depth 2 --samples 8
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import yaml

from wmhri.report import t_interval

WMHRI = str(Path(sys.executable).parent / "wmhri")


def run(*args: object) -> None:
    subprocess.run([WMHRI, *map(str, args)], check=True, stdout=subprocess.DEVNULL)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--episodes", type=int, default=25)
    parser.add_argument("--depth", type=int, default=2)
    parser.add_argument("--samples", type=int, default=8)
    parser.add_argument(
        "--epsilon-decay", type=int, default=30, help="C's schedule (mixed's and the baseline's)"
    )
    parser.add_argument("--seeds", type=int, nargs="*")
    parser.add_argument("--out", default="data/metrics/plan_young.json")
    args = parser.parse_args()
    params = yaml.safe_load(Path("params.yaml").read_text())
    seeds, eval_seed = args.seeds or params["seeds"], params["evaluate"]["seed"]
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        for seed in seeds:
            c, m = d / f"c-{seed}.h5", d / f"m-{seed}.h5"
            run(
                *("train-controller", "--source", "real", "--episodes", args.episodes),
                *("--train-model", "--model-out", m, "--seed", seed, "--out", c),
                *("--epsilon-decay", args.epsilon_decay),
                *("--metrics", d / f"c-{seed}.json", "--plots", d),
            )
            row = {"seed": seed}
            for name, extra in (("c_alone", ()), ("planned", ("--plan", args.depth))):
                out = d / f"{name}-{seed}.json"
                run(
                    *("evaluate", "--controller", c, "--seed", eval_seed, "--out", out),
                    *extra,
                    *("--plan-samples", args.samples, "--mdn", m, "--json"),
                )
                ev = json.loads(out.read_text())
                row[name] = {"success": ev["success_rate"], "accuracy": ev["policy_accuracy"]}
            rows.append(row)
            print(f"seed {seed}: {row}", flush=True)
    summary = {"episodes": args.episodes, "depth": args.depth, "samples": args.samples}
    summary["epsilon_decay"] = args.epsilon_decay
    summary |= {"seeds": seeds, "runs": rows}
    print(f"\n| {args.episodes} real episodes | success (mean ± std) | 95% t interval | worst |")
    print("| --- | --- | --- | --- |")
    for name in ("c_alone", "planned"):
        s = np.array([r[name]["success"] for r in rows])
        summary[name] = {"mean": s.mean(), "std": s.std(ddof=1), "t95": t_interval(s)}
        lo, hi = summary[name]["t95"]
        label = "C alone" if name == "c_alone" else f"C + depth-{args.depth} plan in M"
        print(
            f"| {label} | {100 * s.mean():.1f} ± {100 * s.std(ddof=1):.1f}% | "
            f"[{100 * lo:.1f}, {100 * hi:.1f}]% | {100 * s.min():.1f}% |"
        )
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(summary, indent=2, default=float))


if __name__ == "__main__":
    main()
