"""Mixed learning with a gate: imagined transitions M's members disagree on are not learnt."""

import dataclasses
from types import SimpleNamespace

import numpy as np
import pytest
import torch

from wmhri.controller import DQN, ControllerConfig
from wmhri.dyna import BAND_NAMES, DynaConfig, Gate, OnlineModel, imagine, train_in_env
from wmhri.ensemble import EnsembleStep
from wmhri.env import HRIPickPlaceEnv
from wmhri.known import KnownInputs
from wmhri.model import REWARDS, MDNConfig, Step
from wmhri.rollout import Observer, RecurrentObserver
from wmhri.task import N_ACTIONS, N_STATES
from wmhri.training import FitConfig

CFG = ControllerConfig(obs_dim=N_STATES, batch_size=16, learning_starts=1)


class DoubtsAction3:
    """A constructed ensemble: the members agree on every action but the last."""

    def __init__(self) -> None:
        self.steps = 0

    def step(self, z, a, temperature=1.0, generator=None):
        self.steps += 1
        doubt = (a == 3).float()
        return EnsembleStep(
            z.clone(),
            torch.ones(len(z)),
            torch.zeros(len(z), dtype=torch.bool),
            3 * doubt,
            0 * doubt,
        )


def _agent_with_data(seed: int = 0) -> DQN:
    agent = DQN(CFG, np.random.default_rng(seed))
    eye = np.eye(N_STATES, dtype=np.float32)
    agent.buffer.add(eye, np.zeros(N_STATES), np.zeros(N_STATES), eye, np.zeros(N_STATES))
    return agent


def test_the_gate_learns_only_what_the_members_agree_on():
    agent, model = _agent_with_data(), DoubtsAction3()
    learnt = []
    real_update = agent.update
    agent.update = lambda batch: learnt.append(batch.action.clone()) or real_update(batch)
    gate = Gate(latent=1.0, reward=1.0)
    dyna = DynaConfig(imagined_per_real=6, horizon=3)
    used = imagine(agent, model, dyna, epsilon=1.0, gate=gate)
    actions = torch.cat(learnt)
    assert len(actions) == used > 0 and not (actions == 3).any()  # the doubted rows dropped
    assert gate.bands.sum() == 16 * 6  # every imagined row is audited, learnt or not
    assert gate.bands[BAND_NAMES.index("2_to_4")] == 16 * 6 - used  # spread 3 = 3x threshold


def test_without_a_gate_every_imagined_row_is_learnt():
    agent, model = _agent_with_data(), DoubtsAction3()
    assert imagine(agent, model, DynaConfig(imagined_per_real=6), epsilon=1.0) == 16 * 6


def test_the_gate_threshold_is_the_quantile_of_the_disagreement_on_real_data():
    class Known:
        def step(self, z, a, temperature=1.0, generator=None):
            spread = z[:, 0]
            return EnsembleStep(z, spread, spread > 0, spread, 2 * spread)

    z = torch.arange(101, dtype=torch.float32)[:, None]
    gate = Gate.calibrated(Known(), z, torch.zeros(101, dtype=torch.long), 0.9)
    assert (gate.latent, gate.reward) == (90.0, 180.0)


@pytest.mark.parametrize("uncertainty", ["ensemble", "dropout"])
def test_a_gated_mixed_run_audits_every_imagined_transition(uncertainty):
    """A real ensemble (or MC-dropout) M grown online: the audit's bands add up to every
    imagined row, of which the learnt ones are those within the threshold."""
    agent = DQN(dataclasses.replace(CFG, batch_size=8), np.random.default_rng(0))
    gen = torch.Generator().manual_seed(0)
    cfg = MDNConfig(latent=N_STATES, components=2, hidden=8, ensemble=3, uncertainty=uncertainty)
    online = OnlineModel(cfg, FitConfig(2, 16, 1e-3), gen)
    dyna = DynaConfig(imagined_per_real=2, warmup_episodes=1, imagine_until=1.0, gate_quantile=0.8)
    curve, imagined, audit = train_in_env(
        agent, HRIPickPlaceEnv(obs_mode="state"), Observer(), 8, 0, online, dyna
    )
    steps = curve.real_steps
    assert audit.shape == (7, 1 + len(BAND_NAMES)) and audit[:, 0].tolist() == list(range(2, 9))
    tried = audit[:, 1:].sum()
    assert tried == 8 * 2 * (steps[-1] - steps[0])  # imagination from episode 2 on
    passed = audit[:, 1 : 1 + BAND_NAMES.index("0.5_to_1") + 1].sum()
    assert imagined == passed and 0 < imagined < tried


