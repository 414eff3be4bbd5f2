"""The explorer's replay scans (`wmhri.dyna.failed_actions`, `untried_actions`), which
`--explore avoid` and `untried` run on every real step: milliseconds per call against the
one-pass check they replaced (every stored input compared with x, session 39).

Run `.venv/bin/python -m bench.explore` from the project root. The buffers are synthetic and
full (50,000 rows, the replay's capacity): clustered inputs the size of pickplace's latent
(4 numbers) and of the sequence variant's [z, h] (36), one step in ten a failure. Each
input x is a stored one (a state C has seen, the common case) or one far from them all (a
new state: every row must be looked at). Both checks are alternated in rounds and each
figure is the best round's median, so their ratio is measured side by side; every answer
is compared and must be equal.
"""

from __future__ import annotations

import platform
import statistics
import time

import numpy as np
import torch

from wmhri.controller import ReplayBuffer
from wmhri.dyna import failed_actions, untried_actions
from wmhri.known import KNOWN_RADIUS
from wmhri.runtime import set_threads
from wmhri.task import N_ACTIONS, REWARD_WRONG

ROWS = 50_000  # DQNConfig.buffer_size
CALLS = 50
ROUNDS = 5


def one_pass(buffer: ReplayBuffer, x: np.ndarray) -> tuple[list, list]:
    """(failed, untried) as the checks were before session 41: the reference."""
    n = len(buffer)
    near = ((buffer.obs[:n] - x) ** 2).sum(1) <= KNOWN_RADIUS**2
    failed = np.unique(buffer.action[:n][near & (buffer.reward[:n] == REWARD_WRONG)])
    untried = np.setdiff1d(np.arange(N_ACTIONS), buffer.action[:n][near])
    return failed.tolist(), untried.tolist()


def scans(buffer: ReplayBuffer, x: np.ndarray) -> tuple[list, list]:
    return failed_actions(buffer, x).tolist(), untried_actions(buffer, x).tolist()


def synthetic(dim: int, rng: np.random.Generator) -> tuple[ReplayBuffer, dict]:
    """A full buffer around 40 centres (spread 0.3 over the whole row), random actions, 1
    step in 10 a failure; inputs that are stored rows ("seen") and far points ("new")."""
    centres = rng.normal(scale=3.0, size=(40, dim)).astype(np.float32)
    obs = centres[rng.integers(0, 40, ROWS)]
    obs += (0.3 / dim**0.5 * rng.normal(size=(ROWS, dim))).astype(np.float32)
    reward = np.where(rng.random(ROWS) < 0.1, REWARD_WRONG, 1.0)
    buffer = ReplayBuffer(ROWS, dim)
    buffer.add(obs, rng.integers(0, N_ACTIONS, ROWS), reward, obs, np.zeros(ROWS))
    seen = obs[rng.integers(0, ROWS, CALLS)]
    new = (10 * rng.normal(size=(CALLS, dim))).astype(np.float32)
    return buffer, {"seen": seen, "new": new}


def compare(buffer: ReplayBuffer, inputs: np.ndarray) -> tuple[float, float]:
    """Both checks' ms per call (best round's median); their answers must agree."""
    times = {one_pass: [], scans: []}
    for _ in range(ROUNDS):
        for check, laps in times.items():
            lap = []
            for x in inputs:
                t = time.perf_counter()
                check(buffer, x)
                lap.append(time.perf_counter() - t)
            laps.append(statistics.median(lap))
    for x in inputs:
        if one_pass(buffer, x) != scans(buffer, x):
            raise SystemExit("the explorer's scans disagree with the one-pass check")
    return 1000 * min(times[one_pass]), 1000 * min(times[scans])


def main() -> None:
    set_threads()
    rng = np.random.default_rng(0)
    print(
        f"{platform.processor() or platform.machine()}, torch {torch.__version__}, "
        f"{torch.get_num_threads()} thread(s), {ROWS:,} stored inputs"
    )
    print("| dim | x | one-pass ms | scans ms | speed-up |")
    print("| --- | --- | --- | --- | --- |")
    for dim in (4, 36):
        buffer, sets = synthetic(dim, rng)
        for name, inputs in sets.items():
            old, new = compare(buffer, inputs)
            print(f"| {dim} | {name} | {old:.2f} | {new:.2f} | {old / new:.1f}× |")


if __name__ == "__main__":
    main()
