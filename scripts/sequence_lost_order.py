"""Who loses the shown order on the sequence task: V, M's memory or C (README: "Who loses
the order")? Along a dream C's greedy test-bank episodes (evaluation seed 5000), at the
first ask:

- **V's reading**: each showing frame's latent mapped to its nearest view centroid (the
  centroids of V's training bank's training split, as train-vae's probe). An episode is
  *read clean* when every showing frame is read as the view it shows.
- **M's memory**: the give M's reward head scores likeliest to be right there (to go on,
  reward 0, at the first two asks; +5 at the last), on the real [z, h] C reads.
- **Ties by class**: how often more than one of the six handovers has +5 as its likeliest
  reward class there (imagination pays C, and the default planner values a branch by, that
  class: such handovers look alike to them, whatever the odds).
- **Two interventions** on M's input, replaying the episode's frames and actions from
  h = 0: every frame's z replaced by the centroid of the view it truly shows (clean
  input: if M is then right where it was wrong, V's latents lost the order), or by the
  centroid of the view V read it as (V's reading without the within-view spread).

The true states score and pick the centroids only (a diagnostic; no learner sees them).

    OMP_NUM_THREADS=1 .venv/bin/python scripts/sequence_lost_order.py \
        VAE.h5 TRAIN_BANK.h5 TEST_BANK.h5 MDN.h5 C.h5 [EPISODES [OUT.json]]

Prints, over all episodes, split by read clean or not and by C's failures, and per order
(split the same way): the episodes, C's success, the read-clean share, of those that reached
the ask the shares where M's order is the shown one on each input, where C handed over in
M's order, and where two or more handovers tie at +5; then V's misreads of the showing
frames. OUT.json gets the same figures. (On C's failed episodes, "M right" and "C followed
M" add to at most 1: they are not separate evidence.)
"""

from __future__ import annotations

import json
import sys
from collections import Counter
from pathlib import Path

import numpy as np
import torch
from sequence_orders import recurrent_controller

from stages._shared import load_vae_and_bank
from wmhri.env import HRIEnv, ImageBank
from wmhri.rollout import Observer
from wmhri.task import REWARD_VALUES
from wmhri.tasks.sequence import ASK_VIEW, ORDERS, STATES, VIEWS, _key, _view
from wmhri.vision import encode, nearest, state_centroids


def _replayed(model, zs: list[np.ndarray], actions: list[int]) -> torch.Tensor:
    """M's h (1, H) stepped from 0 over frames' (z, action): an intervention's input."""
    h = model.initial_state(1)
    for z, a in zip(zs, actions, strict=True):
        h = model.advance(torch.from_numpy(z[None]), torch.tensor([a]), h)[0]
    return h


def _implied_orders(model, h, z_ask, gave_views: np.ndarray) -> tuple[int, float, int]:
    """M's order at the first ask, from its h (1, H) there: of the six ways to hand the
    objects over, the one whose last give M's reward head scores likeliest to pay +5, that
    probability, and how many of the six have +5 as their likeliest reward class (above 1,
    the class alone ties them). The asks after each give show `gave_views[k]` (the view
    "object k just given", which the gives alone decide)."""
    h, n = h.expand(len(ORDERS), -1), len(ORDERS)
    gives = torch.tensor(ORDERS)  # (6, 3)
    z = torch.from_numpy(np.repeat(z_ask[None], n, 0))
    for i in range(2):
        h = model.advance(z, gives[:, i], h)[0]
        z = torch.from_numpy(gave_views[gives[:, i].numpy()])
    probs = model.reward_probs(z, gives[:, 2], h)
    p5, tied = probs[:, HANDOVER_PAYS], int((probs.argmax(-1) == HANDOVER_PAYS).sum())
    return int(p5.argmax()), float(p5.max()), tied


HANDOVER_PAYS = REWARD_VALUES.index(5)


