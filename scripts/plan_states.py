"""Where planning in M goes wrong on pickplace: per state, how often the depth-2 expectimax
in the pipeline's M (C's values at the leaves) and C alone pick the optimal action, over
the test bank's images, and how often M's data tried the planner's favourite wrong action.

The bank's labels score the diagnostic only. Needs `dvc repro` first.

    .venv/bin/python scripts/plan_states.py [CONTROLLER]   # default data/controllers/real-10.h5
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import torch

from stages._mdn import load_mdn_for
from stages._shared import load_controller_for, load_vae_and_bank
from wmhri import artefacts
from wmhri.planning import PlanConfig, expectimax_values
from wmhri.rollout import Observer
from wmhri.task import ACTION_NAMES, STATE_NAMES, optimal_action


def main(controller: Path) -> None:
    vae, test = Path("data/vae.h5"), Path("data/test-images.h5")
    v, bank = load_vae_and_bank(vae, test, None, "cpu", test_bank_ok=True)
    model = load_mdn_for(Path("data/mdn.h5"), vae, v)[0]
    q, _ = load_controller_for(controller, vae, v)
    z = torch.from_numpy(Observer(v, bank.images).latents)
    planned = expectimax_values(model, z, q, PlanConfig(2, 8, q.cfg.gamma), torch.Generator())
    with torch.no_grad():
        alone = q(z).argmax(-1).numpy()
    planned = planned.argmax(-1).numpy()
    data = artefacts.read("data/transitions.h5", "transitions")
    ds, da = np.asarray(data["state"]), np.asarray(data["action"])
    head = "| state | optimal | planner right | C right | planner's wrong favourite | in M's data |"
    print(head)
    print("| --- | --- | --- | --- | --- | --- |")
    for s, name in enumerate(STATE_NAMES):
        rows, best = bank.states == s, optimal_action(s)
        wrong = planned[rows][planned[rows] != best]
        worst = int(np.bincount(wrong, minlength=4).argmax()) if len(wrong) else None
        tried = "—"
        if worst is not None:
            tried = f"{int(((ds == s) & (da == worst)).sum())} of {int((ds == s).sum())}"
        print(f"| {name} | {ACTION_NAMES[best]} | {(planned[rows] == best).mean():.0%} | "
              f"{(alone[rows] == best).mean():.0%} | "
              f"{ACTION_NAMES[worst] if worst is not None else '—'} | {tried} |")  # fmt: skip


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path("data/controllers/real-10.h5"))
