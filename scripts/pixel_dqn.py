"""The model-free reference on pixels: DQN with a CNN trained by the TD loss alone.

For each seed: the style's training bank (generate-images --seed SEED, the training split),
`--episodes` real episodes of pixel DQN (wmhri/pixels.py), then the paper's protocol on the
style's test bank (10 x 100 episodes, evaluation seed 5000). Episodes to solve are counted as
train-controller counts them (the first 20 successes in a row). Rows go to
data/metrics/pixel_dqn.json as they finish; a summary line per style is printed.

    OMP_NUM_THREADS=1 .venv/bin/python scripts/pixel_dqn.py --style photo --seeds 10,11,12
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

from wmhri.controller import ControllerConfig
from wmhri.env import ImageBank
from wmhri.pixels import evaluate_pixels, summary, train_pixel_dqn
from wmhri.report import t_interval
from wmhri.runtime import set_threads

WMHRI = str(Path(sys.executable).parent / "wmhri")
OUT = Path("data/metrics/pixel_dqn.json")


def bank(d: Path, style: str, seed: int, role: str) -> Path:
    path = d / f"{style}-{seed}.h5"
    if not path.exists():
        args = ["generate-images", "--style", style, "--seed", str(seed), "--role", role]
        done = subprocess.run([WMHRI, *args, "--out", str(path), "--plot", str(d / "s.png")],
                              capture_output=True, text=True)  # fmt: skip
        if done.returncode:
            sys.exit(done.stderr.strip()[-400:])
    return path


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--style", default="photo")
    ap.add_argument("--seeds", default="10,11,12")
    ap.add_argument("--episodes", type=int, default=2000)
    ap.add_argument("--lr", type=float, default=1e-3)
    ap.add_argument("--batch-size", type=int, default=64)
    ap.add_argument("--epsilon-decay", type=int, default=200)
    ap.add_argument("--no-jitter", action="store_true", help="no DrQ augmentation")
    ap.add_argument("--out", type=Path, default=OUT, help="rows (JSON), appended to")
    args = ap.parse_args()
    set_threads()
    params = yaml.safe_load(Path("params.yaml").read_text())
    c = params["controller"]
    cfg = ControllerConfig(
        obs_dim=1, hidden=c["hidden"], gamma=c["gamma"], lr=args.lr, batch_size=args.batch_size,
        target_every=c["target_every"], epsilon_decay=args.epsilon_decay,
    )  # fmt: skip
    rows = json.loads(args.out.read_text())["runs"] if args.out.exists() else []
    with tempfile.TemporaryDirectory() as tmp:
        test = ImageBank.load(bank(Path(tmp), args.style, params["images"]["test_seed"], "test"))
        for seed in map(int, args.seeds.split(",")):
            train = ImageBank.load(bank(Path(tmp), args.style, seed, "train"), split=0)
            t0 = time.perf_counter()
            agent, curve = train_pixel_dqn(train, args.episodes, cfg, seed, not args.no_jitter)
            seconds = time.perf_counter() - t0
            ev = params["evaluate"]
            result = evaluate_pixels(agent, test, ev["runs"], ev["episodes"], ev["seed"])
            rows.append({
                "style": args.style, "seed": seed, "jitter": not args.no_jitter,
                "role": "tuning" if seed in params["tuning_seeds"] else "reporting",
                "lr": args.lr, "batch_size": args.batch_size, **summary(curve),
                "test_success": result["success_rate"],
                "test_policy_accuracy": result["policy_accuracy"],
                "seconds": round(seconds, 1),
                "threads": os.environ.get("OMP_NUM_THREADS", "unset"),
            })  # fmt: skip
            print(json.dumps(rows[-1]), flush=True)
            args.out.write_text(json.dumps({"runs": rows}, indent=2) + "\n")
    got = rows[len(rows) - len(args.seeds.split(",")) :]  # this invocation's seeds
    s = np.array([r["test_success"] for r in got])
    lo, hi = np.clip(t_interval(s), 0, 1) if len(s) > 1 else (np.nan, np.nan)
    solved = [r["episodes_to_solve"] for r in got]
    sd = s.std(ddof=1 if len(s) > 1 else 0)
    print(
        f"{args.style}: test success {100 * s.mean():.1f} ± {100 * sd:.1f}% "
        f"[{100 * lo:.1f}, {100 * hi:.1f}], episodes to solve {solved}"
    )


if __name__ == "__main__":
    main()
