"""The ensemble M: stacked members that each fit, step together, and disagree honestly."""

import dataclasses
import math

import numpy as np
import pytest
import torch

from wmhri import checkpoints
from wmhri.ensemble import EnsembleWorldModel, bootstrap, member, member_data, spearman
from wmhri.model import RESAMPLES, MDNConfig, build_world_model, load_mdn, train_world_model
from wmhri.training import FitConfig

CFG = MDNConfig(latent=2, components=3, hidden=16, ensemble=4)


def _bimodal(n: int, seed: int = 0):
    """z ~ N(0, 0.1); z' at (+2, 0) with probability 0.7, else (-2, 0); reward 1, never ends."""
    gen = torch.Generator().manual_seed(seed)
    z = torch.randn(n, 2, generator=gen) * 0.1
    upper = torch.rand(n, generator=gen) < 0.7
    z_next = torch.where(upper[:, None], torch.tensor([2.0, 0.0]), torch.tensor([-2.0, 0.0]))
    return {
        "z": z,
        "a": torch.zeros(n, dtype=torch.long),
        "reward": torch.ones(n),
        "z_next": z_next + 0.05 * torch.randn(n, 2, generator=gen),
        "terminated": torch.zeros(n, dtype=torch.bool),
    }


def test_bootstrap_gives_each_member_its_own_resample():
    data = {"a": torch.arange(1000)}
    cols = bootstrap(data, 5, torch.Generator().manual_seed(0))["a"]  # (N, E)
    assert cols.shape == (1000, 5)
    unique = [len(torch.unique(cols[:, e])) for e in range(5)]
    assert all(550 < u < 720 for u in unique)  # ~63% of the points, with repeats
    assert not torch.equal(cols[:, 0], cols[:, 1])


def test_resample_none_gives_every_member_all_of_the_data_and_draws_nothing():
    """Members on all the data (deep ensembles): each column is the whole training set in
    its order, the generator is not drawn from, and bootstrap's columns are resamples."""
    data = {"a": torch.arange(50), "z": torch.randn(50, 2)}
    gen = torch.Generator().manual_seed(3)
    before = gen.get_state()
    train, val = member_data(dataclasses.replace(CFG, resample="none"), data, data, gen)
    assert torch.equal(gen.get_state(), before)
    for e in range(CFG.ensemble):
        assert torch.equal(train["a"][:, e], data["a"]) and torch.equal(val["z"][:, e], data["z"])
    train, _ = member_data(CFG, data, data, gen)  # the default: bootstrap
    assert not torch.equal(train["a"][:, 0], data["a"]) and not torch.equal(gen.get_state(), before)


def test_train_world_model_fits_the_columns_its_resample_names(monkeypatch):
    import wmhri.ensemble

    seen, columns = [], wmhri.ensemble.ensemble_columns
    monkeypatch.setattr(
        wmhri.ensemble, "ensemble_columns", lambda *a: seen.append(a[-1]) or columns(*a)
    )
    data = _bimodal(64)
    for resample in RESAMPLES:
        cfg = dataclasses.replace(CFG, resample=resample)
        fit = FitConfig(1, 32, 1e-3)
        train_world_model(cfg, fit, data, data, torch.Generator(), show_progress=False)
    assert seen == list(RESAMPLES)
    with pytest.raises(ValueError, match="resample"):
        columns(data, data, 2, torch.Generator(), "None")


def test_every_member_learns_both_modes_and_the_members_differ():
    torch.manual_seed(0)  # the members' initial weights: not whatever ran before
    gen = torch.Generator().manual_seed(0)
    data = _bimodal(3000)
    val = {k: v[:300] for k, v in _bimodal(300, seed=1).items()}
    model, curve = train_world_model(
        MDNConfig(latent=2, components=5, hidden=32, ensemble=3),
        FitConfig(40, 128, 3e-3),
        data,
        val,
        gen,
        show_progress=False,
    )
    assert curve[-1, 1] < curve[0, 1] and np.isfinite(curve[:, 2]).all()
    z, a = data["z"][:4000], data["a"][:4000]
    for e in range(3):  # each member on its own is a fitted M
        s = member(model, e).step(z, a, 1.0, gen)
        assert (s.z[:, 0] > 0).float().mean().item() == pytest.approx(0.7, abs=0.06)
        assert s.reward.eq(1.0).all() and not s.done.any()
    w = model.mdn[0].weight
    assert not torch.allclose(w[0], w[1])  # own initialisation, own data


@pytest.mark.parametrize("temperature", [1.0, 0.5])
def test_the_stacked_step_is_each_members_own_step(temperature):
    """Row i of the batched step is member m_i's `sample` with row i's draws."""
    model = EnsembleWorldModel(MDNConfig(latent=3, components=5, hidden=12, ensemble=4))
    with torch.no_grad():
        for p in model.parameters():
            p.normal_(generator=torch.Generator().manual_seed(p.numel()))
    n, gen = 500, torch.Generator().manual_seed(2)
    z, a = torch.randn(n, 3, generator=gen), torch.randint(0, 4, (n,), generator=gen)
    out = model.step(z, a, temperature, torch.Generator().manual_seed(5))
    draws = torch.Generator().manual_seed(5)  # the step's draws, in its order
    m = torch.randint(4, (n,), generator=draws)
    u, noise = torch.rand((n, 1), generator=draws), torch.randn((n, 3), generator=draws)
    assert len(torch.unique(m)) == 4
    for e in range(4):
        rows = m == e
        with torch.no_grad():
            own = member(model, e).sample(z[rows], a[rows], u[rows], noise[rows], temperature)
        assert torch.allclose(out.z[rows], own.z, atol=1e-5)
        assert torch.equal(out.reward[rows], own.reward) and torch.equal(out.done[rows], own.done)