def test_a_saturated_disagreement_does_not_gate_out_rows_that_agree():
    """If M's heads agree almost exactly on its own data, the threshold is the floor, so
    rows that agree as well still pass (no ratio of two near-zeros decides)."""
    from wmhri.dyna import SPREAD_FLOOR

    class Agreeing:
        def step(self, z, a, temperature=1.0, generator=None):
            tiny = torch.full((len(z),), 1e-9)
            return EnsembleStep(z, tiny, tiny > 1, tiny, tiny)

    z = torch.zeros(10, 2)
    gate = Gate.calibrated(Agreeing(), z, torch.zeros(10, dtype=torch.long), 0.9)
    assert gate.latent == gate.reward == SPREAD_FLOOR
    assert gate.passes(Agreeing().step(z, None)).all()


def test_the_metrics_total_the_audit_per_band():
    from wmhri.learn import Learnt

    audit = np.array([[2, 1, 2, 3, 4, 5], [3, 10, 0, 0, 0, 1]])
    run = Learnt(agent=None, curve=None, imagined=0, online=None, audit=audit)
    assert run.audit_summary() == {
        "gate_bands": dict(zip(BAND_NAMES, [11, 2, 3, 4, 6], strict=True))
    }
    assert Learnt(agent=None, curve=None, imagined=0, online=None).audit_summary() == {}


def _learner(act_depth: int):
    """A mixed learner past its exploration, whose online M is the exact task."""
    from test_planning import ExactTask

    from wmhri.dyna import _EnvLearner
    from wmhri.imagination import Curve

    cfg = dataclasses.replace(CFG, epsilon_decay=1, epsilon_end=0.0)
    agent = DQN(cfg, np.random.default_rng(0))  # untrained: its greedy actions are arbitrary
    online = OnlineModel(MDNConfig(latent=N_STATES), FitConfig(1, 8, 1e-3), torch.Generator())
    online.model = ExactTask()
    dyna = DynaConfig(act_depth=act_depth, act_samples=4)
    learner = _EnvLearner(agent, online, dyna, 10, Curve(), None, 5, model_ready=True)
    return learner, agent


def test_planned_real_actions_follow_m_not_the_untrained_c():
    from wmhri.task import optimal_action

    eye = np.eye(N_STATES, dtype=np.float32)
    learner, agent = _learner(act_depth=1)
    assert [learner.choose(eye[s], s, 5) for s in range(N_STATES)] == [
        optimal_action(s) for s in range(N_STATES)
    ]
    learner, agent = _learner(act_depth=0)  # without planning: C's own greedy action
    assert [learner.choose(eye[s], s, 5) for s in range(N_STATES)] == [
        int(agent.greedy(eye[s])[0]) for s in range(N_STATES)
    ]
    assert [int(agent.greedy(eye[s])[0]) for s in range(N_STATES)] != [
        optimal_action(s) for s in range(N_STATES)
    ]


@pytest.mark.parametrize(
    "changes, uses_m",
    [
        ({"episodes": 9, "imagine_until": 0.6}, True),  # 5.4 > 5: imagines in episode 5
        ({"episodes": 8, "imagine_until": 0.6}, False),  # 4.8: never past the warm-up
        ({"episodes": 6, "imagine_until": 1.0}, True),
        ({"episodes": 5, "imagine_until": 1.0}, False),
        ({"episodes": 150, "imagined_per_real": 0}, False),  # imagines nothing a step
        ({"episodes": 20, "imagine_until": 0.0, "act_plan": 2}, True),  # plans in M
        ({"episodes": 5, "act_plan": 2}, False),
    ],
)
def test_mixed_settings_refused_exactly_when_m_is_never_used(changes, uses_m):
    """The rule agrees with _EnvLearner: M is first used after the warm-up episodes and
    imagination runs while episode < imagine_until * episodes."""
    from wmhri.errors import UsageError
    from wmhri.learn import Settings

    s = Settings(source="mixed", **changes)
    if uses_m:
        assert s.resolved().episodes == changes["episodes"]
    else:
        with pytest.raises(UsageError, match="would learn from real steps alone"):
            s.resolved()
    assert DynaConfig.warmup_episodes == 5  # the cases above are written for it


