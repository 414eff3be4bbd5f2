import math
import time

import numpy as np
import pytest
import torch

from wmhri import fast_step
from wmhri.model import MDNConfig, Mixture, WorldModel, mixture_nll, train_world_model
from wmhri.training import FitConfig


def _mixture():
    logits = torch.tensor([[0.3, -0.2]])
    mu = torch.tensor([[[1.0, -1.0], [-2.0, 0.5]]])
    log_sigma = torch.tensor([[[0.1, -0.3], [-0.5, 0.2]]])
    return Mixture(logits, mu, log_sigma)


def test_nll_matches_analytic_mixture():
    mix, x = _mixture(), np.array([0.4, -0.1])
    pi = np.exp(mix.logits.numpy()[0]) / np.exp(mix.logits.numpy()[0]).sum()
    density = 0.0
    for k in range(2):
        mu, sigma = mix.mu.numpy()[0, k], np.exp(mix.log_sigma.numpy()[0, k])
        density += pi[k] * np.prod(
            np.exp(-0.5 * ((x - mu) / sigma) ** 2) / (sigma * math.sqrt(2 * math.pi))
        )
    got = mixture_nll(mix, torch.tensor(x[None], dtype=torch.float32)).item()
    assert got == pytest.approx(-math.log(density), rel=1e-5)


def _fixed(model: WorldModel, mix: Mixture):
    """Make M's MDN output `mix` for every input: zero its last layer, set its bias."""
    lo, hi = model.cfg.min_log_sigma, model.cfg.max_log_sigma
    raw = torch.logit((mix.log_sigma - lo) / (hi - lo))
    with torch.no_grad():
        model.mdn[4].weight.zero_()
        model.mdn[4].bias.copy_(torch.cat([mix.logits[0], mix.mu[0].flatten(), raw[0].flatten()]))


def test_sampling_at_unit_temperature_reproduces_moments():
    model = WorldModel(MDNConfig(latent=2, components=2, hidden=8))
    mix = _mixture()
    _fixed(model, mix)
    n = 40_000
    gen = torch.Generator().manual_seed(0)
    z = model.step(torch.zeros(n, 2), torch.zeros(n, dtype=torch.long), 1.0, gen).z.numpy()
    pi = torch.softmax(mix.logits[0], 0).numpy()[:, None]
    mu, var = mix.mu[0].numpy(), np.exp(2 * mix.log_sigma[0].numpy())
    mean = (pi * mu).sum(0)
    second = (pi * (var + mu**2)).sum(0)
    assert np.allclose(z.mean(0), mean, atol=0.03)
    assert np.allclose(z.var(0), second - mean**2, rtol=0.03)


def test_low_temperature_sharpens_the_choice_of_component():
    model = WorldModel(MDNConfig(latent=2, components=2, hidden=8))
    _fixed(model, _mixture())
    gen = torch.Generator().manual_seed(0)
    n = 20_000
    z = model.step(torch.zeros(n, 2), torch.zeros(n, dtype=torch.long), 0.1, gen).z.numpy()
    assert (z[:, 0] > -0.5).mean() > 0.99  # component 0 has the larger logit


def test_learns_both_modes_of_a_bimodal_transition():
    gen = torch.Generator().manual_seed(0)
    n = 3000
    z = torch.randn(n, 2, generator=gen) * 0.1
    upper = torch.rand(n, generator=gen) < 0.7
    z_next = torch.where(upper[:, None], torch.tensor([2.0, 0.0]), torch.tensor([-2.0, 0.0]))
    z_next = z_next + 0.05 * torch.randn(n, 2, generator=gen)
    data = {
        "z": z,
        "a": torch.zeros(n, dtype=torch.long),
        "reward": torch.ones(n),
        "z_next": z_next,
        "terminated": torch.zeros(n, dtype=torch.bool),
    }
    val = {k: v[:300] for k, v in data.items()}
    model, curve = train_world_model(
        MDNConfig(latent=2, components=5, hidden=32),
        FitConfig(40, 128, 3e-3),
        data,
        val,
        gen,
        show_progress=False,
    )
    s = model.step(z, torch.zeros(n, dtype=torch.long), 1.0, gen)
    frac_upper = (s.z[:, 0] > 0).float().mean().item()
    assert frac_upper == pytest.approx(0.7, abs=0.05)
    assert s.reward.eq(1.0).all() and not s.done.any()
    assert curve[-1, 1] < curve[0, 1]


def test_nll_is_bounded_below_by_the_scale_floor():
    model = WorldModel(MDNConfig(latent=2, components=3, hidden=8))
    z = torch.zeros(4, 2)
    # Even when the target sits on a component mean, sigma >= exp(min_log_sigma).
    nll = model.nll(z, torch.zeros(4, dtype=torch.long), model.mixture(z, torch.zeros(4)).mu[:, 0])
    floor = 2 * (model.cfg.min_log_sigma + 0.5 * math.log(2 * math.pi))
    assert torch.isfinite(nll).all() and (nll >= floor - 1e-4).all()


def _inputs(n: int, latent: int, seed: int = 0):
    gen = torch.Generator().manual_seed(seed)
    return torch.randn(n, latent, generator=gen), torch.randint(0, 4, (n,), generator=gen)


def test_fused_inference_equals_the_three_mlps_and_follows_training():
    model = WorldModel(MDNConfig(latent=3, components=5, hidden=10))
    z, a = _inputs(300, 3)
    opt = torch.optim.Adam(model.parameters(), lr=0.1)
    for _ in range(2):  # before and after the weights change: the fused copy is rebuilt
        with torch.no_grad():
            out, reward_logits, done_logit = fast_step.fused_forward(model, z, a)
            x = model._input(z, a)
            assert torch.allclose(out, model.mdn(x), atol=1e-5)
            assert torch.allclose(reward_logits, model.reward(x), atol=1e-5)
            assert torch.allclose(done_logit, model.done(x).squeeze(-1), atol=1e-5)
        loss = model.mdn(model._input(z, a)).square().mean()
        opt.zero_grad()
        loss.backward()
        opt.step()


