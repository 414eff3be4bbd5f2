"""M's reward head scored on every action (`learn_model.reward_any_action`), not only the
recorded one: the diagnostic that shows where a collector never tried an action."""

from __future__ import annotations

import numpy as np
import torch

from wmhri.learn_model import reward_any_action
from wmhri.model import MDNConfig, WorldModel
from wmhri.rnn import RecurrentWorldModel, RNNConfig
from wmhri.task import N_ACTIONS, REWARD_VALUES, STATE_NAMES
from wmhri.tasks import pickplace_task

TASK = pickplace_task()
PICK = REWARD_VALUES.index(1.0)


def _transitions(episodes: int = 12, length: int = 3, seed: int = 0) -> dict[str, np.ndarray]:
    """Random latents and states, episodes stored out of order (as no file promises)."""
    rng = np.random.default_rng(seed)
    n = episodes * length
    episode = np.repeat(rng.permutation(episodes), length)
    step = np.tile(np.arange(length), episodes)
    order = rng.permutation(n)  # rows interleaved across episodes
    return {
        "episode": episode[order],
        "step": step[order],
        "state": rng.integers(0, len(STATE_NAMES), n)[order],
        "mu": rng.normal(size=(n, 4)).astype(np.float32)[order],
        "action": rng.integers(0, N_ACTIONS, n)[order],
    }


def _always(model, net, cls: int) -> None:
    """Make `net` (a reward MLP) predict reward class `cls` for every input."""
    with torch.no_grad():
        last = net[-1]
        last.weight.zero_()
        last.bias.zero_()
        last.bias[cls] = 1.0


def test_a_head_that_always_says_pick_is_right_exactly_on_the_picks():
    tr = _transitions()
    model = WorldModel(MDNConfig(latent=4))
    _always(model, model.reward, PICK)
    out = reward_any_action(model, tr, np.ones(len(tr["state"]), bool), TASK)
    for name, pair in out["per_pair"].items():
        state, action = name.split("/")
        s, a = STATE_NAMES.index(state), TASK.action_names.index(action)
        assert pair["accuracy"] == (1.0 if TASK.outcome(s, a).reward == 1.0 else 0.0), name
        assert pair["steps"] == int((tr["state"] == s).sum())
    picks = sum(p["accuracy"] for p in out["per_pair"].values())
    assert out["mean"] == picks / len(out["per_pair"])
    assert out["worst"] == 0.0


def test_the_rnn_head_reads_h_from_its_own_episode_in_step_order():
    """Against a reference that walks each episode step by step: rows stored out of order
    must not get another step's h."""
    torch.manual_seed(0)
    tr = _transitions(seed=1)
    model = RecurrentWorldModel(RNNConfig(latent=4, components=3, hidden=16, state=8)).eval()
    keep = np.ones(len(tr["state"]), bool)
    out = reward_any_action(model, tr, keep, TASK)
    right = {}  # pair -> [right, steps]
    with torch.no_grad():
        for ep in np.unique(tr["episode"]):
            rows = np.flatnonzero(tr["episode"] == ep)
            rows = rows[np.argsort(tr["step"][rows])]
            h = model.initial_state(1)
            for i in rows:
                z = torch.from_numpy(tr["mu"][i : i + 1])
                s = int(tr["state"][i])
                for a in range(N_ACTIONS):
                    x = model.advance(z, torch.tensor([a]), h)[1]
                    guess = int(model.outputs(x)[1].argmax(-1))
                    true = REWARD_VALUES.index(TASK.outcome(s, a).reward)
                    tally = right.setdefault(f"{STATE_NAMES[s]}/{TASK.action_names[a]}", [0, 0])
                    tally[0] += guess == true
                    tally[1] += 1
                h = model.advance(z, torch.tensor([int(tr["action"][i])]), h)[0]
    assert set(out["per_pair"]) == set(right)
    for name, (n_right, steps) in right.items():
        assert out["per_pair"][name]["steps"] == steps
        assert abs(out["per_pair"][name]["accuracy"] - n_right / steps) < 1e-9, name


def test_only_the_held_out_steps_are_scored():
    tr = _transitions()
    model = WorldModel(MDNConfig(latent=4))
    keep = tr["episode"] < 3
    out = reward_any_action(model, tr, keep, TASK)
    assert sum(p["steps"] for p in out["per_pair"].values()) == N_ACTIONS * keep.sum()
    empty = reward_any_action(model, tr, np.zeros(len(keep), bool), TASK)
    assert empty["per_pair"] == {} and empty["worst_pair"] is None
