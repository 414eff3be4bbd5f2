"""What an rnn M pays at the sequence task's last ask, by class and by expectation: playing
optimally on the test bank, at each order's third ask, M's likeliest reward class for each
of the four actions, and whether its expected reward ranks the right give first. Shows
where paying C the class leaves a tie (all gives -5, or two at +5) that the expected reward
breaks (train-controller --imagined-reward expected). True states score only.

    .venv/bin/python scripts/sequence_last_ask.py DIR [EPISODES]

DIR holds vae.h5, test-images.h5 and the rnn M m4.h5 (scripts/sequence_m.sh's OUT/diag).
Prints, per order: visits of the last ask; how often the right give's class is +5; how
often every action's class is -5 (the -5 tie);
how often two or more actions are +5 (the +5 tie); how often the expected reward ranks the
right give first; and P(+5) of the right give and of the likeliest wrong action, each
averaged over the visits.
"""

from __future__ import annotations

import sys
from collections import defaultdict
from pathlib import Path

import numpy as np
import torch
from sequence_holes import play
from sequence_orders import recurrent_run

from wmhri.model import REWARDS
from wmhri.tasks import get_task
from wmhri.tasks.sequence import STATES, _key

PLUS5 = REWARDS.tolist().index(5.0)


def last_asks(run, episodes: int) -> dict[str, list[dict]]:
    """Per order, one row per third-ask visit under optimal play: each action's class and
    P(+5), and the expected reward's ranking."""
    task, rows = get_task("sequence"), defaultdict(list)

    def act(x, state, ep, q, model):
        s, right = STATES[state], task.optimal_action(state)
        if s[0] == "ask" and len(s[2]) == 2:
            z, h = x[:, : -model.memory], x[:, -model.memory :]
            probs = model.reward_probs(z.repeat(4, 1), torch.arange(4), h.repeat(4, 1))
            cls = REWARDS[probs.argmax(-1)].numpy()
            mean = (probs @ REWARDS).numpy()
            rows[_key(s[1])].append(
                {"right": right, "cls": cls, "p5": probs[:, PLUS5].numpy(), "mean": mean}
            )
        return right

    play(run, episodes, act)
    return rows


if __name__ == "__main__":
    folder = Path(sys.argv[1])
    episodes = int(sys.argv[2]) if len(sys.argv) > 2 else 1200
    run = recurrent_run(folder, None)
    print("order: visits, right +5, -5 tie, +5 tie, expected ranks right first, "
          "P(+5) right / best wrong")  # fmt: skip
    for order, rows in sorted(last_asks(run, episodes).items()):
        right_plus = minus_tie = plus_tie = ranked = 0
        p_right, p_wrong = [], []
        for r in rows:
            k, cls = r["right"], r["cls"]
            wrong = [a for a in range(4) if a != k]
            right_plus += cls[k] == 5
            minus_tie += (cls == -5).all()
            plus_tie += (cls == 5).sum() >= 2
            ranked += int(np.argmax(r["mean"])) == k
            p_right.append(r["p5"][k])
            p_wrong.append(max(r["p5"][a] for a in wrong))
        n = len(rows)
        print(
            f"{order}: {n}, {right_plus / n:.0%}, {minus_tie / n:.0%}, {plus_tie / n:.0%}, "
            f"{ranked / n:.0%}, {np.mean(p_right):.3f} / {np.mean(p_wrong):.3f}"
        )
