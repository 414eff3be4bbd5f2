import numpy as np
import pytest
import torch

from wmhri.env import ImageBank
from wmhri.explore import learned_transitions, played_transitions, random_transitions
from wmhri.params import rule_of
from wmhri.task import REWARD_VALUES, STATES, TaskConfig, optimal_action, outcome
from wmhri.training import FitConfig
from wmhri.vision import (
    OBJECTIVES,
    VAE,
    VAEConfig,
    class_weights,
    step_pairs,
    to_tensor,
    train_vae,
)


def _bank(per_state=3, side=16, seed=0) -> ImageBank:
    rng = np.random.default_rng(seed)
    states = np.repeat(np.arange(len(STATES)), per_state)
    images = rng.integers(0, 255, (len(states), side, side, 3), dtype=np.uint8)
    return ImageBank(images, states)


def test_random_play_is_the_env_seen_through_images():
    """Each step's reward class and end are the task's for the state behind its image, the
    next image shows a state the task can reach, and episodes end exactly `episodes` times."""
    bank, cfg = _bank(), TaskConfig()
    play = random_transitions(bank, 300, seed=1)
    assert set(play) == {"image_index", "action", "reward_class", "next_image_index", "done"}
    assert play["done"].sum() == 300  # random play ends every episode by a wrong action
    for i, a, r, j, d in zip(*(play[k] for k in
                                ("image_index", "action", "reward_class", "next_image_index",
                                 "done")), strict=True):  # fmt: skip
        out = outcome(int(bank.states[i]), int(a), cfg)
        assert REWARD_VALUES[r] == out.reward and bool(d) == out.terminated
        if not out.terminated:
            assert int(bank.states[j]) in out.next_distribution
    assert len(np.unique(play["action"])) == 4
    again = random_transitions(bank, 300, seed=1)
    assert all(np.array_equal(play[k], again[k]) for k in play)
    other = random_transitions(bank, 300, seed=2)
    assert not np.array_equal(play["action"], other["action"])


def test_played_transitions_show_the_chooser_the_state_its_image_shows():
    """The chooser sees each step's own info (the state behind the image it acts on): acting
    optimally from it never pays -5 and ends every episode with the +5 handover."""
    bank = _bank()
    seen = []

    def optimal(info, rng):
        seen.append((info["state"], int(bank.states[info["image_index"]])))
        return optimal_action(info["state"])

    play = played_transitions(bank, 50, 3, optimal)
    assert seen and all(a == b for a, b in seen) and len(seen) == len(play["action"])
    rewards = np.array(REWARD_VALUES)[play["reward_class"]]
    assert rewards.min() >= 0 and (rewards == 5).sum() == 50 == play["done"].sum()


def test_learned_play_is_the_env_seen_through_images(monkeypatch):
    """The next round's play (collect's DQN on a V's latents) has random play's columns,
    each step's reward and end the task's for the state behind its image, each next image a
    state the task can reach; it is seeded, and it asks collect's behaviour for an
    epsilon-greedy DQN with the given exploration floor."""
    from wmhri import explore

    bank, cfg = _bank(), TaskConfig()
    vae = VAE(VAEConfig(latent=2, size=16))
    asked = []
    real = explore.behaviour
    monkeypatch.setattr(
        explore, "behaviour", lambda *a, **k: asked.append((a[0], k)) or real(*a, **k)
    )
    play = learned_transitions(vae, bank, 120, seed=4, epsilon_floor=0.3)
    assert asked == [("epsilon-greedy", {"epsilon_floor": 0.3})]
    assert set(play) == {"image_index", "action", "reward_class", "next_image_index", "done"}
    assert len(play["action"]) > 64  # past the DQN's learning_starts: it learnt as it played
    rows = zip(*(play[k] for k in ("image_index", "action", "reward_class",
                                   "next_image_index", "done")), strict=True)  # fmt: skip
    for i, a, r, j, d in rows:
        out = outcome(int(bank.states[i]), int(a), cfg)
        assert REWARD_VALUES[r] == out.reward and bool(d) == out.terminated
        if not out.terminated:
            assert int(bank.states[j]) in out.next_distribution
    assert 0 < play["done"].sum() <= 120  # one end at most per episode
    again = learned_transitions(vae, bank, 120, seed=4, epsilon_floor=0.3)
    assert all(np.array_equal(play[k], again[k]) for k in play)
    other = learned_transitions(vae, bank, 120, seed=5, epsilon_floor=0.3)
    assert not np.array_equal(play["action"][:50], other["action"][:50])