def test_a_pair_is_untried_until_a_nearby_real_latent_took_that_action():
    from wmhri.controller import ReplayBuffer
    from wmhri.dyna import untried
    from wmhri.known import KNOWN_RADIUS

    buffer = ReplayBuffer(100, 2)
    # a cluster at the origin where only action 0 was taken, one far off with 0..3
    here = np.zeros((3, 2), np.float32)
    there = np.full((4, 2), 10 * KNOWN_RADIUS, np.float32)
    for obs, acts in ((here, np.zeros(3)), (there, np.arange(4))):
        buffer.add(obs, acts, np.zeros(len(obs)), obs, np.zeros(len(obs)))
    r = 0.9 * KNOWN_RADIUS
    z = torch.tensor([[r, 0.0]] * 4 + [[1.1 * KNOWN_RADIUS, 0.0]])
    a = torch.tensor([0, 1, 2, 3, 0])
    # within the radius only action 0 is known; the far cluster's actions do not leak in,
    # and just outside the radius even action 0 is untried
    assert untried(buffer, z, a).tolist() == [False, True, True, True, True]


class MovesAway:
    """A constructed M: every action pays 1 and moves the latent far from any real one."""

    def step(self, z, a, temperature=1.0, generator=None):
        n = len(z)
        return EnsembleStep(
            z + 100.0, torch.ones(n), torch.zeros(n, dtype=torch.bool), *torch.zeros(2, n)
        )


def test_optimism_imagines_the_optimistic_reward_on_untried_pairs_and_ends_them():
    agent = _agent_with_data()  # the buffer took action 0 only, on the one-hot latents
    learnt = []
    real_update = agent.update
    agent.update = lambda batch: learnt.append(batch) or real_update(batch)
    dyna = DynaConfig(imagined_per_real=2, horizon=3, optimism=5.0)
    imagine(agent, MovesAway(), dyna, epsilon=1.0)
    first, second = learnt
    new = first.action != 0
    assert new.any() and (~new).any()
    assert (first.reward[new] == 5.0).all() and (first.done[new] == 1).all()  # R-MAX's pay
    assert (first.reward[~new] == 1.0).all() and (first.done[~new] == 0).all()  # M's step
    # an optimistic row ends: its next step restarts from a real latent; the others go on
    # from M's next latent, 100 away from every real one, where every action is untried
    real = second.obs.abs().max(1).values <= 1
    assert (real == new).all()
    assert (second.reward[~real] == 5.0).all()
    # where "state": at M's next latents, far from every real input, M's guess stands
    learnt.clear()
    at_known = DynaConfig(imagined_per_real=2, horizon=3, optimism=5.0, optimism_where="state")
    imagine(agent, MovesAway(), at_known, epsilon=1.0)
    first, second = learnt
    assert (first.reward[first.action != 0] == 5.0).all()  # at real latents: as before
    away = second.obs.abs().max(1).values > 1
    assert away.any() and (second.reward[away] == 1.0).all() and (second.done[away] == 0).all()
    off = DynaConfig(imagined_per_real=2, horizon=3)  # the default: M's guess everywhere
    learnt.clear()
    imagine(agent, MovesAway(), off, epsilon=1.0)
    assert (torch.cat([b.reward for b in learnt]) == 1.0).all()


def test_optimism_in_a_trained_m_counts_m_s_data_not_c_s_buffer():
    """Mixed in a trained M (`known` given): a pair is tried when M's data took it, whatever
    C's own buffer holds; C's buffer took action 0 only, M's data action 1 only."""
    agent = _agent_with_data()
    learnt = []
    real_update = agent.update
    agent.update = lambda batch: learnt.append(batch) or real_update(batch)
    eye = torch.eye(N_STATES)
    known = KnownInputs(eye, torch.ones(N_STATES, dtype=torch.int64))
    dyna = DynaConfig(imagined_per_real=1, optimism=-4.9, optimism_where="state")
    imagine(agent, MovesAway(), dyna, epsilon=1.0, known=known)
    (batch,) = learnt
    by_m = batch.action == 1
    assert by_m.any() and (~by_m).any()
    assert (batch.reward[by_m] == 1.0).all() and (batch.done[by_m] == 0).all()  # M's step
    assert (batch.reward[~by_m] == -4.9).all() and (batch.done[~by_m] == 1).all()


