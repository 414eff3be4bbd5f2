"""A recipe's pipeline run once per V seed, each in its own checkout, summed up as one record.

    OMP_NUM_THREADS=1 .venv/bin/python scripts/vseeds_report.py OUT.json NAME RUN_DIR ... \
        [--sources real dream] [--note TEXT]

Each RUN_DIR is a checkout where `dvc repro` made V, M and the controllers of the matrix seeds
(its own params.yaml, whose `seed` is that run's V seed), and where every controller was
evaluated on the test bank by `wmhri evaluate --source S --train-seed N --json >
eval-S-N.json`. A reporting script, not a tuning one: it reads the test bank, so its figures
must never choose a setting. Per V seed: V's validation probe (train-vae) and its
nearest-centroid probe on every test-bank image (centroids from V's training split), M's TV,
and per source the C seeds' test-bank success and episodes to solve. Across V seeds (the
independent unit here: C seeds share a V): the mean of each V's C mean, its std and a t 95%
interval, and the worst single controller. All V seeds share one test bank and evaluation
seed, so the interval holds V's and C's variation, not the test bank's sampling.
"""

from __future__ import annotations

import argparse
import json
import subprocess
from pathlib import Path

import numpy as np
import yaml
from _runs import probe_fields

from stages._shared import load_vae_and_bank
from wmhri.env import ImageBank
from wmhri.report import SeedRun, summarize, t_interval
from wmhri.runtime import set_threads
from wmhri.vision import probe_predictions


def v_seed_run(run: Path, sources: list[str]) -> dict:
    """One checkout's figures, or a row saying it is unfinished (its run.sh status not DONE)."""
    params = yaml.safe_load((run / "params.yaml").read_text())
    status = (run / "status").read_text().split() if (run / "status").exists() else []
    if status != ["DONE"]:
        return {"v_seed": params["seed"], "unfinished": True, "status": " ".join(status)}
    started = int((run / "t0").read_text())
    vae_path, test_path = (_fresh(run, f"data/{n}.h5", started) for n in ("vae", "test-images"))
    vae, test = load_vae_and_bank(vae_path, test_path, test_bank_ok=True)
    if test.role != "test":
        raise SystemExit(f"{run}/data/test-images.h5 is not a test bank (role {test.role!r})")
    train = ImageBank.load(_fresh(run, "data/images.h5", started), split=0)
    test_probe = probe_fields(
        probe_predictions(vae, test.images, train.images, train.states), test.states, test.names
    )
    return {
        "v_seed": params["seed"],
        "commit": _git(run, "rev-parse", "--short", "HEAD"),
        "changed": _git(run, "status", "--porcelain", "--untracked-files=no"),
        "params": {key: params[key] for key in ("task", "images", "vae", "collect", "mdn")},
        "vae": _json(run, "data/metrics/vae.json", started),
        "test_bank_images": int(len(test.states)),
        "test_probe": round(test_probe["val_probe"], 5),
        "test_probe_confusions": test_probe["confusions"],
        "mdn_fidelity": _json(run, "data/metrics/mdn.json", started)["fidelity"],
        "collect": _json(run, "data/metrics/collect.json", started),
        "sources": {source: _source(run, source, params, started) for source in sources},
    }


def _source(run: Path, source: str, params: dict, started: int) -> dict:
    """One source's C seeds through `wmhri report`'s own summary: test-bank success and
    episodes to solve (a C that never solved counts its whole budget in the mean)."""
    seeds = []
    for seed in params["seeds"]:
        name = f"{source}-{seed}"
        evaluation = _json(run, f"eval-{name}.json", started)
        protocol = {k: evaluation.get(k) for k in ("bank", "train_seed", "source", "split")}
        expected = {"bank": "test", "train_seed": seed, "source": source, "split": "all"}
        if protocol != expected or (evaluation["runs"], evaluation["episodes"]) != (10, 100):
            raise SystemExit(f"{run}/eval-{name}.json is not the 10 x 100 test-bank protocol")
        train = _json(run, f"data/metrics/controllers/{name}.json", started)
        seeds.append(SeedRun(seed, train, evaluation, curve=np.empty((0, 5))))
    figures = summarize(seeds, np.random.default_rng(0))
    return {
        "c_seeds": params["seeds"],
        "per_seed": figures["per_seed"],
        "mean": figures["success_mean"],
        "episodes_to_solve_per_seed": figures["episodes_to_solve_per_seed"],  # dream: in M
        "episodes_to_solve_mean": figures["episodes_to_solve_mean"],
    }


def across(runs: list[dict], sources: list[str]) -> dict:
    """Each source's figures over the finished V seeds (the unit: C seeds share a V)."""
    done = [r for r in runs if not r.get("unfinished")]
    summary = {"v_seeds": [r["v_seed"] for r in done],
               "unfinished": [r["v_seed"] for r in runs if r.get("unfinished")]}  # fmt: skip
    for key, values in (
        ("val_probe", [r["vae"]["probe_accuracy"] for r in done]),
        ("test_probe", [r["test_probe"] for r in done]),
        ("tv_mean", [r["mdn_fidelity"]["tv_mean"] for r in done]),
        ("tv_worst", [r["mdn_fidelity"]["tv_worst"] for r in done]),
    ):
        summary[key] = _spread(np.array(values, np.float64))
    for source in sources:
        figures = _spread(np.array([r["sources"][source]["mean"] for r in done]))
        figures["worst_controller"] = min(min(r["sources"][source]["per_seed"]) for r in done)
        figures["controllers"] = sum(len(r["sources"][source]["per_seed"]) for r in done)
        solve = [r["sources"][source]["episodes_to_solve_mean"] for r in done]
        figures["episodes_to_solve_mean"] = round(float(np.mean(solve)), 5)
        summary[source] = figures
    return summary


def _spread(values: np.ndarray) -> dict:
    """Mean, std and the t 95% interval (clipped to [0, 1]; None under two values)."""
    if len(values) < 2:
        return {"per_v_seed": values.tolist(), "mean": float(values.mean()), "std": None,
                "t95": None}  # fmt: skip
    lo, hi = t_interval(values)
    return {
        "per_v_seed": [round(float(v), 5) for v in values],
        "mean": round(float(values.mean()), 5),
        "std": round(float(values.std(ddof=1)), 5),
        "t95": [round(max(0.0, lo), 5), round(min(1.0, hi), 5)],
    }


def _fresh(run: Path, name: str, started: int) -> Path:
    """`run/name`, refused when older than the run (a file committed or left from before)."""
    path = run / name
    if not path.exists() or path.stat().st_mtime < started:
        raise SystemExit(f"{path}: missing, or older than the run that should have made it")
    return path


def _json(run: Path, name: str, started: int) -> dict:
    return json.loads(_fresh(run, name, started).read_text())


def _git(run: Path, *args: str) -> str:
    return subprocess.run(
        ["git", "-C", str(run), *args], capture_output=True, text=True, check=True
    ).stdout.strip()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path)
    parser.add_argument("name")
    parser.add_argument("runs", type=Path, nargs="+")
    parser.add_argument("--sources", nargs="+", default=["real", "dream"])
    parser.add_argument("--note", default="")
    args = parser.parse_args()
    set_threads()
    runs = [v_seed_run(run, args.sources) for run in args.runs]
    record = {"variant": args.name, "note": args.note, "summary": across(runs, args.sources),
              "runs": runs}  # fmt: skip
    args.out.write_text(json.dumps(record, indent=1) + "\n")
    print(json.dumps(record["summary"], indent=1))


if __name__ == "__main__":
    main()
