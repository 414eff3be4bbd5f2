"""Why a dream-trained C fails one order of the sequence task: where its episodes go wrong,
what M's reward head says there, and how often M's data showed it. The true states are
read here only to score and to count (a diagnostic; no learner sees them).

    .venv/bin/python scripts/sequence_holes.py DIR C.h5 TRANSITIONS.h5
    .venv/bin/python scripts/sequence_holes.py DIR - TRANSITIONS.h5    # M alone, no C

DIR holds vae.h5, test-images.h5 and the rnn M m4.h5 (scripts/sequence_iterate.sh's
names); TRANSITIONS.h5 is what that M learnt from (a variant's data/iterate/N/
transitions.h5). Prints three tables, evaluation seed 5000:
- C's failed test episodes (600, greedy), by order and by the give that first went wrong
  (left out with `-` for C: then M is judged before any C is trained in it);
- playing optimally (1,200 episodes), at each ask of each order: how often M, on the real
  [z, h], names +5 / 0 / -5 as the reward of the right give;
- in TRANSITIONS, per order: the last asks after the two right gives, and the rewarded
  last gives.
"""

from __future__ import annotations

import sys
from collections import Counter
from pathlib import Path

import h5py
import numpy as np
import torch
from sequence_orders import recurrent_run

from wmhri.model import REWARDS
from wmhri.rollout import run_episodes
from wmhri.tasks import get_task
from wmhri.tasks.sequence import STATES, _key


def play(run, episodes: int, act):
    """`episodes` episodes of `run` (`recurrent_run`'s), `act(x, state, episode, q, model)`
    choosing each action; returns the run's record."""
    env, observer, q, model = run

    def choose(x: np.ndarray, state: int, ep: int) -> int:
        return act(torch.from_numpy(x[None]).float(), state, ep, q, model)

    return run_episodes(env, observer, choose, episodes, 5000)


def first_mistakes(run, episodes: int = 600) -> Counter:
    """(order, the give that first went wrong: 1, 2 or 3) over C's failed episodes."""
    task = get_task("sequence")
    first: dict[int, tuple[str, int]] = {}  # episode -> (order, give)

    def act(x, state, ep, q, model):
        with torch.no_grad():
            a = int(q(x).argmax(1)[0])
        s = STATES[state]
        if s[0] == "ask" and a != task.optimal_action(state) and ep not in first:
            first[ep] = (_key(s[1]), len(s[2]) + 1)
        return a

    rec = play(run, episodes, act)
    return Counter(first[ep] for ep, ok in enumerate(rec.successes) if not ok and ep in first)


def reward_of_right_give(run, episodes: int = 1200) -> Counter:
    """(order, ask 1-3, M's reward for the right give) while playing optimally."""
    task, out = get_task("sequence"), Counter()

    def act(x, state, ep, q, model):
        s, right = STATES[state], task.optimal_action(state)
        if s[0] == "ask":
            z, h = x[:, : -model.memory], x[:, -model.memory :]
            probs = model.reward_probs(z, torch.tensor([right]), h)  # an ensemble's: the mean
            out[(_key(s[1]), len(s[2]) + 1, float(REWARDS[probs.argmax(-1)][0]))] += 1
        return right

    play(run, episodes, act)
    return out


def data_counts(path: Path) -> tuple[Counter, Counter]:
    """Per order: last asks after the two right gives, and rewarded last gives."""
    with h5py.File(path, "r") as f:
        state, reward = f["state"][()], f["reward"][()]
    visits, paid = Counter(), Counter()
    for s_i, r in zip(state, reward, strict=True):
        s = STATES[s_i]
        if s[0] == "ask" and len(s[2]) == 2:
            visits[_key(s[1])] += tuple(s[2]) == tuple(s[1][:2])
            paid[_key(s[1])] += bool(np.isclose(r, 5.0))
    return visits, paid


if __name__ == "__main__":
    folder, ctrl, transitions = Path(sys.argv[1]), sys.argv[2], Path(sys.argv[3])
    if ctrl == "-":
        run = recurrent_run(folder, None)  # M alone
    else:
        print(f"{Path(ctrl).name}: failed test episodes by (order, first wrong give):")
        run = recurrent_run(folder, Path(ctrl))  # V, the bank, C and M, loaded once
        for (order, give), n in sorted(first_mistakes(run).items()):
            print(f"  {order} give {give}: {n}")
    print("playing optimally: M's reward for the right give, by (order, ask):")
    said = reward_of_right_give(run)
    for order in sorted({k[0] for k in said}):
        for ask in (1, 2, 3):
            row = sorted((r, n) for (o, a, r), n in said.items() if o == order and a == ask)
            print(f"  {order} ask {ask}: " + ", ".join(f"{r:+g}: {n}" for r, n in row))
    visits, paid = data_counts(transitions)
    print(f"{transitions}: last asks after the right two gives / rewarded last gives, by order:")
    for order in sorted(visits):
        print(f"  {order}: {visits[order]} / {paid[order]}")
