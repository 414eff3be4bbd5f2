"""What test-time copies (`vae.copies`) cost V's reading, side by side on the default bank.

Run `.venv/bin/python -m bench.copies [ROUNDS] [K,K,...]` from the project root after `dvc
repro` (it reads data/images.h5 and data/vae.h5). Each round encodes every image of the bank
once per K (default 0, 4, 8) in this one process, in alternating order, and the table gives
each K's median seconds and its ratio to K = 0 from the same rounds. Every stage that reads
a bank (collect, the controllers, evaluate) pays this once per bank it encodes.
"""

from __future__ import annotations

import sys
import time
from dataclasses import replace

from bench import print_ratio_table
from wmhri.env import ImageBank
from wmhri.runtime import set_threads
from wmhri.vision import encode, load_vae


def main() -> None:
    rounds = int(sys.argv[1]) if len(sys.argv) > 1 else 3
    ks = [int(k) for k in sys.argv[2].split(",")] if len(sys.argv) > 2 else [0, 4, 8]
    set_threads()
    images = ImageBank.load("data/images.h5").images
    vae, _ = load_vae("data/vae.h5")
    times: dict[int, list[float]] = {k: [] for k in ks}
    for r in range(rounds):
        for k in ks if r % 2 == 0 else ks[::-1]:
            vae.cfg = replace(vae.cfg, copies=k)
            start = time.perf_counter()
            encode(vae, images)
            times[k].append(time.perf_counter() - start)
            print(f"round {r + 1} copies {k}: {times[k][-1]:.2f} s", flush=True)
    named = {f"copies {k}": t for k, t in times.items()}
    print_ratio_table(named, f"encode {len(images)} images", f"copies {ks[0]}")


if __name__ == "__main__":
    main()
