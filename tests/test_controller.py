import dataclasses
from pathlib import Path

import numpy as np
import pytest
import torch

from wmhri.controller import DQN, ControllerConfig, ReplayBuffer, Transitions
from wmhri.dyna import train_in_env
from wmhri.env import HRIPickPlaceEnv
from wmhri.evaluation import evaluate_policy
from wmhri.imagination import (
    DreamConfig,
    Optimism,
    episodes_to_solve,
    imagined_success,
    train_in_dream,
)
from wmhri.model import REWARDS, Step
from wmhri.rollout import Observer
from wmhri.task import (
    HANDOVER,
    INITIAL_STATES,
    N_STATES,
    STATE_NAMES,
    TaskConfig,
    optimal_action,
    outcome,
    transition_table,
)

STATE_CFG = ControllerConfig(obs_dim=N_STATES, epsilon_decay=300)


def test_replay_buffer_wraps_and_samples_typed_batches():
    buf = ReplayBuffer(capacity=5, obs_dim=2)
    for i in range(7):
        buf.add(
            np.full(2, i),
            np.array([i % 4]),
            np.array([float(i)]),
            np.full(2, i + 1),
            np.array([0.0]),
        )
    assert len(buf) == 5
    assert sorted(buf.reward.tolist()) == [2.0, 3.0, 4.0, 5.0, 6.0]  # 0 and 1 overwritten
    batch = buf.sample(64, np.random.default_rng(0))
    assert isinstance(batch, Transitions) and batch.obs.shape == (64, 2)
    assert batch.action.dtype == torch.int64
    assert torch.equal(batch.next_obs[:, 0], batch.obs[:, 0] + 1)  # rows stay aligned


def test_input_noise_draws_each_input_from_vs_posterior_around_its_mean():
    """With noise, a sampled input is mu + noise * sd * N(0, 1) for its own row's sd (a row
    stored without sd stays exact), next inputs are never drawn, noise 0 gives the stored
    means, and the same rng gives the same draws."""
    buf = ReplayBuffer(capacity=4, obs_dim=2)
    buf.add(np.zeros(2), np.array([0]), np.array([0.0]), np.full(2, 7.0), np.array([0.0]),
            obs_sd=np.array([1.0, 2.0]))  # fmt: skip
    buf.add(np.full(2, 5.0), np.array([1]), np.array([0.0]), np.full(2, 7.0), np.array([0.0]))
    b = buf.sample(40_000, np.random.default_rng(0), noise=0.5)
    drawn = b.obs[b.action == 0].numpy()
    assert np.allclose(drawn.mean(0), 0.0, atol=0.03)
    assert np.allclose(drawn.std(0), [0.5, 1.0], rtol=0.03)
    assert torch.all(b.obs[b.action == 1] == 5.0) and torch.all(b.next_obs == 7.0)
    exact = buf.sample(100, np.random.default_rng(0))
    assert torch.all((exact.obs == 0.0) | (exact.obs == 5.0))
    again = buf.sample(40_000, np.random.default_rng(0), noise=0.5)
    assert torch.equal(again.obs, b.obs)


def test_a_dqn_learns_from_noisy_inputs_only_when_told():
    """DQN.sample (its updates' minibatches, and mixed's imagined starts) draws with the
    config's input_noise; at 0 it reads the stored means."""
    obs = np.random.default_rng(1).normal(size=(50, N_STATES)).astype(np.float32)
    drawn = {}
    for noise in (0.0, 0.5):
        cfg = dataclasses.replace(STATE_CFG, input_noise=noise, learning_starts=10**9)
        agent = DQN(cfg, np.random.default_rng(0))
        agent.observe(obs, np.zeros(50, np.int64), np.zeros(50), obs, np.zeros(50),
                      np.full_like(obs, 0.2))  # fmt: skip
        batch = agent.sample(20)
        drawn[noise] = batch.obs
        stored = torch.from_numpy(obs)
        assert all(any(torch.equal(row, o) for o in stored) for row in batch.next_obs)
    assert all(any(torch.equal(row, o) for o in stored) for row in drawn[0.0])
    assert not any(any(torch.equal(row, o) for o in stored) for row in drawn[0.5])


def test_replay_buffer_adds_batches():
    buf = ReplayBuffer(capacity=10, obs_dim=3)
    buf.add(np.zeros((4, 3)), np.arange(4), np.ones(4), np.ones((4, 3)), np.zeros(4))
    assert len(buf) == 4 and buf.action[:4].tolist() == [0, 1, 2, 3]


