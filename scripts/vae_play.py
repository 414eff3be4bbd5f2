"""Does V's probe depend on which real steps its heads learn from? A tuning diagnostic.

    OMP_NUM_THREADS=1 .venv/bin/python scripts/vae_play.py BANK OBJECTIVE SEED PLAY [ARG]

PLAY says what V's heads learn from (train_vae with OBJECTIVE, head batch 128, 60 epochs,
as vae_tune.py; the validation split's nearest-centroid probe):

- `random EPISODES`: uniformly random play, as train-vae's --interact (2,000 by default).
- `oracle P [EPISODES]`: 2,000 episodes (or EPISODES) acting optimally with probability P,
  else at random (P 0: random play with its own stream). This
  policy reads the env's true state, so it is a **diagnostic, never a method**: it asks
  whether the same objective does better when play reaches the rare holding states (and
  tries their actions) more often. No state label reaches V's loss either way.
- `from TRANSITIONS`: 2,000 random episodes plus the steps of a transitions artefact
  (`wmhri collect` with a V trained first), label-free: its image indices, actions, rewards
  and ends. Steps whose images lie outside V's training split are dropped (collect draws
  from the whole bank), so the validation images stay unseen.

Prints the play's steps per state (read from the bank, for the diagnostic only) and appends
the row to data/metrics/vae_play.json. No test bank is read.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import h5py
import numpy as np
from _runs import append_run, probe_fields

from wmhri.env import ImageBank
from wmhri.explore import played_transitions, random_transitions
from wmhri.runtime import seed_everything, set_threads
from wmhri.task import N_ACTIONS, REWARD_VALUES
from wmhri.tasks import get_task
from wmhri.training import FitConfig
from wmhri.vision import VAEConfig, probe_predictions, train_vae

OUT = Path("data/metrics/vae_play.json")
EPISODES = 2000


def oracle_play(bank: ImageBank, episodes: int, seed: int, p_opt: float) -> dict:
    """Play acting optimally (from the true state: diagnostic only) with probability p_opt."""
    optimal_action = get_task(bank.task).optimal_action

    def choose(info: dict, rng: np.random.Generator) -> int:
        best = optimal_action(info["state"])
        return best if rng.random() < p_opt else int(rng.integers(N_ACTIONS))

    return played_transitions(bank, episodes, seed, choose)


def collected(bank_path: str, path: str) -> dict:
    """A transitions artefact's steps, as indices into the bank's training split."""
    split = h5py.File(bank_path)["split"][:]
    to_train = np.full(len(split), -1)
    to_train[split == 0] = np.arange((split == 0).sum())
    with h5py.File(path) as f:
        i, j = to_train[f["image_index"][:]], to_train[f["next_image_index"][:]]
        keep = (i >= 0) & (j >= 0)
        rewards = f["reward"][:][keep]
        return {
            "image_index": i[keep], "next_image_index": j[keep], "action": f["action"][:][keep],
            "reward_class": np.array([REWARD_VALUES.index(float(r)) for r in rewards], np.int64),
            "done": f["terminated"][:][keep].astype(np.float32),
        }  # fmt: skip


def main() -> None:
    bank_path, objective, seed, play_kind = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4]
    arg = sys.argv[5] if len(sys.argv) > 5 else None
    set_threads()
    train, val = ImageBank.load(bank_path, split=0), ImageBank.load(bank_path, split=1)
    if play_kind == "random":
        play = random_transitions(train, int(arg or EPISODES), seed)
    elif play_kind == "oracle":
        episodes = int(sys.argv[6]) if len(sys.argv) > 6 else EPISODES
        play = oracle_play(train, episodes, seed, float(arg))
    elif play_kind == "from":
        extra, play = collected(bank_path, arg), random_transitions(train, EPISODES, seed)
        play = {k: np.concatenate([play[k], extra[k]]) for k in play}
    else:
        raise SystemExit(f"PLAY must be random, oracle or from, got {play_kind!r}")
    per_state = np.bincount(train.states[play["image_index"]], minlength=len(train.names))
    print("play steps", len(play["action"]), "per state", per_state.tolist(), flush=True)
    gen = seed_everything(seed)
    cfg = VAEConfig(4, train.size, objective=objective, head_batch=128)
    t0 = time.perf_counter()
    vae, _ = train_vae(cfg, FitConfig(60, 32, 1e-3), train.images, val.images, gen, "cpu", play)
    predicted = probe_predictions(vae, val.images, train.images, train.states)
    row = {
        "bank": Path(bank_path).name, "objective": objective, "seed": seed, "play": play_kind,
        "arg": " ".join(sys.argv[5:]), "play_steps": len(play["action"]),
        "play_per_state": per_state.tolist(),
        **probe_fields(predicted, val.states, train.names),
        "seconds": round(time.perf_counter() - t0),
    }  # fmt: skip
    append_run(OUT, row)


if __name__ == "__main__":
    main()
