import numpy as np
import pytest
import torch

from bench.planning import EveryCopy
from wmhri.controller import ControllerConfig, QNet
from wmhri.dropout import DropoutWorldModel
from wmhri.ensemble import EnsembleWorldModel
from wmhri.env import HRIPickPlaceEnv
from wmhri.evaluation import evaluate_policy
from wmhri.model import MDNConfig, Step, WorldModel, build_world_model
from wmhri.planning import PlanConfig, expected_reward, expectimax_values, planning_policy
from wmhri.rnn import RecurrentWorldModel, RNNConfig, WithState, build_recurrent
from wmhri.rollout import Observer
from wmhri.task import (
    N_STATES,
    REWARD_VALUES,
    TaskConfig,
    optimal_action,
    outcome,
    transition_table,
)


class ExactTask:
    """The pickplace task over one-hot state latents, behind M's `step` interface."""

    def __init__(self) -> None:
        self.table = torch.from_numpy(transition_table(TaskConfig())).float()
        out = [[outcome(s, a, TaskConfig()) for a in range(4)] for s in range(N_STATES)]
        self.reward = torch.tensor([[o.reward for o in row] for row in out])
        self.done = torch.tensor([[o.terminated for o in row] for row in out])

    def step(self, z, a, temperature=1.0, generator=None) -> Step:
        s = z.argmax(-1)
        probs = self.table[s, a]
        probs[probs.sum(-1) == 0] = 1.0  # an ended branch: any next state, masked out
        nxt = torch.multinomial(probs, 1, generator=generator).squeeze(-1)
        onehot = torch.nn.functional.one_hot(nxt, N_STATES).float()
        return Step(onehot, self.reward[s, a], self.done[s, a])


def exact_values(state: int, depth: int, leaf: np.ndarray, gamma: float) -> list[float]:
    """Expectimax over the task's true next-state probabilities; leaf (12, 4) Q-values."""
    values = []
    for a in range(4):
        o = outcome(state, a, TaskConfig())
        nxt = sum(
            p * (leaf[s].max() if depth == 1 else max(exact_values(s, depth - 1, leaf, gamma)))
            for s, p in o.next_distribution.items()  # empty when the action ends the task
        )
        values.append(o.reward + gamma * nxt)
    return values


@pytest.mark.parametrize("depth", [1, 2])
def test_planner_in_the_exact_task_acts_optimally_in_every_state(depth):
    # Depth 1 already suffices here: every wrong action pays -5 and ends the episode, and
    # every right one pays 0, 1 or 5, so the immediate reward alone ranks the right action
    # first in all 12 states. What needs the lookahead is in the toy tests below.
    act = planning_policy(ExactTask(), None, PlanConfig(depth=depth, samples=16), _gen(0))
    eye = np.eye(N_STATES, dtype=np.float32)
    assert [act(eye[s]) for s in range(N_STATES)] == [optimal_action(s) for s in range(N_STATES)]


def test_planning_policy_is_an_evaluation_policy_that_solves_the_task():
    act = planning_policy(ExactTask(), None, PlanConfig(depth=2, samples=4), _gen(0))
    result = evaluate_policy(act, HRIPickPlaceEnv(obs_mode="state"), Observer(), 1, 20, seed=0)
    assert result["success_rate"] == 1.0


@pytest.mark.parametrize(("depth", "samples", "tol"), [(1, 4000, 0.15), (2, 64, 0.6)])
def test_sampled_values_match_the_exact_expectimax_of_the_task(depth, samples, tol):
    # Means over K samples, not a max or a sum: a pick branches three ways (a handover
    # request with probability 1/3), and the leaves differ between those next states.
    # Over seeds 0-9 the worst error was 0.08 (depth 1) and 0.40 (depth 2); a max over
    # the samples errs by 2.8 and 2.6.
    leaf = np.random.default_rng(0).normal(0.0, 3.0, (N_STATES, 4)).astype(np.float32)
    q = lambda z: z @ torch.from_numpy(leaf)  # noqa: E731
    cfg = PlanConfig(depth=depth, samples=samples)
    got = expectimax_values(ExactTask(), torch.eye(N_STATES), q, cfg, _gen(1))
    want = [exact_values(s, depth, leaf, cfg.gamma) for s in range(N_STATES)]
    assert np.abs(got.numpy() - np.array(want)).max() < tol


