"""M's reward head scored on every action (`learn_model.reward_any_action`), not only the
recorded one: the diagnostic that shows where a collector never tried an action."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from wmhri.ensemble import EnsembleWorldModel
from wmhri.learn_model import reward_any_action
from wmhri.model import MDNConfig, WorldModel
from wmhri.rnn import RecurrentWorldModel, RNNConfig
from wmhri.task import N_ACTIONS, REWARD_VALUES, STATE_NAMES
from wmhri.tasks import pickplace_task

TASK = pickplace_task()


def _transitions(episodes: int = 14, seed: int = 0) -> dict[str, np.ndarray]:
    """Random latents and states in episodes of 1 to 5 steps, the rows stored out of
    order (no file promises episode order), so padding and row order both matter."""
    rng = np.random.default_rng(seed)
    lengths = rng.integers(1, 6, episodes)
    episode = np.repeat(rng.permutation(episodes), lengths)
    step = np.concatenate([np.arange(n) for n in lengths])
    n = len(step)
    order = rng.permutation(n)
    return {
        "episode": episode[order],
        "step": step[order],
        "state": rng.integers(0, len(STATE_NAMES), n),
        "mu": (3 * rng.normal(size=(n, 4))).astype(np.float32),
        "action": rng.integers(0, N_ACTIONS, n),
    }


def _true_class(s: int, a: int) -> int:
    return REWARD_VALUES.index(TASK.outcome(s, a).reward)


def _reference(tr, keep, guess) -> dict[str, list[int]]:
    """pair -> [right, steps], walking each kept episode in step order; `guess(i, a, h)` is
    the head's class for row i and action a given the state h carried along (`carry`)."""
    tally: dict[str, list[int]] = {}
    for ep in np.unique(tr["episode"][keep]):
        rows = np.flatnonzero((tr["episode"] == ep) & keep)
        h = None
        for i in rows[np.argsort(tr["step"][rows])]:
            s = int(tr["state"][i])
            for a in range(N_ACTIONS):
                pair = tally.setdefault(f"{STATE_NAMES[s]}/{TASK.action_names[a]}", [0, 0])
                pair[0] += guess(i, a, h)[0] == _true_class(s, a)
                pair[1] += 1
            h = guess(i, int(tr["action"][i]), h)[1]
    return tally


def _check(out: dict, tally: dict) -> None:
    assert set(out["per_pair"]) == set(tally)
    for name, (right, steps) in tally.items():
        assert out["per_pair"][name]["steps"] == steps, name
        assert out["per_pair"][name]["accuracy"] == pytest.approx(right / steps), name
    assert out["mean"] == pytest.approx(np.mean([r / n for r, n in tally.values()]))
    assert out["worst"] == min(p["accuracy"] for p in out["per_pair"].values())


def _louder(net: torch.nn.Sequential) -> None:
    """Scale a head's last layer so a random network's guesses vary across inputs."""
    with torch.no_grad():
        net[-1].weight.mul_(30)


@pytest.mark.parametrize("value", REWARD_VALUES)
def test_a_head_that_always_says_one_reward_is_right_exactly_where_that_is_paid(value):
    tr = _transitions()
    model = WorldModel(MDNConfig(latent=4))
    with torch.no_grad():
        model.reward[-1].weight.zero_()
        model.reward[-1].bias.zero_()
        model.reward[-1].bias[REWARD_VALUES.index(value)] = 1.0
    out = reward_any_action(model, tr, np.ones(len(tr["state"]), bool), TASK)
    for name, pair in out["per_pair"].items():
        state, action = name.split("/")
        s, a = STATE_NAMES.index(state), TASK.action_names.index(action)
        assert pair["accuracy"] == (1.0 if TASK.outcome(s, a).reward == value else 0.0), name
        assert pair["steps"] == int((tr["state"] == s).sum())


def test_the_mlp_head_is_asked_about_each_action_on_each_row():
    torch.manual_seed(0)
    tr = _transitions(seed=2)
    model = WorldModel(MDNConfig(latent=4, components=3, hidden=16)).eval()
    _louder(model.reward)
    keep = np.ones(len(tr["state"]), bool)

    def guess(i, a, h):
        with torch.no_grad():
            logits = model.heads(torch.from_numpy(tr["mu"][i : i + 1]), torch.tensor([a]))[0]
        return int(logits.argmax(-1)), None

    tally = _reference(tr, keep, guess)
    classes = {guess(i, a, None)[0] for i in range(len(keep)) for a in range(N_ACTIONS)}
    assert len(classes) > 1  # else the comparison could not tell the rows apart
    _check(reward_any_action(model, tr, keep, TASK), tally)


def test_an_ensemble_is_scored_by_its_members_mean_probabilities():
    torch.manual_seed(0)
    tr = _transitions(seed=3)
    model = EnsembleWorldModel(MDNConfig(latent=4, components=3, hidden=16, ensemble=2)).eval()
    with torch.no_grad():
        model.reward[-1].weight.mul_(30)
    keep = np.ones(len(tr["state"]), bool)

    def guess(i, a, h):
        with torch.no_grad():
            z = torch.from_numpy(tr["mu"][i : i + 1])
            probs = model.members(z, torch.tensor([a]))[1].softmax(-1).mean(0)
        return int(probs.argmax(-1)), None

    _check(reward_any_action(model, tr, keep, TASK), _reference(tr, keep, guess))


@pytest.mark.parametrize("held", ["all", "some"])
def test_the_rnn_head_reads_h_from_its_own_episode_in_step_order(held):
    """Against a reference that walks each episode step by step: rows stored out of order,
    or in padded episodes of other lengths, must not get another step's h."""
    torch.manual_seed(0)
    tr = _transitions(seed=1)
    model = RecurrentWorldModel(RNNConfig(latent=4, components=3, hidden=16, state=8)).eval()
    with torch.no_grad():  # the head's class: the largest of h'[0:4], and h' leans on h
        for layer in (model.reward[0], model.reward[2]):
            layer.weight.copy_(torch.eye(16))
            layer.bias.zero_()
        model.reward[4].weight.copy_(torch.eye(4, 16))
        model.reward[4].bias.zero_()
        model.cell.weight_hh.mul_(4)
    keep = np.ones(len(tr["state"]), bool) if held == "all" else tr["episode"] % 3 == 0

    def guess(i, a, h):
        h = model.initial_state(1) if h is None else h
        with torch.no_grad():
            h_next, x = model.advance(torch.from_numpy(tr["mu"][i : i + 1]), torch.tensor([a]), h)
            return int(model.outputs(x)[1].argmax(-1)), h_next

    tally = _reference(tr, keep, guess)
    rights = {r for r, _ in tally.values()}
    assert len(tally) > 4 and len(rights) > 2  # the guesses vary, so rows can be told apart
    _check(reward_any_action(model, tr, keep, TASK), tally)


def test_only_the_held_out_steps_are_scored():
    tr = _transitions()
    model = WorldModel(MDNConfig(latent=4))
    keep = tr["episode"] < 3
    out = reward_any_action(model, tr, keep, TASK)
    assert sum(p["steps"] for p in out["per_pair"].values()) == N_ACTIONS * keep.sum()
    empty = reward_any_action(model, tr, np.zeros(len(keep), bool), TASK)
    assert empty["per_pair"] == {} and empty["worst_pair"] is None