def test_members_that_agree_have_no_spread_and_members_that_differ_do():
    model = EnsembleWorldModel(CFG)
    z, a = torch.randn(64, 2), torch.randint(0, 4, (64,))
    assert (model.step(z, a).latent_spread > 0).all()  # independent initialisations
    with torch.no_grad():
        for p in model.parameters():
            p.copy_(p[:1].expand_as(p))  # every member = member 0
    same = model.step(z, a)
    assert torch.allclose(same.latent_spread, torch.zeros(64), atol=1e-6)
    assert torch.allclose(same.reward_spread, torch.zeros(64), atol=1e-6)


@pytest.mark.parametrize("uncertainty", ["ensemble", "dropout"])
def test_an_ensemble_artefact_loads_back_as_the_same_ensemble(tmp_path, uncertainty):
    """Bootstrap members or MC dropout: the artefact rebuilds that kind, stepping the same."""
    cfg = dataclasses.replace(CFG, uncertainty=uncertainty)
    model = build_world_model(cfg)
    data = {
        "centroids": np.zeros((12, 2), np.float32),
        "initial_latents": np.zeros((3, 2), np.float32),
        "loss_curve": np.zeros((1, 3), np.float32),
    }
    checkpoints.save(tmp_path / "m.h5", "mdn", model, data, params={}, inputs={})
    back, _ = load_mdn(tmp_path / "m.h5")
    assert type(back) is type(model) and back.cfg == cfg
    z, a = torch.randn(50, 2), torch.randint(0, 4, (50,))
    one = model.step(z, a, 1.0, torch.Generator().manual_seed(0))
    two = back.step(z, a, 1.0, torch.Generator().manual_seed(0))
    assert all(torch.equal(x, y) for x, y in zip(one, two, strict=True))


def test_spearman_is_the_rank_correlation_with_average_ranks_for_ties():
    x = np.array([1.0, 2.0, 2.0, 3.0, 5.0])
    y = np.array([10.0, 20.0, 25.0, 30.0, 1.0])
    rx, ry = np.array([0, 1.5, 1.5, 3, 4]), np.array([1, 2, 3, 4, 0])
    assert spearman(x, y) == pytest.approx(np.corrcoef(rx, ry)[0, 1])
    assert spearman(x, 2 * x + 1) == pytest.approx(1.0)
    assert np.isnan(spearman(x[:2], y[:2]))


def _data(n=60, seed=0):
    gen = torch.Generator().manual_seed(seed)
    return {
        "z": torch.randn(n, 2, generator=gen),
        "a": torch.randint(0, 4, (n,), generator=gen),
        "reward": torch.tensor([-5.0, 0.0, 1.0, 5.0])[torch.randint(0, 4, (n,), generator=gen)],
        "z_next": torch.randn(n, 2, generator=gen),
        "terminated": torch.rand(n, generator=gen) < 0.3,
    }


def test_the_ensemble_loss_is_the_mean_of_each_members_own_loss_on_its_own_column():
    from wmhri.ensemble import ensemble_loss
    from wmhri.model import world_model_loss

    model = EnsembleWorldModel(CFG).eval()
    cols = bootstrap(_data(), 4, torch.Generator().manual_seed(1))  # (N, E, ...)
    per_member = [
        world_model_loss(member(model, e), {k: v[:, e] for k, v in cols.items()}) for e in range(4)
    ]
    assert torch.allclose(ensemble_loss(model, cols), torch.stack(per_member).mean(), atol=1e-6)


def test_the_disagreements_are_the_spread_of_the_members_own_predictions():
    model = EnsembleWorldModel(CFG)
    z, a = torch.randn(30, 2), torch.randint(0, 4, (30,))
    out = model.step(z, a, 0.7, torch.Generator().manual_seed(0))
    means, probs = [], []
    with torch.no_grad():
        for e in range(4):
            m = member(model, e)
            mix = m.mixture(z, a)
            means.append((mix.logits.softmax(-1)[..., None] * mix.mu).sum(1))  # (B, D)
            reward_logits, done_logit = m.heads(z, a)
            probs.append(torch.cat([reward_logits.softmax(-1), done_logit.sigmoid()[:, None]], 1))
    means, probs = torch.stack(means), torch.stack(probs)
    expected_latent = means.var(0, unbiased=False).mean(-1).sqrt()
    assert torch.allclose(out.latent_spread, expected_latent, atol=1e-5)
    assert torch.allclose(out.reward_spread, probs.std(0, unbiased=False).amax(-1), atol=1e-6)


def test_held_out_metrics_of_an_ensemble_carry_its_calibration():
    from wmhri.fidelity import heldout_metrics

    report = heldout_metrics(EnsembleWorldModel(CFG), _data())
    assert set(report) == {
        "nll_per_dim",
        "reward_accuracy",
        "termination_accuracy",
        "spread_nll_spearman",
        "reward_ece",
    }
    assert -1 <= report["spread_nll_spearman"] <= 1 and np.isfinite(report["nll_per_dim"])


def test_reward_ece_is_the_gap_between_confidence_and_accuracy():
    """Members that all say class 3 with probability ~0.9 and are right half the time:
    ECE = |0.9 - 0.5| in the one occupied bin."""
    from wmhri.ensemble import calibration

    model = EnsembleWorldModel(CFG)
    with torch.no_grad():
        last = model.reward[4]
        last.weight.zero_()
        last.bias.copy_(torch.tensor([0.0, 0.0, 0.0, math.log(27.0)]).expand_as(last.bias))
    b = _data(40)
    b["reward"] = torch.tensor([5.0, 1.0]).repeat(20)  # right on half the rows
    ece = calibration(model, b)["reward_ece"]
    assert ece == pytest.approx(0.9 - 0.5, abs=1e-4)