def test_epsilon_schedule():
    agent = DQN(
        dataclasses.replace(STATE_CFG, epsilon_decay=10, epsilon_end=0.1), np.random.default_rng(0)
    )
    assert agent.epsilon(0) == 1.0
    assert agent.epsilon(5) == pytest.approx(0.55)
    assert agent.epsilon(10) == agent.epsilon(500) == pytest.approx(0.1)


def _success(agent, seed=123, episodes=200):
    env = HRIPickPlaceEnv(obs_mode="state")
    return evaluate_policy(lambda x: int(agent.greedy(x)[0]), env, Observer(), 1, episodes, seed)[
        "success_rate"
    ]


def test_dqn_solves_the_state_env():
    torch.manual_seed(0)
    agent = DQN(STATE_CFG, np.random.default_rng(0))
    curve, imagined, _ = train_in_env(
        agent, HRIPickPlaceEnv(obs_mode="state"), Observer(), 450, seed=0
    )
    assert imagined == 0 and curve.real_steps[-1] > 450
    assert _success(agent) == 1.0
    assert episodes_to_solve(curve.successes) is not None


class ExactModel:
    """The true dynamics over one-hot state codes, behind M's `step` interface."""

    def __init__(self) -> None:
        self.table = torch.from_numpy(transition_table(TaskConfig()))
        out = [[outcome(s, a, TaskConfig()) for a in range(4)] for s in range(N_STATES)]
        self.reward = torch.tensor([[o.reward for o in row] for row in out])
        self.done = torch.tensor([[o.terminated for o in row] for row in out])

    def step(self, z, a, temperature=1.0, generator=None) -> Step:
        s = z.argmax(-1)
        probs = self.table[s, a].clone()
        probs[probs.sum(-1) == 0] = 1.0  # terminal: any next state, ignored
        nxt = torch.multinomial(probs, 1, generator=generator).squeeze(-1)
        return Step(
            torch.nn.functional.one_hot(nxt, N_STATES).float(), self.reward[s, a], self.done[s, a]
        )


def test_dream_training_against_exact_dynamics_solves_the_real_env():
    initial = np.eye(N_STATES, dtype=np.float32)[list(INITIAL_STATES)]
    torch.manual_seed(1)
    agent = DQN(STATE_CFG, np.random.default_rng(1))
    curve, imagined = train_in_dream(
        agent, ExactModel(), initial, 600, DreamConfig(), torch.Generator().manual_seed(1)
    )
    assert len(curve.returns) == 600 and set(curve.real_steps) == {0}
    assert imagined >= 600
    assert _success(agent) == 1.0


def test_dream_success_means_an_imagined_handover():
    class AlwaysHandover:
        def step(self, z, a, temperature=1.0, generator=None):
            n = len(z)
            return Step(z, torch.full((n,), 5.0), torch.ones(n, dtype=torch.bool))

    agent = DQN(STATE_CFG, np.random.default_rng(0))
    curve, _ = train_in_dream(
        agent,
        AlwaysHandover(),
        np.eye(12, dtype=np.float32)[:3],
        50,
        DreamConfig(parallel=8),
        torch.Generator(),
    )
    assert all(curve.successes) and curve.returns == [5.0] * 50


def test_evaluate_counts_successes_of_scripted_controllers():
    env, obs = HRIPickPlaceEnv(obs_mode="state"), Observer()
    perfect = evaluate_policy(lambda x: optimal_action(int(x.argmax())), env, obs, 3, 50, 0)
    assert perfect["success_rate"] == 1.0 and perfect["per_run"] == [1.0] * 3
    assert perfect["mean_return"] == pytest.approx(8.0, abs=0.6)
    never = evaluate_policy(lambda x: HANDOVER, env, obs, 2, 50, 0)
    assert never["success_rate"] == 0.0 and never["mean_length"] == 1.0
    assert never["mean_return"] == -5.0

    def wrong_on_point1(x):  # fails exactly the episodes that start at point1-empty
        s = int(x.argmax())
        return HANDOVER if STATE_NAMES[s] == "point1-empty" else optimal_action(s)

    env.reset(seed=7)
    starts = [env.reset()[1]["state"] for _ in range(400)]
    r = evaluate_policy(wrong_on_point1, env, obs, 1, 400, 7)
    # point1-empty is also revisited after a swap, so the rate is below the start share.
    assert r["success_rate"] <= 1 - starts.count(0) / 400 + 1e-9
    assert 0.3 < r["success_rate"] < 0.7


