"""Why a real-trained C on the sequence task fails one order (README: "Why the real-trained
reference stalls on one order"). On the training bank's validation images (a tuning-seed
diagnostic; evaluation seed 1000), per shown order: C's success, its commonest gives, and
its mean Q-values at the first ask; then how well [z, h] tells the orders apart there: a
nearest-centroid probe of the shown order at each ask, fitted on half of 1,200 optimal
episodes and scored on the other half. The true state is read only to score.

    .venv/bin/python scripts/sequence_stuck.py DIR C.h5 [C.h5 ...]

DIR holds vae.h5, images.h5 and the rnn M m4.h5 (scripts/sequence_iterate.sh's names).
"""

from __future__ import annotations

import sys
from collections import Counter, defaultdict
from pathlib import Path

import numpy as np
import torch
from sequence_orders import recurrent_controller

from stages._mdn import load_mdn_for
from stages._shared import load_vae_and_bank
from wmhri.env import HRIEnv
from wmhri.rollout import Observer, RecurrentObserver, run_episodes
from wmhri.tasks.sequence import STATES, WAIT, _key, optimal_action

VAL, SEED = 1, 1000


def per_order(d: Path, controller: Path, v, bank) -> None:
    q, model = recurrent_controller(d, controller, v)
    orders, gives, first_q, current = [], defaultdict(Counter), defaultdict(list), []

    def choose(x: np.ndarray, state: int, ep: int) -> int:
        s = STATES[state]
        if len(orders) == ep:
            orders.append(_key(s[1]))
            current.clear()
        with torch.no_grad():
            values = q(torch.from_numpy(x[None]).float())[0]
        a = int(values.argmax())
        if s[0] == "ask":
            if not s[2]:
                first_q[orders[-1]].append(values.numpy())
            current.append(a)
            if len(current) == 3 or a == WAIT:
                gives[orders[-1]][
                    "-".join("wait" if g == WAIT else str(g + 1) for g in current)
                ] += 1
        return a

    observer = RecurrentObserver(Observer(v, bank.images), model)
    rec = run_episodes(HRIEnv(task="sequence", image_bank=bank), observer, choose, 600, SEED)
    won, shown = (
        Counter(o for o, s in zip(orders, rec.successes, strict=True) if s),
        Counter(orders),
    )
    print(controller.name)
    for o in sorted(shown):
        top = ", ".join(f"{g} x{n}" for g, n in gives[o].most_common(3))
        qs = " ".join(f"{x:+.2f}" for x in np.mean(first_q[o], 0))
        print(f"  {o}: {100 * won[o] / shown[o]:3.0f}%  gives {top}  Q at first ask {qs}")


def order_probe(d: Path, v, bank) -> None:
    model, _ = load_mdn_for(d / "m4.h5", d / "vae.h5", v)
    observer = RecurrentObserver(Observer(v, bank.images), model)
    xs, ys, asks = [], [], []

    def choose(x: np.ndarray, state: int, ep: int) -> int:
        s = STATES[state]
        if s[0] == "ask":
            xs.append(x.copy()), ys.append(_key(s[1])), asks.append(len(s[2]))
        return optimal_action(state)

    run_episodes(HRIEnv(task="sequence", image_bank=bank), observer, choose, 1200, 7)
    xs, ys, asks = np.array(xs), np.array(ys), np.array(asks)
    for g in range(3):
        x, y = xs[asks == g], ys[asks == g]
        n, classes = len(x) // 2, sorted(set(y))
        cent = np.stack([x[:n][y[:n] == c].mean(0) for c in classes])
        guess = np.array(classes)[((x[n:, None] - cent[None]) ** 2).sum(-1).argmin(1)]
        print(
            f"ask {g + 1}: the shown order read from [z, h] on {100 * np.mean(guess == y[n:]):.1f}%"
        )


if __name__ == "__main__":
    folder = Path(sys.argv[1])
    v, bank = load_vae_and_bank(folder / "vae.h5", folder / "images.h5", VAL)
    for c in sys.argv[2:]:
        per_order(folder, Path(c), v, bank)
    order_probe(folder, v, bank)
