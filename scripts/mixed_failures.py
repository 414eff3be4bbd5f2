"""What mixed learning's failed real episodes before solving are (README: "What mixed's
failed episodes are"). Trains mixed on pickplace with params.yaml's settings for each SEED
(tuning seeds only) and sorts every failed episode up to the one that solves by its last,
failing step: a random (epsilon) action, C's greedy first try of that (state, action), or a
greedy repeat of a pair it had already failed on (and whether the repeat came within
`KNOWN_RADIUS` of the earlier failure's input, where the pair counts as tried). The labels
only score it: a hook reads the env's true state beside each step. Run after `dvc repro`.

    .venv/bin/python scripts/mixed_failures.py SEEDS [EPSILON_DECAY] [--print-repeats]
"""

from __future__ import annotations

import dataclasses
import json
import sys
from pathlib import Path
from typing import NamedTuple

import numpy as np
import torch
import yaml

import wmhri.dyna as dyna
import wmhri.env as env
from stages._shared import load_vae_and_bank
from wmhri.imagination import expected_reward
from wmhri.known import KNOWN_RADIUS
from wmhri.learn import Settings, from_params, learn
from wmhri.runtime import seed_everything, set_threads
from wmhri.task import REWARD_HANDOVER, REWARD_WRONG


class Step(NamedTuple):
    state: int  # the env's true state (the diagnostic's label)
    action: int
    reward: float
    greedy: bool  # the action was C's greedy one
    x: np.ndarray  # C's input
    m_reward: float | None  # the online M's expected reward for the action (None: no M yet)
    q: list[float]  # C's Q-values at x


def episodes(steps: list[Step]) -> list[list[Step]]:
    """Steps split into episodes: one ends at a wrong action or a correct handover."""
    out, cur = [], []
    for s in steps:
        cur.append(s)
        if s.reward in (REWARD_WRONG, REWARD_HANDOVER):
            out.append(cur)
            cur = []
    return out


def classify(eps: list[list[Step]], radius: float = KNOWN_RADIUS) -> dict:
    """Counts of the failed episodes by their failing step, in order: random, greedy first
    try of the (state, action), greedy repeat within `radius` of an earlier failure of the
    pair, greedy repeat beyond it. `repeats` lists the repeats within the radius."""
    failed_at: dict[tuple[int, int], list[np.ndarray]] = {}
    n = dict(failed=0, random=0, first=0, repeat_near=0, repeat_far=0)
    repeats = []
    for e in eps:
        last = e[-1]
        if last.reward != REWARD_WRONG:
            continue
        n["failed"] += 1
        pair = (last.state, last.action)
        if not last.greedy:
            n["random"] += 1
        elif pair not in failed_at:
            n["first"] += 1
        else:
            d = min(float(np.linalg.norm(last.x - y)) for y in failed_at[pair])
            near = d <= radius
            n["repeat_near" if near else "repeat_far"] += 1
            if near:
                repeats.append(last)
        failed_at.setdefault(pair, []).append(last.x)
    return n | {"repeats": repeats}


def hooked_learn(s: Settings, v, bank, on_step, on_choose) -> int:
    """One mixed run of `learn` with the env's step and C's choice hooked: `on_step(state,
    action, out)` sees each env step with the true state before it, `on_choose(learner, x,
    state, ep, choose)` returns the action (`choose` is the learner's own). Both are
    restored after. Returns the episode that solved (the budget if none)."""
    step, choose = env.HRIPickPlaceEnv.step, dyna._EnvLearner.choose

    def logging_step(self, action):
        state, out = self._state, step(self, action)
        on_step(state, int(action), out)
        return out

    def logging_choose(self, x, state, ep):
        return on_choose(self, x, state, ep, choose)

    env.HRIPickPlaceEnv.step, dyna._EnvLearner.choose = logging_step, logging_choose
    try:
        run = learn(s, v, bank, seed_everything(s.seed), torch.device("cpu"))
    finally:
        env.HRIPickPlaceEnv.step, dyna._EnvLearner.choose = step, choose
    return run.summary(s)["episodes_to_solve"] or s.episodes


def _hooked_run(s: Settings, v, bank) -> tuple[list[Step], int]:
    """One mixed run with the env's step and C's choice logged; returns the steps and the
    episode that solved (the budget if none)."""
    logged, chosen = [], []

    def log_choice(learner, x, state, ep, choose):
        a = choose(learner, x, state, ep)
        x = np.asarray(x, np.float32).ravel().copy()
        m = None
        with torch.no_grad():
            if learner.model_ready and learner.online is not None:
                z, act = torch.from_numpy(x)[None], torch.tensor([a])
                m = float(expected_reward(learner.online.model, z, act)[0])
            q = learner.agent.q(torch.from_numpy(x)[None])[0].tolist()
        chosen.append((int(learner.agent.greedy(x)[0]) == a, x, m, q))
        return a

    def log_step(state, action, out):
        logged.append((state, action, float(out[1])))

    solve = hooked_learn(s, v, bank, log_step, log_choice)
    return [Step(*a, *b) for a, b in zip(logged, chosen, strict=True)], solve


def main(seeds: list[int], decay: int | None, show: bool) -> None:
    set_threads()
    params = yaml.safe_load(Path("params.yaml").read_text())
    base = Settings(source="mixed", **from_params(params, "mixed"))
    v, bank = load_vae_and_bank(Path("data/vae.h5"), Path("data/images.h5"))
    rows = []
    for seed in seeds:
        s = dataclasses.replace(base, seed=seed)
        s = dataclasses.replace(s, epsilon_decay=decay) if decay is not None else s
        steps, solve = _hooked_run(s.resolved(), v, bank)
        counts = classify(episodes(steps)[:solve])
        for r in counts.pop("repeats") if show else []:
            print(f"  seed {seed}: repeat at state {r.state}, action {r.action}, M's expected "
                  f"reward {r.m_reward}, Q {np.round(r.q, 2).tolist()}")  # fmt: skip
        rows.append({"seed": seed, "episodes_to_solve": solve, **counts})
        rows[-1].pop("repeats", None)
        print(json.dumps(rows[-1]), flush=True)


if __name__ == "__main__":
    args = [a for a in sys.argv[1:] if a != "--print-repeats"]
    main(
        [int(x) for x in args[0].split(",")],
        int(args[1]) if len(args) > 1 else None,
        "--print-repeats" in sys.argv,
    )