def test_episodes_to_solve():
    assert episodes_to_solve([True] * 19) is None
    assert episodes_to_solve([False, *([True] * 20)]) == 21
    assert episodes_to_solve([True] * 10 + [False] + [True] * 20, window=20) == 31


def test_zero_epsilon_decay_starts_at_the_floor():
    agent = DQN(
        dataclasses.replace(STATE_CFG, epsilon_decay=0, epsilon_end=0.05), np.random.default_rng(0)
    )
    assert agent.epsilon(0) == agent.epsilon(9) == pytest.approx(0.05)


def test_mixed_learning_imagines_only_until_its_cutoff():
    from wmhri.dyna import DynaConfig, OnlineModel
    from wmhri.model import MDNConfig
    from wmhri.training import FitConfig

    cfg = dataclasses.replace(STATE_CFG, batch_size=8, learning_starts=1)
    agent = DQN(cfg, np.random.default_rng(0))
    gen = torch.Generator().manual_seed(0)
    online = OnlineModel(
        MDNConfig(latent=N_STATES, components=2, hidden=8), FitConfig(1, 16, 1e-3), gen
    )
    dyna = DynaConfig(imagined_per_real=2, warmup_episodes=1, imagine_until=0.5)
    curve, imagined, _ = train_in_env(
        agent, HRIPickPlaceEnv(obs_mode="state"), Observer(), 10, 0, online, dyna
    )
    steps = curve.real_steps
    # M is first fitted after episode 1; imagination runs in episodes 2..5 and stops there.
    assert imagined == 8 * 2 * (steps[4] - steps[0]) > 0


# Tests of the equations and the bookkeeping, written against mutants that survived the
# suite (`make mutate`): each pins a number a wrong sign, factor or index would change.


def test_td_target_bootstraps_with_gamma_through_live_transitions_only():
    from wmhri.controller import td_target

    reward, done = torch.tensor([1.0, 2.0, -1.0]), torch.tensor([0.0, 1.0, 0.0])
    next_q = torch.tensor([[1.0, 3.0], [5.0, 7.0], [-4.0, -2.0]])  # the target net's
    online = torch.tensor([[9.0, 0.0], [0.0, 9.0], [0.0, 1.0]])  # picks actions 0, 1, 1
    double = td_target(reward, done, next_q, online, 0.5)
    assert torch.allclose(double, torch.tensor([1.5, 2.0, -2.0]))  # 1 + .5*1, 2 (ended), -1 - 1
    plain = td_target(reward, done, next_q, None, 0.5)  # the target net's own max
    assert torch.allclose(plain, torch.tensor([2.5, 2.0, -2.0]))


def test_the_target_network_is_a_copy_synced_every_target_every_updates():
    cfg = dataclasses.replace(STATE_CFG, target_every=3, lr=0.1)
    agent = DQN(cfg, np.random.default_rng(0))
    eye = torch.eye(N_STATES)
    batch = Transitions(eye, torch.zeros(N_STATES, dtype=torch.long), torch.ones(N_STATES), eye,
                        torch.zeros(N_STATES))  # fmt: skip

    def same() -> bool:
        return all(
            torch.equal(p, t)
            for p, t in zip(agent.q.parameters(), agent.target.parameters(), strict=True)
        )

    assert same()
    for i in range(1, 7):
        agent.update(batch)
        assert agent.updates == i and same() == (i % 3 == 0), i  # its own weights between syncs


def test_updates_start_at_learning_starts_and_follow_the_replay_ratio():
    cfg = dataclasses.replace(STATE_CFG, learning_starts=4, replay_ratio=0.5, batch_size=2)
    agent = DQN(cfg, np.random.default_rng(0))
    x = np.eye(N_STATES, dtype=np.float32)[0]
    counts = []
    for _ in range(9):
        agent.observe(x, 0, 1.0, x, 0.0)
        counts.append(agent.updates)
    # none before 4 transitions are stored; then one update per 2 transitions
    assert counts == [0, 0, 0, 0, 1, 1, 2, 2, 3]


def test_acting_is_greedy_at_epsilon_0_and_uniform_over_all_actions_at_1():
    agent = DQN(STATE_CFG, np.random.default_rng(0))
    obs = np.eye(N_STATES, dtype=np.float32)[np.arange(4000) % N_STATES]
    assert (agent.act(obs, 0.0) == agent.greedy(obs)).all()
    counts = np.bincount(agent.act(obs, 1.0), minlength=4)
    assert counts.min() > 850 and counts.sum() == 4000  # every action, 0 included


