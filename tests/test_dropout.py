"""The MC-dropout M: one network that fits, whose masks disagree where it has seen nothing."""

import types

import numpy as np
import pytest
import torch
from test_ensemble import _bimodal

from wmhri.dropout import DropoutWorldModel, through
from wmhri.ensemble import EnsembleWorldModel
from wmhri.fidelity import heldout_metrics
from wmhri.model import MDNConfig, build_world_model, train_world_model
from wmhri.training import FitConfig

CFG = MDNConfig(latent=2, components=3, hidden=16, ensemble=4, uncertainty="dropout", dropout=0.2)


def _trained(seed: int = 0) -> DropoutWorldModel:
    torch.manual_seed(seed)  # training's dropout masks come from torch's seeded generator
    gen = torch.Generator().manual_seed(seed)
    val = {k: v[:300] for k, v in _bimodal(300, seed=1).items()}
    cfg = MDNConfig(latent=2, components=5, hidden=32, ensemble=5, uncertainty="dropout")
    model, curve = train_world_model(
        cfg, FitConfig(30, 128, 3e-3), _bimodal(3000), val, gen, show_progress=False
    )
    assert curve[-1, 1] < curve[0, 1] and np.isfinite(curve[:, 2]).all()
    return model


def test_build_picks_dropout_and_refuses_what_cannot_be_one():
    assert isinstance(build_world_model(CFG), DropoutWorldModel)
    with pytest.raises(ValueError, match="masks"):
        DropoutWorldModel(MDNConfig(ensemble=1, uncertainty="dropout"))
    with pytest.raises(ValueError, match="dropout must be"):
        DropoutWorldModel(MDNConfig(ensemble=3, uncertainty="dropout", dropout=1.0))
    with pytest.raises(ValueError, match="uncertainty"):
        build_world_model(MDNConfig(ensemble=3, uncertainty="bayes"))


def test_a_dropout_m_learns_both_modes_and_disagrees_more_away_from_its_data():
    model = _trained()
    z, a = _bimodal(4000)["z"], torch.zeros(4000, dtype=torch.long)
    seen = model.step(z, a, 1.0, torch.Generator().manual_seed(0))
    assert (seen.z[:, 0] > 0).float().mean().item() == pytest.approx(0.7, abs=0.05)
    assert seen.reward.eq(1.0).all() and not seen.done.any()
    for seed in range(5):  # the same masks score both: the spread rises with the distance
        spread = [
            model.step(torch.full((100, 2), c), a[:100], 1.0, torch.Generator().manual_seed(seed))
            .latent_spread.mean()
            .item()
            for c in (0.0, 6.0, 20.0)  # data at N(0, 0.1); 60 and 200 sigma away
        ]
        assert spread[0] < spread[1] < spread[2] and spread[2] > 3 * spread[0]


def test_masks_are_per_member_not_per_row_and_eval_is_the_mean_network():
    """Member e drops the same units for every row (a sub-network), so a row's outputs do
    not depend on the batch it is in; eval-mode `forward` drops nothing; training drops."""
    model = DropoutWorldModel(CFG)
    z, a = torch.randn(20, 2), torch.randint(0, 4, (20,))
    x = model._input(z, a)  # (E, B, D + A)
    whole = model.raw(x, torch.Generator().manual_seed(3))[0]
    alone = model.raw(x[:, 7:8], torch.Generator().manual_seed(3))[0]
    assert torch.allclose(whole[:, 7:8], alone, atol=1e-6)
    assert not torch.allclose(whole[0], whole[1])  # the members' masks differ
    model.eval()
    mix, reward_logits, _ = model(z[None], a[None])
    with torch.no_grad():
        plain = model.reward(x[:1])  # nn.Sequential without masks: the mean network
    assert torch.allclose(reward_logits, plain) and mix.mu.shape == (1, 20, 3, 2)
    model.train()
    assert not torch.allclose(model(z[None], a[None])[1], plain)


