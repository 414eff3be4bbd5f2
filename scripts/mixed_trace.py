"""Where mixed learning's real episodes go before it solves, against the oracle of
wmhri/floor.py (README: "Why mixed cannot learn like the oracle"). Trains mixed on
pickplace with params.yaml's settings for each SEED (tuning seeds only) and counts its
failed episodes by their failing step: C's greedy action (after avoid's check) or another
one (explored; under settle and --seek also a paid action taken for C), in a state whose
right action had or had not been taken before (the oracle without epsilon never fails in
a solved state), and the episode by which every state's right action had been taken. An
explored action that equals C's greedy one counts as greedy, so the greedy counts are upper
bounds. The labels only score it: a hook reads the env's true state beside each step. Run
after `dvc repro`.

    .venv/bin/python scripts/mixed_trace.py SEEDS EXPLORE [--radius R] [--recall] [--seek]
        [--nearest]
    .venv/bin/python scripts/mixed_trace.py oracle RUNS EPSILON_DECAY   # the oracle's counts

Variants (throwaway tests of session 43, none in wmhri): `--radius R` the explorer's and
pessimism's neighbourhood (`KNOWN_RADIUS`, 1.0); `--recall` an imagined pair that a real
step near its input took pays the mean recorded reward there and ends as most did;
`--seek` acts as the oracle does on V's latents (an action that paid nearby; else an
untried one; else C's, avoiding failures), ignoring epsilon; `--nearest` an action counts
as paid (or failed) nearby by the nearest real step that took it, not by any.
"""

from __future__ import annotations

import dataclasses
import json
import sys
from pathlib import Path

import numpy as np
import torch
import yaml
from mixed_failures import hooked_learn

import wmhri.dyna as dyna
from stages._shared import load_vae_and_bank
from wmhri.controller import Transitions
from wmhri.floor import WINDOW, Oracle
from wmhri.imagination import expected_reward, rollout
from wmhri.learn import Settings, from_params
from wmhri.runtime import set_threads
from wmhri.task import N_ACTIONS, N_STATES, REWARD_WRONG


def recorded(buffer, z: torch.Tensor, a: torch.Tensor):
    """(B,) whether a real step within the radius of z took a, its mean reward, and
    whether most of those steps ended the episode."""
    n = len(buffer)
    obs, act = torch.from_numpy(buffer.obs[:n]), torch.from_numpy(buffer.action[:n])
    near = ((torch.cdist(z.float(), obs) <= dyna.KNOWN_RADIUS) & (act[None] == a[:, None])).float()
    count = near.sum(1).clamp(min=1)
    reward = near @ torch.from_numpy(buffer.reward[:n]) / count
    ended = near @ torch.from_numpy(buffer.done[:n]) / count
    return near.sum(1) > 0, reward, ended > 0.5


def imagine_recalled(agent, model, dy, epsilon=1.0, gate=None, known=None):
    """`dyna.imagine` without a gate, paying known pairs what real steps there paid."""
    n, k, used = agent.cfg.batch_size, dy.imagined_per_real, 0
    new = torch.zeros(n, dtype=torch.bool)
    ended_here = torch.zeros(n, dtype=torch.bool)  # the rows learnt as ended: restart them

    def choose(z):
        if epsilon >= 1.0:
            return torch.from_numpy(agent.rng.integers(0, N_ACTIONS, n))
        return torch.from_numpy(agent.act(z.numpy(), epsilon))

    def on_step(z, a, out):
        nonlocal used
        paid = out.reward if dy.reward == "class" else expected_reward(model, z, a)
        reward, done = paid.clone(), out.done.clone()
        known_pair, r, ended = recorded(agent.buffer, z, a)
        reward[known_pair], done[known_pair] = r[known_pair], ended[known_pair]
        if dy.optimism:
            new[:] = dyna.untried(agent.buffer, z, a, dy.optimism_where)
            reward[new], done = dy.optimism, done | new
        agent.update(Transitions(z, a, reward, out.z.clone(), done.float()))
        ended_here[:] = done
        used += n

    def restart(i, out):
        fresh = agent.sample(n).obs
        if (i + 1) % dy.horizon == 0 and i + 1 < k:
            return agent.sample(n).obs
        return torch.where(ended_here[:, None], fresh, out.z.clone())

    rollout(model, agent.sample(n).obs, choose, dy.temperature, None, on_step, restart, steps=k)
    return used


def nearest_outcomes(buffer, x) -> np.ndarray:
    """(A,) per action: 1 if the nearest real step within the radius that took it paid,
    -1 if it failed, 0 if none did."""
    n = len(buffer)
    d = ((buffer.obs[:n] - np.asarray(x, np.float32).ravel()) ** 2).sum(1)
    out = np.zeros(N_ACTIONS, np.int8)
    for a in range(N_ACTIONS):
        rows = np.flatnonzero((buffer.action[:n] == a) & (d <= dyna.KNOWN_RADIUS**2))
        if len(rows):
            out[a] = -1 if buffer.reward[rows[np.argmin(d[rows])]] == REWARD_WRONG else 1
    return out


