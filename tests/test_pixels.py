"""The pixel DQN reference (wmhri/pixels.py): it reads images through their bank index,
jitters only what a gradient step sees, and learns the task from the TD loss alone."""

from __future__ import annotations

import numpy as np
import torch

from wmhri.controller import ControllerConfig
from wmhri.env import ImageBank
from wmhri.pixels import IndexObserver, PixelQNet, evaluate_pixels, summary, train_pixel_dqn
from wmhri.task import N_STATES


def colour_bank(per_state: int = 3, size: int = 16, seed: int = 0) -> ImageBank:
    """Each state a flat colour of its own, with a little pixel noise per image."""
    rng = np.random.default_rng(seed)
    palette = rng.integers(0, 256, (N_STATES, 3))
    states = np.repeat(np.arange(N_STATES), per_state)
    noise = rng.integers(-8, 9, (len(states), size, size, 3))
    images = np.clip(palette[states][:, None, None, :] + noise, 0, 255).astype(np.uint8)
    return ImageBank(images, states)


def test_index_lookup_and_jitter_only_under_grad():
    bank = colour_bank()
    net = PixelQNet(bank.images, 32, torch.Generator().manual_seed(0))
    idx = torch.tensor([[0.0], [0.0], [5.0]])
    with torch.no_grad():
        q = net(idx)
        again = net(idx)
    assert torch.equal(q[0], q[1]) and not torch.allclose(q[0], q[2])  # same index, same Q
    assert torch.equal(q, again)  # acting sees the images as they are: deterministic
    jittered = net(idx)  # a gradient step: augmented copies, so the Q-values move
    assert not torch.allclose(jittered, q)
    net.show(bank.images[::-1].copy())  # another bank: index 0 is now the last image
    with torch.no_grad():
        assert torch.allclose(net(torch.tensor([[float(len(bank.images) - 1)]])), q[:1])


def test_observer_gives_the_bank_index():
    obs = IndexObserver(7)
    x, lv = obs(None, {"image_index": 4})
    assert x.tolist() == [4.0] and lv.tolist() == [0.0]
    assert obs.latents.shape == (7, 1) and obs.latents[3, 0] == 3


def test_pixel_dqn_learns_to_read_the_pixels():
    """A policy blind to the image is optimal on at most 3 of the 12 states (each action is
    optimal in 3); the pixel DQN must do far better from the TD loss alone."""
    bank = colour_bank()
    cfg = ControllerConfig(obs_dim=1, hidden=32, lr=3e-3, batch_size=32, epsilon_decay=100)
    agent, curve = train_pixel_dqn(bank, 400, cfg, seed=0, jitter=False, probe_every=20)
    got = summary(curve)
    assert got["episodes"] == 400 and got["real_steps"] == curve.real_steps[-1]
    assert curve.probe_values[0] <= 0.34 and got["final_probe"] >= 0.5, curve.probe_values
    result = evaluate_pixels(agent, bank, runs=2, episodes=20, seed=5)
    assert result["policy_accuracy"] == got["final_probe"]  # the same greedy policy
    assert 0.0 <= result["success_rate"] <= 1.0 and len(result["per_run"]) == 2


def test_jittered_training_runs_and_keeps_the_target_clean():
    """The reported runs' path: DrQ jitter inside DQN's updates, the target synced by
    state dict (the image table is not part of it, so each net keeps its bank)."""
    bank = colour_bank()
    cfg = ControllerConfig(obs_dim=1, hidden=16, batch_size=16, target_every=5, learning_starts=8)
    agent, _ = train_pixel_dqn(bank, 40, cfg, seed=1, jitter=True, probe_every=20)
    assert agent.updates > 10 and agent.q.gen is not None
    assert "images" not in agent.q.state_dict()
    idx = torch.tensor([[0.0], [7.0]])
    with torch.no_grad():  # how the target is used: no jitter, so repeatable
        assert torch.equal(agent.target(idx), agent.target(idx))
