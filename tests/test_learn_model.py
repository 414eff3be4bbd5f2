"""M from recorded transitions: the epoch the held-out split chooses, and `fit_on` "all",
which fits M again on every episode so that what only held-out episodes show is learnt."""

import numpy as np
import pytest
import torch
from test_rnn import _memory_episodes

from wmhri.learn_model import best_epoch, held_out_episodes, learn_world_model
from wmhri.model import reward_class
from wmhri.rnn import RNNConfig, episode_batch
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
