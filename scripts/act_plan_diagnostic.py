"""Why acting by planning in the online M (`train-controller --act-plan`) does not help.

Trains mixed controllers with `--act-plan D` on the tuning seeds (the pipeline's V and
bank; `dvc repro` first) and every 5 episodes scores, on half the training bank's images,
the fraction whose action is optimal: C's greedy action, the planner's (depth 1 in the
online M, C's values at the leaves), and the planner's with M's reward alone (no leaves).
The bank's labels score the diagnostic only; no learner reads them. With
`--expected-reward` the planner values each branch by the expected reward under M's
reward-class probabilities instead of the most likely class's. Prints per-episode rows,
then each seed's episodes to solve and success on the validation images (evaluation
seed 1000).

    .venv/bin/python scripts/act_plan_diagnostic.py --depth 1 --epsilon-decay 10 --seeds 0
    .venv/bin/python scripts/act_plan_diagnostic.py --depth 1 --epsilon-decay 30 --expected-reward
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import numpy as np
import torch
import yaml

from stages._shared import load_vae_and_bank
from wmhri import dyna
from wmhri.controller import greedy_policy
from wmhri.evaluation import evaluate_on_bank
from wmhri.learn import Settings, from_params, learn
from wmhri.model import REWARDS, Step
from wmhri.planning import PlanConfig, expectimax_values
from wmhri.rollout import Observer
from wmhri.runtime import resolve_device, seed_everything, set_threads
from wmhri.tasks import get_task


class ExpectedReward:
    """M with each step's reward replaced by its expectation under the reward head."""

    def __init__(self, model) -> None:
        self.model = model

    def step(self, z, a, temperature=1.0, generator=None) -> Step:
        out = self.model.step(z, a, temperature, generator)
        with torch.inference_mode():
            logits, _ = self.model.heads(z, a)
        return Step(out.z, logits.softmax(-1) @ REWARDS, out.done)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--depth", type=int, default=1)
    parser.add_argument("--epsilon-decay", type=int, default=10)
    parser.add_argument("--seeds", type=int, nargs="+", default=None)
    parser.add_argument("--expected-reward", action="store_true")
    args = parser.parse_args()
    params = yaml.safe_load(Path("params.yaml").read_text())
    base = Settings(source="mixed", **from_params(params, "mixed"))
    v, bank = load_vae_and_bank(Path("data/vae.h5"), Path("data/images.h5"))
    _, val_bank = load_vae_and_bank(Path("data/vae.h5"), Path("data/images.h5"), 1)
    lat = torch.from_numpy(Observer(v, bank.images).latents[::2])
    task = get_task(bank.task)
    best = np.array([task.optimal_action(int(s)) for s in bank.states[::2]])
    wrap = ExpectedReward if args.expected_reward else (lambda m: m)
    if args.expected_reward:  # the planner the learner builds plans in the wrapped M
        plan = dyna.planning_policy
        dyna.planning_policy = lambda m, q, cfg, gen: plan(wrap(m), q, cfg, gen)
    score = dyna._EnvLearner.on_episode

    def on_episode(self, ep: int) -> None:
        score(self, ep)
        if not (self.model_ready and ep % 5 == 0):
            return
        m, g = wrap(self.online.model), torch.Generator().manual_seed(0)
        cfg = PlanConfig(args.depth, 8, self.agent.cfg.gamma)
        with torch.no_grad():
            c = self.agent.q(lat).argmax(-1).numpy()
        planned = expectimax_values(m, lat, self.agent.q, cfg, g).argmax(-1).numpy()
        reward_only = expectimax_values(m, lat, None, cfg, g).argmax(-1).numpy()
        accs = [(x == best).mean() for x in (c, planned, reward_only)]
        print(f"episode {ep}: optimal on the bank: C {accs[0]:.2f}, planner {accs[1]:.2f}, "
              f"reward alone {accs[2]:.2f}", flush=True)  # fmt: skip

    dyna._EnvLearner.on_episode = on_episode
    set_threads()
    for seed in args.seeds or params["tuning_seeds"]:
        s = dataclasses.replace(
            base, seed=seed, act_plan=args.depth, epsilon_decay=args.epsilon_decay
        ).resolved()
        run = learn(s, v, bank, seed_everything(seed), resolve_device("cpu"), None, None)
        ev = evaluate_on_bank(
            greedy_policy(run.agent.q), Observer(v, val_bank.images), val_bank, 10, 100, 1000
        )
        solved = run.summary(s)["episodes_to_solve"]
        print(f"seed {seed}: episodes to solve {solved}, success {ev['success_rate']:.3f}")


if __name__ == "__main__":
    main()