def test_objectives_are_one_list():
    from stages.train_vae import REMEDIES

    assert rule_of("vae", "objective")[1] == OBJECTIVES
    assert set(REMEDIES) == set(OBJECTIVES)  # the health check has advice for each
    assert not hasattr(VAE(VAEConfig(latent=2, size=16)), "heads")  # the paper's V: no heads
    assert hasattr(VAE(VAEConfig(latent=2, size=16, objective="predictive")), "heads")


def test_predictive_objective_needs_transitions():
    imgs = np.zeros((4, 16, 16, 3), np.uint8)
    with pytest.raises(ValueError, match="needs real transitions"):
        train_vae(VAEConfig(latent=2, size=16, objective="predictive"), FitConfig(1, 2, 1e-3),
                  imgs, imgs, torch.Generator().manual_seed(0))  # fmt: skip


def _noisy_colours(rng, n: int, side: int) -> tuple[np.ndarray, np.ndarray]:
    """n images, each red (0) or blue (1) under heavy noise, and their colours."""
    colour = rng.integers(0, 2, n)
    base = np.where(colour[:, None], [[30, 30, 200]], [[200, 30, 30]])[:, None, None, :]
    noise = rng.integers(-60, 60, (n, side, side, 3))
    return np.clip(base + noise, 0, 255).astype(np.uint8), colour


def _two_colour_task(n=32, side=16, seed=0):
    """Images red or blue under heavy noise; action 0 is right on red, 1 on blue."""
    rng = np.random.default_rng(seed)
    images, colour = _noisy_colours(rng, n, side)
    idx = rng.integers(0, n, 400)
    action = rng.integers(0, 2, 400)
    right = action == colour[idx]
    play = {
        "image_index": idx.astype(np.int64),
        "action": action.astype(np.int64),
        "reward_class": np.where(right, REWARD_VALUES.index(1.0), REWARD_VALUES.index(-5.0)),
        "next_image_index": rng.integers(0, n, 400).astype(np.int64),
        "done": (~right).astype(np.float32),
    }
    return images, play


@pytest.mark.parametrize("objective", ["predictive", "predictive-augment"])
def test_predictive_v_learns_the_reward_and_stays_bounded(objective):
    """The heads learn the reward from (z, action), and the next-latent term does not blow
    the latent up (at a consistency weight of 100 it did, within 50 steps)."""
    images, play = _two_colour_task()
    torch.manual_seed(0)
    cfg = VAEConfig(latent=2, size=16, objective=objective)
    vae, curve = train_vae(cfg, FitConfig(40, 8, 2e-3), images, images[:8],
                           torch.Generator().manual_seed(0), transitions=play)  # fmt: skip
    assert np.isfinite(curve).all()
    with torch.no_grad():
        mu, _ = vae.encode(to_tensor(images[play["image_index"]]))
        onehot = torch.nn.functional.one_hot(torch.from_numpy(play["action"]), 4).float()
        logits = vae.heads(torch.cat([mu, onehot], -1))[:, :4]
    accuracy = (logits.argmax(1).numpy() == play["reward_class"]).mean()
    assert accuracy > 0.95  # the majority class alone is about 0.5
    assert float(mu.abs().max()) < 20


def test_step_pairs_join_consecutive_steps_of_one_episode():
    play = random_transitions(_bank(), 400, seed=3)
    pairs = step_pairs(play)
    assert len(pairs) > 20  # a right first action (1 in 4) lets an episode go on
    assert (play["done"][pairs] == 0).all()
    assert np.array_equal(play["image_index"][pairs + 1], play["next_image_index"][pairs])
    ends = np.flatnonzero(play["done"] == 1)
    assert not np.isin(ends, pairs).any()  # never across an episode's end
    assert len(step_pairs({k: v[:1] for k, v in play.items()})) == 0


