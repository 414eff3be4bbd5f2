"""Before and after, side by side in one run: imagination and the dream command of an older
checkout against this one.

Usage (from the project root, after `make repro`):
    git worktree add /tmp/old <commit>
    .venv/bin/python -m bench.compare /tmp/old

Both M implementations load the same weights and are timed in alternating rounds against
the same big matmul; the dream commands alternate too, so machine drift hits both alike.
"""

from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import torch

from bench.__main__ import MATMUL, dream_args, step_flops
from wmhri.model import load_mdn

ROOT = Path.cwd()


def _timed(fn) -> float:
    start = time.perf_counter()
    fn()
    return time.perf_counter() - start


def _old_model_module(tree: Path):
    spec = importlib.util.spec_from_file_location("old_model", tree / "wmhri" / "model.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules["old_model"] = module
    spec.loader.exec_module(module)
    return module


def imagination(tree: Path, batch: int = 65536, rounds: int = 10) -> dict:
    new, art = load_mdn(ROOT / "data/mdn.h5")
    old_module = _old_model_module(tree)
    old = old_module.WorldModel(old_module.MDNConfig(**new.cfg.__dict__))
    old.load_state_dict(new.state_dict())
    z = torch.from_numpy(art["initial_latents"][np.arange(batch) % len(art["initial_latents"])])
    a = torch.randint(0, 4, (batch,), generator=torch.Generator().manual_seed(0))
    gen = torch.Generator().manual_seed(0)
    x, y = torch.randn(MATMUL, MATMUL), torch.randn(MATMUL, MATMUL)
    cases = {
        "matmul": lambda: x @ y,
        "old": lambda: old.step(z, a, 1.0, gen),
        "new": lambda: new.step(z, a, 1.0, gen),
    }
    best = dict.fromkeys(cases, float("inf"))
    for _ in range(rounds):
        for key, fn in cases.items():
            best[key] = min(best[key], _timed(fn))
    limit = 2 * MATMUL**3 / best["matmul"] / step_flops(new)
    return {
        "limit_per_s": limit,
        **{f"{k}_per_s": batch / best[k] for k in ("old", "new")},
        **{f"{k}_fraction": batch / best[k] / limit for k in ("old", "new")},
    }


def dream_command(tree: Path, repeats: int = 3) -> dict:
    out = ROOT / "data/bench/compare"
    out.mkdir(parents=True, exist_ok=True)
    args = [sys.executable, "-c", "from wmhri.cli import main; main()"]
    args += dream_args(out, ROOT / "data")

    def run(code: Path) -> float:
        env = {**os.environ, "PYTHONPATH": str(code)}
        return _timed(
            lambda: subprocess.run(args, env=env, cwd=out, check=True, capture_output=True)
        )

    walls: dict[str, list[float]] = {"old_s": [], "new_s": []}
    for _ in range(repeats):
        walls["old_s"].append(run(tree))
        walls["new_s"].append(run(ROOT))
    torch_import = min(
        _timed(lambda: subprocess.run([sys.executable, "-c", "import torch"], check=True))
        for _ in range(repeats)
    )
    return {**walls, "import_torch_s": torch_import}


def main() -> None:
    tree = Path(sys.argv[1]).resolve()
    print(json.dumps({"imagination": imagination(tree), "dream": dream_command(tree)}, indent=2))


if __name__ == "__main__":
    main()
