"""M from recorded transitions: the epoch the held-out split chooses, `fit_on` "all",
which fits M again on every episode so that what only held-out episodes show is learnt, and
`balance`, which weighs the reward head's classes so a rare one is not drowned."""

import numpy as np
import pytest
import torch
from test_rnn import _memory_episodes

from wmhri.ensemble import EnsembleWorldModel, ensemble_loss, repeat_members
from wmhri.learn_model import (
    _transitions,
    best_epoch,
    held_out_episodes,
    learn_world_model,
    weighted,
)
from wmhri.model import MDNConfig, WorldModel, reward_class, train_world_model, world_model_loss
from wmhri.rnn import (
    RecurrentEnsemble,
    RecurrentWorldModel,
    RNNConfig,
    ensemble_recurrent_loss,
    episode_batch,
    recurrent_loss,
)
from wmhri.tasks import get_task
from wmhri.training import FitConfig

CFG = RNNConfig(latent=14, components=3, hidden=32, state=16)


def test_best_epoch_is_the_last_lowest_held_out_loss():
    curve = np.array([[1, 5, 3.0], [2, 4, 2.0], [3, 3, 2.0], [4, 2, 4.0]], np.float32)
    assert best_epoch(curve) == 3  # keep_best keeps the later of two equal losses
    curve[:, 2] = np.nan  # nothing held out: every epoch was trained
    assert best_epoch(curve) == 4


def _marked(seed: int):
    """`memory` episodes of which a quarter of the held-out ones (for rng `seed`) carry a
    marker latent (dim 13) and a +5 at their first step: what only those episodes show (the
    rest keep the held-out loss a measure of the usual episodes, so it chooses a late epoch)."""
    data, noise = _memory_episodes(160, 0), np.random.default_rng(1)
    for k in ("mu", "next_mu"):  # latents with some spread, so the held-out NLL stays finite
        one_hot = np.pad(data[k], ((0, 0), (0, 1)))
        data[k] = (one_hot + noise.normal(0, 0.05, one_hot.shape)).astype(np.float32)
    data["logvar"] = data["next_logvar"] = np.full_like(data["mu"], -20.0)
    held = held_out_episodes(data["episode"], 0.25, np.random.default_rng(seed))
    held &= np.isin(data["episode"], np.unique(data["episode"][held])[::4])
    data["mu"][held, 13] += 1.0  # an input M has to see to know
    data["reward"][held & (data["step"] == 0)] = 5.0
    return data, held


def _learn(data, fit_on: str, seed: int):
    torch.manual_seed(seed)
    gen, rng = torch.Generator().manual_seed(seed), np.random.default_rng(seed)
    fit_cfg = FitConfig(25, 16, 3e-3)
    task = get_task("memory")
    return learn_world_model(data, CFG, fit_cfg, 0.25, None, gen, rng, task=task, fit_on=fit_on)


@torch.no_grad()
def _says_five_at_the_marked_first_steps(model, data, held) -> float:
    batch = episode_batch(data)
    first = batch["mask"] & (batch["z"][..., 13] > 0.5)  # the marked episodes' steps
    first[:, 1:] = False
    x = model.unroll(batch["z"], batch["a"])[first]
    five = reward_class(torch.tensor([5.0]))
    return (model.outputs(x)[1].argmax(-1) == five).float().mean().item()


def test_fit_on_all_learns_what_only_the_held_out_episodes_show(monkeypatch):
    """The split fit never sees the marked episodes; the refit does, for the epochs the split
    chose, and its report stays the split fit's (the only one on unseen episodes)."""
    import wmhri.learn_model

    data, held, calls, real_fit = *_marked(7), [], wmhri.learn_model.fit

    def spy(module, loss, train, val, cfg, *args, **kwargs):
        calls.append((cfg.epochs, None if val is None else len(val["mask"]), len(train["mask"])))
        return real_fit(module, loss, train, val, cfg, *args, **kwargs)

    split = _learn(data, "train", 7)
    monkeypatch.setattr(wmhri.learn_model, "fit", spy)
    every = _learn(data, "all", 7)
    # the split fit (25 epochs, 40 episodes held out), then all 160 for the epochs it chose
    assert calls == [(25, 40, 120), (best_epoch(split.curve), None, 160)]
    assert best_epoch(split.curve) < 25  # so a refit for every epoch would fail the line above
    assert _says_five_at_the_marked_first_steps(split.model, data, held) < 0.2
    assert _says_five_at_the_marked_first_steps(every.model, data, held) > 0.9
    refit = every.report.pop("refit")
    assert split.report.pop("refit") is None
    assert refit == {
        "epochs": best_epoch(split.curve),
        "episodes": 160,
        "transitions": len(data["episode"]),
    }
    np.testing.assert_array_equal(split.curve, every.curve)
    assert split.report["nll_per_dim"] == every.report["nll_per_dim"]
    assert split.report["reward_any_action"] == every.report["reward_any_action"]


def test_an_unknown_fit_on_is_refused():
    data, _ = _marked(7)
    with pytest.raises(ValueError, match="fit_on"):
        _learn(data, "everything", 7)


