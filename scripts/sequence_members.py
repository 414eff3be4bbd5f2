"""Each member of an rnn ensemble on its own, at chosen last asks of a sequence draw's data
(README: "Members on all the data"): the member's mean P(+5) over the steps of each ask.
The true states are read only to group the steps (a diagnostic; no learner sees them).

    .venv/bin/python scripts/sequence_members.py M.h5 TRANSITIONS.h5 [ORDER:GIVEN:ACTION:REWARD ...]

An ask is the order shown, the objects given so far, the action (1-3 give that object)
and the step's true reward, e.g. 123:12:3:5 (1-2-3 shown, 1 and 2 given, give 3: +5).
The default pair is the seed-2 draw's: 123:12:3:5 and 123:23:1:-5. Each member is run
over all of M's data, so a bootstrap member is also scored on episodes it did not fit.
"""

from __future__ import annotations

import sys

import h5py
import numpy as np
import torch
from sequence_m_check import last_asks

from wmhri.model import load_mdn
from wmhri.rnn import inputs_along, recurrent_member

DEFAULT = ["123:12:3:5", "123:23:1:-5"]


def member_rows(model, tr: dict[str, np.ndarray], asks: list[tuple]) -> list[list[tuple]]:
    """Per member: (ask, steps, mean P(+5)) for each ask."""
    out = []
    for e in range(model.cfg.members):
        one = recurrent_member(model, e)
        rows = last_asks(one, tr, inputs_along(one, tr))
        out.append([(k, len(rows[k]), float(np.mean(rows[k], 0)[3])) for k in asks])
    return out


if __name__ == "__main__":
    torch.set_num_threads(1)
    model, _ = load_mdn(sys.argv[1])
    if getattr(model.cfg, "members", 1) < 2:
        sys.exit(
            f"error: {sys.argv[1]} is not an rnn ensemble (train-mdn --arch rnn --ensemble 2+)"
        )
    with h5py.File(sys.argv[2], "r") as f:
        tr = {k: f[k][()] for k in f if isinstance(f[k], h5py.Dataset)}
    asks = [
        (o, g, int(a), float(r)) for o, g, a, r in (k.split(":") for k in sys.argv[3:] or DEFAULT)
    ]
    for e, row in enumerate(member_rows(model, tr, asks)):
        cells = (
            f"{k[0]} gave {k[1]} give {k[2]} ({k[3]:+g}, {n} steps): P(+5) {p:.2f}"
            for k, n, p in row
        )
        print(f"member {e}: " + "; ".join(cells))
