"""Training C in imagination: batched dreams inside M, and Dyna-style mixed learning."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
import torch

from wmhri.controller import DQN, Transitions
from wmhri.env import HRIPickPlaceEnv
from wmhri.model import MDNConfig, Step, WorldModel, world_model_loss
from wmhri.optim import Adam
from wmhri.rollout import Observer, run_episodes
from wmhri.task import N_ACTIONS, REWARD_HANDOVER
from wmhri.training import FitConfig, evaluate, fit


def episodes_to_solve(successes: list[bool], window: int = 20) -> int | None:
    """First episode (1-based) closing a run of `window` successes in a row, or None."""
    run = 0
    for i, ok in enumerate(successes):
        run = run + 1 if ok else 0
        if run >= window:
            return i + 1
    return None


class Dynamics(Protocol):
    """Anything with M's batched `step`: the learned MDN, or an exact model in tests."""

    def step(
        self,
        z: torch.Tensor,
        a: torch.Tensor,
        temperature: float = 1.0,
        generator: torch.Generator | None = None,
    ) -> Step: ...


Probe = Callable[[DQN], float]  # a diagnostic of the greedy policy, e.g. policy accuracy


@dataclass
class Curve:
    """Per-episode learning curve: return, success, and real env steps used so far; and the
    probe's value after every `probe_every`-th episode (a diagnostic, never learnt from)."""

    returns: list[float] = field(default_factory=list)
    successes: list[bool] = field(default_factory=list)
    real_steps: list[int] = field(default_factory=list)
    probe_episodes: list[int] = field(default_factory=list)
    probe_values: list[float] = field(default_factory=list)

    def check(self, agent: DQN, probe: Probe | None, every: int, n: int) -> None:
        """Record the probe after episode `n` (1-based) when `n` is a multiple of `every`."""
        if probe is not None and n % every == 0:
            self.probe_episodes.append(n)
            self.probe_values.append(float(probe(agent)))


def first_perfect(curve: Curve) -> int | None:
    """The first checked episode after which the probe read 1.0 (100% policy accuracy)."""
    checks = zip(curve.probe_episodes, curve.probe_values, strict=True)
    return next((e for e, v in checks if v >= 1.0), None)


@dataclass(frozen=True)
class DreamConfig:
    """How imagined episodes are run."""

    parallel: int = 32  # imagined episodes stepped together in one batch
    max_steps: int = 30  # an imagined episode is cut after this many steps
    temperature: float = 1.0  # M's sampling temperature


def rollout(
    model: Dynamics,
    z: torch.Tensor,
    choose: Callable[[torch.Tensor], torch.Tensor],
    temperature: float,
    gen: torch.Generator | None,
    on_step: Callable[[torch.Tensor, torch.Tensor, Step], bool | None],
    restart: Callable[[int, Step], torch.Tensor] | None = None,
    steps: int | None = None,
) -> torch.Tensor:
    """The one loop that steps M, for dream training, Dyna and the dream pictures.

    From latents z (B, D), each step: `choose(z)` -> actions (B,), M's batched `step`, then
    `on_step(z, a, out)` (return False to stop), then the next latents: `restart(t, out)`
    (which may start some rows afresh) or M's own `out.z`. Stops after `steps` if given.
    """
    t = 0
    while steps is None or t < steps:
        a = choose(z)
        out = model.step(z, a, temperature, gen)
        go_on = on_step(z, a, out)
        z = out.z if restart is None else restart(t, out)
        t += 1
        if go_on is False:
            break
    return z


