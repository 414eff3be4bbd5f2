"""V's objectives on both image styles: the state probe, M's fidelity and dream-only success.

For each style, seed and `vae.objective`, through the CLI (into a temporary folder):

    wmhri generate-images --style STYLE --seed SEED                  # the training bank
    wmhri generate-images --style STYLE --seed 7919 --role test      # the test bank
    wmhri train-vae --objective OBJ --seed SEED
    wmhri collect --seed SEED                                        # params.yaml's recipe
    wmhri train-mdn --seed SEED
    wmhri train-controller --params params.yaml --source dream --seed SEED
    wmhri evaluate --controller C --images TEST --seed 5000 --json   # the test bank

V's probe is reported on the test bank (centroids of the training split; no stage trained
on those images) beside train-vae's own validation probe. Every other setting is
params.yaml's. Results go to data/metrics/vae_ablation.json, one row per run as it finishes,
and a Markdown table is printed.

    .venv/bin/python scripts/vae_ablation.py [--styles render,photo]
        [--objectives reconstruct,augment,predictive-augment] [--seeds 10,11,12] [--epochs N]
        [--latent D]

`--latent` widens V's latent from the paper's 4 (the documented fallback); M and C read
the wider latent as they would through the pipeline (`vae.latent`).

The predictive objectives' heads learn from params.yaml's `vae.head_batch` transitions per
minibatch (the table labels each row with it; rows made before it existed had 32).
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

from wmhri.env import ImageBank
from wmhri.report import t_interval
from wmhri.vision import load_vae, probe_predictions

WMHRI = str(Path(sys.executable).parent / "wmhri")
OUT = Path("data/metrics/vae_ablation.json")
INTERACT = 2000  # predictive objectives: random-action episodes (chosen on tuning seed 0)


def run(*args: object) -> None:
    done = subprocess.run([WMHRI, *map(str, args)], capture_output=True, text=True)
    if done.returncode:
        sys.exit(f"{' '.join(map(str, args[:1]))} failed: {done.stderr.strip()[-500:]}")


def test_probe(vae_path: Path, train_bank: Path, test_bank: Path) -> float:
    """Nearest-centroid state probe on the test bank, centroids from the training split."""
    vae, _ = load_vae(vae_path)
    train, test = ImageBank.load(train_bank, split=0), ImageBank.load(test_bank)
    predicted = probe_predictions(vae, test.images, train.images, train.states)
    return float((predicted == test.states).mean())


def variant(objective: str, epochs: int | None, latent: int | None) -> str:
    """The row's objective with what differs from params.yaml's V."""
    return (
        objective
        + (f", {epochs} epochs" if epochs else "")
        + (f", latent {latent}" if latent else "")
    )


def one_run(
    d: Path, style: str, objective: str, seed: int, params: dict, epochs: int | None,
    latent: int | None = None,
) -> dict:  # fmt: skip
    bank, test = d / f"{style}-{seed}-images.h5", d / f"{style}-test.h5"
    if not bank.exists():
        run("generate-images", "--style", style, "--seed", seed, "--out", bank, "--plot",
            d / "sheet.png")  # fmt: skip
    if not test.exists():
        run("generate-images", "--style", style, "--seed", params["images"]["test_seed"],
            "--role", "test", "--out", test, "--plot", d / "sheet.png")  # fmt: skip
    w = d / f"{style}-{objective}-{seed}-{epochs}-{latent}"
    w.mkdir()
    longer = ("--epochs", epochs) if epochs else ()
    longer += ("--latent", latent) if latent else ()
    t0 = time.perf_counter()
    predictive = objective.startswith(("predictive", "multistep"))
    interact = ("--interact", INTERACT) if predictive else ()
    run("train-vae", "--images", bank, "--objective", objective, *interact, *longer, "--seed", seed,
        "--out", w / "vae.h5", "--metrics", w / "vae.json", "--plots", w)  # fmt: skip
    v_seconds = time.perf_counter() - t0
    common = ("--images", bank, "--vae", w / "vae.h5")
    run("collect", *common, "--seed", seed, "--out", w / "t.h5")
    run("train-mdn", *common, "--transitions", w / "t.h5", "--seed", seed,
        "--out", w / "mdn.h5", "--metrics", w / "mdn.json", "--plots", w)  # fmt: skip
    run("train-controller", "--params", "params.yaml", "--source", "dream", "--seed", seed,
        *common, "--mdn", w / "mdn.h5", "--out", w / "c.h5", "--metrics", w / "c.json",
        "--plots", w)  # fmt: skip
    run("evaluate", "--controller", w / "c.h5", "--vae", w / "vae.h5", "--images", test,
        "--seed", params["evaluate"]["seed"], "--out", w / "e.json", "--json")  # fmt: skip
    fidelity = json.loads((w / "mdn.json").read_text())["fidelity"]
    return {
        "style": style,
        "objective": variant(objective, epochs, latent),
        "seed": seed,
        "val_probe": json.loads((w / "vae.json").read_text())["probe_accuracy"],
        "test_probe": test_probe(w / "vae.h5", bank, test),
        "tv_mean": fidelity["tv_mean"],
        "tv_worst": fidelity["tv_worst"],
        "dream_success": json.loads((w / "e.json").read_text())["success_rate"],
        "train_vae_seconds": round(v_seconds, 1),
        "vae_real_episodes": json.loads((w / "vae.json").read_text())["real_episodes"],
        "head_batch": load_vae(w / "vae.h5")[0].cfg.head_batch if predictive else None,
        "threads": os.environ.get("OMP_NUM_THREADS", "unset"),
    }


def label(row: dict) -> str:
    """The objective, with the heads' batch for the predictive ones (rows from before
    --head-batch existed had 32)."""
    if not row["objective"].startswith(("predictive", "multistep")):
        return row["objective"]
    return f"{row['objective']} (head batch {row.get('head_batch') or 32})"


def table(rows: list[dict]) -> str:
    lines = [
        "| style | objective | seeds | V probe, test bank | M's TV (mean / worst) "
        "| dream-only success (mean ± std) | 95% t |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    cells = sorted({(r["style"], label(r)) for r in rows}, key=lambda c: (c[0] != "render", c))
    for style, objective in cells:
        got = [r for r in rows if (r["style"], label(r)) == (style, objective)]
        probe = np.array([r["test_probe"] for r in got])
        s = np.array([r["dream_success"] for r in got])
        lo, hi = np.clip(t_interval(s), 0, 1) if len(s) > 1 else (float("nan"), float("nan"))
        lines.append(
            f"| {style} | {objective} | {len(got)} | {100 * probe.mean():.1f} ± "
            f"{100 * probe.std(ddof=min(1, len(probe) - 1)):.1f}% | "
            f"{np.mean([r['tv_mean'] for r in got]):.3f} / "
            f"{np.max([r['tv_worst'] for r in got]):.3f} | {100 * s.mean():.1f} ± "
            f"{100 * s.std(ddof=min(1, len(s) - 1)):.1f}% | [{100 * lo:.1f}, {100 * hi:.1f}]% |"
        )
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--styles", default="photo,render")
    ap.add_argument("--objectives", default="reconstruct,augment,predictive-augment")
    ap.add_argument("--seeds", default="10,11,12")
    ap.add_argument("--epochs", type=int, help="V's epochs, if not params.yaml's")
    ap.add_argument("--latent", type=int, help="V's latent dimensions, if not params.yaml's")
    ap.add_argument("--out", type=Path, default=OUT, help="rows (JSON), appended to")
    args = ap.parse_args()
    params = yaml.safe_load(Path("params.yaml").read_text())
    rows = json.loads(args.out.read_text())["runs"] if args.out.exists() else []
    done = {(r["style"], label(r), r["seed"]) for r in rows}
    with tempfile.TemporaryDirectory() as tmp:
        for style in args.styles.split(","):
            for seed in map(int, args.seeds.split(",")):
                for objective in args.objectives.split(","):
                    tag = variant(objective, args.epochs, args.latent)
                    tag = label({"objective": tag, "head_batch": params["vae"]["head_batch"]})
                    if (style, tag, seed) in done:
                        continue
                    rows.append(
                        one_run(Path(tmp), style, objective, seed, params, args.epochs, args.latent)
                    )
                    print(json.dumps(rows[-1]), flush=True)
                    args.out.write_text(json.dumps({"runs": rows}, indent=2) + "\n")
    print(table(rows))


if __name__ == "__main__":
    main()