def test_through_drops_at_its_rate_and_scales_what_it_keeps():
    net = torch.nn.Sequential(torch.nn.ReLU(), torch.nn.Identity(), torch.nn.ReLU())
    x = torch.ones(200, 500)
    torch.manual_seed(0)
    y = through(net, x, None, 0.3)
    assert (y == 0).float().mean().item() == pytest.approx(1 - 0.7 * 0.7, abs=0.01)
    assert torch.allclose(y[y > 0], torch.tensor(1 / 0.7**2))


def test_held_out_metrics_of_a_dropout_m_repeat_and_carry_its_calibration():
    model = DropoutWorldModel(CFG)
    val = {k: v[:200] for k, v in _bimodal(200).items()}
    first, second = heldout_metrics(model, val), heldout_metrics(model, val)
    assert first == second  # the masks scored are seed 0's, every time
    assert {"spread_nll_spearman", "reward_ece"} <= set(first)


def test_every_step_draws_fresh_masks_and_a_seed_repeats_them():
    """Imagination steps M without a generator (torch's seeded global one): each step must
    see new sub-networks, or the disagreement is that of 5 fixed networks forever."""
    model = DropoutWorldModel(CFG)
    z, a = torch.randn(64, 2), torch.randint(0, 4, (64,))
    torch.manual_seed(0)
    first, second = model.step(z, a).latent_spread, model.step(z, a).latent_spread
    assert not torch.allclose(first, second)
    torch.manual_seed(0)
    assert torch.equal(model.step(z, a).latent_spread, first)
    seeded = [model.step(z, a, 1.0, torch.Generator().manual_seed(5)) for _ in range(2)]
    assert torch.equal(seeded[0].latent_spread, seeded[1].latent_spread)


@pytest.mark.parametrize(("temperature", "rows"), [(1.0, 200), (0.5, 200), (1.0, 1), (1.0, 2)])
def test_the_fewer_flops_heads_are_the_heads_of_raw_and_its_masks(temperature, rows):
    """`DropoutWorldModel.step_heads` (first layer once, scales for each row's own mask
    only) must give what slicing `raw` gives, from the same draws: the next latents, the
    rewards, the ends and both disagreements of the reference step, exactly (to rounding
    at 1-2 rows, where MKL's matmul takes another path)."""
    torch.manual_seed(0)
    cfg = MDNConfig(latent=3, components=6, hidden=24, ensemble=4, uncertainty="dropout")
    model = DropoutWorldModel(cfg).eval()
    z, a = torch.randn(rows, 3) * 2, torch.randint(0, 4, (rows,))
    generic = types.MethodType(EnsembleWorldModel.step_heads, model)
    fast = model.reference_step_samples(z, a, 1, temperature, torch.Generator().manual_seed(4))
    model.step_heads = generic  # the definition: every sub-network's whole head, sliced
    slow = model.reference_step_samples(z, a, 1, temperature, torch.Generator().manual_seed(4))
    for name, mine, theirs in zip(fast._fields, fast, slow, strict=True):
        if rows > 2 or mine.dtype == torch.bool or name == "reward":
            assert torch.equal(mine, theirs), name
        else:
            assert torch.allclose(mine, theirs, atol=1e-6), name
    assert fast.latent_spread.gt(0).all() and fast.done.dtype == torch.bool


def test_the_benchmark_counts_the_flops_the_dropout_step_runs():
    """bench.ensemble's matmul limit for MC dropout counts what its definition runs (first
    layers once, the MDN's scales for one mask; `wmhri.fast_members` runs these layers
    padded to 144 units): torch's FLOP counter on `step_heads` agrees."""
    from torch.utils.flop_counter import FlopCounterMode

    from bench.ensemble import flops

    model = DropoutWorldModel(MDNConfig(ensemble=5, uncertainty="dropout")).eval()
    z, a = torch.randn(64, 4), torch.randint(0, 4, (64,))
    with FlopCounterMode(display=False) as counter:
        model.step_heads(z, a, torch.zeros(64, dtype=torch.long), torch.arange(64))
    assert counter.get_total_flops() == 64 * flops(model)