def train_in_dream(
    agent: DQN,
    model: Dynamics,
    initial: np.ndarray,
    episodes: int,
    cfg: DreamConfig,
    gen: torch.Generator,
    bar: Callable | None = None,
    probe: Probe | None = None,
    probe_every: int = 10,
) -> tuple[Curve, int]:
    """DQN entirely inside M: no real interaction. Returns the curve and imagined steps.

    `parallel` imagined episodes advance together; each finished one is replaced by a new
    episode seeded from a real initial-state latent, until `episodes` have finished.
    """
    rng, b = agent.rng, cfg.parallel
    z0 = initial[rng.integers(0, len(initial), b)]  # (B, D)
    ret, t, finished = np.zeros(b), np.zeros(b, np.int64), np.zeros(b, bool)
    curve, imagined = Curve(), [0]
    ticker = bar(range(episodes), episodes) if bar else None

    def choose(z: torch.Tensor) -> torch.Tensor:
        return torch.from_numpy(agent.act(z.numpy(), agent.epsilon(len(curve.returns))))

    def on_step(z: torch.Tensor, a: torch.Tensor, out: Step) -> bool:
        z_next, r, done = out.z.numpy(), out.reward.numpy(), out.done.numpy()
        agent.observe(z.numpy(), a.numpy(), r, z_next, done.astype(np.float32))
        imagined[0] += b
        ret[:], t[:] = ret + r, t + 1
        finished[:] = done | (t >= cfg.max_steps)
        for i in np.flatnonzero(finished)[: episodes - len(curve.returns)]:
            curve.returns.append(float(ret[i]))
            curve.successes.append(bool(done[i] and r[i] == REWARD_HANDOVER))
            curve.real_steps.append(0)
            curve.check(agent, probe, probe_every, len(curve.returns))
            if ticker is not None:
                next(ticker, None)
        return len(curve.returns) < episodes

    def restart(step: int, out: Step) -> torch.Tensor:
        fresh = initial[rng.integers(0, len(initial), b)]
        ret[finished], t[finished] = 0.0, 0
        return torch.from_numpy(np.where(finished[:, None], fresh, out.z.numpy()))

    rollout(model, torch.from_numpy(z0), choose, cfg.temperature, gen, on_step, restart)
    return curve, imagined[0]


class OnlineModel:
    """M trained online on the real transitions collected so far (Adam state kept)."""

    def __init__(
        self,
        cfg: MDNConfig,
        fit_cfg: FitConfig,
        gen: torch.Generator,
        device: torch.device | str = "cpu",
    ) -> None:
        self.model = WorldModel(cfg).to(device)
        self.fit_cfg, self.gen = fit_cfg, gen
        self.opt = Adam(self.model.parameters(), lr=fit_cfg.lr)
        self.data: dict[str, list] = {
            k: [] for k in ("z", "z_logvar", "a", "reward", "z_next", "terminated")
        }
        self.curves: list[np.ndarray] = []  # one (epochs, 3) curve per call of `train`
        self.seen = 0  # transitions M had been trained on at the last call

    def add(self, x, lv, a, r, x2, term) -> None:
        for key, v in zip(self.data, (x, lv, a, r, x2, term), strict=True):
            self.data[key].append(v)

    @property
    def loss_curve(self) -> np.ndarray:
        """(epochs, 3): epoch counted over all calls, train loss, and as held-out loss
        the loss on the transitions new since the last call, before M trained on them."""
        if not self.curves:
            return np.zeros((0, 3), np.float32)
        curve = np.concatenate(self.curves)
        curve[:, 0] = np.arange(1, len(curve) + 1)
        return curve

    def train(self) -> None:
        dtypes = {"a": torch.int64, "terminated": torch.bool}
        batch = {
            k: torch.as_tensor(np.asarray(v), dtype=dtypes.get(k, torch.float32))
            for k, v in self.data.items()
        }
        loss = lambda b: world_model_loss(self.model, b)  # noqa: E731
        new = {k: v[self.seen :] for k, v in batch.items()}
        unseen = evaluate(self.model, loss, new, self.fit_cfg)  # eval mode: draws nothing
        self.seen = len(batch["a"])
        curve = fit(
            self.model,
            loss,
            batch,
            None,
            self.fit_cfg,
            self.gen,
            "online M",
            show_progress=False,
            opt=self.opt,
        )
        curve[:, 2] = unseen
        self.curves.append(curve)


@dataclass(frozen=True)
class DynaConfig:
    """Mixed learning: real steps, M trained online, imagined updates after each real step."""

    imagined_per_real: int = 6  # imagined DQN updates after each real step
    horizon: int = 3  # imagined steps rolled from each real latent before restarting
    model_epochs: int = 10  # epochs of M on all real data after each real episode (paper: 4)
    model_batch_size: int = 64  # M's online minibatch
    model_lr: float = 2e-3  # M's online Adam learning rate
    warmup_episodes: int = 5  # real episodes before imagination starts
    # Fraction of the episodes after which C learns from real steps only: imagination from
    # a young M speeds up early learning, but its mistakes in rare states linger in C.
    imagine_until: float = 0.6
    temperature: float = 1.0


