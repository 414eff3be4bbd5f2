"""Where a sequence draw's rnn M goes wrong on its own data, and whether its h remembers
the order (README: "Why the held-out draw missed"). The true states are read only to
group and to score (a diagnostic; no learner sees them).

    .venv/bin/python scripts/sequence_m_check.py M.h5 TRANSITIONS.h5

Prints two tables:
- at every last ask of TRANSITIONS (two objects given), by (order shown, objects given,
  action, true reward): the steps, how many M's reward head names rightly, and its mean
  probabilities of -5 and +5 (an ensemble's: the members' mean);
- how well M's h tells the six orders apart at the asks on the right path (after 0, 1
  and 2 right gives): nearest-centroid accuracy per order, centroids from a random half
  of those steps, scored on the other half.
"""

from __future__ import annotations

import sys
from collections import defaultdict

import h5py
import numpy as np
import torch

from wmhri.model import REWARDS, load_mdn
from wmhri.rnn import inputs_along
from wmhri.tasks.sequence import STATES, _key


def last_asks(model, tr: dict[str, np.ndarray], x: np.ndarray) -> dict:
    """(order, given, action, true reward) -> list of M's reward probabilities there."""
    d = model.cfg.latent
    z, h = torch.from_numpy(x[:, :d]), torch.from_numpy(x[:, d:])
    probs = model.reward_probs(z, torch.from_numpy(tr["action"].astype(np.int64)), h).numpy()
    rows = defaultdict(list)
    for i, s_i in enumerate(tr["state"]):
        s = STATES[s_i]
        if s[0] == "ask" and len(s[2]) == 2:
            given = "".join(str(o + 1) for o in s[2])
            rows[(_key(s[1]), given, int(tr["action"][i]) + 1, float(tr["reward"][i]))].append(
                probs[i]
            )
    return rows


def _on_path(s: tuple, given: int) -> bool:
    """An ask after `given` gives, all of them right so far."""
    return s[0] == "ask" and len(s[2]) == given and tuple(s[2]) == tuple(s[1][:given])


def h_probe(model, tr: dict[str, np.ndarray], x: np.ndarray, seed: int = 0) -> dict:
    """Given-count -> {order: nearest-centroid accuracy of h on the held half}."""
    h, states = x[:, model.cfg.latent :], [STATES[s] for s in tr["state"]]
    out = {}
    for given in (0, 1, 2):
        idx = [i for i, s in enumerate(states) if _on_path(s, given)]
        labels, hs = np.array([_key(states[i][1]) for i in idx]), h[idx]
        half = np.random.default_rng(seed).random(len(idx)) < 0.5
        orders = sorted(set(labels))
        centroids = np.stack([hs[half & (labels == o)].mean(0) for o in orders])
        dist = ((hs[~half, None] - centroids[None]) ** 2).sum(-1)
        guess = np.array(orders)[dist.argmin(1)]
        out[given] = {o: float((guess[labels[~half] == o] == o).mean()) for o in orders}
    return out


if __name__ == "__main__":
    torch.set_num_threads(1)
    model, _ = load_mdn(sys.argv[1])
    with h5py.File(sys.argv[2], "r") as f:
        tr = {k: f[k][()] for k in f if isinstance(f[k], h5py.Dataset)}
    x = inputs_along(model, tr)
    print("last asks: order given action true-reward: steps, named rightly, mean P(-5) P(+5)")
    for key, ps in sorted(last_asks(model, tr, x).items()):
        p = np.mean(ps, 0)
        right = sum(float(REWARDS[q.argmax()]) == key[3] for q in ps)
        print(f"  {key[0]} gave {key[1]} give {key[2]} ({key[3]:+g}): {len(ps)}, {right}, "
              f"{p[0]:.2f} {p[3]:.2f}")  # fmt: skip
    print("h's nearest-centroid accuracy per order at the asks on the right path:")
    for given, acc in h_probe(model, tr, x).items():
        print(f"  after {given} right gives: " + ", ".join(f"{o} {a:.0%}" for o, a in acc.items()))