class SureOfAction0:
    """An M whose reward head, at a real latent (|z| <= 1), is sure of action 0's +1 and
    near even on the others: P(+1) 0.6 against P(-5) 0.4, so their likeliest class is +1
    but their mean is -1.4. Its next latent is 100 away, where every action is a sure -5."""

    def reward_probs(self, z, a, generator=None):
        probs = torch.zeros(len(a), len(REWARDS))
        real = (z.abs().max(1).values <= 1).float()
        sure = (a == 0).float()
        plus = real * (sure + (1 - sure) * 0.6)
        probs[:, REWARDS.tolist().index(1.0)] = plus
        probs[:, REWARDS.tolist().index(-5.0)] = 1 - plus
        return probs

    def step(self, z, a, temperature=1.0, generator=None):
        r = REWARDS[self.reward_probs(z, a).argmax(-1)]
        return Step(z + 100, r, torch.zeros(len(z), dtype=torch.bool))


@pytest.mark.parametrize("reward", ["class", "expected"])
def test_mixed_imagination_pays_the_class_or_ms_expected_reward(reward):
    agent, learnt = _agent_with_data(), []
    real_update = agent.update
    agent.update = lambda batch: learnt.append(batch) or real_update(batch)
    imagine(agent, SureOfAction0(), DynaConfig(imagined_per_real=3, reward=reward), epsilon=1.0)
    first = learnt[0]  # from real latents; the two steps after it start 100 away
    a, r = first.action, first.reward
    assert len(learnt) == 3 and (a == 0).any() and (a != 0).any()
    assert (r[a == 0] == 1.0).all()
    other = 1.0 if reward == "class" else 0.6 * 1.0 - 0.4 * 5.0
    assert torch.allclose(r[a != 0], torch.tensor(other))
    assert all((b.reward == -5.0).all() for b in learnt[1:])  # read where each step starts


def test_mixed_imagined_reward_must_be_a_known_kind():
    with pytest.raises(ValueError, match="reward must be one of class, expected"):
        DynaConfig(reward="mean")


@pytest.mark.parametrize("uncertainty", ["ensemble", "dropout"])
def test_a_capped_refit_takes_at_most_its_minibatches_however_much_data(uncertainty):
    """`max_steps` (train-controller --model-refit-steps) bounds every refit of the online
    M: its loss curve gains at most as many epochs as the cap needs, and the data's size
    no longer sets a refit's cost."""
    gen = torch.Generator().manual_seed(0)
    cfg = MDNConfig(latent=2, components=2, hidden=8, ensemble=3, uncertainty=uncertainty)
    online = OnlineModel(cfg, FitConfig(10, 16, 1e-3, max_steps=3), gen)
    calls = []
    loss = online.model.forward  # count the training minibatches through the forward pass
    online.model.forward = lambda *a, **k: calls.append(online.model.training) or loss(*a, **k)
    rng = np.random.default_rng(0)
    for n in (20, 200):  # one refit on 20 transitions, then on 220
        for _ in range(n):
            z = rng.normal(size=2).astype(np.float32)
            online.add(z, np.zeros(2, np.float32), int(rng.integers(4)), -5.0, z, True)
        calls.clear()
        online.train()
        assert sum(calls) == 3  # three training minibatches, at 20 rows as at 220
    assert len(online.loss_curve) == 2 + 1  # 20 rows: 2 epochs (2 + 1 steps); 220: 1 epoch


def _explorer(explore: str, seed: int = 0):
    """A real-source learner (no M) that explores on every step (epsilon stays near 1)."""
    from wmhri.dyna import _EnvLearner
    from wmhri.imagination import Curve

    cfg = dataclasses.replace(CFG, epsilon_decay=10**9, learning_starts=10**9)
    agent = DQN(cfg, np.random.default_rng(seed))
    return _EnvLearner(agent, None, None, 10, Curve(), None, 5, explore=explore), agent


