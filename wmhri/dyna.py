"""Mixed (Dyna-style) learning: C acts in the real env, M learns online from what it saw,
and between real steps C also learns from rollouts imagined in M.

With an ensemble M and a gate (`DynaConfig.gate_quantile`), an imagined transition is
learnt from, and its rollout continued, only while the members agree about it as well as
they do on the real transitions M was trained on; where they disagree more, M is guessing,
and the rollout restarts from a real latent. Every imagined transition is counted in a
disagreement band (the uncertainty audit), learnt from or not.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import torch

from wmhri.controller import DQN, ReplayBuffer, Transitions
from wmhri.env import HRIPickPlaceEnv
from wmhri.imagination import (
    Curve,
    Dynamics,
    Probe,
    check_reward_kind,
    expected_reward,
    rollout,
)
from wmhri.known import KNOWN_RADIUS, KnownInputs, untried_pairs
from wmhri.model import MDNConfig, Step, build_world_model, world_model_loss
from wmhri.optim import Adam
from wmhri.planning import PlanConfig, planning_policy
from wmhri.rollout import Observer, run_episodes
from wmhri.task import N_ACTIONS, REWARD_WRONG
from wmhri.training import FitConfig, evaluate, fit

# Audit bands, as multiples of the gate's threshold: the first two pass, the rest do not.
BAND_EDGES = (0.5, 1.0, 2.0, 4.0)
BAND_NAMES = ("below_0.5", "0.5_to_1", "1_to_2", "2_to_4", "above_4")
SPREAD_FLOOR = 1e-3  # the smallest threshold: spreads below it always pass
# How a real step explores, when it does (with C's epsilon): uniform over the actions (DQN's
# epsilon-greedy), or untried: uniform over the actions no real input of C's near this one
# took (`KNOWN_RADIUS`), and greedy where every action has been tried nearby, so a failure
# already seen is not paid for again by a random action; avoid: as untried, and a greedy
# step takes no action that ended a real episode of C's in failure near this input
# (`KNOWN_RADIUS`) while another action has not: a wrong action's value is exactly its -5,
# which C's Q-network, among close values, may not yet rank below the others; settle: as
# avoid, and where an action paid near this input (a real step of C's with it did not end
# in failure) and never failed near it, a real step takes C's best such action, neither
# exploring nor trying another: in these tasks only one action of the four does not fail,
# so once it has paid at an input like this one there is nothing left there to find;
# unsolved: as avoid, but an exploring step comes only where no action has paid nearby in
# that way (elsewhere the step is greedy, with avoid's check), so exploration is spent
# where something is left to find while C's own greedy mistakes are still tried and learnt
EXPLORE = ("uniform", "untried", "avoid", "settle", "unsolved")
AVOIDS = ("avoid", "settle", "unsolved")  # the kinds whose greedy step skips a failure nearby
# The explorer's replay inputs compared with a real input at a time: a check stops at the
# first block after which every action has been seen nearby
NEAR_BLOCK = 16384
SCREEN_DIMS = 4  # the columns screened first (V's latent, ahead of M's h where C reads it)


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
    # With an ensemble M: imagined transitions pass while both disagreements are at most
    # this quantile of theirs on M's own training transitions (0: no gate).
    gate_quantile: float = 0.0
    # Exploration of imagined actions: 1 acts at random; below 1, epsilon-greedy with
    # max(this, C's current epsilon), so rollouts follow the policy being learnt.
    imagine_epsilon: float = 1.0
    # Real actions: 0 takes C's epsilon-greedy action; D > 0 plans each greedy choice by a
    # depth-D expectimax in the online M with C's values at the leaves (`wmhri.planning`),
    # so what M has learnt acts at once, before C has caught up with it.
    act_depth: int = 0
    act_samples: int = 8  # planning: next latents drawn from M per branch
    # R-MAX optimism: an imagined action that no real input of C's near this one took
    # (`KNOWN_RADIUS`, set for V's 4-d latent; with the rnn arch C reads [z, h]) pays this
    # reward and ends the rollout, instead of M's guess for a pair it never saw, so C
    # tries it for real (0: off; measured to hurt on pickplace). With a gate, rows out of
    # the gate are dropped, optimistic or not.
    optimism: float = 0.0
    optimism_where: str = "pair"  # pair: any untried pair; state: only at known inputs
    # What an imagined step pays C: M's likeliest reward class, or its expected reward
    # under M's reward head (`wmhri.imagination.REWARD_KINDS`)
    reward: str = "class"

    def __post_init__(self) -> None:
        check_reward_kind(self.reward)


class OnlineModel:
    """M (one, an ensemble or MC dropout) trained online on the real transitions so far
    (Adam state kept); an ensemble's members each refit their own bootstrap resample every
    time."""

    def __init__(
        self,
        cfg: MDNConfig,
        fit_cfg: FitConfig,
        gen: torch.Generator,
        device: torch.device | str = "cpu",
    ) -> None:
        self.model = build_world_model(cfg).to(device)
        self.cfg, self.fit_cfg, self.gen = cfg, fit_cfg, gen
        self.opt = Adam(self.model.parameters(), lr=fit_cfg.lr)
        self.data: dict[str, list] = {
            k: [] for k in ("z", "z_logvar", "a", "reward", "z_next", "terminated")
        }
        self.curves: list[np.ndarray] = []  # one (epochs run, 3) curve per call of `train`
        self.seen = 0  # transitions M had been trained on at the last call

    def add(self, x, lv, a, r, x2, term) -> None:
        for key, v in zip(self.data, (x, lv, a, r, x2, term), strict=True):
            self.data[key].append(v)

    @property
    def loss_curve(self) -> np.ndarray:
        """(epochs, 3): epoch counted over all calls (with a refit cap, an epoch cut short
        counts as one), train loss, and as held-out loss the loss on the transitions new
        since the last call, before M trained on them."""
        if not self.curves:
            return np.zeros((0, 3), np.float32)
        curve = np.concatenate(self.curves)
        curve[:, 0] = np.arange(1, len(curve) + 1)
        return curve

    def batch(self) -> dict[str, torch.Tensor]:
        """Every real transition so far, as tensors."""
        dtypes = {"a": torch.int64, "terminated": torch.bool}
        return {
            k: torch.as_tensor(np.asarray(v), dtype=dtypes.get(k, torch.float32))
            for k, v in self.data.items()
        }

    def train(self) -> None:
        batch = self.batch()
        new = {k: v[self.seen :] for k, v in batch.items()}
        self.seen = len(batch["a"])
        loss = lambda b: world_model_loss(self.model, b)  # noqa: E731
        if self.cfg.ensemble > 1:
            from wmhri.ensemble import ensemble_loss, member_data

            batch, new = member_data(self.cfg, batch, new, self.gen)
            loss = lambda b: ensemble_loss(self.model, b)  # noqa: E731
        unseen = evaluate(self.model, loss, new, self.fit_cfg)  # eval mode: draws nothing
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


@dataclass
class Gate:
    """Thresholds on an ensemble step's two disagreements, and the audit of every imagined
    transition by band (multiples of the thresholds)."""

    latent: float  # largest latent spread that passes
    reward: float  # largest reward / termination spread that passes
    bands: np.ndarray = field(default_factory=lambda: np.zeros(len(BAND_NAMES), np.int64))

    @classmethod
    def calibrated(cls, model, z: torch.Tensor, a: torch.Tensor, quantile: float) -> Gate:
        """Thresholds at `quantile` of each disagreement on real transitions (z, a), each
        at least `SPREAD_FLOOR` (saturated heads must not reject rows that agree). Each
        disagreement is gated at its own quantile, so on (z, a) itself between 2q - 1 and
        q of the rows pass both."""
        out = model.step(z, a, 1.0, torch.Generator().manual_seed(0))  # the spreads draw nothing
        return cls(
            max(float(torch.quantile(out.latent_spread, quantile)), SPREAD_FLOOR),
            max(float(torch.quantile(out.reward_spread, quantile)), SPREAD_FLOOR),
        )

    def passes(self, out) -> torch.Tensor:
        """(B,) bool: the rows whose disagreements are within the thresholds; each row is
        counted in its audit band."""
        ratio = torch.maximum(out.latent_spread / self.latent, out.reward_spread / self.reward)
        band = np.searchsorted(BAND_EDGES, ratio.numpy(), side="left")  # (lo, hi]
        self.bands += np.bincount(band, minlength=len(BAND_NAMES))
        return ratio <= 1.0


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
    fixed: Dynamics | None = None,
    known: tuple[torch.Tensor, torch.Tensor] | None = None,
    explore: str = "uniform",
) -> tuple[Curve, int, np.ndarray | None]:
    """DQN in the real env; with `online`, M learns from it; with `dyna`, C also learns in M
    (the mixed source; without either it is the real or baseline source). With `fixed`
    (dynamics over C's inputs, such as a trained recurrent M's `WithState`), `dyna`
    imagines in it instead of in an online M, and `known` (the inputs, (N, D), and actions,
    (N,), of the data `fixed` learnt from) is what `dyna.optimism` counts as tried; without
    it, C's own replay buffer, which is what the online M learns from. `explore` is how a
    real step explores (`EXPLORE`).

    Returns the curve, the number of imagined transitions learnt from, and with a gate the
    audit: per episode since the first gate, the episode and its imagined transitions
    counted per disagreement band (`BAND_NAMES`).
    """
    if explore not in EXPLORE:
        raise ValueError(f"explore must be one of {EXPLORE}, got {explore!r}")
    index = None if known is None else KnownInputs(*known)  # once: M's data can be many
    learner = _EnvLearner(
        agent,
        online,
        dyna,
        episodes,
        Curve(),
        probe,
        probe_every,
        fixed,
        index,
        explore,
        observer.input_sd,
    )
    rec = run_episodes(
        env, observer, learner.choose, episodes, seed, learner.on_step, learner.on_episode, bar
    )
    curve = learner.curve
    curve.returns, curve.successes, curve.real_steps = rec.returns, rec.successes, rec.real_steps
    audit = np.array(learner.audit) if learner.audit else None
    return curve, learner.imagined, audit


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
    fixed: Dynamics | None = None  # trained dynamics to imagine in, instead of `online`'s M
    known: KnownInputs | None = None  # the inputs and actions `fixed` learnt from
    explore: str = "uniform"  # how a real step explores (`EXPLORE`)
    input_sd: Callable = np.zeros_like  # V's logvar -> each input's posterior sd (observer's)
    episode: int = 0  # real episodes finished
    model_ready: bool = False  # M can be imagined in: trained once, or a fixed M past warm-up
    imagined: int = 0  # imagined transitions learnt from
    gate: Gate | None = None  # the gate of the M trained last
    planner: Callable | None = None  # real actions planned in M (DynaConfig.act_depth)
    audit: list = field(default_factory=list)  # per episode: [episode, *count per band]

    def imagining(self, episode: int) -> bool:
        """Mixed learning imagines until `imagine_until` of the episodes have passed."""
        return self.dyna is not None and episode < self.dyna.imagine_until * self.episodes

    def needs_model(self, episode: int) -> bool:
        """M keeps learning while C imagines in it or plans its real actions in it."""
        return self.imagining(episode) or (self.dyna is not None and self.dyna.act_depth > 0)

    def _unsolved(self, x) -> bool:
        """Whether exploring at x may find something: always, but with `unsolved` only
        where no action paid near x and never failed there (`paid_actions`)."""
        return self.explore != "unsolved" or not len(paid_actions(self.agent.buffer, x))

    def choose(self, x, state, ep: int) -> int:
        epsilon = self.agent.epsilon(ep)
        if self.explore == "settle":  # the way on is known here: take it
            paid = paid_actions(self.agent.buffer, x)
            if len(paid):
                return best_among(self.agent, x, paid)
        if self.explore != "uniform":  # explore among the actions not tried near x, if any
            if self.agent.rng.random() < epsilon and self._unsolved(x):
                fresh = untried_actions(self.agent.buffer, x)
                if len(fresh):
                    return int(self.agent.rng.choice(fresh))
            epsilon = 0.0  # the greedy (or planned) action
        planned = self.dyna is not None and self.model_ready and self.dyna.act_depth > 0
        if not planned:
            a = int(self.agent.act(x, epsilon)[0])
            return avoiding_failures(self.agent, x, a) if self.explore in AVOIDS else a
        if self.agent.rng.random() < epsilon:  # explore as C's epsilon-greedy would
            return int(self.agent.rng.integers(0, N_ACTIONS))
        if self.planner is None:  # the online M is trained in place: one planner serves
            cfg = PlanConfig(
                self.dyna.act_depth,
                self.dyna.act_samples,
                self.agent.cfg.gamma,
                reward=self.dyna.reward,
            )
            seed = int(self.agent.rng.integers(2**63))
            self.planner = planning_policy(
                self.online.model, self.agent.q, cfg, torch.Generator().manual_seed(seed)
            )
        return self.planner(x)

    def on_step(self, x, lv, a, r, x2, term) -> None:
        sd = self.input_sd(lv) if self.agent.cfg.input_noise > 0 else None
        self.agent.observe(x, a, r, x2, float(term), sd)
        if self.online is not None:
            self.online.add(x, lv, a, r, x2, term)
        if self.model_ready and self.imagining(self.episode):
            epsilon = max(self.dyna.imagine_epsilon, self.agent.epsilon(self.episode))
            model = self.fixed if self.fixed is not None else self.online.model
            self.imagined += imagine(self.agent, model, self.dyna, epsilon, self.gate, self.known)

    def on_episode(self, ep: int) -> None:
        self.episode = ep + 1
        self.curve.check(self.agent, self.probe, self.probe_every, ep + 1)
        if self.gate is not None:
            self.audit.append([ep + 1, *self.gate.bands])
            self.gate.bands[:] = 0
        if self.fixed is not None:  # a trained M: ready once the buffer has the warm-up's
            self.model_ready = ep + 1 >= self.dyna.warmup_episodes
        if self.online is None:
            return
        if self.dyna is None:  # real with --train-model: M grows after every episode
            self.online.train()
            self.model_ready = True
        # M trained after episode ep first serves episode ep + 1; once neither imagination
        # nor planning needs it (mixed does not keep it), none is trained
        elif self.needs_model(ep + 1) and ep + 1 >= self.dyna.warmup_episodes:
            self.online.train()
            self.model_ready = True
            if self.dyna.gate_quantile > 0:
                b = self.online.batch()
                q = self.dyna.gate_quantile
                self.gate = Gate.calibrated(self.online.model, b["z"], b["a"], q)


def imagine(
    agent: DQN,
    model,
    dyna: DynaConfig,
    epsilon: float = 1.0,
    gate: Gate | None = None,
    known: KnownInputs | None = None,
) -> int:
    """Dyna planning: imagined rollouts of `horizon` steps from real latents in the replay
    buffer (drawn with C's `input_noise`), each step one DQN update. Rolling on past the
    first step reaches states that real experience rarely shows (those after rarer
    gestures). Actions are random at `epsilon` 1, else epsilon-greedy in C. With a `gate`,
    only the rows it passes are learnt from, and the others restart from real latents.
    `dyna.reward` "expected" pays each imagined step M's expected reward in place of its
    likeliest class. `known`: what optimism counts as tried (default C's replay buffer).
    Returns the transitions learnt from.
    """
    n, k = agent.cfg.batch_size, dyna.imagined_per_real
    used = 0
    out_of_gate = torch.zeros(n, dtype=torch.bool)  # the rows the gate turned away last step
    new = torch.zeros(n, dtype=torch.bool)  # the rows optimism ended last step

    def choose(z: torch.Tensor) -> torch.Tensor:
        if epsilon >= 1.0:
            return torch.from_numpy(agent.rng.integers(0, N_ACTIONS, n))
        return torch.from_numpy(agent.act(z.numpy(), epsilon))

    def on_step(z: torch.Tensor, a: torch.Tensor, out: Step) -> None:
        nonlocal used
        # clone: tensors made under inference mode cannot enter autograd
        paid = out.reward if dyna.reward == "class" else expected_reward(model, z, a)
        reward, done = paid.clone(), out.done
        if dyna.optimism:
            if known is None:
                new[:] = untried(agent.buffer, z, a, dyna.optimism_where)
            else:
                new[:] = known.untried(z, a, dyna.optimism_where)
            reward[new], done = dyna.optimism, done | new
        batch = Transitions(z, a, reward, out.z.clone(), done.float())
        if gate is not None:
            out_of_gate[:] = ~gate.passes(out)
            batch = Transitions(*(t[~out_of_gate] for t in batch))
        if len(batch.obs):
            agent.update(batch)
        used += len(batch.obs)

    def restart(i: int, out: Step) -> torch.Tensor:
        fresh = agent.sample(n).obs
        if (i + 1) % dyna.horizon == 0 and i + 1 < k:  # a new rollout from real latents
            return agent.sample(n).obs
        return torch.where((out.done | out_of_gate | new)[:, None], fresh, out.z.clone())

    z0 = agent.sample(n).obs
    rollout(model, z0, choose, dyna.temperature, None, on_step, restart, steps=k)
    return used


def failed_actions(buffer: ReplayBuffer, x: np.ndarray) -> np.ndarray:
    """The actions that ended a real episode in failure (`REWARD_WRONG`) at an input in
    `buffer` within `KNOWN_RADIUS` of x, in order. Only the failed steps' inputs are
    compared (at most one a real episode), so a long run's full buffer costs little."""
    rows = np.flatnonzero(buffer.reward[: len(buffer)] == REWARD_WRONG)
    return np.unique(buffer.action[rows][_near(buffer.obs[rows], x)])


def paid_actions(buffer: ReplayBuffer, x: np.ndarray) -> np.ndarray:
    """The actions that a real step in `buffer` within `KNOWN_RADIUS` of x took without
    failing (any reward but `REWARD_WRONG`) and that never failed there, in order. One
    pass over the buffer's inputs."""
    n = len(buffer)
    near = _near(buffer.obs[:n], x)
    failed = buffer.reward[:n] == REWARD_WRONG
    paid = np.unique(buffer.action[:n][near & ~failed])
    return np.setdiff1d(paid, buffer.action[:n][near & failed])


def best_among(agent: DQN, x: np.ndarray, allowed: np.ndarray) -> int:
    """C's best action at x among `allowed` (ties to the lowest, as argmax)."""
    with torch.inference_mode():
        q = agent.q(torch.from_numpy(np.asarray(x, np.float32)[None]).to(agent.device))[0]
    masked = np.full(N_ACTIONS, -np.inf)
    masked[allowed] = q.cpu().numpy()[allowed]
    return int(masked.argmax())


def avoiding_failures(agent: DQN, x: np.ndarray, greedy: int) -> int:
    """`greedy`, C's greedy action at x, unless it failed near x (`failed_actions`) while
    another action did not: then C's best among those."""
    failed = failed_actions(agent.buffer, x)
    if greedy not in failed or len(failed) == N_ACTIONS:
        return greedy
    return best_among(agent, x, np.setdiff1d(np.arange(N_ACTIONS), failed))


def untried_actions(buffer: ReplayBuffer, x: np.ndarray, block: int = NEAR_BLOCK) -> np.ndarray:
    """The actions that no real input in `buffer` within `KNOWN_RADIUS` of x took, in order
    (every action while the buffer is empty). The inputs are compared `block` rows at a
    time, stopping once every action has been seen near x."""
    n, seen = len(buffer), np.zeros(N_ACTIONS, bool)
    for start in range(0, n, block):
        stop = min(n, start + block)
        seen[buffer.action[start:stop][_near(buffer.obs[start:stop], x)]] = True
        if seen.all():
            break
    return np.flatnonzero(~seen)


def _near(inputs: np.ndarray, x: np.ndarray) -> np.ndarray:
    """(len(inputs),) bool: the rows of `inputs` (N, D) within `KNOWN_RADIUS` of x. The rows
    are first screened on their first `SCREEN_DIMS` columns, one column at a time (no
    row reduction), whose distance cannot exceed the whole row's; only the rows that pass
    (with a margin for rounding) are compared in full, as every row was before."""
    x, limit = np.asarray(x, np.float32), KNOWN_RADIUS**2
    head = np.zeros(len(inputs), np.float32)
    for j in range(min(SCREEN_DIMS, inputs.shape[1])):
        head += np.square(inputs[:, j] - x[j])
    rows = np.flatnonzero(head <= limit * (1 + 1e-4))
    near = np.zeros(len(inputs), bool)
    near[rows] = ((inputs[rows] - x) ** 2).sum(1) <= limit
    return near


def untried(
    buffer: ReplayBuffer, z: torch.Tensor, a: torch.Tensor, where: str = "pair"
) -> torch.Tensor:
    """(B,) bool: the pairs (z, a) for which no real latent in `buffer` within
    `KNOWN_RADIUS` of z took action a: R-MAX's unknown pairs, on which M's reward is a
    guess from other states (most often the commonest reward, -5); `where` as
    `untried_pairs`."""
    n = len(buffer)
    obs, action = torch.from_numpy(buffer.obs[:n]), torch.from_numpy(buffer.action[:n])
    return untried_pairs(obs, action, z, a, where=where)