def seek(learner, x) -> int:
    """The oracle's rule on V's latents instead of the true state."""
    agent = learner.agent
    paid = dyna.paid_actions(agent.buffer, x)
    if len(paid):
        return dyna.best_among(agent, x, paid)
    fresh = dyna.untried_actions(agent.buffer, x)
    if len(fresh):
        return int(agent.rng.choice(fresh))
    return dyna.avoiding_failures(agent, x, int(agent.act(x, 0.0)[0]))


def traced(s: Settings, v, bank, use_seek: bool) -> dict:
    """One mixed run with the env's true state and C's greedy choice logged."""
    logged, greedy = [], []

    def log_step(state, action, out):
        logged.append((state, action, float(out[1]), bool(out[2] or out[3])))

    def log_choice(learner, x, state, ep, choose):
        a = seek(learner, x) if use_seek else choose(learner, x, state, ep)
        g = int(learner.agent.greedy(np.asarray(x, np.float32).ravel())[0])
        if learner.explore in dyna.AVOIDS:
            g = dyna.avoiding_failures(learner.agent, x, g)
        greedy.append(a == g)
        return a

    solve = hooked_learn(s, v, bank, log_step, log_choice)
    return {"seed": s.seed, "episodes_to_solve": solve, **classify(logged, greedy, solve)}


def classify(logged: list, greedy: list, solve: int) -> dict:
    """Failed episodes up to `solve` by their last step, and when every state was solved."""
    right: dict[int, int] = {}  # state -> episode its right action was first taken
    n = dict(random_unsolved=0, random_solved=0, greedy_unsolved=0, greedy_solved=0)
    episode = 1
    for (state, _, reward, ended), was_greedy in zip(logged, greedy, strict=True):
        if episode > solve:
            break
        if reward == REWARD_WRONG:
            kind = "solved" if state in right else "unsolved"
            n[("greedy_" if was_greedy else "random_") + kind] += 1
        else:
            right.setdefault(state, episode)
        if ended:  # a failure, a handover, or the step limit
            episode += 1
    every = max(right.values()) if len(right) == N_STATES else None
    return {"failed": sum(n.values()), **n, "every_state_solved_by": every}


def oracle_counts(runs: int, epsilon_decay: int, seed: int = 0) -> dict:
    """The oracle's means over `runs` runs: episodes to solve, the episode by which every
    state's right action had been taken (over the runs that took them all before solving;
    `solved_first` counts the others), and failed episodes before solving."""
    rng, rows = np.random.default_rng(seed), []
    for _ in range(runs):
        oracle, streak, every, failed = Oracle(), 0, None, 0
        for ep in range(1, 1001):
            epsilon = max(0.0, 1.0 - (ep - 1) / epsilon_decay) if epsilon_decay else 0.0
            ok = oracle.episode(rng, epsilon)  # the DQN's schedule, as floor.py's
            failed += not ok
            if every is None and len(oracle.right) == oracle.task.n_states:
                every = ep
            streak = streak + 1 if ok else 0
            if streak == WINDOW:
                break
        else:  # floor.floor refuses it too: a mean would hide it
            raise RuntimeError("an oracle run did not solve within 1,000 episodes")
        rows.append((ep, every, failed))
    solve, every, failed = np.array(rows, float).T  # every: NaN where it solved first
    return {"runs": runs, "epsilon_decay": epsilon_decay, "episodes_to_solve": solve.mean(),
            "every_state_solved_by": np.nanmean(every), "solved_first": int(np.isnan(every).sum()),
            "failed": failed.mean()}  # fmt: skip


def main(argv: list[str]) -> None:
    if argv[0] == "oracle":
        print(json.dumps(oracle_counts(int(argv[1]), int(argv[2]))))
        return
    flags = {a for a in argv if a in ("--recall", "--seek", "--nearest")}
    args = [a for a in argv if a not in flags]
    radius = None
    if "--radius" in args:
        i = args.index("--radius")
        radius = float(args[i + 1])
        del args[i : i + 2]
    seeds, explore = [int(x) for x in args[0].split(",")], args[1]
    set_threads()
    if radius is not None:  # the explorer's checks read dyna's; pessimism's its default
        dyna.KNOWN_RADIUS, untried = radius, dyna.untried_pairs
        dyna.untried_pairs = lambda *a, **k: untried(*a, **(k | {"radius": radius}))
    if "--recall" in flags:
        dyna.imagine = imagine_recalled
    if "--nearest" in flags:
        dyna.paid_actions = lambda b, x: np.flatnonzero(nearest_outcomes(b, x) == 1)
        dyna.failed_actions = lambda b, x: np.flatnonzero(nearest_outcomes(b, x) == -1)
    params = yaml.safe_load(Path("params.yaml").read_text())
    base = dataclasses.replace(
        Settings(source="mixed", **from_params(params, "mixed")), explore=explore
    )
    v, bank = load_vae_and_bank(Path("data/vae.h5"), Path("data/images.h5"))
    for seed in seeds:
        row = traced(dataclasses.replace(base, seed=seed).resolved(), v, bank, "--seek" in flags)
        print(
            json.dumps({"explore": explore, "variant": sorted(flags), "radius": radius, **row}),
            flush=True,
        )


if __name__ == "__main__":
    main(sys.argv[1:])