def test_untried_exploration_picks_only_actions_not_taken_near_the_input():
    """At an input where actions 0 and 1 were taken, untried exploration draws 2 or 3 (both);
    once all four were taken nearby it acts greedily; far from every known input, any
    action. Uniform exploration keeps drawing all four."""
    from wmhri.known import KNOWN_RADIUS

    eye = np.eye(N_STATES, dtype=np.float32)
    learner, agent = _explorer("untried")
    near = eye[0] + 0.5 * KNOWN_RADIUS / N_STATES
    for a in (0, 1):
        agent.buffer.add(eye[0], np.array([a]), np.zeros(1), eye[0], np.zeros(1))
    assert {learner.choose(near, 0, 0) for _ in range(60)} == {2, 3}
    assert {learner.choose(eye[5], 5, 0) for _ in range(80)} == {0, 1, 2, 3}
    for a in (2, 3):
        agent.buffer.add(eye[0], np.array([a]), np.zeros(1), eye[0], np.zeros(1))
    assert {learner.choose(eye[0], 0, 0) for _ in range(20)} == {int(agent.greedy(eye[0])[0])}
    uniform, other = _explorer("uniform")
    for a in (0, 1, 2, 3):
        other.buffer.add(eye[0], np.array([a]), np.zeros(1), eye[0], np.zeros(1))
    assert {uniform.choose(eye[0], 0, 0) for _ in range(80)} == {0, 1, 2, 3}


def test_untried_exploration_never_pays_twice_for_a_failure_in_a_state():
    """In the env, exploring on every step: with untried exploration no action is taken
    again in a state while another is still untried there (the greedy action comes only
    once all four were), which uniform exploration does within the same episodes."""
    retried = {}
    for explore in ("untried", "uniform"):
        agent = DQN(dataclasses.replace(CFG, epsilon_decay=10**9), np.random.default_rng(0))
        train_in_env(agent, HRIPickPlaceEnv(obs_mode="state"), Observer(), 200, 0,
                     explore=explore)  # fmt: skip
        n, tried, retried[explore] = len(agent.buffer), {}, 0
        states, actions = agent.buffer.obs[:n].argmax(1), agent.buffer.action[:n]
        for state, action in zip(states, actions, strict=True):
            seen = tried.setdefault(int(state), set())
            retried[explore] += int(action) in seen and len(seen) < N_ACTIONS
            seen.add(int(action))
        assert sum(len(t) == N_ACTIONS for t in tried.values()) >= 3  # states fully tried
    assert retried["untried"] == 0 and retried["uniform"] > 10


def test_a_real_step_stores_its_inputs_posterior_sd_only_for_input_noise():
    """The env learner keeps each stored input's sd as the observer gives it (V's posterior),
    for input_noise's draws; without noise it stores none, so the run is as before."""
    observer = Observer()
    observer.input_sd = lambda logvar: np.full(N_STATES, 0.3, np.float32)
    for noise in (0.0, 0.5):
        agent = DQN(dataclasses.replace(CFG, input_noise=noise), np.random.default_rng(0))
        train_in_env(agent, HRIPickPlaceEnv(obs_mode="state"), observer, 20, 0)
        n = len(agent.buffer)
        assert n > 20 and np.all(agent.buffer.obs_sd[:n] == (0.3 if noise else 0.0))


def test_the_recurrent_observer_draws_no_noise_on_ms_state():
    """[z, h]: z's sd is V's exp(logvar / 2), h's is 0 (M's state is no draw of V's); a
    one-hot state has none."""
    base = Observer()
    base.vae, base.dim = object(), 2  # a V's latent of 2, as far as input_sd reads it
    model = SimpleNamespace(memory=3, initial_state=lambda n: torch.zeros(n, 3))
    rec = RecurrentObserver(base, model)
    sd = rec.input_sd(np.array([np.log(0.25), 0.0, 0.0, 0.0, 0.0], np.float32))
    assert np.allclose(sd, [0.5, 1.0, 0.0, 0.0, 0.0])
    assert np.all(Observer().input_sd(np.zeros(N_STATES)) == 0.0)


