"""The recurrent M: its batched step against one sequence at a time and against training's
unroll, its training on whole episodes, and memory solved through [z, h] in a dream."""

from dataclasses import dataclass

import numpy as np
import torch

from wmhri.controller import DQN, ControllerConfig
from wmhri.dyna import DynaConfig, train_in_env
from wmhri.env import HRIEnv
from wmhri.evaluation import evaluate_policy
from wmhri.imagination import DreamConfig, train_in_dream
from wmhri.model import Step, draw
from wmhri.planning import PlanConfig, planning_policy
from wmhri.rnn import (
    RecurrentWorldModel,
    RNNConfig,
    WithState,
    episode_batch,
    inputs_along,
    recurrent_loss,
)
from wmhri.rollout import Observer, RecurrentObserver
from wmhri.task import sample_next
from wmhri.tasks import get_task
from wmhri.training import FitConfig, fit

CFG = RNNConfig(latent=3, components=5, hidden=16, state=8)


def _model(seed: int = 0) -> RecurrentWorldModel:
    torch.manual_seed(seed)
    return RecurrentWorldModel(CFG).eval()


def test_batched_step_equals_one_sequence_at_a_time():
    model, rows, steps = _model(), 6, 5
    z = torch.randn(rows, steps, CFG.latent, generator=torch.Generator().manual_seed(1))
    a = torch.randint(0, 4, (rows, steps), generator=torch.Generator().manual_seed(2))
    h = model.initial_state(rows)
    one = [model.initial_state(1) for _ in range(rows)]
    for t in range(steps):
        out = model.step(z[:, t], a[:, t], h, 1.0, torch.Generator().manual_seed(t))
        for i in range(rows):
            single = model.step(z[i : i + 1, t], a[i : i + 1, t], one[i], 1.0, torch.Generator())
            torch.testing.assert_close(single.h, out.h[i : i + 1])
            assert single.reward.item() == out.reward[i].item()
            assert single.done.item() == out.done[i].item()
            one[i] = single.h
        h = out.h
    # and training's unroll walks through the same states h
    states = model.states(z, a)
    torch.testing.assert_close(states[:, -1], _h_before_last(model, z, a))


def _h_before_last(model, z, a):
    h = model.initial_state(len(z))
    for t in range(z.shape[1] - 1):
        h = model.advance(z[:, t], a[:, t], h)[0]
    return h


def test_step_draws_its_latent_from_the_mixture_of_its_state():
    """The sampled z' is `draw` of the heads' mixture at [h', z, a], with the step's own
    random numbers: a seed replays it exactly."""
    model = _model()
    z, a, h = torch.randn(4, CFG.latent), torch.tensor([0, 1, 2, 3]), torch.randn(4, CFG.state)
    gen = torch.Generator().manual_seed(7)
    u, noise = torch.rand((4, 1), generator=gen), torch.randn((4, CFG.latent), generator=gen)
    with torch.no_grad():
        mix = model.outputs(model.advance(z, a, h)[1])[0]
        expected = draw(mix, u, noise, 0.5)
    out = model.step(z, a, h, 0.5, torch.Generator().manual_seed(7))
    torch.testing.assert_close(out.z, expected)
    torch.testing.assert_close(
        WithState(model).step(torch.cat([z, h], 1), a, 0.5, torch.Generator().manual_seed(7)).z,
        torch.cat([expected, out.h], 1),
    )


def _memory_episodes(n: int, seed: int) -> dict[str, np.ndarray]:
    """Optimal-with-noise episodes of `memory` with a one-hot latent per view."""
    task, rng = get_task("memory"), np.random.default_rng(seed)
    eye = np.eye(len(task.views), dtype=np.float32)
    names = ("mu", "next_mu", "action", "reward", "terminated", "episode", "step", "state")
    rows = {k: [] for k in (*names, "next_state")}
    for ep in range(n):
        s, t = int(rng.choice(task.initial)), 0
        while True:
            a = task.optimal_action(s) if rng.random() > 0.3 else int(rng.integers(4))
            out = task.outcome(s, a)
            nxt = s if out.terminated else sample_next(out.next_distribution, rng)
            for k, v in zip(
                rows,
                (
                    eye[task.view_of[s]],
                    eye[task.view_of[nxt]],
                    a,
                    out.reward,
                    out.terminated,
                    ep,
                    t,
                    s,
                    nxt,
                ),
                strict=True,
            ):
                rows[k].append(v)
            if out.terminated:
                break
            s, t = nxt, t + 1
    arrays = {k: np.array(v) for k, v in rows.items()}
    arrays["logvar"] = arrays["next_logvar"] = np.full_like(arrays["mu"], -20.0)
    arrays["reward"] = arrays["reward"].astype(np.float32)
    return arrays


