import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import wmhri  # noqa: F401  (registers the env)
from wmhri.env import ENV_ID, HRIPickPlaceEnv, ImageBank
from wmhri.errors import WmhriError
from wmhri.task import STATE_NAMES, TaskConfig, optimal_action


@pytest.mark.parametrize("obs_mode", ["image", "state"])
def test_check_env(obs_mode):
    env = gym.make(ENV_ID, obs_mode=obs_mode)
    check_env(env.unwrapped, skip_render_check=False)


def test_check_env_with_image_bank(tiny_bank):
    check_env(HRIPickPlaceEnv(image_bank=tiny_bank))


def _run(env, policy, seed):
    obs, info = env.reset(seed=seed)
    total, length, trace = 0.0, 0, [info["state"]]
    while True:
        obs, r, term, trunc, info = env.step(policy(info["state"]))
        total, length = total + r, length + 1
        trace.append(info["state"])
        if term or trunc:
            return total, length, info["success"], trace


def test_optimal_policy_returns_eight_and_always_succeeds():
    env = HRIPickPlaceEnv(obs_mode="state")
    results = [_run(env, optimal_action, seed) for seed in range(4000)]
    returns = np.array([r[0] for r in results])
    lengths = np.array([r[1] for r in results])
    assert all(r[2] for r in results)
    # Return = picks + 5 with picks ~ Geometric(1/3): std of the mean is sqrt(6/4000) ~ 0.04.
    assert returns.mean() == pytest.approx(8.0, abs=0.15)
    assert lengths.mean() == pytest.approx(6.0, abs=0.3)


def test_wrong_action_fails_and_ends_episode():
    env = HRIPickPlaceEnv(obs_mode="state")
    _, info = env.reset(seed=1)
    wrong = 3  # hand over while the human points: always wrong at the start
    _, reward, term, trunc, info = env.step(wrong)
    assert (reward, term, trunc, info["success"]) == (-5.0, True, False, False)


def test_truncation_after_max_steps():
    env = HRIPickPlaceEnv(obs_mode="state", task=TaskConfig(p_handover=0.0, max_steps=7))
    total, length, success, _ = _run(env, optimal_action, seed=0)
    assert length == 7 and not success


def test_same_seed_same_trajectory_and_images(tiny_bank):
    def roll(seed):
        env = HRIPickPlaceEnv(image_bank=tiny_bank)
        obs, info = env.reset(seed=seed)
        frames, states = [obs], [info["state"]]
        for _ in range(6):
            obs, _, term, _, info = env.step(optimal_action(info["state"]))
            frames.append(obs)
            states.append(info["state"])
            if term:
                break
        return np.stack(frames), states

    a, b, c = roll(5), roll(5), roll(6)
    assert a[1] == b[1] and np.array_equal(a[0], b[0])
    assert not (a[1] == c[1] and np.array_equal(a[0], c[0]))


def test_observations_come_from_the_bank(tiny_bank):
    bank = ImageBank.load(tiny_bank)
    env = HRIPickPlaceEnv(image_bank=bank)
    obs, info = env.reset(seed=0)
    candidates = bank.images[bank.by_state[info["state"]]]
    assert any(np.array_equal(obs, c) for c in candidates)
    assert np.array_equal(env.render(), obs)


def test_state_obs_and_info():
    env = HRIPickPlaceEnv(obs_mode="state")
    obs, info = env.reset(seed=2)
    assert obs == info["state"] and info["state_name"] == STATE_NAMES[obs]


def test_bad_obs_mode_and_action():
    with pytest.raises(WmhriError, match="obs_mode"):
        HRIPickPlaceEnv(obs_mode="pixels")
    env = HRIPickPlaceEnv(obs_mode="state")
    env.reset(seed=0)
    with pytest.raises(WmhriError, match="action"):
        env.step(7)


def test_the_observer_encodes_the_bank_once_and_other_images_when_seen():
    import torch

    from wmhri.rollout import Observer
    from wmhri.vision import VAE, VAEConfig, encode

    torch.manual_seed(0)
    vae = VAE(VAEConfig(latent=3, size=16, channels=(4, 4, 4, 4))).eval()
    bank = np.random.default_rng(0).integers(0, 255, (5, 16, 16, 3), dtype=np.uint8)
    obs = Observer(vae, bank)
    mu, logvar = encode(vae, bank)
    assert obs.dim == 3 and np.array_equal(obs.latents, mu)
    x, lv = obs(bank[0], {"image_index": 2})  # a bank image: looked up by its index
    assert np.array_equal(x, mu[2]) and np.array_equal(lv, logvar[2])
    other = np.full((16, 16, 3), 7, np.uint8)
    x, _ = obs(other, {})  # not in the bank: encoded now
    assert np.allclose(x, encode(vae, other[None])[0][0])
    assert not any(np.allclose(x, m) for m in mu)
    state, zeros = Observer()(5, {})  # no V: the one-hot true state (the state env)
    assert state.argmax() == 5 and state.sum() == 1 and not zeros.any()