def test_avoid_never_greedily_repeats_a_failure_near_the_input():
    """With avoid, a greedy step whose action failed (-5) within KNOWN_RADIUS of the input
    takes C's best other action; an action that failed far away, or one that paid, is
    still taken; where all four failed nearby, C's greedy action. Untried takes the failed
    greedy action again."""
    from wmhri.dyna import failed_actions
    from wmhri.known import KNOWN_RADIUS
    from wmhri.task import REWARD_PICK, REWARD_WRONG

    eye = np.eye(N_STATES, dtype=np.float32)
    torch.manual_seed(0)  # C's weights, and so its ranking of the actions
    learner, agent = _explorer("avoid")
    agent.epsilon = lambda ep: 0.0  # greedy steps only
    near = eye[0] + 0.5 * KNOWN_RADIUS / N_STATES
    q = agent.q(torch.from_numpy(near[None]))[0].detach().numpy()  # C's ranking where it acts
    best, second = np.argsort(-q)[:2]

    def add(x, a, r):
        agent.buffer.add(x, np.array([a]), np.array([r]), x, np.array([float(r == -5)]))

    add(eye[3], best, REWARD_WRONG)  # a failure at another state
    add(eye[0], best, REWARD_PICK)  # a success here
    assert learner.choose(near, 0, 0) == best
    add(eye[0], best, REWARD_WRONG)
    assert failed_actions(agent.buffer, near).tolist() == [best]
    assert learner.choose(near, 0, 0) == second
    plain, plain_agent = _explorer("untried")
    plain_agent.q.load_state_dict(agent.q.state_dict())
    plain_agent.epsilon = lambda ep: 0.0
    plain_agent.buffer = agent.buffer
    assert plain.choose(near, 0, 0) == best
    for a in range(N_ACTIONS):
        add(eye[0], a, REWARD_WRONG)
    assert learner.choose(near, 0, 0) == best  # every action failed here: C's own choice


def test_avoid_never_fails_twice_with_a_pair_in_a_state():
    """In the env, with exact state inputs and greedy C (epsilon 0 from the start): avoid
    never fails again with a (state, action) it failed with while another action had not
    failed there; untried, whose greedy C learns slowly, does."""
    repeats = {}
    for explore in ("avoid", "untried"):
        cfg = dataclasses.replace(CFG, epsilon_decay=1, epsilon_end=0.0)
        agent = DQN(cfg, np.random.default_rng(0))
        train_in_env(agent, HRIPickPlaceEnv(obs_mode="state"), Observer(), 60, 0,
                     explore=explore)  # fmt: skip
        n, failed, repeats[explore] = len(agent.buffer), {}, 0
        states, actions = agent.buffer.obs[:n].argmax(1), agent.buffer.action[:n]
        for state, action, r in zip(states, actions, agent.buffer.reward[:n], strict=True):
            bad = failed.setdefault(int(state), set())
            repeats[explore] += int(action) in bad and len(bad) < N_ACTIONS
            if r == -5:
                bad.add(int(action))
    assert repeats["avoid"] == 0 and repeats["untried"] > 0


def _near_state_0(explore: str):
    """An exploring learner (`_explorer`), the one-hot state inputs, an input within
    KNOWN_RADIUS of state 0's, C's actions there best first, and `add(x, a, r)`, which
    stores a real step in C's replay (a -5 ends the episode)."""
    from wmhri.known import KNOWN_RADIUS

    eye = np.eye(N_STATES, dtype=np.float32)
    torch.manual_seed(0)
    learner, agent = _explorer(explore)  # epsilon stays near 1: every step would explore
    near = eye[0] + 0.5 * KNOWN_RADIUS / N_STATES
    q = agent.q(torch.from_numpy(near[None]))[0].detach().numpy()
    ranked = [int(a) for a in np.argsort(-q)]  # C's actions at `near`, best first

    def add(x, a, r):
        agent.buffer.add(x, np.array([a]), np.array([r]), x, np.array([float(r == -5)]))

    return learner, agent, eye, near, ranked, add