def test_each_evaluation_run_is_seeded_apart_and_every_run_counts():
    env, obs = HRIPickPlaceEnv(obs_mode="state"), Observer()
    rng = np.random.default_rng(0)

    def coin(x):  # a gamble in the first state only: runs succeed at different rates
        s = int(x.argmax())
        return int(rng.integers(0, 4)) if s == 0 else optimal_action(s)

    both = evaluate_policy(lambda x: optimal_action(int(x.argmax())), env, obs, 2, 30, 11)
    one = [evaluate_policy(lambda x: optimal_action(int(x.argmax())), env, obs, 1, 30, s)
           for s in (11, 12)]  # fmt: skip
    # run r is seeded seed + r: the two-run result is the two one-run results together
    returns = [o["mean_return"] for o in one]
    assert both["mean_return"] == pytest.approx(np.mean(returns))
    lengths = [o["mean_length"] for o in one]
    assert both["mean_length"] == pytest.approx(np.mean(lengths))
    assert lengths[0] != lengths[1]  # different seeds, different episodes
    mixed = evaluate_policy(coin, env, obs, 4, 25, 0)
    assert mixed["success_std"] == pytest.approx(np.std(mixed["per_run"]))
    assert mixed["success_std"] > 0
    assert (mixed["runs"], mixed["episodes"]) == (4, 25)


def test_the_rollout_loop_steps_restarts_and_stops_as_told():
    from wmhri.imagination import rollout

    class Count:  # z' = z + 1
        def step(self, z, a, temperature=1.0, generator=None):
            n = len(z)
            return Step(z + 1, torch.zeros(n), torch.zeros(n, dtype=torch.bool))

    seen, times = [], []

    def on_step(z, a, out):
        seen.append(float(z[0, 0]))
        return len(seen) < 5  # stop after the 5th step

    def restart(t, out):
        times.append(t)
        return out.z * 10 if t == 1 else out.z

    z = rollout(Count(), torch.zeros(2, 1), lambda z: torch.zeros(2), 1.0, None, on_step, restart)
    assert seen == [0, 1, 20, 21, 22] and times == [0, 1, 2, 3, 4] and float(z[0, 0]) == 23
    counted = []
    rollout(Count(), torch.zeros(1, 1), lambda z: torch.zeros(1), 1.0, None,
            lambda z, a, out: counted.append(1), steps=4)  # fmt: skip
    assert len(counted) == 4


def test_the_probe_is_read_after_every_probe_every_th_episode():
    from wmhri.imagination import Curve

    curve, calls = Curve(), []
    for n in range(1, 11):
        curve.check("agent", lambda a, n=n: calls.append(a) or n / 10, 3, n)
    assert curve.probe_episodes == [3, 6, 9] and curve.probe_values == [0.3, 0.6, 0.9]
    assert calls == ["agent"] * 3


def test_a_dream_episode_succeeds_only_by_ending_in_a_handover_and_is_cut_at_max_steps():
    class Script:  # from latent 0: +5 without ending, then -5 ending; latent 1: never ends
        def step(self, z, a, temperature=1.0, generator=None):
            first = z[:, 0] > 0.5
            step = z[:, 2]
            reward = torch.where(first, torch.where(step < 0.5, 5.0, -5.0), torch.ones(len(z)))
            done = first & (step > 0.5)
            z2 = z.clone()
            z2[:, 2] += 1
            return Step(z2, reward, done)

    agent = DQN(dataclasses.replace(STATE_CFG, obs_dim=3), np.random.default_rng(0))
    initial = np.array([[1, 0, 0], [0, 1, 0]], np.float32)
    curve, imagined = train_in_dream(
        agent, Script(), initial, 40, DreamConfig(parallel=4, max_steps=6), torch.Generator()
    )
    assert not any(curve.successes)  # +5 that does not end the episode is no handover
    assert set(curve.returns) <= {0.0, 6.0}  # 5 - 5, or six +1 steps cut at max_steps
    assert {0.0, 6.0} <= set(curve.returns) and imagined >= 40 * 2