def train_in_env(
    agent: DQN,
    env: HRIPickPlaceEnv,
    observer: Observer,
    episodes: int,
    seed: int,
    online: OnlineModel | None = None,
    dyna: DynaConfig | None = None,
    bar: Callable | None = None,
    probe: Probe | None = None,
    probe_every: int = 5,
) -> tuple[Curve, int]:
    """DQN in the real env; with `online`, M learns from it; with `dyna`, C also learns in M
    (the mixed source; without either it is the real or baseline source).

    Returns the curve and the number of imagined transitions used.
    """
    learner = _EnvLearner(agent, online, dyna, episodes, Curve(), probe, probe_every)
    rec = run_episodes(
        env, observer, learner.choose, episodes, seed, learner.on_step, learner.on_episode, bar
    )
    curve = learner.curve
    curve.returns, curve.successes, curve.real_steps = rec.returns, rec.successes, rec.real_steps
    return curve, learner.imagined


@dataclass
class _EnvLearner:
    """What `train_in_env` does on each real step and after each real episode."""

    agent: DQN
    online: OnlineModel | None
    dyna: DynaConfig | None
    episodes: int
    curve: Curve
    probe: Probe | None
    probe_every: int
    episode: int = 0  # real episodes finished
    model_ready: bool = False  # M has been trained at least once
    imagined: int = 0  # imagined transitions learnt from

    def imagining(self, episode: int) -> bool:
        """Mixed learning imagines until `imagine_until` of the episodes have passed."""
        return self.dyna is not None and episode < self.dyna.imagine_until * self.episodes

    def choose(self, x, state, ep: int) -> int:
        return int(self.agent.act(x, self.agent.epsilon(ep))[0])

    def on_step(self, x, lv, a, r, x2, term) -> None:
        self.agent.observe(x, a, r, x2, float(term))
        if self.online is not None:
            self.online.add(x, lv, a, r, x2, term)
        if self.model_ready and self.imagining(self.episode):
            self.imagined += _imagine(self.agent, self.online.model, self.dyna)

    def on_episode(self, ep: int) -> None:
        self.episode = ep + 1
        self.curve.check(self.agent, self.probe, self.probe_every, ep + 1)
        if self.online is None:
            return
        if self.dyna is None:  # real with --train-model: M grows after every episode
            self.online.train()
            self.model_ready = True
        # M trained after episode ep first serves episode ep + 1; once imagination has
        # stopped no M is needed any more (mixed does not keep it), so none is trained
        elif self.imagining(ep + 1) and ep + 1 >= self.dyna.warmup_episodes:
            self.online.train()
            self.model_ready = True


def _imagine(agent: DQN, model: WorldModel, dyna: DynaConfig) -> int:
    """Dyna planning: imagined rollouts of `horizon` steps from real latents in the replay
    buffer, with random actions, each step one DQN update. Rolling on past the first step
    reaches states that real experience rarely shows (those after rarer gestures).
    """
    n, k = agent.cfg.batch_size, dyna.imagined_per_real

    def choose(z: torch.Tensor) -> torch.Tensor:
        return torch.from_numpy(agent.rng.integers(0, N_ACTIONS, n))

    def on_step(z: torch.Tensor, a: torch.Tensor, out: Step) -> None:
        # clone: tensors made under inference mode cannot enter autograd
        agent.update(Transitions(z, a, out.reward.clone(), out.z.clone(), out.done.float()))

    def restart(i: int, out: Step) -> torch.Tensor:
        fresh = torch.from_numpy(agent.buffer.sample(n, agent.rng).obs.numpy())
        if (i + 1) % dyna.horizon == 0 and i + 1 < k:  # a new rollout from real latents
            return agent.buffer.sample(n, agent.rng).obs
        return torch.where(out.done[:, None], fresh, out.z.clone())

    z0 = agent.buffer.sample(n, agent.rng).obs
    rollout(model, z0, choose, dyna.temperature, None, on_step, restart, steps=k)
    return n * k