def test_settle_takes_an_action_that_paid_near_the_input_without_exploring():
    """With settle, an action that paid (did not fail) within KNOWN_RADIUS of the input
    and never failed there is taken on every step, even at epsilon 1 and against C's
    greedy choice; of two such actions, C's better; one that paid far away, or paid and
    also failed nearby, is not settled on (the step explores or avoids as `avoid` would)."""
    from wmhri.dyna import paid_actions
    from wmhri.task import REWARD_PICK, REWARD_PLACE, REWARD_WRONG

    learner, agent, eye, near, ranked, add = _near_state_0("settle")

    add(eye[4], ranked[3], REWARD_PICK)  # paid at another state: explore here as avoid
    assert {learner.choose(near, 0, 0) for _ in range(60)} == set(range(N_ACTIONS))
    add(eye[0], ranked[3], REWARD_PLACE)  # C's worst action paid here (a put-back's 0)
    assert paid_actions(agent.buffer, near).tolist() == [ranked[3]]
    assert {learner.choose(near, 0, 0) for _ in range(60)} == {ranked[3]}
    add(eye[0], ranked[2], REWARD_PICK)  # two paid here: C's better of them
    assert {learner.choose(near, 0, 0) for _ in range(30)} == {ranked[2]}
    add(eye[0], ranked[2], REWARD_WRONG)  # ranked[2] also failed here: not settled on
    add(eye[0], ranked[3], REWARD_WRONG)
    assert paid_actions(agent.buffer, near).tolist() == []
    avoid, other = _explorer("avoid")
    other.q.load_state_dict(agent.q.state_dict())
    other.buffer = agent.buffer
    picks = {learner.choose(near, 0, 0) for _ in range(60)}
    assert picks == {avoid.choose(near, 0, 0) for _ in range(60)} == {ranked[0], ranked[1]}


def _late_failures(explore: str) -> int:
    """Failures, in 60 real episodes with exact state inputs, in a state where an action had
    already paid."""
    agent = DQN(CFG, np.random.default_rng(1))
    train_in_env(agent, HRIPickPlaceEnv(obs_mode="state"), Observer(), 60, 0, explore=explore)
    n, paid, late = len(agent.buffer), set(), 0
    for state, r in zip(agent.buffer.obs[:n].argmax(1), agent.buffer.reward[:n], strict=True):
        late += int(state) in paid and r == -5
        if r != -5:
            paid.add(int(state))
    return late


def test_settle_never_fails_in_a_state_where_an_action_already_paid():
    """In the env, with exact state inputs: once an action paid in a state, settle never
    fails there again (it explores only where nothing has paid yet); avoid, whose random
    steps go on trying the untried actions of a solved state, does."""
    assert _late_failures("settle") == 0 and _late_failures("avoid") > 0


def test_unsolved_explores_only_where_nothing_paid_and_acts_as_c_elsewhere():
    """With unsolved, where an action paid near the input (and never failed there) even a
    step at epsilon 1 is C's greedy one, not the paid action settle would take, and a
    greedy action that failed nearby is still skipped; where nothing paid nearby (only
    elsewhere, or paid and failed) it explores as avoid does."""
    from wmhri.task import REWARD_PICK, REWARD_WRONG

    learner, agent, eye, near, ranked, add = _near_state_0("unsolved")

    add(eye[4], ranked[3], REWARD_PICK)  # paid at another state: explore here
    assert {learner.choose(near, 0, 0) for _ in range(60)} == set(range(N_ACTIONS))
    add(eye[0], ranked[3], REWARD_PICK)  # C's worst action paid here: C's greedy, no exploring
    assert {learner.choose(near, 0, 0) for _ in range(60)} == {ranked[0]}
    add(eye[0], ranked[0], REWARD_WRONG)  # C's greedy failed here: avoid's check skips it
    assert {learner.choose(near, 0, 0) for _ in range(60)} == {ranked[1]}
    add(eye[0], ranked[3], REWARD_WRONG)  # the paid action failed too: explore again
    assert {learner.choose(near, 0, 0) for _ in range(60)} == {ranked[1], ranked[2]}


def test_unsolved_fails_less_than_avoid_in_states_where_an_action_already_paid():
    """In the env, with exact state inputs: unsolved's late failures (in a state where an
    action had paid) are only C's greedy mistakes, fewer than avoid's, whose random steps
    also try the solved states' untried actions."""
    assert _late_failures("unsolved") < _late_failures("avoid")