@pytest.mark.parametrize("double", [True, False])
def test_the_update_picks_next_actions_with_the_online_net_only_in_double_dqn(double, monkeypatch):
    import wmhri.controller

    seen = []
    real = wmhri.controller.td_target
    monkeypatch.setattr(
        wmhri.controller, "td_target", lambda *args: seen.append(args[3]) or real(*args)
    )
    agent = DQN(dataclasses.replace(STATE_CFG, double=double), np.random.default_rng(0))
    eye = torch.eye(N_STATES)
    agent.update(Transitions(eye, torch.zeros(N_STATES, dtype=torch.long), torch.ones(N_STATES),
                             eye, torch.zeros(N_STATES)))  # fmt: skip
    assert (seen[0] is not None) == double
    if double:  # the online net's Q-values of the next observations, before the step
        assert torch.allclose(seen[0], agent.target(eye))  # = the online net until it moves


def test_recorded_transitions_carry_their_step_and_image_indices(tiny_bank):
    from wmhri.env import ImageBank
    from wmhri.rollout import run_episodes

    env = HRIPickPlaceEnv(image_bank=ImageBank.load(tiny_bank))
    blind = lambda obs, info: (np.zeros(1, np.float32), np.zeros(1, np.float32))  # noqa: E731
    rec = run_episodes(env, blind, lambda x, s, ep: optimal_action(s), 5, 3)
    cols = rec.arrays()
    for ep in range(5):
        steps = cols["step"][cols["episode"] == ep]
        assert steps.tolist() == list(range(len(steps)))  # 0, 1, 2, ... within each episode
    assert (cols["image_index"] >= 0).all() and (cols["next_image_index"] >= 0).all()
    assert (cols["image_index"][1:] == cols["next_image_index"][:-1])[cols["step"][1:] > 0].all()
    assert rec.successes == [True] * 5 and len(rec.real_steps) == 5


def test_dream_optimism_pays_untried_pairs_and_ends_their_episodes():
    """R-MAX in the dream: a pair no known input took pays the optimistic reward and ends
    the imagined episode (not as a handover); a known pair gets M's own step."""

    class Steady:  # M says +1 and never ends
        def step(self, z, a, temperature=1.0, generator=None):
            n = len(z)
            return Step(z.clone(), torch.ones(n), torch.zeros(n, dtype=torch.bool))

    class Handover:  # M says every action is the +5 handover
        def step(self, z, a, temperature=1.0, generator=None):
            n = len(z)
            return Step(z.clone(), torch.full((n,), 5.0), torch.ones(n, dtype=torch.bool))

    agent = DQN(dataclasses.replace(STATE_CFG, obs_dim=2), np.random.default_rng(0))
    seen, observe = [], agent.observe
    agent.observe = lambda *args: seen.append(args) or observe(*args)
    hope = Optimism(torch.zeros(1, 2), torch.zeros(1, dtype=torch.long), 5.0)  # action 0 at 0
    initial = np.array([[0, 0], [3, 3]], np.float32)  # the known input, and one far from it
    cfg = DreamConfig(parallel=8, max_steps=4)
    curve, _ = train_in_dream(agent, Steady(), initial, 60, cfg, torch.Generator(), optimism=hope)
    z, a, r, _, done = map(np.concatenate, zip(*seen, strict=True))
    tried = (np.abs(z).max(1) == 0) & (a == 0)
    assert tried.any() and (~tried).any()
    assert (r[tried] == 1).all() and (done[tried] == 0).all()  # M's own step
    assert (r[~tried] == 5).all() and (done[~tried] == 1).all()  # R-MAX's pay, episode over
    assert not any(curve.successes)  # paid +5 like a handover, but none was made
    assert len(curve.returns) == 60
    # one-step episodes in an M of handovers: a known pair is M's +5 handover, a success;
    # an untried one pays R = 2 instead, and is none
    agent = DQN(dataclasses.replace(STATE_CFG, obs_dim=2), np.random.default_rng(1))
    curve, _ = train_in_dream(agent, Handover(), initial, 60, cfg, torch.Generator(),
                              optimism=hope._replace(reward=2.0))  # fmt: skip
    assert set(curve.returns) == {5.0, 2.0}
    assert curve.successes == [r == 5.0 for r in curve.returns]
    # where "state": the input far from the known one keeps M's step; at the known input
    # an untried action still pays R
    seen.clear()
    agent = DQN(dataclasses.replace(STATE_CFG, obs_dim=2), np.random.default_rng(0))
    agent.observe = lambda *args: seen.append(args) or observe(*args)
    at_known = hope._replace(where="state")
    train_in_dream(agent, Steady(), initial, 60, cfg, torch.Generator(), optimism=at_known)
    z, a, r, _, done = map(np.concatenate, zip(*seen, strict=True))
    far, known = np.abs(z).max(1) == 3, np.abs(z).max(1) == 0
    assert far.any() and (r[far] == 1).all() and (done[far] == 0).all()
    assert (r[known & (a != 0)] == 5).all() and (r[known & (a == 0)] == 1).all()