@torch.inference_mode()
def trace(vae_path, train_path, test_path, mdn_path, c_path, episodes=600, seed=5000):
    """One row per episode: its order, C's gives and success, whether V read every showing
    frame as the view it shows, and M's order at the first ask on the real, the clean and
    V's read input (None for an episode C ended before the ask)."""
    v, bank = load_vae_and_bank(Path(vae_path), Path(test_path), test_bank_ok=True)
    train = ImageBank.load(train_path, split=0)
    centroids = state_centroids(encode(v, train.images)[0], train.states, len(VIEWS))
    gave_views = centroids[ASK_VIEW + 1 : ASK_VIEW + 1 + len(ORDERS[0])]
    q, model = recurrent_controller(
        Path(c_path).parent, Path(c_path), v, Path(mdn_path), Path(vae_path)
    )
    test_mu = Observer(v, bank.images).latents
    env = HRIEnv(task="sequence", image_bank=bank)
    env.reset(seed=seed)
    rows, confusion = [], Counter()
    for _ in range(episodes):
        _, info = env.reset()
        h = model.initial_state(1)
        clean_in, read_in, acts, gives = [], [], [], []
        row = {"clean": True, "m_real": None, "m_clean": None, "m_read": None}
        while True:
            s = STATES[info["state"]]
            row.setdefault("order", ORDERS.index(s[1]))
            z = test_mu[info["image_index"]]
            true, read = _view(s), int(nearest(z[None], centroids)[0])
            x = torch.from_numpy(np.concatenate([z, h[0].numpy()])[None])
            a = int(q(x).argmax(1)[0])
            if s[0] == "ask":
                gives.append(a)
                if not s[2]:
                    row["m_real"], row["m_real_p5"], row["plus5_orders"] = _implied_orders(
                        model, h, z, gave_views
                    )
                    for key, zs, z_ask in (
                        ("m_clean", clean_in, centroids[true]),
                        ("m_read", read_in, centroids[read]),
                    ):
                        h_in = _replayed(model, zs, acts)
                        row[key] = _implied_orders(model, h_in, z_ask, gave_views)[0]
            else:
                confusion[(VIEWS_NAMES[true], VIEWS_NAMES[read])] += 1
                row["clean"] &= read == true
            clean_in.append(centroids[true])
            read_in.append(centroids[read])
            acts.append(a)
            h = model.advance(torch.from_numpy(z[None]), torch.tensor([a]), h)[0]
            _, _, term, trunc, info = env.step(a)
            if term or trunc:
                break
        row["success"] = bool(info.get("success", False))
        row["c_gives"] = tuple(gives)
        rows.append(row)
    return rows, confusion


VIEWS_NAMES = (
    "point1",
    "point2",
    "point3",
    "neutral",
    "ask",
    "ask-gave1",
    "ask-gave2",
    "ask-gave3",
)


def summarise(rows: list[dict]) -> dict:
    """Per group of episodes: their number, C's success, the read-clean share, and of those
    that reached the ask, the shares where M's order on each input is the shown one, where
    C handed over in M's order (real input), and where C's first give is M's first object."""

    def share(xs):
        return round(float(np.mean(xs)), 4) if len(xs) else None

    def block(sel):
        asked = [r for r in sel if r["m_real"] is not None]
        return {
            "episodes": len(sel),
            "success": share([r["success"] for r in sel]),
            "read_clean": share([r["clean"] for r in sel]),
            "asked": len(asked),
            **{
                f"{k}_right": share([r[k] == r["order"] for r in asked])
                for k in ("m_real", "m_clean", "m_read")
            },
            "c_follows_m": share([r["c_gives"] == ORDERS[r["m_real"]] for r in asked]),
            "c_first_is_m_first": share([r["c_gives"][0] == ORDERS[r["m_real"]][0] for r in asked]),
            "m_real_p5": share([r["m_real_p5"] for r in asked]),
            "plus5_tied": share([r["plus5_orders"] > 1 for r in asked]),
        }

    out = {"all": block(rows)}
    out["all read clean"] = block([r for r in rows if r["clean"]])
    out["all misread"] = block([r for r in rows if not r["clean"]])
    out["all failed"] = block([r for r in rows if not r["success"]])
    for o in sorted({r["order"] for r in rows}):
        sel = [r for r in rows if r["order"] == o]
        name = _key(ORDERS[o])
        out[name] = block(sel)
        out[name + " read clean"] = block([r for r in sel if r["clean"]])
        out[name + " misread"] = block([r for r in sel if not r["clean"]])
        out[name + " failed"] = block([r for r in sel if not r["success"]])
    return out


if __name__ == "__main__":
    if len(sys.argv) < 6:
        raise SystemExit(__doc__)
    torch.set_num_threads(1)
    n = int(sys.argv[6]) if len(sys.argv) > 6 else 600
    rows, confusion = trace(*sys.argv[1:6], episodes=n)
    summary = summarise(rows)
    for k, b in summary.items():
        print(k, json.dumps(b))
    wrong = {f"{t}->{r}": c for (t, r), c in confusion.items() if t != r}
    total = Counter()
    for (t, _), c in confusion.items():
        total[t] += c
    print("showing frames per view:", dict(total))
    print("misreads:", dict(sorted(wrong.items(), key=lambda kv: -kv[1])))
    if len(sys.argv) > 7:
        summary["showing_frames"], summary["misreads"] = dict(total), wrong
        Path(sys.argv[7]).write_text(json.dumps(summary, indent=1) + "\n")
