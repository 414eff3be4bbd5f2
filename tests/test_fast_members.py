"""The ensemble's and MC dropout's fast step (`wmhri.fast_members`) against its definition."""

import pytest
import torch

from wmhri import fast_members
from wmhri.fast_step import draw
from wmhri.model import MDNConfig, build_world_model

SIZES = {  # (latent, components, hidden, members)
    "small": (3, 6, 24, 4),
    "default": (4, 48, 128, 5),  # bench.ensemble's: 128 + 1 padded to 144
    "tight": (1, 1, 15, 2),  # 15 + 1 is already a multiple of 16: no padding
}


def _model(uncertainty: str, size: str = "small"):
    torch.manual_seed(3)
    latent, components, hidden, members = SIZES[size]
    cfg = MDNConfig(latent, components, hidden, ensemble=members, uncertainty=uncertainty)
    model = build_world_model(cfg).eval()
    with torch.no_grad():  # rewards and ends that vary from row to row and member to member
        for head in (model.reward, model.done):
            head[-1].weight.normal_(0.0, 3.0)
    return model


def _same_step(fast, slow, atol=2e-5):
    """Equal to float rounding (the fused layers sum in another order): latents and
    spreads close, the reward classes and ends, discrete, the same."""
    assert torch.allclose(fast.z, slow.z, atol=atol)
    assert torch.equal(fast.reward, slow.reward) and torch.equal(fast.done, slow.done)
    assert torch.allclose(fast.latent_spread, slow.latent_spread, atol=atol)
    assert torch.allclose(fast.reward_spread, slow.reward_spread, atol=atol)


@pytest.mark.parametrize("uncertainty", ["ensemble", "dropout"])
@pytest.mark.parametrize(
    ("rows", "samples", "temperature"),
    [
        (0, 1, 1.0),
        (1, 1, 1.0),
        (3, 1, 1.0),
        (200, 1, 0.5),
        (2 * fast_members.BLOCK + 37, 1, 1.0),
        (9, 4, 0.7),
        (300, 3, 1.3),
    ],
)
@pytest.mark.filterwarnings("ignore:.*degrees of freedom")  # the reference's var of no rows
def test_the_fast_step_is_the_reference_step(uncertainty, rows, samples, temperature):
    """No rows, one block, several blocks (the last a short one) and the planner's repeated
    rows: the same draws as the definition, the same step to float rounding."""
    model = _model(uncertainty)
    gen = torch.Generator().manual_seed(rows)
    z, a = torch.randn(rows, 3, generator=gen) * 2, torch.randint(0, 4, (rows,), generator=gen)
    fast = model.step_samples(z, a, samples, temperature, torch.Generator().manual_seed(8))
    gen = torch.Generator().manual_seed(8)
    slow = model.reference_step_samples(z, a, samples, temperature, gen)
    _same_step(fast, slow)
    assert len(fast.z) == rows * samples
    if rows >= 9:  # the rows exercise more than one reward class
        assert fast.reward.unique().numel() > 1


@pytest.mark.parametrize("uncertainty", ["ensemble", "dropout"])
def test_blocks_on_two_threads_step_as_one_thread(uncertainty):
    """The blocks run on the pool's threads: the rows, their order and their draws must not
    depend on how many threads ran them."""
    model = _model(uncertainty)
    z, a = torch.randn(3 * fast_members.BLOCK, 3), torch.randint(0, 4, (3 * fast_members.BLOCK,))
    threads = torch.get_num_threads()
    try:
        torch.set_num_threads(1)
        one = model.step(z, a, 1.0, torch.Generator().manual_seed(1))
        torch.set_num_threads(2)
        two = model.step(z, a, 1.0, torch.Generator().manual_seed(1))
    finally:
        torch.set_num_threads(threads)
    for mine, theirs in zip(one, two, strict=True):
        assert torch.equal(mine, theirs)


@pytest.mark.parametrize("uncertainty", ["ensemble", "dropout"])
def test_the_fused_weights_follow_a_change_of_the_weights(uncertainty):
    """An optimiser step changes M in place: the next step must use the new weights."""
    model = _model(uncertainty)
    z, a = torch.randn(50, 3), torch.randint(0, 4, (50,))
    before = model.step(z, a, 1.0, torch.Generator().manual_seed(2))
    with torch.no_grad():
        model.mdn[0].weight.add_(0.5)
        bias = model.reward[-1].bias
        bias.add_(torch.tensor([5.0, 0.0, 0.0, 0.0]).expand_as(bias))
    after = model.step(z, a, 1.0, torch.Generator().manual_seed(2))
    _same_step(after, model.reference_step_samples(z, a, 1, 1.0, torch.Generator().manual_seed(2)))
    assert not torch.allclose(before.z, after.z)


def test_a_draw_reads_the_same_values_in_either_column_order():
    """`draw(..., order="dk")` on the `dimension_major` columns draws exactly what the
    MDN's own component-major layout draws."""
    cfg = MDNConfig(latent=3, components=5)
    gen = torch.Generator().manual_seed(0)
    head = torch.randn(40, 5 * 7, generator=gen)
    u, noise = torch.rand(40, 1, generator=gen), torch.randn(40, 3, generator=gen)
    kd = draw(head, u, noise, 1.0, cfg)
    dk = draw(head[:, fast_members.dimension_major(cfg)], u, noise, 1.0, cfg, order="dk")
    assert torch.equal(kd, dk)
    pair = torch.tensor([0, 0, 3, 39])
    assert torch.equal(
        draw(head, u[:4], noise[:4], 1.0, cfg, pair),
        draw(head[:, fast_members.dimension_major(cfg)], u[:4], noise[:4], 1.0, cfg, pair, "dk"),
    )


@pytest.mark.parametrize("uncertainty", ["ensemble", "dropout"])
@pytest.mark.parametrize("size", ["default", "tight"])
def test_the_fast_step_is_the_reference_step_at_other_sizes(uncertainty, size):
    """The benchmark's size (hidden blocks padded) and one needing no padding, with one
    component and one latent dimension, over several blocks."""
    model = _model(uncertainty, size)
    latent, rows = SIZES[size][0], fast_members.BLOCK + 100
    z, a = torch.randn(rows, latent) * 2, torch.randint(0, 4, (rows,))
    fast = model.step(z, a, 0.8, torch.Generator().manual_seed(6))
    _same_step(fast, model.reference_step_samples(z, a, 1, 0.8, torch.Generator().manual_seed(6)))


@pytest.mark.parametrize("uncertainty", ["ensemble", "dropout"])
def test_a_double_precision_m_steps_in_double_precision(uncertainty):
    model = _model(uncertainty).double()
    z, a = torch.randn(40, 3, dtype=torch.float64), torch.randint(0, 4, (40,))
    fast = model.step(z, a, 1.0, torch.Generator().manual_seed(2))
    assert fast.z.dtype == torch.float64 and fast.latent_spread.dtype == torch.float64
    slow = model.reference_step_samples(z, a, 1, 1.0, torch.Generator().manual_seed(2))
    _same_step(fast, slow, atol=1e-10)