def _two_step_task(n=64, side=16, seed=0):
    """First images red or blue pay 0 for either first action and go on to an image coloured
    by that action; the second action pays +1 where it matches the first image's colour:
    one step's reward cannot tell red from blue, the second step's can."""
    rng = np.random.default_rng(seed)
    colour = rng.integers(0, 2, n)
    base = np.where(colour[:, None], [[30, 30, 200]], [[200, 30, 30]])[:, None, None, :]
    images = np.clip(base + rng.integers(-60, 60, (n, side, side, 3)), 0, 255).astype(np.uint8)
    first = rng.integers(0, n, 300)
    a1, a2 = rng.integers(0, 2, 300), rng.integers(0, 2, 300)
    after = np.array([rng.choice(np.flatnonzero(colour == a)) for a in a1])
    rows = np.stack([first, after], 1).ravel()
    nxt = np.stack([after, rng.integers(0, n, 300)], 1).ravel()
    right = np.where(a2 == colour[first], REWARD_VALUES.index(1.0), REWARD_VALUES.index(-5.0))
    play = {
        "image_index": rows.astype(np.int64),
        "action": np.stack([a1, a2], 1).ravel().astype(np.int64),
        "reward_class": np.stack([np.full(300, REWARD_VALUES.index(0.0)), right], 1).ravel(),
        "next_image_index": nxt.astype(np.int64),
        "done": np.tile([0.0, 1.0], 300).astype(np.float32),
    }
    return images, play, colour


def test_multistep_v_learns_what_the_second_step_pays_and_the_last_action():
    images, play, colour = _two_step_task()
    pairs = step_pairs(play)
    assert len(pairs) == 300
    torch.manual_seed(0)
    cfg = VAEConfig(latent=2, size=16, objective="multistep")
    vae, curve = train_vae(cfg, FitConfig(40, 8, 2e-3), images, images[:8],
                           torch.Generator().manual_seed(0), transitions=play)  # fmt: skip
    assert np.isfinite(curve).all()
    with torch.no_grad():
        mu, _ = vae.encode(to_tensor(images[play["image_index"][pairs]]))
        acts = torch.from_numpy(np.stack([play["action"][pairs], play["action"][pairs + 1]], 1))
        both = torch.nn.functional.one_hot(acts, 4).float().flatten(1)
        second = vae.second(torch.cat([mu, both], -1))[:, :4].argmax(1).numpy()
        mu2, _ = vae.encode(to_tensor(images[play["next_image_index"][pairs]]))
        recalled = vae.recall(mu2).argmax(1).numpy()
    assert (second == play["reward_class"][pairs + 1]).mean() > 0.9  # chance: about 0.5
    assert (recalled == play["action"][pairs]).mean() > 0.9  # the after image shows it


def test_multistep_free_keeps_the_reconstruction_out_of_the_latent():
    x = to_tensor(np.random.default_rng(0).integers(0, 255, (4, 16, 16, 3), dtype=np.uint8))
    for objective, reaches in (("multistep", True), ("multistep-free", False)):
        torch.manual_seed(0)
        vae = VAE(VAEConfig(latent=2, size=16, objective=objective))
        recon, _ = vae.loss(x)
        recon.sum().backward()
        encoder = sum(float(p.grad.abs().sum()) for p in vae.encoder.parameters()
                      if p.grad is not None)  # fmt: skip
        decoder = sum(float(p.grad.abs().sum()) for p in vae.decoder.parameters())
        assert decoder > 0 and (encoder > 0) == reaches


def test_multistep_objectives_need_pairs_of_steps():
    images, play = _two_colour_task()
    play["done"][:] = 1.0  # every episode one step long
    cfg = VAEConfig(latent=2, size=16, objective="multistep")
    with pytest.raises(ValueError, match="two steps or more"):
        train_vae(cfg, FitConfig(1, 8, 1e-3), images, images[:8],
                  torch.Generator().manual_seed(0), transitions=play)  # fmt: skip


def test_class_weights_give_each_observed_class_the_same_total():
    classes = torch.tensor([0, 0, 0, 1, 0, 0, 1, 0])  # 6 of class 0, 2 of class 1, none of 2, 3
    w = class_weights(classes, 4, 1.0)
    assert torch.allclose(w[classes].mean(), torch.tensor(1.0))  # the loss keeps its scale
    assert torch.allclose(6 * w[0], 2 * w[1]) and w[2] == 0 and w[3] == 0
    assert torch.equal(class_weights(classes, 4, 0.0)[:2], torch.ones(2))  # 0: as observed
    half = class_weights(classes, 4, 0.5)
    assert w[1] / w[0] > half[1] / half[0] > 1  # a smaller exponent, a milder reweighting