# A deterministic toy with 2-d latents: four states coded as bits, s = x + 2y.
CODES = torch.tensor([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
NEXT = torch.tensor([[0, 1, 2, 3], [1, 1, 1, 1], [2, 2, 2, 2], [3, 3, 3, 3]])
REWARD = torch.tensor([[1.0, 0.0, -1.0, 0.0], [10.0, 0, 0, 0], [0.0] * 4, [100.0] * 4])
DONE = torch.tensor(
    [[True, False, False, True], [True, False, False, False], [False] * 4, [False] * 4]
)
LEAF = torch.tensor([[2.0, 0, 0, 0], [8.0, 0, 0, 0], [4.0, 0, 0, 0], [1000.0, 0, 0, 0]])


class Chain:
    """s0: a0 pays 1 and ends; a1 leads to s1, whose a0 pays 10 and ends; a2 pays -1 into
    s2; a3 ends, paying 0, in s3, whose leaf and rewards are huge: only a planner that
    bootstraps through a terminal transition would value it."""

    def step(self, z, a, temperature=1.0, generator=None) -> Step:
        s = (z[:, 0] + 2 * z[:, 1]).round().long()
        return Step(CODES[NEXT[s, a]], REWARD[s, a], DONE[s, a])


def chain_q(z: torch.Tensor) -> torch.Tensor:
    return LEAF[(z[:, 0] + 2 * z[:, 1]).round().long()]  # (B, 4)


@pytest.mark.parametrize(
    ("depth", "q", "want"),
    [
        # r + 0.5 V_leaf(s'): a0 and a3 end (bootstrapping would give 2 and 500); gamma
        # twice would make a1 2, no gamma 8.
        (1, chain_q, [[1, 4, 1, 0], [10, 4, 4, 4], [2, 2, 2, 2]]),
        # V1(s1) = max(10, 0 + 0.5 * 8) = 10, V1(s2) = 0 + 0.5 * 4 = 2.
        (2, chain_q, [[1, 5, 0, 0], [10, 5, 5, 5], [1, 1, 1, 1]]),
        (1, None, [[1, 0, -1, 0], [10, 0, 0, 0], [0, 0, 0, 0]]),
        (2, None, [[1, 5, -1, 0], [10, 5, 5, 5], [0, 0, 0, 0]]),
    ],
)
def test_values_of_a_deterministic_toy_match_a_hand_computation(depth, q, want):
    cfg = PlanConfig(depth=depth, samples=3, gamma=0.5)
    got = expectimax_values(Chain(), CODES[:3], q, cfg, _gen(0))
    assert torch.allclose(got, torch.tensor(want, dtype=torch.float32))


def test_the_lookahead_or_the_leaf_values_change_the_decision():
    # At s0 the immediate reward favours a0 (1, then the end); a1 pays only through what
    # follows: two steps of M see it (0 + 0.5 * 10), one step needs C's leaf (0 + 0.5 * 8).
    s0 = CODES[0].numpy()

    def act(depth, q):
        return planning_policy(Chain(), q, PlanConfig(depth=depth, samples=1, gamma=0.5))(s0)

    assert (act(1, None), act(2, None), act(1, chain_q)) == (0, 1, 1)


class Linear:
    """A deterministic toy with continuous 2-d latents: z' = tanh(z W_a + b_a)."""

    def __init__(self) -> None:
        g = _gen(3)
        self.w, self.b = torch.randn(4, 2, 2, generator=g), torch.randn(4, 2, generator=g)
        self.c = torch.randn(4, 2, generator=g)
        self.calls: list[tuple[int, float]] = []  # (rows, temperature) of each step

    def step(self, z, a, temperature=1.0, generator=None) -> Step:
        self.calls.append((len(z), temperature))
        nxt = torch.tanh(torch.einsum("bd,bde->be", z, self.w[a]) + self.b[a])
        return Step(nxt, (z * self.c[a]).sum(-1), z[:, 0] + 0.4 * a > 0.6)


def reference_values(model, z, q, depth, samples, gamma) -> list[float]:
    """Q_plan(z, .) by plain recursion, one action and one sample at a time; z (D,)."""
    values = []
    for a in range(4):
        total = 0.0
        for _ in range(samples):
            out = model.step(z[None], torch.tensor([a]))
            if bool(out.done):
                later = 0.0
            elif depth == 1:
                later = float(q(out.z).max())
            else:
                later = max(reference_values(model, out.z[0], q, depth - 1, samples, gamma))
            total += float(out.reward) + gamma * later
        values.append(total / samples)
    return values


@pytest.mark.parametrize("depth", [1, 2, 3])
def test_batched_values_equal_a_naive_recursion_with_one_step_per_level(depth):
    torch.manual_seed(0)
    q = QNet(ControllerConfig(obs_dim=2))
    model, z = Linear(), torch.rand(4, 2, generator=_gen(4)) * 2 - 1  # (N, D)
    dones = model.step(z.repeat(4, 1), torch.arange(4).repeat_interleave(4)).done
    assert 0 < int(dones.sum()) < len(dones)  # both kinds of transition at the root
    cfg = PlanConfig(depth=depth, samples=2, gamma=0.8, temperature=0.7)
    model.calls.clear()
    got = expectimax_values(model, z, q, cfg, _gen(0))
    assert model.calls == [(4 * 8**level, 0.7) for level in range(1, depth + 1)]
    with torch.no_grad():
        want = [reference_values(model, x, q, depth, 2, 0.8) for x in z]
    assert torch.allclose(got, torch.tensor(want), atol=1e-5)


class ActionReward:
    """Every action ends at once, paying its entry of `reward`."""

    def __init__(self, reward: list[float]) -> None:
        self.reward = torch.tensor(reward)

    def step(self, z, a, temperature=1.0, generator=None) -> Step:
        return Step(z, self.reward[a], torch.ones(len(z), dtype=torch.bool))


@pytest.mark.parametrize(
    ("reward", "action"), [([0, 1, 1, 0], 1), ([0, 0, 0, 0], 0), ([0, 0, 0, 2], 3)]
)
def test_planning_policy_breaks_ties_to_the_lowest_action(reward, action):
    act = planning_policy(ActionReward(reward), None, PlanConfig(depth=1, samples=2))
    assert act(np.zeros(2, np.float32)) == action


def test_values_with_a_real_world_model_are_finite_and_seeded():
    torch.manual_seed(0)
    model = WorldModel(MDNConfig(latent=4, components=4, hidden=16))
    q = QNet(ControllerConfig(obs_dim=4))
    z, cfg = torch.randn(3, 4, generator=_gen(5)), PlanConfig(depth=2, samples=4)
    first = expectimax_values(model, z, q, cfg, _gen(1))
    assert first.shape == (3, 4) and first.dtype == torch.float32
    assert torch.isfinite(first).all()
    assert torch.equal(first, expectimax_values(model, z, q, cfg, _gen(1)))
    assert not torch.equal(first, expectimax_values(model, z, q, cfg, _gen(2)))  # M samples
    act = planning_policy(model, q, cfg, _gen(1))
    assert act(z[0].numpy()) == int(expectimax_values(model, z[:1], q, cfg, _gen(1)).argmax())


@pytest.mark.parametrize("bad", [{"depth": 0}, {"samples": 0}])
def test_plan_config_refuses_an_empty_tree(bad):
    with pytest.raises(ValueError, match="must be >= 1"):
        PlanConfig(**bad)


class Odds:
    """Every action ends at once; M's likeliest reward class is +5 for actions 0 and 1, at
    0.6 and 0.99, and -5 for 2 and 3: the sequence task's tie between two handover orders
    (README: "Who loses the order")."""

    probs = torch.tensor(  # P(-5, 0, +1, +5) per action
        [[0.4, 0.0, 0.0, 0.6], [0.01, 0.0, 0.0, 0.99], [0.9, 0.1, 0.0, 0.0], [1.0, 0, 0, 0]]
    )

    def step(self, z, a, temperature=1.0, generator=None) -> Step:
        reward = torch.tensor(REWARD_VALUES, dtype=torch.float32)[self.probs[a].argmax(-1)]
        return Step(z, reward, torch.ones(len(z), dtype=torch.bool))

    def reward_probs(self, z, a, generator=None):
        return self.probs[a]


def test_expected_reward_breaks_the_tie_that_the_likeliest_class_leaves():
    z = np.zeros(2, np.float32)
    by_class = expectimax_values(Odds(), torch.zeros(1, 2), None, PlanConfig(depth=1))
    assert by_class.tolist() == [[5.0, 5.0, -5.0, -5.0]]
    assert planning_policy(Odds(), None, PlanConfig(depth=1))(z) == 0  # the tie, to 0
    cfg = PlanConfig(depth=1, reward="expected")
    got = expectimax_values(Odds(), torch.zeros(1, 2), None, cfg)
    assert torch.allclose(got, torch.tensor([[1.0, 4.9, -4.5, -5.0]]))  # sum_c p_c r_c
    assert planning_policy(Odds(), None, cfg)(z) == 1


@pytest.mark.parametrize("members", [1, 3])
def test_expected_reward_of_a_real_world_model_is_its_heads_mean(members):
    torch.manual_seed(0)
    cfg = MDNConfig(latent=4, components=4, hidden=16, ensemble=members)
    model = WorldModel(cfg) if members == 1 else EnsembleWorldModel(cfg)
    z, a = torch.randn(5, 4, generator=_gen(6)), torch.tensor([0, 1, 2, 3, 1])
    logits = model.heads(z, a)[0] if members == 1 else model.raw(model._input(z, a))[1]
    probs = logits.softmax(-1) if members == 1 else logits.softmax(-1).mean(0)
    want = probs @ torch.tensor(REWARD_VALUES, dtype=torch.float32)
    assert torch.allclose(expected_reward(model, z, a), want, atol=1e-6)
    plan = PlanConfig(depth=1, samples=1, gamma=0.5, reward="expected")
    q_plan = expectimax_values(model, z[:1], None, plan, _gen(1))  # no leaves: r alone
    assert torch.allclose(q_plan[0], expected_reward(model, z[:1].repeat(4, 1), torch.arange(4)))


def test_expected_reward_of_an_rnn_m_reads_h():
    torch.manual_seed(0)
    model = RecurrentWorldModel(RNNConfig(latent=4, components=4, hidden=16, state=8))
    dyn = WithState(model)
    x, a = torch.randn(3, 12, generator=_gen(7)), torch.tensor([0, 2, 3])
    want = model.reward_probs(x[:, :4], a, x[:, 4:]) @ torch.tensor(REWARD_VALUES).float()
    assert torch.allclose(expected_reward(dyn, x, a), want)
    other = x.clone()
    other[:, 4:] = torch.randn(3, 8, generator=_gen(8))
    assert not torch.allclose(expected_reward(dyn, other, a), want)  # h matters


def test_expected_reward_needs_the_models_probabilities():
    with pytest.raises(ValueError, match="no reward probabilities"):
        expectimax_values(Linear(), torch.zeros(1, 2), None, PlanConfig(depth=1, reward="expected"))


@pytest.mark.parametrize(
    ("bad", "match"),
    [
        ({"reward": "mean"}, "reward must be one of class, expected"),
        ({"temperature": 0}, "> 0"),
        ({"temperature": float("nan")}, "finite"),
    ],
)
def test_plan_config_refuses_an_unknown_reward_or_a_zero_temperature(bad, match):
    with pytest.raises(ValueError, match=match):
        PlanConfig(**bad)


def _gen(seed: int) -> torch.Generator:
    return torch.Generator().manual_seed(seed)


def _assert_same_step(fast, plain) -> None:
    """step_samples against step of the repeated rows: the same draws, so the same rewards
    and ends exactly, and the same next latents and spreads to float rounding (bit for bit
    on the Intel CPUs of sessions 27-29; on an AMD EPYC the matmuls of the distinct rows
    and of the repeated ones round differently in the last bit, up to 2e-7 here)."""
    for name, mine, theirs in zip(fast._fields, fast, plain, strict=True):
        if mine.dtype.is_floating_point and name not in ("reward", "done"):
            torch.testing.assert_close(mine, theirs, rtol=1e-5, atol=1e-6, msg=name)
        else:
            assert torch.equal(mine, theirs), name


def test_expected_reward_of_mc_dropout_is_seeded_by_the_planners_generator():
    torch.manual_seed(0)
    cfg = MDNConfig(latent=4, components=4, hidden=16, ensemble=3, uncertainty="dropout")
    model = DropoutWorldModel(cfg)
    z, a = torch.randn(5, 4, generator=_gen(9)), torch.tensor([0, 1, 2, 3, 0])
    first = expected_reward(model, z, a, _gen(3))
    assert first.shape == (5,) and torch.equal(first, expected_reward(model, z, a, _gen(3)))
    assert not torch.equal(first, expected_reward(model, z, a, _gen(4)))  # other masks


def test_step_samples_is_the_step_of_the_repeated_rows():
    torch.manual_seed(0)
    model = WorldModel(MDNConfig(latent=3, components=5, hidden=16)).eval()
    with torch.no_grad():  # rewards and ends that vary from row to row
        model.reward[-1].weight.mul_(50.0)
        model.done[-1].weight.mul_(50.0)
    z, a = torch.randn(7, 3) * 2, torch.randint(0, 4, (7,))
    once = model.step(z, a)
    assert len(once.reward.unique()) > 1 and 0 < once.done.sum() < 7
    for temperature in (1.0, 0.3):
        fast = model.step_samples(z, a, 6, temperature, torch.Generator().manual_seed(2))
        rows, acts = z.repeat_interleave(6, 0), a.repeat_interleave(6, 0)
        plain = model.step(rows, acts, temperature, torch.Generator().manual_seed(2))
        _assert_same_step(fast, plain)
        assert fast.z.view(7, 6, 3).std(1).gt(0).all()  # the K samples of a row differ
    # one row: MKL's one-row matmul path may differ from the repeated batch's in the last bit
    one = model.step_samples(z[:1], a[:1], 6, 1.0, torch.Generator().manual_seed(2))
    rows = model.step(z[:1].repeat(6, 1), a[:1].repeat(6), 1.0, torch.Generator().manual_seed(2))
    assert torch.allclose(one.z, rows.z, atol=1e-5) and torch.equal(one.reward, rows.reward)


def test_planning_a_default_size_m_through_step_samples_plans_as_stepping_every_copy():
    torch.manual_seed(3)
    model, q = WorldModel(MDNConfig(latent=4)).eval(), QNet(ControllerConfig(obs_dim=4))
    z, cfg = torch.randn(5, 4), PlanConfig(2, 8, 0.9)
    fast = expectimax_values(model, z, q, cfg, torch.Generator().manual_seed(1))
    plain = expectimax_values(EveryCopy(model), z, q, cfg, torch.Generator().manual_seed(1))
    assert torch.equal(fast, plain)


@pytest.mark.parametrize(
    ("depth", "samples", "temperature", "reward"),
    [(2, 8, 1.0, "class"), (2, 4, 0.5, "expected"), (3, 2, 1.0, "class"), (1, 5, 1.0, "expected")],
)
def test_planning_through_step_samples_plans_as_stepping_every_copy(
    depth, samples, temperature, reward
):
    torch.manual_seed(1)
    model = WorldModel(MDNConfig(latent=4, components=6, hidden=32)).eval()
    q, z = QNet(ControllerConfig(obs_dim=4)), torch.randn(3, 4)
    cfg = PlanConfig(depth, samples, 0.9, temperature, reward)
    fast = expectimax_values(model, z, q, cfg, torch.Generator().manual_seed(5))
    plain = expectimax_values(EveryCopy(model), z, q, cfg, torch.Generator().manual_seed(5))
    assert torch.equal(fast, plain) and fast.shape == (3, 4)


@pytest.mark.parametrize("members", [1, 2])
def test_planning_in_an_rnn_m_through_step_samples_plans_as_stepping_every_copy(members):
    """C's inputs [z, h]: `WithState.step_samples` runs the GRU cell and heads once per
    branch (an ensemble of rnn M's steps every copy), and must plan exactly as `step` on
    all K copies; h' must be each copy's own branch's."""
    torch.manual_seed(2)
    cfg = RNNConfig(latent=4, components=4, hidden=16, state=8, members=members)
    model = WithState(build_recurrent(cfg).eval())
    with torch.no_grad():  # rewards and ends that vary from branch to branch
        for head in (model.model.reward, model.model.done):
            head[-1].weight.normal_(0.0, 10.0)
            head[-1].bias.zero_()
    memory = model.model.memory  # an ensemble's h: every member's
    x = torch.cat([torch.randn(3, 4), torch.randn(3, memory)], 1)  # [z, h]
    q = QNet(ControllerConfig(obs_dim=4 + memory))
    a, gen = torch.arange(4).repeat(3), torch.Generator().manual_seed(3)
    fast = model.step_samples(x.repeat_interleave(4, 0), a, 5, 0.7, gen)
    rows, acts = x.repeat_interleave(20, 0), a.repeat_interleave(5, 0)
    plain = model.step(rows, acts, 0.7, torch.Generator().manual_seed(3))
    _assert_same_step(fast, plain)
    assert len(plain.reward.unique()) > 1 and 0 < plain.done.sum() < len(plain.done)
    for reward in ("class", "expected"):
        cfg_plan = PlanConfig(2, 3, 0.9, 1.0, reward)
        mine = expectimax_values(model, x, q, cfg_plan, torch.Generator().manual_seed(6))
        every = EveryCopy(model)
        theirs = expectimax_values(every, x, q, cfg_plan, torch.Generator().manual_seed(6))
        torch.testing.assert_close(mine, theirs, rtol=1e-5, atol=1e-5, msg=reward)


@pytest.mark.parametrize("uncertainty", ["ensemble", "dropout"])
def test_planning_in_a_multi_member_m_through_step_samples_plans_as_stepping_every_copy(
    uncertainty,
):
    """An ensemble's (or MC dropout's) `step_samples`: each copy draws its own member (or
    mask), component and noise, as `step` of the repeated rows does, and shares its row's
    disagreement; the planner must plan exactly as stepping every copy, both reward kinds
    (MC dropout's expected reward draws masks: the same ones either way)."""
    torch.manual_seed(4)
    cfg = MDNConfig(latent=4, components=6, hidden=32, ensemble=3, uncertainty=uncertainty)
    model = build_world_model(cfg).eval()
    with torch.no_grad():  # rewards and ends that vary from row to row
        for head in (model.reward, model.done):
            head[-1].weight.normal_(0.0, 10.0)
    z, a = torch.randn(6, 4) * 2, torch.randint(0, 4, (6,))
    fast = model.step_samples(z, a, 5, 0.7, torch.Generator().manual_seed(3))
    rows, acts = z.repeat_interleave(5, 0), a.repeat_interleave(5, 0)
    plain = model.step(rows, acts, 0.7, torch.Generator().manual_seed(3))
    _assert_same_step(fast, plain)
    assert len(plain.reward.unique()) > 1 and 0 < plain.done.sum() < len(plain.done)
    q = QNet(ControllerConfig(obs_dim=4))
    for reward in ("class", "expected"):
        plan = PlanConfig(2, 4, 0.9, 1.0, reward)
        mine = expectimax_values(model, z[:3], q, plan, torch.Generator().manual_seed(6))
        every = EveryCopy(model)
        theirs = expectimax_values(every, z[:3], q, plan, torch.Generator().manual_seed(6))
        torch.testing.assert_close(mine, theirs, rtol=1e-5, atol=1e-5, msg=reward)
