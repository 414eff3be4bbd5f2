"""The recurrent ensemble: its stacked step against each member run alone, its loss
against the members' own losses, and members that fit their own bootstrap episodes."""

import numpy as np
import pytest
import torch
from test_rnn import _memory_episodes

from wmhri.ensemble import ensemble_columns
from wmhri.model import draw
from wmhri.rnn import (
    RecurrentEnsemble,
    RNNConfig,
    WithState,
    build_recurrent,
    ensemble_recurrent_loss,
    episode_batch,
    recurrent_heldout_metrics,
    recurrent_loss,
    recurrent_member,
)
from wmhri.training import FitConfig, fit

CFG = RNNConfig(latent=3, components=5, hidden=16, state=8, members=3)


def _ensemble(seed: int = 0) -> RecurrentEnsemble:
    torch.manual_seed(seed)
    return build_recurrent(CFG).eval()


def test_each_member_of_the_stacked_step_is_that_member_run_alone():
    model, g = _ensemble(), torch.Generator().manual_seed(1)
    z, a = torch.randn(6, CFG.latent, generator=g), torch.randint(0, 4, (6,), generator=g)
    h = torch.randn(6, model.memory, generator=g)
    assert model.memory == 3 * 8 and model.initial_state(2).shape == (2, 24)
    h_next, x = model.advance(z, a, h)
    mix, reward, done = model.outputs(x)
    for e in range(3):
        one = recurrent_member(model, e)
        own = slice(8 * e, 8 * (e + 1))
        h_e, x_e = one.advance(z, a, h[:, own])
        torch.testing.assert_close(h_next[:, own], h_e)
        mix_e, reward_e, done_e = one.outputs(x_e)
        torch.testing.assert_close(mix.mu[e], mix_e.mu)
        torch.testing.assert_close(reward[e], reward_e)
        torch.testing.assert_close(done[e], done_e)
    # over whole episodes, each member's slice of h is that member's own states
    zs, acts = torch.randn(2, 5, CFG.latent, generator=g), torch.randint(0, 4, (2, 5), generator=g)
    states = model.states(zs, acts)
    for e in range(3):
        own = slice(8 * e, 8 * (e + 1))
        torch.testing.assert_close(states[..., own], recurrent_member(model, e).states(zs, acts))


def test_each_imagined_row_comes_from_the_member_drawn_for_it():
    """z', reward and end of each row are its drawn member's (drawn first, then the
    uniform and the noise, as a seed replays); h' advances every member."""
    model, n = _ensemble(), 64
    z, a = torch.randn(n, CFG.latent), torch.randint(0, 4, (n,))
    h = torch.randn(n, model.memory)
    out = model.step(z, a, h, 0.7, torch.Generator().manual_seed(5))
    gen = torch.Generator().manual_seed(5)
    member = torch.randint(3, (n,), generator=gen)
    u, noise = torch.rand((n, 1), generator=gen), torch.randn((n, CFG.latent), generator=gen)
    assert set(member.tolist()) == {0, 1, 2}
    for e in range(3):
        rows = member == e
        one = recurrent_member(model, e)
        h_e, x_e = one.advance(z[rows], a[rows], h[rows][:, 8 * e : 8 * (e + 1)])
        mix, logits, done = one.outputs(x_e)
        torch.testing.assert_close(out.z[rows], draw(mix, u[rows], noise[rows], 0.7))
        assert torch.equal(out.done[rows], done > 0)
        rewards = torch.tensor([-5.0, 0.0, 1.0, 5.0])[logits.argmax(-1)]
        assert torch.equal(out.reward[rows], rewards)
        torch.testing.assert_close(out.h[rows][:, 8 * e : 8 * (e + 1)], h_e)
    stepped = WithState(model).step(torch.cat([z, h], 1), a, 0.7, torch.Generator().manual_seed(5))
    torch.testing.assert_close(stepped.z, torch.cat([out.z, out.h], 1))


def test_the_ensemble_loss_is_the_mean_of_the_members_own_losses():
    """With every member given the same episodes (ragged lengths, padded), the stacked
    loss is the mean of each member's `recurrent_loss` run alone."""
    model = _ensemble()
    batch = episode_batch(_memory_episodes(12, 3))
    # the test episodes carry 13-d one-hot latents: project them to the config's 3
    proj = torch.randn(13, CFG.latent, generator=torch.Generator().manual_seed(0))
    batch["z"], batch["z_next"] = batch["z"] @ proj, batch["z_next"] @ proj
    batch["z_logvar"] = batch["z_logvar"][..., : CFG.latent]
    lengths = batch["mask"].sum(1)
    assert lengths.min() < lengths.max()  # padding is exercised
    _, columns = ensemble_columns(batch, batch, 3, torch.Generator(), "bootstrap")
    with torch.no_grad():
        stacked = ensemble_recurrent_loss(model, columns)
        alone = [recurrent_loss(recurrent_member(model, e), batch) for e in range(3)]
    torch.testing.assert_close(stacked, torch.stack(alone).mean())


@pytest.mark.parametrize("resample", ["bootstrap", "none"])
def test_members_differ_and_each_learns_what_the_frame_hides(resample):
    """On `memory`, members fitted each to its own bootstrap episodes (or all of them, from
    their own initial weights) end different, and each predicts the reward of a pick at the
    resting arm (which only h can know)."""
    data = _memory_episodes(200, 0)
    cfg = RNNConfig(latent=13, components=3, hidden=32, state=16, members=3)
    torch.manual_seed(0)
    model = build_recurrent(cfg)
    batch = episode_batch(data)
    gen = torch.Generator().manual_seed(0)
    train, _ = ensemble_columns(batch, batch, 3, gen, resample)
    own = not torch.equal(train["z"][:, 0], train["z"][:, 1])
    assert own == (resample == "bootstrap")  # their own resamples, or all the episodes
    fit(model, lambda b: ensemble_recurrent_loss(model, b), train, None,
        FitConfig(30, 16, 3e-3), gen, "test", show_progress=False)  # fmt: skip
    model.eval()
    neutral = batch["mask"] & (batch["z"][..., 12] > 0.5)  # steps shown the resting arm
    truth = (batch["reward"][neutral] > 0).long() * 2  # +1 is class 2, -5 is class 0
    weights = []
    for e in range(3):
        one = recurrent_member(model, e)
        with torch.no_grad():
            predicted = one.outputs(one.unroll(batch["z"], batch["a"])[neutral])[1].argmax(-1)
        assert (predicted == truth).float().mean() > 0.95, e
        weights.append(one.cell.weight_ih.detach())
    assert not torch.allclose(weights[0], weights[1])
    report = recurrent_heldout_metrics(model, batch)
    assert report["reward_accuracy"] > 0.95 and np.isfinite(report["nll_per_dim"])


def test_the_benchmark_counts_every_members_gru_and_heads():
    """bench.rnn's matmul limit for the ensemble's step counts all E members' stacked GRU
    gates and head layers: E times one member's (else its share of the limit is inflated)."""
    from bench.rnn import flops

    assert flops(_ensemble()) == 3 * flops(recurrent_member(_ensemble(), 0))
