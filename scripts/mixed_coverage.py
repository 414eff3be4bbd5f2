"""What a young mixed run knows, per state (README: "What holds mixed learning near 100
episodes"). Trains mixed on pickplace for EPISODES real episodes (imagination on to the
end, epsilon over 15), then prints per true state: C's greedy accuracy on the bank's
images, the online M's predicted reward for each action against the task's, and how often
each action was taken there in the real steps M learnt from. The labels only score it:
a real step's state is its latent's nearest bank image's. Run after `dvc repro`.

    .venv/bin/python scripts/mixed_coverage.py SEED EPISODES [OPTIMISM]
"""

from __future__ import annotations

import dataclasses
import sys
from collections import Counter
from pathlib import Path

import numpy as np
import torch
import yaml

from stages._shared import load_vae_and_bank
from wmhri.evaluation import OPTIMAL
from wmhri.learn import Settings, from_params, learn
from wmhri.rollout import Observer
from wmhri.runtime import seed_everything, set_threads
from wmhri.task import N_ACTIONS, STATE_NAMES, TaskConfig, outcome


def main(seed: int, episodes: int, optimism: float = 0.0) -> None:
    set_threads()
    params = yaml.safe_load(Path("params.yaml").read_text())
    s = Settings(source="mixed", **from_params(params, "mixed"))
    s = dataclasses.replace(
        s, episodes=episodes, imagine_until=1.0, epsilon_decay=15, seed=seed, optimism=optimism
    ).resolved()
    v, bank = load_vae_and_bank(Path("data/vae.h5"), Path("data/images.h5"))
    run = learn(s, v, bank, seed_everything(seed), torch.device("cpu"))
    lat, states = Observer(v, bank.images).latents, bank.states
    greedy = run.agent.greedy(lat)
    m = run.online.model.eval()
    x = torch.from_numpy(lat).float()
    with torch.no_grad():
        reward = np.stack(
            [
                m.step(
                    x, torch.full((len(x),), a), 1.0, torch.Generator().manual_seed(0)
                ).reward.numpy()
                for a in range(N_ACTIONS)
            ],
            1,
        )
    z, acts = np.asarray(run.online.data["z"]), np.asarray(run.online.data["a"])
    at = states[((z[:, None] - lat[None]) ** 2).sum(-1).argmin(1)]
    visits = Counter(zip(at.tolist(), acts.tolist(), strict=True))
    print(
        f"seed {seed}, {episodes} episodes: {len(z)} real steps, "
        f"{sum(run.curve.successes)} successes"
    )
    for k in np.unique(states):
        mine = states == k
        true = [outcome(int(k), a, TaskConfig()).reward for a in range(N_ACTIONS)]
        print(
            f"{STATE_NAMES[k]:>18}  C right {100 * np.mean(greedy[mine] == OPTIMAL[k]):5.1f}%  "
            f"reward {true}  M's [{', '.join(f'{r:.1f}' for r in reward[mine].mean(0))}]  "
            f"taken {[visits[(int(k), a)] for a in range(N_ACTIONS)]}"
        )


if __name__ == "__main__":
    main(int(sys.argv[1]), int(sys.argv[2]), float(sys.argv[3]) if len(sys.argv) > 3 else 0.0)