@pytest.mark.parametrize("source", ["dream", "mixed"])
def test_the_optimism_rule_reaches_what_each_source_imagines_with(monkeypatch, chain, source):
    """`Settings.optimism_where` is handed to the dream's Optimism and to mixed's DynaConfig."""
    import wmhri.learn as learn
    from stages._shared import load_vae_and_bank
    from wmhri.model import load_mdn

    got = {}

    def capture(*args, **kwargs):
        got["where"] = args[-1].where if source == "dream" else args[6].optimism_where
        raise RuntimeError("captured")

    name = "train_in_dream" if source == "dream" else "train_in_env"
    monkeypatch.setattr(learn, name, capture)
    v, bank = load_vae_and_bank(chain["vae"], chain["images"])
    model, art = load_mdn(chain["mdn"])
    s = learn.Settings(source=source, episodes=20, optimism=-4.9, optimism_where="state")
    known = (art["initial_latents"][:2], np.zeros(2, np.int64))
    with pytest.raises(RuntimeError, match="captured"):
        learn.learn(s.resolved(), v, bank, torch.Generator(), "cpu", model,
                    art["initial_latents"], known=known)  # fmt: skip
    assert got == {"where": "state"}


class _TwoHandovers:
    """M's reward head for actions 0-3 at a start latent (|z| < 10): P(+5) 0.9, 0.55, 0, 0
    (the rest -5); every action ends the episode, at a latent 100 further on, where every
    action is a sure -5 (so a reward read at the next latent is caught). Its likeliest
    class pays +5 for both of the first two (the tie a sequence M's head left between two
    handovers), its mean 4.0 and 0.5."""

    P5 = torch.tensor([0.9, 0.55, 0.0, 0.0])

    def reward_probs(self, z, a, generator=None):
        probs = torch.zeros(len(a), len(REWARDS))
        p5 = self.P5[a] * (z.abs().max(1).values < 10)
        probs[:, REWARDS.tolist().index(5.0)] = p5
        probs[:, REWARDS.tolist().index(-5.0)] = 1 - p5
        return probs

    def step(self, z, a, temperature=1.0, generator=None):
        r = REWARDS[self.reward_probs(z, a).argmax(-1)]
        return Step(z + 100, r, torch.ones(len(a), dtype=torch.bool))


@pytest.mark.parametrize("reward", ["class", "expected"])
def test_imagined_reward_pays_c_the_class_or_the_heads_mean_and_counts_successes_by_class(reward):
    """C learns M's likeliest class (+5 for both near handovers: nothing tells them apart)
    or its expected reward (4.0 against 0.5: C prefers the likelier); either way the curve
    counts an end on the +5 class as the success and records the class's return."""
    agent = DQN(dataclasses.replace(STATE_CFG, obs_dim=1), np.random.default_rng(0))
    seen, observe = [], agent.observe
    agent.observe = lambda *args: seen.append(args) or observe(*args)
    cfg = DreamConfig(parallel=8, reward=reward)
    curve, _ = train_in_dream(agent, _TwoHandovers(), np.ones((1, 1), np.float32), 400, cfg,
                              torch.Generator().manual_seed(0))  # fmt: skip
    _, a, r, _, _ = map(np.concatenate, zip(*seen, strict=True))
    paid = {0: 5.0, 1: 5.0, 2: -5.0, 3: -5.0} if reward == "class" else {
        0: 4.0, 1: 0.5, 2: -5.0, 3: -5.0}  # fmt: skip
    assert set(a.tolist()) == {0, 1, 2, 3}
    assert all(np.allclose(r[a == k], v) for k, v in paid.items())
    assert set(curve.returns) == {5.0, -5.0}  # the class's return, whatever C learns
    assert curve.successes == [ret == 5.0 for ret in curve.returns]
    if reward == "expected":
        assert agent.greedy(np.ones((1, 1), np.float32)).tolist() == [0]


