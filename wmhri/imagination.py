"""Training C in imagination: the one loop that steps M, and batched dreams inside it.

Mixed (Dyna-style) learning, real steps with imagined updates between them, is in
`wmhri/dyna.py`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import NamedTuple, Protocol

import numpy as np
import torch

from wmhri.controller import DQN
from wmhri.known import KnownInputs
from wmhri.model import REWARDS, Step
from wmhri.task import REWARD_HANDOVER

# What an imagined step pays C: the value of M's likeliest reward class (the paper's), or
# the classes' values weighted by M's reward head (where two classes are near even, C
# learns the odds, not the tie-break)
REWARD_KINDS = ("class", "expected")


def check_reward_kind(kind: str) -> None:
    """A ValueError unless `kind` is one of REWARD_KINDS (dream, Dyna and the planner)."""
    if kind not in REWARD_KINDS:
        raise ValueError(f"reward must be one of {', '.join(REWARD_KINDS)}, got {kind!r}")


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


class SampledDynamics(Dynamics, Protocol):
    """Dynamics that step each row K times with their networks run once per row (the
    planner's K draws of a branch; `wmhri.planning` uses it where a model has it).
    `step_samples(z, a, k)` must return `step` of the rows repeated k times each
    (`repeat_interleave` order), drawing the same numbers in the same order, and the
    model's `reward_probs` (if any) must draw nothing that depends on the number of rows,
    as the planner reads it once per row, not per copy."""

    def step_samples(
        self,
        z: torch.Tensor,
        a: torch.Tensor,
        samples: int,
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


class Optimism(NamedTuple):
    """R-MAX in the dream: an imagined action that no `known` real input (N, D) near this
    one took (`known_actions`, (N,)) pays `reward` and ends the imagined episode, instead
    of M's guess for a pair its data never held (`where` "state": only where the imagined
    input itself is near a known one, `untried_pairs`)."""

    known: torch.Tensor
    known_actions: torch.Tensor
    reward: float
    where: str = "pair"


@dataclass(frozen=True)
class DreamConfig:
    """How imagined episodes are run."""

    parallel: int = 32  # imagined episodes stepped together in one batch
    max_steps: int = 30  # an imagined episode is cut after this many steps
    temperature: float = 1.0  # M's sampling temperature
    reward: str = "class"  # what an imagined step pays C (REWARD_KINDS)

    def __post_init__(self) -> None:
        check_reward_kind(self.reward)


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
    optimism: Optimism | None = None,
) -> tuple[Curve, int]:
    """DQN entirely inside M: no real interaction. Returns the curve and imagined steps.

    `parallel` imagined episodes advance together; each finished one is replaced by a new
    episode seeded from a real initial-state latent, until `episodes` have finished. With
    `optimism`, an untried pair pays its reward and ends the episode (`Optimism`). With
    `cfg.reward` "expected", C learns each step's expected reward under M's reward head;
    the curve's returns and successes stay M's likeliest class (a success: an end on the
    handover's +5), so both kinds are scored alike.
    """
    rng, b = agent.rng, cfg.parallel
    z0 = initial[rng.integers(0, len(initial), b)]  # (B, D)
    ret, t, finished = np.zeros(b), np.zeros(b, np.int64), np.zeros(b, bool)
    curve, imagined = Curve(), [0]
    ticker = bar(range(episodes), episodes) if bar else None
    index = None if optimism is None else KnownInputs(optimism.known, optimism.known_actions)

    def choose(z: torch.Tensor) -> torch.Tensor:
        return torch.from_numpy(agent.act(z.numpy(), agent.epsilon(len(curve.returns))))

    def on_step(z: torch.Tensor, a: torch.Tensor, out: Step) -> bool:
        z_next, r, done = out.z.numpy(), out.reward.numpy(), out.done.numpy()
        won = done & (r == REWARD_HANDOVER)  # an optimistic end is no success
        paid = r if cfg.reward == "class" else expected_reward(model, z, a, gen).numpy()
        if optimism is not None:
            new = index.untried(z, a, optimism.where).numpy()
            hope = np.float32(optimism.reward)
            r, paid = np.where(new, hope, r), np.where(new, hope, paid)
            done, won = done | new, won & ~new
        paid, ended = paid.astype(np.float32), done.astype(np.float32)
        agent.observe(z.numpy(), a.numpy(), paid, z_next, ended)
        imagined[0] += b
        ret[:], t[:] = ret + r, t + 1
        finished[:] = done | (t >= cfg.max_steps)
        for i in np.flatnonzero(finished)[: episodes - len(curve.returns)]:
            curve.returns.append(float(ret[i]))
            curve.successes.append(bool(won[i]))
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


def expected_reward(
    model: Dynamics, z: torch.Tensor, a: torch.Tensor, generator: torch.Generator | None = None
) -> torch.Tensor:
    """M's expected reward (B,) of actions a at z: its reward classes' values weighted by
    the reward head's probabilities (an ensemble's: the members' mean; MC dropout's: over
    masks drawn from `generator`, as its `step` draws them)."""
    probs = getattr(model, "reward_probs", None)
    if probs is None:
        raise ValueError(f"{type(model).__name__} has no reward probabilities to weigh")
    return probs(z, a, generator).to(z.device, z.dtype) @ REWARDS.to(z.device, z.dtype)


def imagined_success(
    greedy: Callable[[np.ndarray], np.ndarray],
    model: Dynamics,
    initial: np.ndarray,
    episodes: int,
    cfg: DreamConfig,
    gen: torch.Generator,
    rng: np.random.Generator,
) -> float:
    """C's greedy success inside M: `episodes` imagined episodes, all stepped in one batch,
    each from a real initial-state input drawn from `initial` by `rng`, C acting greedily
    (`greedy`: inputs (B, D) -> actions (B,)), until it ends or `cfg.max_steps` pass. A
    success is an end on the handover's reward, as in dream training. No label is read:
    a label-free estimate of how C does where M is right (where M is wrong, C can score
    in M what it would not in the env)."""
    z0 = initial[rng.integers(0, len(initial), episodes)]
    live, won = np.ones(episodes, bool), np.zeros(episodes, bool)
    t = [0]

    @torch.inference_mode()
    def choose(z: torch.Tensor) -> torch.Tensor:
        return torch.from_numpy(np.asarray(greedy(z.numpy()), np.int64))

    def on_step(z: torch.Tensor, a: torch.Tensor, out: Step) -> bool:
        done, r = out.done.numpy(), out.reward.numpy()
        won[:] |= live & done & (r == REWARD_HANDOVER)
        live[:] &= ~done
        t[0] += 1
        return bool(live.any()) and t[0] < cfg.max_steps

    rollout(model, torch.from_numpy(z0), choose, cfg.temperature, gen, on_step)
    return float(won.mean())