def _flat(n: int, seed: int = 0) -> dict[str, np.ndarray]:
    """`n` one-step episodes of 2-d latents, rewards drawn from (-5, 0, 5) unequally."""
    rng = np.random.default_rng(seed)
    mu = rng.normal(size=(n, 2)).astype(np.float32)
    reward = rng.choice(np.array([-5.0, 0.0, 5.0], np.float32), n, p=[0.2, 0.75, 0.05])
    return {
        "mu": mu,
        "next_mu": rng.normal(size=(n, 2)).astype(np.float32),
        "logvar": np.full((n, 2), -20.0, np.float32),
        "action": rng.integers(0, 4, n),
        "reward": reward,
        "terminated": reward != 0,
        "episode": np.arange(n),
        "step": np.zeros(n, np.int64),
    }


def test_weighted_gives_each_fitted_class_its_share_and_held_out_steps_theirs():
    data = _flat(400)
    fitted = np.arange(400) < 300
    w = weighted(data, fitted, 1.0)["reward_weight"]
    totals = [w[fitted & (data["reward"] == r)].sum() for r in (-5.0, 0.0, 5.0)]
    assert np.allclose(totals, totals[0]) and np.isclose(w[fitted].mean(), 1.0)
    for r in (-5.0, 0.0, 5.0):  # a held-out step weighs what a fitted one of its class does
        same = data["reward"] == r
        assert np.allclose(w[same], w[same & fitted][0])
    assert w[data["reward"] == 5.0][0] > w[data["reward"] == 0.0][0]
    assert weighted(data, fitted, 0.0) is data  # the paper's loss, untouched


def _losses():
    """Each reward-weighted loss with a model and a batch for it."""
    torch.manual_seed(0)
    data = _flat(48)
    flat = _transitions(data)
    mlp_cfg, rnn_cfg = MDNConfig(latent=2, components=3, hidden=8), RNNConfig(2, 3, 8, 4)
    members = MDNConfig(latent=2, components=3, hidden=8, ensemble=2)
    return [
        (world_model_loss, WorldModel(mlp_cfg), flat),
        (ensemble_loss, EnsembleWorldModel(members), repeat_members(flat, 2)),
        (recurrent_loss, RecurrentWorldModel(rnn_cfg), episode_batch(data)),
        (
            ensemble_recurrent_loss,
            RecurrentEnsemble(RNNConfig(2, 3, 8, 4, members=2)),
            repeat_members(episode_batch(data), 2),
        ),
    ]


@pytest.mark.parametrize("case", range(4))
def test_every_loss_weighs_each_steps_reward_cross_entropy_by_its_weight(case):
    """Weights of 1 give the unweighted loss; the loss is linear in the weights, and at 0
    the reward targets no longer count (MLP, ensemble, rnn, rnn ensemble)."""
    loss_fn, model, batch = _losses()[case]
    model.eval()
    like = batch["reward"].float()

    def loss(scale: float, reward=None) -> float:
        b = dict(batch) | {"reward_weight": torch.full_like(like, scale)}
        if reward is not None:
            b["reward"] = reward
        return loss_fn(model, b).item()

    with torch.no_grad():
        plain = loss_fn(model, batch).item()
        assert loss(1.0) == pytest.approx(plain, rel=1e-6)
        assert loss(2.0) - loss(0.0) == pytest.approx(2 * (loss(1.0) - loss(0.0)), rel=1e-5)
        assert loss(1.0) > loss(0.0)
        assert loss(0.0) == pytest.approx(loss(0.0, torch.zeros_like(batch["reward"])))


def test_a_balanced_head_names_a_rare_reward_where_it_is_a_large_minority():
    """Where +5 follows 30% of the steps from one latent and pays nothing otherwise, the
    unweighted head says 0 there; with the classes balanced (+5 rare overall) it says +5."""
    rng = np.random.default_rng(0)
    data = _flat(600)
    data["reward"][:] = np.where(rng.random(600) < 0.3, -5.0, 0.0)  # elsewhere: -5 or 0
    spot = np.arange(600) < 80  # one latent, +5 on 6 of each action's 20 steps there
    data["mu"][spot] = np.array([4.0, 4.0], np.float32)
    data["action"][spot] = np.repeat(np.arange(4), 20)
    data["reward"][spot] = np.tile(np.r_[np.full(6, 5.0), np.zeros(14)], 4)
    data["terminated"] = data["reward"] != 0
    said = {}
    for balance in (0.0, 1.0):
        batch = _transitions(weighted(data, np.ones(600, bool), balance))
        gen = torch.Generator().manual_seed(0)
        cfg = MDNConfig(latent=2, components=2, hidden=16)
        model, _ = train_world_model(cfg, FitConfig(30, 64, 1e-2), batch, None, gen)
        with torch.no_grad():
            logits = model.heads(torch.tensor([[4.0, 4.0]] * 4), torch.arange(4))[0]
        said[balance] = logits.argmax(-1).tolist()
    five, nothing = int(reward_class(torch.tensor(5.0))), int(reward_class(torch.tensor(0.0)))
    assert said[0.0] == [nothing] * 4 and said[1.0] == [five] * 4