def test_optimism_pays_untried_pairs_and_the_expected_reward_on_known_ones():
    """Dream with optimism and the expected reward: a pair no known input took pays R; a
    known one M's expected reward (action 0: 4.0), not its class (+5)."""
    agent = DQN(dataclasses.replace(STATE_CFG, obs_dim=1), np.random.default_rng(0))
    seen, observe = [], agent.observe
    agent.observe = lambda *args: seen.append(args) or observe(*args)
    hope = Optimism(torch.zeros(1, 1), torch.zeros(1, dtype=torch.long), 2.0)  # action 0 at 0
    initial = np.array([[0.0], [3.0]], np.float32)  # the known input, and one far from it
    cfg = DreamConfig(parallel=8, reward="expected")
    train_in_dream(agent, _TwoHandovers(), initial, 60, cfg, torch.Generator(), optimism=hope)
    z, a, r, _, _ = map(np.concatenate, zip(*seen, strict=True))
    tried = (z[:, 0] == 0) & (a == 0)
    assert tried.any() and (~tried).any()
    assert np.allclose(r[tried], 4.0) and np.allclose(r[~tried], 2.0)


def test_imagined_reward_must_be_a_known_kind():
    with pytest.raises(ValueError, match="reward must be one of class, expected"):
        DreamConfig(reward="mean")


def test_the_imagined_reward_reaches_the_sources_that_imagine_from_a_params_file():
    """controller.imagined_reward: the dream and mixed sources take it; real and baseline
    leave it out (so a params file with `expected` does not refuse them)."""
    import yaml

    from wmhri.learn import Settings, from_params

    root = Path(__file__).resolve().parents[1]
    params = yaml.safe_load((root / "params.yaml").read_text())
    params["controller"]["imagined_reward"] = "expected"
    for source in ("dream", "mixed", "real", "baseline"):
        s = Settings(source=source, **from_params(params, source)).resolved()
        assert s.imagined_reward == ("expected" if source in ("dream", "mixed") else "class")


def test_an_expected_reward_needs_ms_reward_probabilities():
    class NoHead:
        def step(self, z, a, temperature=1.0, generator=None):
            return Step(z, torch.zeros(len(z)), torch.ones(len(z), dtype=torch.bool))

    agent = DQN(dataclasses.replace(STATE_CFG, obs_dim=1), np.random.default_rng(0))
    with pytest.raises(ValueError, match="NoHead has no reward probabilities"):
        train_in_dream(agent, NoHead(), np.ones((1, 1), np.float32), 5,
                       DreamConfig(parallel=2, reward="expected"), torch.Generator())  # fmt: skip


class _Corridor:
    """s0 -> s1 -> s2 by waiting (action 3, reward 0); any other action, and everything at
    s2, ends with -5: M's belief where its data never showed a way on."""

    def step(self, z, a, temperature=1.0, generator=None):
        s = z.argmax(-1)
        on = (a == 3) & (s < 2)
        nxt = torch.nn.functional.one_hot(torch.clamp(s + 1, max=2), 3).float()
        return Step(nxt, torch.where(on, 0.0, -5.0), ~on)


@pytest.mark.parametrize("hope", [-1.0, 1.0])
def test_negative_optimism_tries_the_untried_pair_at_the_end_of_a_failing_path(hope):
    """Two untried pairs: action 2 at s0 (the path's start) and at s2 (its end, where all
    M knows ends in -5). Paid +1, C takes the first at once; paid -1, ending later is
    worth more (-0.9^k > -1), so C walks on and tries the one at the end."""
    eye = torch.eye(3)
    known = torch.cat([eye[[0, 0, 0]], eye[[1, 1, 1, 1]], eye[[2, 2, 2]]])
    took = torch.tensor([0, 1, 3, 0, 1, 2, 3, 0, 1, 3])
    agent = DQN(
        dataclasses.replace(STATE_CFG, obs_dim=3, epsilon_decay=200), np.random.default_rng(0)
    )
    train_in_dream(agent, _Corridor(), np.eye(3, dtype=np.float32)[:1], 600,
                   DreamConfig(parallel=8), torch.Generator().manual_seed(0),
                   optimism=Optimism(known, took, hope))  # fmt: skip
    greedy = agent.greedy(np.eye(3, dtype=np.float32)).tolist()
    assert greedy == ([3, 3, 2] if hope < 0 else [2, 3, 2])


def _success_from(state: int, wrong_at: int) -> float:
    """Exact chance that the optimal policy, except for a handover in `wrong_at`, ends an
    episode from `state` on the handover's +5: the task's outcomes, solved as a chain."""
    p = np.zeros(N_STATES)
    for _ in range(200):  # the chain ends within a few steps: this converges
        for s in range(N_STATES):
            o = outcome(s, HANDOVER if s == wrong_at else optimal_action(s), TaskConfig())
            nxt = sum(q * p[t] for t, q in o.next_distribution.items())
            p[s] = float(o.reward == 5.0) if o.terminated else nxt
    return p[state]