def test_explore_must_be_a_known_kind_and_is_for_the_sources_with_real_steps():
    from wmhri.errors import UsageError
    from wmhri.learn import Settings, from_params

    agent = DQN(CFG, np.random.default_rng(0))
    with pytest.raises(ValueError, match="explore must be one of"):
        train_in_env(agent, HRIPickPlaceEnv(obs_mode="state"), Observer(), 1, 0, explore="ucb")
    with pytest.raises(UsageError, match="--explore applies to the sources with real steps"):
        Settings(source="dream", explore="untried").resolved()
    defaults = {"real": "unsolved", "mixed": "avoid", "baseline": "avoid"}
    for source, explore in defaults.items():  # the default, and uniform when asked
        assert Settings(source=source).resolved().explore == explore
        assert Settings(source=source, explore="uniform").resolved().explore == "uniform"
    assert Settings(source="dream").resolved().explore == "uniform"
    params = {"controller": {"sources": {"dream": {}, "real": {"explore": "untried"}}}}
    assert "explore" not in from_params(params, "dream")  # each real-step source's own
    assert from_params(params, "real")["explore"] == "untried"


def test_untried_actions_agree_with_the_untried_pair_rule():
    """The explorer's one-pass check names exactly the actions `untried` (the pessimism's
    pair rule, the same radius) calls untried at that input."""
    from wmhri.controller import ReplayBuffer
    from wmhri.dyna import untried, untried_actions

    g = np.random.default_rng(3)
    buffer = ReplayBuffer(500, 3)
    obs = g.normal(size=(300, 3)).astype(np.float32)
    buffer.add(obs, g.integers(0, 4, 300), np.zeros(300), obs, np.zeros(300))
    probes = g.normal(scale=1.5, size=(40, 3)).astype(np.float32)
    sizes = set()
    for x in probes:
        z = torch.from_numpy(np.repeat(x[None], N_ACTIONS, 0))
        want = untried(buffer, z, torch.arange(N_ACTIONS)).nonzero().squeeze(1).tolist()
        assert untried_actions(buffer, x).tolist() == want
        sizes.add(len(want))
    assert {0, N_ACTIONS} < sizes  # inputs with every action tried, none, and some


def test_the_explorers_replay_scans_equal_a_full_comparison_of_every_row():
    """failed_actions (failed steps only) and untried_actions (blocks, early stop, a screen
    on the first columns) name exactly what comparing x with every stored input does, on
    narrow and wide inputs, at rows exactly on the radius, and past a ring buffer's wrap."""
    from bench.explore import one_pass as reference  # the checks as they were
    from wmhri.controller import ReplayBuffer
    from wmhri.dyna import failed_actions, untried_actions
    from wmhri.known import KNOWN_RADIUS
    from wmhri.task import REWARD_WRONG

    g = np.random.default_rng(7)
    kinds = set()
    for dim in (4, 36):
        buffer = ReplayBuffer(900, dim)
        centres = g.normal(scale=2.0, size=(6, dim)).astype(np.float32)
        for _ in range(3):  # 1,200 rows into 900: the ring wraps
            which = g.integers(0, 6, 400)
            scale = 0.6 / np.sqrt(dim)  # half the rows of a centre within the radius
            obs = (centres[which] + g.normal(scale=scale, size=(400, dim))).astype(np.float32)
            reward = np.where(g.random(400) < 0.3, REWARD_WRONG, 1.0)
            buffer.add(obs, g.integers(0, 4, 400), reward, obs, np.zeros(400))
        on_radius = np.zeros(dim, np.float32)
        on_radius[0] = KNOWN_RADIUS  # a row at distance exactly 1 from x = buffer.obs[0]
        buffer.obs[1] = buffer.obs[0] + on_radius
        probes = list(centres) + list(buffer.obs[:40]) + [centres[0] + 5.0]
        for x in probes:
            want_failed, want_untried = reference(buffer, x)
            for block in (7, 64, 16384):
                assert untried_actions(buffer, x, block).tolist() == want_untried
            assert failed_actions(buffer, x).tolist() == want_failed
            kinds.add((len(want_failed) > 0, len(want_untried)))
    assert {0, N_ACTIONS} <= {k for _, k in kinds} and {True, False} <= {f for f, _ in kinds}