def test_trained_rnn_predicts_the_reward_a_frame_does_not_show():
    """On `memory`, the reward of a pick at the resting arm depends on the frame before;
    a few epochs on whole episodes get it right where an MLP on (z, a) cannot."""
    data = _memory_episodes(200, 0)
    cfg = RNNConfig(latent=13, components=3, hidden=32, state=16)
    torch.manual_seed(0)
    model = RecurrentWorldModel(cfg)
    batch = episode_batch(data)
    fit(model, lambda b: recurrent_loss(model, b), batch, None, FitConfig(30, 16, 3e-3),
        torch.Generator().manual_seed(0), "test", show_progress=False)  # fmt: skip
    neutral = batch["z"][..., 12] > 0.5  # steps shown the resting arm
    with torch.no_grad():
        x = model.unroll(batch["z"], batch["a"])[batch["mask"] & neutral]
        predicted = model.outputs(x)[1].argmax(-1)
    truth = (batch["reward"][batch["mask"] & neutral] > 0).long() * 2  # +1 is class 2, -5 is 0
    assert (predicted == truth).float().mean() > 0.95


@dataclass(frozen=True)
class _Cfg:
    state: int = 3


class ExactMemoryModel:
    """The `memory` task exactly, over x = [one-hot view (13), h (3)]: h is the object the
    human last pointed at while the robot held another (the request then hidden)."""

    cfg = _Cfg()
    memory = 3  # the h C reads

    def __init__(self) -> None:
        task = self.task = get_task("memory")
        self.views, n = len(task.views), task.n_states
        out = [[task.outcome(s, a) for a in range(4)] for s in range(n)]
        self.table = torch.zeros(n, 4, n)
        for s in range(n):
            for a in range(4):
                for k, p in out[s][a].next_distribution.items():
                    self.table[s, a, k] = p
        self.reward = torch.tensor([[o.reward for o in row] for row in out])
        self.done = torch.tensor([[o.terminated for o in row] for row in out])
        # the object a view points at while the robot holds another (-1: none)
        self.request = torch.tensor(
            [int(v[5]) - 1 if v.startswith("point") and "holding" in v else -1
             for v in task.view_names]
        )  # fmt: skip
        self.view_of = torch.tensor(task.view_of)

    def initial_state(self, rows: int) -> torch.Tensor:
        return torch.zeros(rows, 3)

    def advance(self, z, a, h):
        request = self.request[z.argmax(-1)]  # (B,)
        fresh = torch.nn.functional.one_hot(request.clamp(min=0), 3).float()
        return torch.where((request >= 0)[:, None], fresh, h), None

    def step(self, x, a, temperature=1.0, generator=None) -> Step:
        z, h = x[:, : self.views], x[:, self.views :]
        view = z.argmax(-1)
        state = torch.where(view == 12, 12 + h.argmax(-1), view)  # neutral: the remembered
        probs = self.table[state, a].clone()
        probs[probs.sum(-1) == 0] = 1.0  # terminal: any next state, ignored
        nxt = torch.multinomial(probs, 1, generator=generator).squeeze(-1)
        code = torch.nn.functional.one_hot(self.view_of[nxt], self.views).float()
        h_next = self.advance(z, a, h)[0]
        return Step(torch.cat([code, h_next], 1), self.reward[state, a], self.done[state, a])


class _ViewObserver(Observer):
    """The true state shown as its view only: what a camera would give, label-free."""

    def __init__(self) -> None:
        super().__init__(n_states=13)
        self.task = get_task("memory")

    def __call__(self, obs, info):
        return super().__call__(self.task.view_of[int(obs)], info)