def _greedy_on_states(wrong_at: int | None = None):
    """Actions for one-hot state inputs: the optimal one, or a handover in `wrong_at`."""

    def greedy(x: np.ndarray) -> np.ndarray:
        s = x.argmax(-1)
        a = np.array([optimal_action(int(i)) for i in s])
        return np.where(s == wrong_at, HANDOVER, a) if wrong_at is not None else a

    return greedy


def test_imagined_success_counts_handover_ends_in_m():
    """C's greedy success inside an exact M: 1 for the optimal policy; for one that hands
    over too early in a state the human reaches now and then, the exact chance of ending
    on +5, within sampling error of 4,000 imagined episodes (the chain's chance has no
    step limit, so the test's M lets every episode end)."""
    initial = np.eye(N_STATES, dtype=np.float32)[list(INITIAL_STATES)]

    def run(greedy, episodes=4000):
        gen, rng = torch.Generator().manual_seed(0), np.random.default_rng(0)
        cfg = DreamConfig(max_steps=200)  # long enough that every episode ends
        return imagined_success(greedy, ExactModel(), initial, episodes, cfg, gen, rng)

    assert run(_greedy_on_states()) == 1.0
    wrong = STATE_NAMES.index("point1-empty")  # a start, and reached again after a put-back
    exact = np.mean([_success_from(s, wrong) for s in INITIAL_STATES])
    assert 0.3 < exact < 0.7  # the test means something: neither all nor none
    assert abs(run(_greedy_on_states(wrong)) - exact) < 0.03  # 4 sigma of 4,000 draws


def test_imagined_success_cuts_an_endless_episode_as_a_failure():
    """An episode M never ends is cut after `max_steps` and is no success."""
    calls = []

    class Endless:
        def step(self, z, a, temperature=1.0, generator=None) -> Step:
            calls.append(len(z))
            n = len(z)
            return Step(z.clone(), torch.full((n,), 5.0), torch.zeros(n, dtype=torch.bool))

    gen, rng = torch.Generator().manual_seed(0), np.random.default_rng(0)
    cfg = DreamConfig(max_steps=7)
    out = imagined_success(
        _greedy_on_states(), Endless(), np.eye(3, dtype=np.float32), 50, cfg, gen, rng
    )
    assert out == 0.0 and calls == [50] * 7


def test_learn_best_trains_each_seed_afresh_and_keeps_the_best_in_m(monkeypatch):
    """Restarts: each C is trained with torch seeded by its own seed (as a lone run of that
    seed would be), and the highest greedy success in M is kept, ties to the lower seed."""
    import wmhri.learn as learn_mod
    from wmhri.imagination import Curve

    in_model = {4: 0.5, 5: 0.9, 6: 0.9, 7: 0.2}
    draws = {}
    passed = ("v", "bank", "device", "model", "initial", "known")

    def fake_learn(s, v, bank, gen, device, model, initial, bar=None, known=None):
        assert s.restarts == 1 and bar == f"bar {s.seed - 4}" and gen.initial_seed() == s.seed
        assert (v, bank, device, model, initial, known) == passed  # each C sees the same M
        draws[s.seed] = torch.rand(1).item()  # what torch's seed gives this C first
        # the last 100 episodes: 80 (seed 5) or 70 successes, the last 20 of them failures
        curve = Curve(successes=[0] * 50 + [1] * (80 if s.seed == 5 else 70) + [0] * 20)
        return learn_mod.Learnt(None, curve, 10 * s.seed, None, in_model=in_model[s.seed])

    monkeypatch.setattr(learn_mod, "learn", fake_learn)
    s = learn_mod.Settings(source="dream", seed=4, restarts=4)
    v, bank, device, model, initial, known = passed
    bar = lambda k: f"bar {k}"  # noqa: E731
    run = learn_mod.learn_best(s, v, bank, device, model, initial, bar, known)
    for seed in in_model:
        torch.manual_seed(seed)
        assert draws[seed] == torch.rand(1).item()
    assert run.in_model == 0.9 and run.imagined == 50  # seed 5's run, not 6's
    summary = run.dream_summary()
    assert summary["kept_seed"] == 5 and summary["imagined_success"] == 0.9
    assert [r["seed"] for r in summary["restarts"]] == [4, 5, 6, 7]
    rates = [r["final_success_rate"] for r in summary["restarts"]]
    assert rates == pytest.approx([0.7, 0.8, 0.7, 0.7])
    assert summary["imagined_all_restarts"] == 40 + 50 + 60 + 70
