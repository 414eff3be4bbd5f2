"""Gated mixed learning on the reporting seeds, beside the pipeline's own mixed controllers.

For each seed, through the CLI:

    wmhri train-controller --params params.yaml --source mixed --seed S \\
        --model-ensemble 5 --gate-quantile 0.9 --imagine-until 1.0 --imagine-epsilon 0.3
    wmhri evaluate --controller C --seed <evaluate.seed> --json        # the test bank

(the settings chosen on the tuning seeds, README). Needs the pipeline's artefacts (`dvc
repro` first). Prints a Markdown table and writes data/metrics/gated_mixed.json; with
`--uncertainty dropout` the online M is MC dropout (`--model-uncertainty dropout`) and the
file is data/metrics/gated_mixed-dropout.json. `--imagined-reward expected` pays C the
online M's expected reward (`--imagined-reward`, README) and adds `-expected` to the name;
`--out` writes the record elsewhere. `--refit-steps N` caps the online M's refits at N
minibatches (`--model-refit-steps`). `--tuning` is for choosing settings: it evaluates
on the training bank's validation images (evaluation seed 1000), not the test bank, and
reads no pipeline controller. Each run's wall time (the train-controller command,
start-up and loading included) and the code's commit (`git describe --always --dirty`,
read before the first run) are recorded.

    .venv/bin/python scripts/gated_mixed.py [--uncertainty ensemble|dropout]
        [--imagined-reward class|expected] [--refit-steps N] [--tuning] [--out FILE]
        [SEED ...]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

from wmhri.report import t_interval

WMHRI = str(Path(sys.executable).parent / "wmhri")
GATE = ("--model-ensemble", 5, "--gate-quantile", 0.9, "--imagine-until", 1.0)
GATE += ("--imagine-epsilon", 0.3)
TUNING_EVAL_SEED = 1000  # the evaluation seed of every tuning run (README)


def run(*args: object) -> None:
    subprocess.run([WMHRI, *map(str, args)], check=True, stdout=subprocess.DEVNULL)


def main(
    seeds: list[int] | None = None,
    uncertainty: str = "ensemble",
    reward: str = "class",
    out: Path | None = None,
    refit_steps: int = 0,
    tuning: bool = False,
) -> None:
    params = yaml.safe_load(Path("params.yaml").read_text())
    seeds, eval_seed = seeds or params["seeds"], params["evaluate"]["seed"]
    bank = ("--images", "data/images.h5", "--split", "val") if tuning else ()
    eval_seed = TUNING_EVAL_SEED if tuning else eval_seed
    settings = (*GATE, "--model-uncertainty", uncertainty, "--imagined-reward", reward)
    settings += ("--model-refit-steps", refit_steps) if refit_steps else ()
    describe = ["git", "describe", "--always", "--dirty"]
    commit = subprocess.run(describe, capture_output=True, text=True).stdout.strip()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        for seed in seeds:
            c, m, e = d / f"c-{seed}.h5", d / f"m-{seed}.json", d / f"e-{seed}.json"
            start = time.perf_counter()
            run(
                *("train-controller", "--params", "params.yaml", "--source", "mixed"),
                *("--seed", seed, *settings, "--out", c, "--metrics", m, "--plots", d),
            )
            wall = time.perf_counter() - start
            run("evaluate", "--controller", c, "--seed", eval_seed, *bank, "--out", e, "--json")
            train, ev = json.loads(m.read_text()), json.loads(e.read_text())
            own = {"success_rate": None}  # the pipeline's own mixed C, where it has one
            pipeline = Path(f"data/metrics/evaluate/mixed-{seed}.json")
            if not tuning and pipeline.exists():
                own = json.loads(pipeline.read_text())
            rows.append(
                {
                    "seed": seed,
                    "success": ev["success_rate"],
                    "episodes_to_solve": train["episodes_to_solve"],
                    "gate_bands": train["gate_bands"],
                    "imagined_transitions": train["imagined_transitions"],
                    "pipeline_mixed_success": own["success_rate"],
                    "train_wall_s": round(wall, 1),
                }
            )
            print(f"seed {seed}: {rows[-1]}", flush=True)
    s = np.array([r["success"] for r in rows])
    solve = [r["episodes_to_solve"] or 150 for r in rows]
    lo, hi = t_interval(s)
    print("\n| mixed | success (mean ± std) | 95% t | worst | episodes to solve |")
    print("| --- | --- | --- | --- | --- |")
    print(
        f"| gated | {100 * s.mean():.1f} ± {100 * s.std(ddof=1):.1f}% | [{100 * lo:.1f}, "
        f"{100 * hi:.1f}]% | {100 * s.min():.1f}% | {np.mean(solve):.0f} {solve} |"
    )
    name = "gated_mixed" + ("" if uncertainty == "ensemble" else f"-{uncertainty}")
    name += "" if reward == "class" else f"-{reward}"
    out = out or Path(f"data/metrics/{name}.json")
    threads = os.environ.get("OMP_NUM_THREADS", "2 (unset)")  # the results depend on it
    record = {"seeds": seeds, "settings": settings, "omp_num_threads": threads}
    record |= {"bank": "training bank, val split" if tuning else "test bank"}
    record |= {"evaluation_seed": eval_seed}
    record |= {"commit": commit, "runs": rows}
    out.write_text(json.dumps(record, indent=2))


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--uncertainty", choices=("ensemble", "dropout"), default="ensemble")
    parser.add_argument("--imagined-reward", choices=("class", "expected"), default="class")
    parser.add_argument("--refit-steps", type=int, default=0)
    parser.add_argument("--tuning", action="store_true")
    parser.add_argument("--out", type=Path, default=None)
    parser.add_argument("seeds", nargs="*", type=int)
    args = parser.parse_args()
    main(
        args.seeds or None,
        args.uncertainty,
        args.imagined_reward,
        args.out,
        args.refit_steps,
        args.tuning,
    )