def test_dream_training_in_an_exact_recurrent_model_solves_memory_in_the_real_env():
    task = get_task("memory")
    model = ExactMemoryModel()
    initial = np.zeros((3, 16), np.float32)
    initial[np.arange(3), [task.view_of[s] for s in task.initial]] = 1.0
    torch.manual_seed(0)
    agent = DQN(ControllerConfig(obs_dim=16, epsilon_decay=300), np.random.default_rng(0))
    train_in_dream(agent, model, initial, 800, DreamConfig(), torch.Generator().manual_seed(0))
    env = HRIEnv(task="memory", obs_mode="state")
    observer = RecurrentObserver(_ViewObserver(), model)

    def act(x: np.ndarray) -> int:
        return int(agent.greedy(x[None])[0])

    result = evaluate_policy(act, env, observer, 2, 100, seed=0)
    assert result["success_rate"] == 1.0
    view = _ViewObserver()

    def forgetful(obs, info):  # the same C with h held at 0: no memory
        x, lv = view(obs, info)
        return np.concatenate([x, np.zeros(3, np.float32)]), lv

    memoryless = evaluate_policy(act, env, forgetful, 2, 100, seed=0)
    assert memoryless["success_rate"] < 0.6


def test_planning_in_an_exact_recurrent_model_carries_the_request_in_h():
    """Expectimax over [view, h] in the exact model acts optimally in the real env (one
    step suffices: the right action is the only one without -5); with h held at 0 the
    same planner cannot know what the resting arm hides."""
    model = ExactMemoryModel()
    env = HRIEnv(task="memory", obs_mode="state")
    act = planning_policy(model, None, PlanConfig(depth=1, samples=4), torch.Generator())
    observer = RecurrentObserver(_ViewObserver(), model)
    assert evaluate_policy(act, env, observer, 2, 50, seed=0)["success_rate"] == 1.0
    view = _ViewObserver()

    def forgetful(obs, info):
        x, lv = view(obs, info)
        return np.concatenate([x, np.zeros(3, np.float32)]), lv

    assert evaluate_policy(act, env, forgetful, 2, 50, seed=0)["success_rate"] < 0.6


def test_mixed_learning_imagines_in_a_trained_recurrent_model_from_real_h():
    """Dyna with a recurrent M (the mixed source with the rnn arch): C acts in the real env
    reading [view, h], and between real steps learns from rollouts imagined in the exact
    model from the [view, h] it saw. After 40 real episodes it acts optimally; C learning
    from those real steps alone has not got there."""
    success = {}
    for name, dyna in (("real", None), ("mixed", DynaConfig(imagine_until=1.0))):
        model = ExactMemoryModel()
        torch.manual_seed(0)
        agent = DQN(ControllerConfig(obs_dim=16, epsilon_decay=20), np.random.default_rng(0))
        env = HRIEnv(task="memory", obs_mode="state")
        observer = RecurrentObserver(_ViewObserver(), model)
        _, imagined, _ = train_in_env(agent, env, observer, 40, 0, None, dyna,
                                      fixed=model if dyna else None)  # fmt: skip
        assert (imagined > 0) == (dyna is not None)

        def act(x: np.ndarray, agent=agent) -> int:
            return int(agent.greedy(x[None])[0])

        observer = RecurrentObserver(_ViewObserver(), model)
        success[name] = evaluate_policy(act, env, observer, 2, 100, seed=7)["success_rate"]
    assert success["mixed"] == 1.0 and success["real"] < 0.5, success


def test_inputs_along_are_z_and_the_h_of_running_m_over_each_episode():
    """C's [z, h] at every recorded step, h from M run over that episode from h = 0, in the
    artefact's own row order (here shuffled, episodes of different lengths)."""
    model, g = _model(), np.random.default_rng(0)
    lengths = [3, 1, 5]
    episode = np.repeat(np.arange(3), lengths)
    step = np.concatenate([np.arange(n) for n in lengths])
    order = g.permutation(len(step))
    tr = {"episode": episode[order], "step": step[order],
          "mu": g.normal(size=(len(step), CFG.latent)).astype(np.float32)[order],
          "action": g.integers(0, 4, len(step))[order]}  # fmt: skip
    got = inputs_along(model, tr)
    assert got.shape == (len(step), CFG.latent + CFG.state)
    for e in range(3):
        rows = np.flatnonzero(tr["episode"] == e)
        rows = rows[np.argsort(tr["step"][rows])]
        h = model.initial_state(1)
        for i in rows:
            np.testing.assert_allclose(got[i, : CFG.latent], tr["mu"][i])
            np.testing.assert_allclose(got[i, CFG.latent :], h[0].detach().numpy(), atol=1e-6)
            z, a = torch.from_numpy(tr["mu"][i : i + 1]), torch.tensor([int(tr["action"][i])])
            h = model.advance(z, a, h)[0]
