"""Benchmarks: imagination throughput against the machine's matmul limit and a naive loop,
dream training, the VAE, HDF5 reads, and every pipeline stage's wall time and peak memory.

Run `make bench` (or `.venv/bin/python -m bench`) from the project root after `make repro`;
it prints a table and writes bench-results.json. Figures are ratios measured side by side
in one run, since absolute times on shared machines are noisy.
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import torch
from rich.console import Console
from rich.table import Table

from wmhri import artefacts
from wmhri.model import load_mdn
from wmhri.optim import Adam
from wmhri.vision import encode, load_vae, to_tensor

BIN = Path(sys.executable).parent
console = Console()


def best_of(fn, repeat: int = 5) -> float:
    """Fastest of `repeat` timings of fn(), in seconds."""
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


MATMUL = 2048  # side of the square float32 matmul that sets the machine's rate


def step_flops(model) -> int:
    """Multiply-adds x 2 of every linear layer one imagined step runs (MDN, reward, done)."""
    return sum(
        2 * m.in_features * m.out_features
        for m in model.modules()
        if isinstance(m, torch.nn.Linear)
    )


def imagination(mdn_path: Path, rounds: int = 10) -> dict:
    """Imagined steps/s against the matmul-bound limit, both measured in the same rounds.

    The machine is shared, so its speed drifts: each round times the big matmul and then
    every batch size once, and each figure is the best over all rounds. The limit and the
    rates then come from the same quiet moments.
    """
    model, art = load_mdn(mdn_path)
    gen = torch.Generator().manual_seed(0)
    x, y = torch.randn(MATMUL, MATMUL), torch.randn(MATMUL, MATMUL)
    cases = {"matmul": lambda: torch.matmul(x, y)}
    for b in (1, 256, 4096, 65536):
        z = torch.from_numpy(art["initial_latents"][np.arange(b) % len(art["initial_latents"])])
        a = torch.randint(0, 4, (b,), generator=gen)
        reps = max(1, 4096 // b)  # small batches: time several calls per sample
        cases[b] = lambda z=z, a=a, reps=reps: [model.step(z, a, 1.0, gen) for _ in range(reps)]
    z1 = torch.from_numpy(art["initial_latents"][:1])
    n = 300
    cases["naive"] = lambda: [model.step(z1, torch.tensor([i % 4]), 1.0, gen) for i in range(n)]
    for fn in cases.values():  # warm-up
        fn()
    best = dict.fromkeys(cases, float("inf"))
    for _ in range(rounds):
        for key, fn in cases.items():
            best[key] = min(best[key], best_of(fn, 1))
    peak = 2 * MATMUL**3 / best["matmul"]
    limit = peak / step_flops(model)
    rows = {b: b * max(1, 4096 // b) / best[b] for b in (1, 256, 4096, 65536)}
    naive_rate = n / best["naive"]
    return {
        "rounds": rounds,
        "matmul_gflops": peak / 1e9,
        "flops_per_step": step_flops(model),
        "limit_per_s": limit,
        "batched_per_s": rows,
        "naive_per_s": naive_rate,
        "fraction_of_limit": rows[65536] / limit,
        "batched_vs_naive": rows[65536] / naive_rate,
    }


def dream_args(out: Path, data: Path = Path("data")) -> list[str]:
    """`wmhri` arguments of the default 1,000-episode dream training, writing into `out`."""
    return [
        "train-controller",
        "--source",
        "dream",
        *("--images", str(data / "images.h5"), "--vae", str(data / "vae.h5")),
        *("--mdn", str(data / "mdn.h5")),
        *("--out", str(out / "c.h5"), "--metrics", str(out / "c.json"), "--plots", str(out)),
    ]


def dream_training() -> dict:
    out = Path("data/bench")
    cmd = [str(BIN / "wmhri"), *dream_args(out)]
    t = time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True)
    wall = time.perf_counter() - t
    summary = json.loads((out / "c.json").read_text())
    return {
        "wall_s": wall,
        "imagined": summary["imagined_transitions"],
        "imagined_per_s_incl_startup": summary["imagined_transitions"] / wall,
    }


def vae(vae_path: Path, images_path: Path) -> dict:
    v, _ = load_vae(vae_path)
    images = artefacts.read(images_path, "images")["images"]
    x = to_tensor(images[:256])
    opt = Adam(v.parameters(), 1e-4)

    def train_step():
        for i in range(0, 256, 32):
            recon, kl = v.loss(x[i : i + 32])
            loss = (recon + kl).mean()
            opt.zero_grad()
            loss.backward()
            opt.step()

    train = 256 / best_of(train_step, 3)
    enc = len(images) / best_of(lambda: encode(v, images), 3)
    return {"train_images_per_s": train, "encode_images_per_s": enc}


def hdf5(images_path: Path) -> dict:
    import h5py

    with h5py.File(images_path) as f:
        nbytes = f["images"].size
        read = best_of(lambda: f["images"][()], 3)
        mem = f["images"][()]
    copy = best_of(lambda: mem.copy(), 5)
    return {
        "mb": nbytes / 1e6,
        "hdf5_mb_per_s": nbytes / 1e6 / read,
        "memory_mb_per_s": nbytes / 1e6 / copy,
        "hdf5_vs_memory": copy / read,
    }


def pipeline() -> dict:
    """Every stage's wall time and peak RSS, measured from a parent without torch loaded."""
    out = Path("data/bench/pipeline.json")
    subprocess.run([sys.executable, "-m", "bench.pipeline", str(out)], check=True)
    return json.loads(out.read_text())


