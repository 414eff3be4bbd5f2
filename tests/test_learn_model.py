"""M from recorded transitions: the epoch the held-out split chooses, `fit_on` "all",
which fits M again on every episode so that what only held-out episodes show is learnt, and
`balance`, which weighs the reward head's classes so a rare one is not drowned."""

from dataclasses import replace

import numpy as np
import pytest
import torch
from test_rnn import _memory_episodes
from torch.nn import functional as F

from wmhri.ensemble import EnsembleWorldModel, bootstrap, ensemble_loss, repeat_members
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


def _flat(n: int, seed: int = 0, longest: int = 1) -> dict[str, np.ndarray]:
    """About `n` steps of 2-d latents in episodes of 1 to `longest` steps, rewards drawn
    from (-5, 0, 5) unequally, each episode ending at its last step."""
    rng = np.random.default_rng(seed)
    lengths = rng.integers(1, longest + 1, n)
    lengths = lengths[: int(np.searchsorted(np.cumsum(lengths), n)) + 1]
    episode = np.repeat(np.arange(len(lengths)), lengths)
    step = np.concatenate([np.arange(k) for k in lengths])
    t = len(episode)
    reward = rng.choice(np.array([-5.0, 0.0, 5.0], np.float32), t, p=[0.2, 0.75, 0.05])
    return {
        "mu": rng.normal(size=(t, 2)).astype(np.float32),
        "next_mu": rng.normal(size=(t, 2)).astype(np.float32),
        "logvar": np.full((t, 2), -20.0, np.float32),
        "action": rng.integers(0, 4, t),
        "reward": reward,
        "terminated": np.r_[episode[1:] != episode[:-1], True],
        "episode": episode,
        "step": step,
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


def test_padded_episodes_carry_each_steps_weight():
    data = weighted(_flat(60, longest=5), np.ones(60, bool), 1.0)
    batch = episode_batch(data)
    order = np.lexsort((data["step"], data["episode"]))
    assert batch["reward_weight"].dtype == torch.float32
    np.testing.assert_array_equal(
        batch["reward_weight"][batch["mask"]].numpy(), data["reward_weight"][order]
    )
    assert not batch["reward_weight"][~batch["mask"]].any()


def _reward_ce(model, batch) -> tuple[torch.Tensor, torch.Tensor]:
    """Each member's (E, N) reward cross-entropy at every real step (E = 1 for a single M),
    written out here from the heads, and the steps' weights (E, N)."""
    if "mask" not in batch and batch["z"].dim() == 2:  # flat transitions (B, ...)
        logits = model.heads(batch["z"], batch["a"])[0][None]
        cols = {k: v[None] for k, v in batch.items()}
    elif "mask" not in batch:  # with members (B, E, ...)
        cols = {k: v.transpose(0, 1) for k, v in batch.items()}
        logits = model(cols["z"], cols["a"])[1]
    elif batch["z"].dim() == 3:  # padded episodes (Ep, T, ...)
        real = batch["mask"]
        logits = model.outputs(model.unroll(batch["z"], batch["a"])[real])[1][None]
        cols = {k: v[real][None] for k, v in batch.items()}
    else:  # padded episodes with members (Ep, E, T, ...)
        cols = {k: v.transpose(0, 1) for k, v in batch.items()}
        real = cols["mask"][0]
        logits = model.outputs(model.unroll_members(cols["z"], cols["a"])[:, real])[1]
        cols = {k: v[:, real] for k, v in cols.items()}
    target = reward_class(cols["reward"])
    ce = F.cross_entropy(logits.flatten(0, 1), target.flatten(), reduction="none")
    return ce.view(target.shape), cols["reward_weight"]


def _losses():
    """Each reward-weighted loss with a model and a batch for it (episodes of 1-5 steps)."""
    torch.manual_seed(0)
    data = _flat(48, longest=5)
    data["reward_weight"] = np.random.default_rng(1).uniform(0.2, 3.0, len(data["episode"]))
    data["reward_weight"] = data["reward_weight"].astype(np.float32)
    flat = _transitions(data)
    mlp_cfg, rnn_cfg = MDNConfig(latent=2, components=3, hidden=8), RNNConfig(2, 3, 8, 4)
    members = MDNConfig(latent=2, components=3, hidden=8, ensemble=2)
    return [
        (world_model_loss, WorldModel(mlp_cfg), flat),
        (ensemble_loss, EnsembleWorldModel(members), bootstrap(flat, 2, torch.Generator())),
        (recurrent_loss, RecurrentWorldModel(rnn_cfg), episode_batch(data)),
        (
            ensemble_recurrent_loss,
            RecurrentEnsemble(RNNConfig(2, 3, 8, 4, members=2)),
            repeat_members(episode_batch(data), 2),
        ),
    ]


@pytest.mark.parametrize("case", range(4))
def test_every_loss_adds_each_steps_weighted_reward_cross_entropy(case):
    """Per-step weights (uneven, over padded episodes and bootstrap members) enter the loss
    as the mean of weight x reward cross-entropy at the real steps, and nowhere else: the
    weighted loss less the loss at weights 0 is that mean (MLP, ensemble, rnn, rnn
    ensemble), and at weights 1 the loss is the unweighted one."""
    loss_fn, model, batch = _losses()[case]
    model.eval()
    with torch.no_grad():
        zero = batch | {"reward_weight": torch.zeros_like(batch["reward_weight"])}
        one = batch | {"reward_weight": torch.ones_like(batch["reward_weight"])}
        plain = {k: v for k, v in batch.items() if k != "reward_weight"}
        ce, w = _reward_ce(model, batch)
        expected = (ce * w).mean(-1).mean()
        added = loss_fn(model, batch) - loss_fn(model, zero)
        assert added.item() == pytest.approx(expected.item(), rel=1e-5)
        assert loss_fn(model, one).item() == pytest.approx(loss_fn(model, plain).item(), rel=1e-6)


@pytest.mark.parametrize("arch", ["mlp", "rnn"])
def test_a_balanced_fit_and_its_refit_fit_weights_from_their_own_steps(monkeypatch, arch):
    """learn_world_model(balance=1, fit_on="all"): the split fit's training batch and the
    refit's each carry weights averaging 1 over the steps that fit trains on."""
    import wmhri.learn_model
    import wmhri.model

    seen, real_fit = [], wmhri.learn_model.fit

    def spy(module, loss, train, val, cfg, *args, **kwargs):
        w = train["reward_weight"]
        seen.append(float(w[train["mask"]].mean() if "mask" in train else w.mean()))
        return real_fit(module, loss, train, val, replace(cfg, epochs=1), *args, **kwargs)

    monkeypatch.setattr(wmhri.learn_model, "fit", spy)
    monkeypatch.setattr(wmhri.model, "fit", spy)
    data = _flat(300, longest=4)
    data["state"] = np.zeros(len(data["episode"]), np.int64)
    gen, rng = torch.Generator().manual_seed(0), np.random.default_rng(0)
    cfg = RNNConfig(2, 3, 8, 4) if arch == "rnn" else MDNConfig(latent=2, components=3, hidden=8)
    args = (data, cfg, FitConfig(1, 32, 1e-3), 0.25, None, gen, rng)
    learn_world_model(*args, task=get_task("memory"), fit_on="all", balance=1.0)
    assert seen == [pytest.approx(1.0, rel=1e-5)] * 2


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
    torch.manual_seed(0)  # the initial weights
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