def _rare_outcome_task(n=64, side=16, seed=0):
    """Two colours; only action 0 on a blue image pays +5 (its episode ends), every other
    step -5: the one outcome that tells the colours apart is 1 in 8 of the transitions."""
    rng = np.random.default_rng(seed)
    images, colour = _noisy_colours(rng, n, side)
    idx = rng.integers(0, n, 800)
    action = rng.integers(0, 4, 800)
    paid = (action == 0) & (colour[idx] == 1)
    play = {
        "image_index": idx.astype(np.int64),
        "action": action.astype(np.int64),
        "reward_class": np.where(paid, REWARD_VALUES.index(5.0), REWARD_VALUES.index(-5.0)),
        "next_image_index": rng.integers(0, n, 800).astype(np.int64),
        "done": np.ones(800, np.float32),
    }
    return images, play, paid


def _plain_and_balanced(images, play, objective: str, epochs: int):
    """(balance, V) for a tiny V trained on `play` with --balance 0 and 1, seeded alike."""
    for balance in (0.0, 1.0):
        torch.manual_seed(0)
        cfg = VAEConfig(latent=2, size=16, objective=objective, balance=balance)
        vae, _ = train_vae(cfg, FitConfig(epochs, 8, 2e-3), images, images[:8],
                           torch.Generator().manual_seed(0), transitions=play)  # fmt: skip
        yield balance, vae


def test_balanced_heads_learn_a_rare_outcome_the_plain_ones_miss():
    """Trained briefly (3 epochs; by 6 both have it), the heads of a plain predictive V
    answer the commonest class (-5) for (blue, action 0) as well; weighing the classes
    alike (--balance 1) they learn the +5 that tells blue from red."""
    images, play, paid = _rare_outcome_task()
    recall = {}
    for balance, vae in _plain_and_balanced(images, play, "predictive", epochs=3):
        with torch.no_grad():
            mu, _ = vae.encode(to_tensor(images[play["image_index"]]))
            onehot = torch.nn.functional.one_hot(torch.from_numpy(play["action"]), 4).float()
            said = vae.heads(torch.cat([mu, onehot], -1))[:, :4].argmax(1).numpy()
        recall[balance] = (said[paid] == REWARD_VALUES.index(5.0)).mean()
    assert recall[1.0] > 0.9 and recall[0.0] < recall[1.0] - 0.3, recall


def _rare_second_step_task(n=64, side=16, seed=0, pairs=400):
    """Two-step episodes whose first step's reward says nothing of the colour (+5 in 7 of
    8, else -5, at random: the opposite of the second step's frequencies, so the first
    step's class weights would sink the second step's +5); the second pays +5 only for
    action 0 after a blue first image, else -5 (1 in 8 of them): only the second step's
    reward tells the colours apart."""
    rng = np.random.default_rng(seed)
    images, colour = _noisy_colours(rng, n, side)
    first, mid, end = (rng.integers(0, n, pairs) for _ in range(3))
    a1, a2 = rng.integers(0, 4, pairs), rng.integers(0, 4, pairs)
    paid = (a2 == 0) & (colour[first] == 1)
    second = np.where(paid, REWARD_VALUES.index(5.0), REWARD_VALUES.index(-5.0))
    lucky = rng.random(pairs) < 7 / 8
    first_reward = np.where(lucky, REWARD_VALUES.index(5.0), REWARD_VALUES.index(-5.0))
    play = {
        "image_index": np.stack([first, mid], 1).ravel(),
        "action": np.stack([a1, a2], 1).ravel(),
        "reward_class": np.stack([first_reward, second], 1).ravel(),
        "next_image_index": np.stack([mid, end], 1).ravel(),
        "done": np.stack([np.zeros(pairs), np.ones(pairs)], 1).ravel().astype(np.float32),
    }
    return images, play, (first, np.stack([a1, a2], 1), paid)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_balance_weighs_the_second_step_reward_too(seed):
    """The multistep head of the second step's reward gets its own class weights: after 6
    epochs the plain head answers -5 for every (blue, *, 0) pair, the balanced one +5
    (weighted by the first step's classes, or not at all, it would not)."""
    images, play, (first, actions, paid) = _rare_second_step_task(seed=seed)
    recall = {}
    for balance, vae in _plain_and_balanced(images, play, "multistep", epochs=6):
        with torch.no_grad():
            mu, _ = vae.encode(to_tensor(images[first]))
            both = torch.nn.functional.one_hot(torch.from_numpy(actions), 4).float().flatten(1)
            said = vae.second(torch.cat([mu, both], -1))[:, :4].argmax(1).numpy()
        recall[balance] = (said[paid] == REWARD_VALUES.index(5.0)).mean()
    assert recall[1.0] > 0.8 and recall[0.0] < 0.2, recall
