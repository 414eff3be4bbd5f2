"""Whether a dream C's failure on one order of the sequence task is M's or C's (README:
"Balance the reward classes"): along C's own greedy test episodes, at each ask, what M's
reward head says for the give C chose. If M scores C's wrong gives -5 there, C settled on
a path its own M calls wrong. The true states are read only to label right and wrong.

    .venv/bin/python scripts/sequence_c_path.py DIR C.h5 [ORDER]

DIR as for scripts/sequence_holes.py (vae.h5, test-images.h5, the rnn M m4.h5); 600 test
episodes, evaluation seed 5000. Prints (order, ask, right/wrong give, M's reward): count,
for ORDER (e.g. 312) or every order.
"""

from __future__ import annotations

import sys
from collections import Counter
from pathlib import Path

import torch
from sequence_holes import play
from sequence_orders import recurrent_run

from wmhri.model import REWARDS
from wmhri.tasks import get_task
from wmhri.tasks.sequence import STATES, _key


def rewards_along_c(run, only: str | None, episodes: int = 600) -> Counter:
    """(order, ask 1-3, "right" or "wrong", M's reward for C's give) over C's episodes."""
    task, out = get_task("sequence"), Counter()

    def act(x, state, ep, q, model):
        with torch.no_grad():
            a = int(q(x).argmax(1)[0])
            s = STATES[state]
            if s[0] == "ask" and (only is None or _key(s[1]) == only):
                z, h = x[:, : -model.memory], x[:, -model.memory :]
                probs = model.reward_probs(z, torch.tensor([a]), h)  # an ensemble's: the mean
                right = "right" if a == task.optimal_action(state) else "wrong"
                out[(_key(s[1]), len(s[2]) + 1, right, float(REWARDS[probs.argmax(-1)][0]))] += 1
        return a

    play(run, episodes, act)
    return out


if __name__ == "__main__":
    torch.set_num_threads(1)
    run = recurrent_run(Path(sys.argv[1]), Path(sys.argv[2]))
    counts = rewards_along_c(run, sys.argv[3] if len(sys.argv) > 3 else None)
    for key in sorted(counts):
        print(key, counts[key])