def main() -> None:
    torch.set_num_threads(os.cpu_count() or 1)
    results = {
        "machine": f"{platform.processor() or platform.machine()}, "
        f"{os.cpu_count()} cores, torch {torch.__version__}",
        "imagination": imagination(Path("data/mdn.h5")),
        "dream_training": dream_training(),
        "vae": vae(Path("data/vae.h5"), Path("data/images.h5")),
        "hdf5": hdf5(Path("data/images.h5")),
    }
    if "--pipeline" in sys.argv:
        results["pipeline"] = pipeline()
    Path("bench-results.json").write_text(json.dumps(results, indent=2))
    table = Table("figure", "value", title=f"wmhri benchmarks ({results['machine']})")
    im = results["imagination"]
    table.add_row("matmul rate (float32, 2048²)", f"{im['matmul_gflops']:.1f} GFLOP/s")
    table.add_row("FLOPs per imagined step", f"{im['flops_per_step']:,}")
    table.add_row("matmul-bound limit", f"{im['limit_per_s']:,.0f} steps/s")
    for b, rate in im["batched_per_s"].items():
        table.add_row(f"imagined steps/s, batch {b:,}", f"{rate:,.0f}")
    table.add_row("naive per-transition loop", f"{im['naive_per_s']:,.0f} steps/s")
    table.add_row("batch 65,536 / limit", f"{im['fraction_of_limit']:.0%}")
    table.add_row("batch 65,536 / naive loop", f"{im['batched_vs_naive']:,.0f}x")
    dt = results["dream_training"]
    table.add_row("1,000-episode dream training, whole command", f"{dt['wall_s']:.1f} s")
    table.add_row(
        "  imagined transitions/s incl. start-up", f"{dt['imagined_per_s_incl_startup']:,.0f}"
    )
    v = results["vae"]
    table.add_row("VAE training", f"{v['train_images_per_s']:,.0f} images/s")
    table.add_row("VAE encoding", f"{v['encode_images_per_s']:,.0f} images/s")
    h = results["hdf5"]
    table.add_row(
        "HDF5 image bank read / memory copy",
        f"{h['hdf5_mb_per_s']:,.0f} / {h['memory_mb_per_s']:,.0f} MB/s "
        f"({h['hdf5_vs_memory']:.2f}x)",
    )
    for name, r in results.get("pipeline", {}).items():
        table.add_row(f"stage {name}", f"{r['wall_s']:.1f} s, peak {r['peak_rss_mb']:.0f} MB")
    console.print(table)


if __name__ == "__main__":
    main()
