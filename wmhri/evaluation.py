"""The paper's protocol: runs x episodes in the real env with greedy actions."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from wmhri.env import HRIEnv, ImageBank
from wmhri.rollout import Observer, RecurrentObserver, run_episodes
from wmhri.task import N_STATES, optimal_action
from wmhri.tasks import get_task

OPTIMAL = np.array([optimal_action(s) for s in range(N_STATES)])  # state -> the right action

Policy = Callable[[np.ndarray], int]  # latent -> action


def evaluate_policy(
    policy: Policy,
    env: HRIEnv,
    observer: Observer | RecurrentObserver,
    runs: int,
    episodes: int,
    seed: int,
    bar: Callable | None = None,
) -> dict[str, object]:
    """Success = the episode ends in a correct handover. Run r is seeded `seed + r`."""
    rates, returns, lengths = [], [], []
    for r in bar(range(runs), runs) if bar else range(runs):
        rec = run_episodes(env, observer, lambda x, s, ep: policy(x), episodes, seed + r)
        rates.append(float(np.mean(rec.successes)))
        returns += rec.returns
        lengths += list(np.diff([0, *rec.real_steps]))
    return {
        "success_rate": float(np.mean(rates)),
        "success_std": float(np.std(rates)),
        "per_run": rates,
        "mean_return": float(np.mean(returns)),
        "mean_length": float(np.mean(lengths)),
        "runs": runs,
        "episodes": episodes,
    }


def policy_accuracy(
    greedy: Callable[[np.ndarray], np.ndarray], latents: np.ndarray, states: np.ndarray
) -> float:
    """Fraction of images (latents (N, D), true states (N,)) on which the greedy action is
    the optimal one: an exact, noise-free check over a finite observation set. The labels
    are read here only, as a diagnostic; no learner sees them."""
    return float(np.mean(greedy(latents) == OPTIMAL[states]))


def evaluate_on_bank(
    policy: Policy,
    observer: Observer | RecurrentObserver,
    bank: ImageBank,
    runs: int,
    episodes: int,
    seed: int,
    bar: Callable | None = None,
    deterministic: bool = True,
) -> dict[str, object]:
    """The 10 x 100 protocol in an env showing `bank`'s images (`observer` made from V and
    this bank), plus the policy accuracy over every image of the bank (one decision per
    image; None where the task hides its state or C reads a recurrent M's h, as no image
    alone then says what is right). A policy that is not `deterministic` (a planner
    sampling M, or a C with memory) decides afresh at every step of every episode."""
    env = HRIEnv(task=bank.task, image_bank=bank)
    if observer.recurrent:
        result = evaluate_policy(policy, env, observer, runs, episodes, seed, bar)
        return result | {"policy_accuracy": None}
    # The env shows bank images only, so a deterministic policy's action on each of them,
    # taken once, is all an episode needs: the same actions, without a call per step.
    actions = {x.tobytes(): policy(x) for x in observer.latents}

    def act(x: np.ndarray) -> int:
        a = actions.get(x.tobytes()) if deterministic else None
        return policy(x) if a is None else a

    result = evaluate_policy(act, env, observer, runs, episodes, seed, bar)
    if not get_task(bank.task).observable:
        return result | {"policy_accuracy": None}
    table = np.array([actions[x.tobytes()] for x in observer.latents])
    result["policy_accuracy"] = policy_accuracy(lambda _: table, observer.latents, bank.states)
    return result