def test_step_does_not_depend_on_how_the_batch_is_split(monkeypatch):
    model = WorldModel(MDNConfig(latent=4, components=6, hidden=16))
    z, a = _inputs(5000, 4)
    threads, runs = torch.get_num_threads(), []
    for block in (256, 10_000):  # threaded blocks, then one block
        monkeypatch.setattr(fast_step, "STEP_BLOCK", block)
        runs.append(model.step(z, a, 1.3, torch.Generator().manual_seed(7)))
    assert all(torch.equal(x, y) for x, y in zip(*runs, strict=True))
    assert torch.get_num_threads() == threads  # the block pool gives torch its threads back


@pytest.mark.parametrize("temperature", [1.0, 0.6, 1.7])
@pytest.mark.parametrize("n", [300, 5000])  # one block, and threaded blocks
def test_fast_step_computes_the_readable_sample(n, temperature, monkeypatch):
    """The fast path (fused weights, one gather, block threads) is `sample`, row for row."""
    monkeypatch.setattr(fast_step, "STEP_BLOCK", 1024)
    model = WorldModel(MDNConfig(latent=3, components=7, hidden=12))
    with torch.no_grad():  # weights of unit scale: mixtures, rewards and ends that vary
        for p in model.parameters():
            p.normal_(generator=torch.Generator().manual_seed(p.numel()))
    z, a = _inputs(n, 3, seed=1)
    fast = model.step(z, a, temperature, torch.Generator().manual_seed(3))
    gen = torch.Generator().manual_seed(3)  # the same draws, in step's order
    u, noise = torch.rand((n, 1), generator=gen), torch.randn((n, 3), generator=gen)
    with torch.no_grad():
        slow = model.sample(z, a, u, noise, temperature)
    assert torch.allclose(fast.z, slow.z, atol=1e-5)
    assert torch.equal(fast.reward, slow.reward) and torch.equal(fast.done, slow.done)
    assert fast.reward.unique().numel() > 1 and 0 < fast.done.float().mean() < 1


def test_a_forked_child_steps_large_batches_with_its_own_threads():
    """The block pool's threads do not survive fork(): a child (a DataLoader worker, a
    mutation tester) must make its own pool, not wait on the parent's forever."""
    import os

    model = WorldModel(MDNConfig(latent=2, components=3, hidden=8))
    z, a = _inputs(3 * fast_step.STEP_BLOCK, 2)
    expected = model.step(z, a, 1.0, torch.Generator().manual_seed(1)).z  # the parent's pool
    pid = os.fork()
    if pid == 0:  # the child: exit 0 only if its threaded step gives the parent's answer
        got = model.step(z, a, 1.0, torch.Generator().manual_seed(1)).z
        os._exit(0 if torch.equal(got, expected) else 1)
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        done, status = os.waitpid(pid, os.WNOHANG)
        if done:
            assert os.waitstatus_to_exitcode(status) == 0
            return
        time.sleep(0.05)
    os.kill(pid, 9)
    os.waitpid(pid, 0)
    pytest.fail("the forked child hung on the parent's thread pool")


def _batch(n: int = 40, latent: int = 3, seed: int = 0):
    gen = torch.Generator().manual_seed(seed)
    return {
        "z": torch.randn(n, latent, generator=gen),
        "a": torch.randint(0, 4, (n,), generator=gen),
        "reward": torch.tensor([-5.0, 0.0, 1.0, 5.0])[torch.randint(0, 4, (n,), generator=gen)],
        "z_next": torch.randn(n, latent, generator=gen),
        "terminated": torch.rand(n, generator=gen) < 0.3,
    }


def test_world_model_loss_is_ce_plus_bce_plus_the_live_nll_per_dimension():
    from torch.nn import functional as F

    from wmhri.model import reward_class, world_model_loss

    model, b = WorldModel(MDNConfig(latent=3, components=4, hidden=8)).eval(), _batch()
    live = ~b["terminated"]
    logits, done = model.heads(b["z"], b["a"])
    nll = model.nll(b["z"][live], b["a"][live], b["z_next"][live])
    expected = (
        F.cross_entropy(logits, reward_class(b["reward"]))
        + F.binary_cross_entropy_with_logits(done, b["terminated"].float())
        + nll.mean() / 3
    )
    assert torch.allclose(world_model_loss(model, b), expected)
    assert reward_class(torch.tensor([-5.0, 0.0, 1.0, 5.0])).tolist() == [0, 1, 2, 3]


def test_training_inputs_are_drawn_from_vs_posterior_with_its_scale():
    """In training, z is replaced by z + eps * exp(logvar / 2): the same loss as on that
    draw in eval mode, for the same random numbers."""
    from wmhri.model import world_model_loss

    model, b = WorldModel(MDNConfig(latent=3, components=4, hidden=8)), _batch()
    b["z_logvar"] = torch.full_like(b["z"], 2 * math.log(3.0))  # sigma 3
    torch.manual_seed(5)
    trained = world_model_loss(model.train(), b)
    torch.manual_seed(5)
    drawn = dict(b, z=b["z"] + torch.randn_like(b["z"]) * 3.0)
    del drawn["z_logvar"]
    assert torch.allclose(trained, world_model_loss(model.eval(), drawn))
    assert not torch.allclose(trained, world_model_loss(model.eval(), b))  # eval: no draw
