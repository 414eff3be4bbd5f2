"""The gives a dream C makes on each order of the sequence test bank, counted by path
(README: "Why the held-out draw missed"). The true states are read only to label.

    .venv/bin/python scripts/sequence_paths.py DIR C.h5 [ORDER]

DIR as for scripts/sequence_holes.py (vae.h5, test-images.h5, the rnn M m4.h5); 600 test
episodes, evaluation seed 5000, greedy. Prints (order, gives, success): episodes, for
ORDER (e.g. 123) or, without it, every failed path.
"""

from __future__ import annotations

import sys
from collections import Counter, defaultdict
from pathlib import Path

import torch
from sequence_holes import play
from sequence_orders import recurrent_run

from wmhri.tasks.sequence import STATES, _key

if __name__ == "__main__":
    torch.set_num_threads(1)
    run = recurrent_run(Path(sys.argv[1]), Path(sys.argv[2]))
    only = sys.argv[3] if len(sys.argv) > 3 else None
    gives, order = defaultdict(list), {}

    def act(x, state, ep, q, model):
        with torch.no_grad():
            a = int(q(x).argmax(1)[0])
        s = STATES[state]
        order.setdefault(ep, _key(s[1]))
        if s[0] == "ask":
            gives[ep].append(str(a + 1))
        return a

    rec = play(run, 600, act)
    paths = Counter((order[e], "-".join(gives[e]), bool(ok)) for e, ok in enumerate(rec.successes))
    for (o, path, ok), n in sorted(paths.items()):
        if o == only or (only is None and not ok):
            print(f"  {o} gives {path} ({'success' if ok else 'failed'}): {n}")
