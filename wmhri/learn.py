"""Training C from any source in one call: settings per source, the run, its summary.

The stage `train-controller` reads its inputs, calls `learn`, and writes what it returns;
a notebook can do the same with no files.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from wmhri.controller import DQN, ControllerConfig
from wmhri.dyna import BAND_NAMES, DynaConfig, OnlineModel, train_in_env
from wmhri.env import HRIEnv, ImageBank
from wmhri.errors import UsageError, WmhriError
from wmhri.evaluation import policy_accuracy
from wmhri.imagination import (
    Curve,
    DreamConfig,
    Optimism,
    episodes_to_solve,
    first_perfect,
    imagined_success,
    train_in_dream,
)
from wmhri.model import MDNConfig, WorldModel
from wmhri.params import SEED_MAX, check_options
from wmhri.rnn import RECURRENT, RecurrentM, WithState
from wmhri.rollout import Observer, RecurrentObserver
from wmhri.runtime import seed_everything
from wmhri.sources import (
    INPUT_NOISE_DEFAULT,
    READS_M,
    SOURCE_DEFAULTS,
    SOURCES,
    SourceDefaults,
)
from wmhri.tasks import get_task
from wmhri.training import FitConfig
from wmhri.vision import VAE

AGENT_STREAM = 1  # the agent's random stream is seeded apart from the env's (seed alone)
ONLINE_EPOCHS_REAL = 4  # real with --train-model: the paper's 4 epochs of M per episode
# A dream C's greedy success inside M: imagined episodes, and the seeds of their draws (the
# same for every C, so C's of one M are compared on the same imagined humans)
IMAGINED_CHECK, CHECK_SEED = 2000, 0
IMAGINES = ("dream", "mixed")  # the sources that learn from imagined steps


@dataclass(frozen=True)
class Settings:
    """Every setting of one controller run; `None` fields take the source's default."""

    source: str = "real"  # real, dream, mixed or baseline
    episodes: int | None = None  # training episodes (imagined ones for dream)
    epsilon_decay: int | None = None  # episodes over which epsilon decays to its floor
    replay_ratio: float | None = None  # gradient updates per stored transition
    epsilon_end: float | None = None  # exploration left after the decay
    hidden: int = ControllerConfig.hidden  # hidden units of the Q-network
    gamma: float = ControllerConfig.gamma  # discount
    lr: float = ControllerConfig.lr  # Adam learning rate
    batch_size: int = ControllerConfig.batch_size  # DQN minibatch
    target_every: int = ControllerConfig.target_every  # updates between target syncs
    temperature: float = DreamConfig.temperature  # M's sampling temperature
    parallel: int = DreamConfig.parallel  # dream: imagined episodes stepped together
    imagined_per_real: int = DynaConfig.imagined_per_real  # mixed: imagined updates per step
    imagine_until: float | None = None  # mixed: imagination stops after this (1: never)
    model_epochs: int = DynaConfig.model_epochs  # mixed: epochs of M after each episode
    # M online: at most this many minibatches a refit (0: no cap). 32 binds only once the
    # data outgrow model_epochs' passes; mixed's C's acted the same at 0.77-0.80x the time
    # on two draws (README, "A refit capped at 32 by default")
    model_refit_steps: int = 32
    model_batch_size: int = DynaConfig.model_batch_size  # M online: minibatch
    model_lr: float = DynaConfig.model_lr  # M online: Adam learning rate
    model_ensemble: int = 1  # mixed: members of the online M (2+ for a gate; others ignore)
    model_uncertainty: str = "ensemble"  # mixed: members as bootstrap models or dropout masks
    gate_quantile: float = DynaConfig.gate_quantile  # mixed: the gate's quantile (0: none)
    imagine_epsilon: float = DynaConfig.imagine_epsilon  # mixed: imagined actions' epsilon
    act_plan: int = DynaConfig.act_depth  # mixed: plan real actions this deep in M (0: C's)
    act_plan_samples: int = DynaConfig.act_samples  # mixed: planning's samples per branch
    optimism: float | None = None  # mixed, dream: reward for an untried pair (0: off)
    optimism_where: str | None = None  # untried anywhere, or at known inputs
    explore: str | None = None  # real, mixed, baseline: a real step's exploration (EXPLORE)
    input_noise: float | None = None  # real, mixed, baseline: V's posterior noise on C's inputs
    train_model: bool = False  # real: also grow M online, as the paper did
    restarts: int = 1  # dream: C's trained (seeds seed, seed + 1, ...); the best in M is kept
    imagined_reward: str = DreamConfig.reward  # dream, mixed: M's likeliest class, or its mean
    probe_every: int = 5  # episodes between policy-accuracy checks on the bank
    seed: int = 0  # C's initialisation, its exploration and the env

    def resolved(self) -> Settings:
        """The source's defaults filled in, every range checked (a `UsageError` names it)."""
        if self.source not in SOURCES:
            raise UsageError(f"--source must be one of {', '.join(SOURCES)}, got {self.source!r}")
        if self.train_model and self.source != "real":
            raise UsageError(
                "--train-model applies to --source real only (mixed always trains "
                "its own M; dream uses --mdn)"
            )
        if self.restarts != 1 and self.source != "dream":
            raise UsageError(
                f"--restarts applies to --source dream only (it keeps the C that does best "
                f"inside M); give --source dream or leave --restarts at 1, got {self.restarts}"
            )
        if self.explore not in (None, "uniform") and self.source == "dream":
            raise UsageError(
                f"--explore applies to the sources with real steps (real, mixed, baseline); "
                f"a dream's exploration is free: leave --explore out, got {self.explore!r}"
            )
        if self.input_noise not in (None, 0) and self.source == "dream":
            raise UsageError(
                f"--input-noise applies to the sources with real steps (real, mixed, "
                f"baseline): a dream's inputs are M's draws, with no V posterior to draw "
                f"from; leave --input-noise out, got {self.input_noise:g}"
            )
        if self.imagined_reward != "class" and self.source not in IMAGINES:
            raise UsageError(
                f"--imagined-reward applies to --source dream and mixed only (what an "
                f"imagined step pays C); give one of them or leave --imagined-reward at "
                f"class, got {self.imagined_reward!r}"
            )
        d = dataclasses.asdict(SOURCE_DEFAULTS[self.source])
        s = dataclasses.replace(self, **{k: v for k, v in d.items() if getattr(self, k) is None})
        if s.input_noise is None:
            noise = 0.0 if s.source == "dream" else INPUT_NOISE_DEFAULT
            s = dataclasses.replace(s, input_noise=noise)
        per_source = tuple(f.name for f in dataclasses.fields(SourceDefaults))
        check_options("source", **{k: getattr(s, k) for k in per_source})
        skip = {*per_source, "source", "seed", "train_model"}
        shared = [f.name for f in dataclasses.fields(s) if f.name not in skip]
        check_options("controller", **{k: getattr(s, k) for k in shared})
        check_options("", seed=s.seed)
        if s.seed + s.restarts - 1 > SEED_MAX:
            raise UsageError(
                f"--seed {s.seed} with --restarts {s.restarts} runs past the last seed "
                f"{SEED_MAX}; give a lower --seed"
            )
        if s.source == "mixed":
            check_imagines(s)
        if s.source == "mixed" and s.gate_quantile > 0 and s.model_ensemble < 2:
            raise UsageError(
                "--gate-quantile needs an ensemble M to measure disagreement: "
                "add --model-ensemble 5 (or set --gate-quantile 0)"
            )
        return s

    def controller_config(self, obs_dim: int) -> ControllerConfig:
        return ControllerConfig(
            obs_dim=obs_dim,
            hidden=self.hidden,
            gamma=self.gamma,
            lr=self.lr,
            batch_size=self.batch_size,
            replay_ratio=self.replay_ratio,
            target_every=self.target_every,
            epsilon_decay=self.epsilon_decay,
            epsilon_end=self.epsilon_end,
            input_noise=self.input_noise or 0.0,
        )


def from_params(params: dict[str, Any], source: str) -> dict[str, Any]:
    """The settings a params file gives for `source`: the shared `controller` keys and
    that source's entry under `controller.sources` (its `needs` is for dvc.yaml only).
    `optimism` and `optimism_where` live in the entries of the sources that imagine (dream
    and mixed, each its own), `imagine_until` in mixed's, `explore` in the entries of the
    sources with real steps. `controller.restarts` is the dream source's alone,
    `controller.input_noise` the sources' with real steps, `controller.imagined_reward`
    the sources' that imagine."""
    skip = {"sources", "input_noise"} if source == "dream" else {"sources", "restarts"}
    if source not in IMAGINES:
        skip.add("imagined_reward")
    shared = {k: v for k, v in params["controller"].items() if k not in skip}
    own = {k: v for k, v in params["controller"]["sources"][source].items() if k != "needs"}
    return shared | own


@dataclass
class Learnt:
    """What a run returns: the trained agent, its curve, and M when it grew one online."""

    agent: DQN
    curve: Curve
    imagined: int
    online: OnlineModel | None
    audit: np.ndarray | None = None  # mixed with a gate: [episode, *count per band] rows
    in_model: float | None = None  # dream: C's greedy success inside M (`imagined_success`)
    restarts: list[dict] | None = None  # dream with restarts: every C tried (`learn_best`)
    kept_seed: int | None = None  # dream with restarts: the seed of the C kept

    @property
    def final_success_rate(self) -> float:
        """Training success over the last 100 episodes (with the run's exploration)."""
        return float(np.mean(self.curve.successes[-100:]))

    def summary(self, settings: Settings) -> dict[str, Any]:
        """The run's metrics: final training success, episodes (and real steps) to solve."""
        c = self.curve
        solved = episodes_to_solve(c.successes)
        return {
            "source": settings.source,
            "seed": settings.seed,
            "episodes": settings.episodes,
            "final_success_rate": self.final_success_rate,
            "episodes_to_solve": solved,
            "real_steps_to_solve": c.real_steps[solved - 1] if solved else None,
            "real_steps": c.real_steps[-1],
            "imagined_transitions": self.imagined,
            # diagnostic: the first check at which the greedy action was optimal on every
            # bank image (bank labels read by the check only; a real robot has none)
            "episodes_to_accurate": first_perfect(c),
            "final_policy_accuracy": c.probe_values[-1] if c.probe_values else None,
            **self.audit_summary(),
            **self.dream_summary(),
        }

    def dream_summary(self) -> dict[str, Any]:
        """A dream C: its greedy success inside M; with restarts, every C tried and the
        seed of the one kept."""
        if self.in_model is None:
            return {}
        out: dict[str, Any] = {"imagined_success": self.in_model}
        if self.restarts is not None:
            imagined = sum(r["imagined"] for r in self.restarts)
            out |= {"kept_seed": self.kept_seed, "restarts": self.restarts}
            out |= {"imagined_all_restarts": imagined}
        return out

    def audit_summary(self) -> dict[str, Any]:
        """With a gate: imagined transitions per disagreement band over the whole run."""
        if self.audit is None:
            return {}
        totals = self.audit[:, 1:].sum(0)
        return {"gate_bands": dict(zip(BAND_NAMES, map(int, totals), strict=True))}

    def arrays(self) -> dict[str, np.ndarray]:
        """The learning curve as a controller artefact stores it."""
        return {
            "curve_return": np.array(self.curve.returns, np.float32),
            "curve_success": np.array(self.curve.successes),
            "curve_real_steps": np.array(self.curve.real_steps, np.int64),
        }

    def curve_rows(self) -> np.ndarray:
        """Per episode: episode, return, success, 20-episode success rate, real steps."""
        s = np.array(self.curve.successes, np.float64)
        n = np.arange(1, len(s) + 1)
        rate = np.convolve(s, np.ones(20), "full")[: len(s)] / np.minimum(n, 20)
        return np.column_stack([n, self.curve.returns, s, rate, self.curve.real_steps])


def learn(
    s: Settings,
    v: VAE,
    bank: ImageBank,
    gen: torch.Generator,
    device: torch.device,
    model: WorldModel | RecurrentM | None = None,
    initial: np.ndarray | None = None,
    bar: Callable | None = None,
    known: tuple[np.ndarray, np.ndarray] | None = None,
) -> Learnt:
    """Train C as `s.source` says: in the env (real, baseline, mixed) or in `model` (dream,
    from the `initial` latents). With a recurrent `model`, C reads [z, h]: h from stepping
    it in the dream, from running it over the latents as they arrive in the env (real,
    mixed); mixed then imagines in `model` from the real [z, h] it saw (no online M).
    Every `probe_every` episodes the greedy policy is checked on the bank's images against
    the optimal action, a diagnostic that learns nothing (and that only a task whose every
    state is its own view, read by a C without memory, allows). Dream, and mixed in a
    recurrent `model`, with `s.optimism`: `known` holds the real inputs M learnt from (C's,
    [z, h] with a recurrent M) and their actions, and an imagined pair none of them took
    pays `s.optimism` (R-MAX). Mixed in its online M counts C's own real steps instead."""
    recurrent = isinstance(model, RECURRENT)
    observer = Observer(v, bank.images)
    if recurrent and s.source != "dream":
        observer = RecurrentObserver(observer, model)
    rng = np.random.default_rng([s.seed, AGENT_STREAM])
    obs_dim = v.cfg.latent + (model.memory if recurrent else 0)
    agent = DQN(s.controller_config(obs_dim), rng, device=device)

    def accuracy(a: DQN) -> float:
        return policy_accuracy(a.greedy, observer.latents, bank.states)

    probe = accuracy if get_task(bank.task).observable and not recurrent else None
    if s.source == "dream":
        dream = DreamConfig(
            parallel=s.parallel, temperature=s.temperature, reward=s.imagined_reward
        )
        dynamics = WithState(model) if recurrent else model
        start = dynamics.start(initial) if recurrent else initial
        hope = None
        if s.optimism and known is None:
            raise UsageError("dream with optimism needs the pairs M's data tried (known)")
        if s.optimism:
            hope = Optimism(*map(torch.from_numpy, known), s.optimism, s.optimism_where)
        curve, imagined = train_in_dream(
            agent, dynamics, start, s.episodes, dream, gen, bar, probe, s.probe_every, hope
        )
        draws = torch.Generator().manual_seed(CHECK_SEED), np.random.default_rng(CHECK_SEED)
        check = imagined_success(agent.greedy, dynamics, start, IMAGINED_CHECK, dream, *draws)
        return Learnt(agent, curve, imagined, None, in_model=check)
    online = fixed = tried = None
    if s.source == "mixed" and recurrent:  # imagine in the trained recurrent M itself
        check_recurrent_mixed(s)
        fixed = WithState(model)
        if s.optimism and known is None:
            raise UsageError("mixed in a trained M with optimism needs the pairs M's data tried")
        if s.optimism:  # what M knows is its own data, not C's buffer
            tried = tuple(map(torch.from_numpy, known))
    elif s.source == "mixed" or s.train_model:
        epochs = s.model_epochs if s.source == "mixed" else ONLINE_EPOCHS_REAL
        fit_cfg = FitConfig(epochs, s.model_batch_size, s.model_lr, s.model_refit_steps)
        members = s.model_ensemble if s.source == "mixed" else 1
        cfg = MDNConfig(latent=v.cfg.latent, ensemble=members, uncertainty=s.model_uncertainty)
        online = OnlineModel(cfg, fit_cfg, gen, device)
    dyna = None
    if s.source == "mixed":
        dyna = DynaConfig(
            imagined_per_real=s.imagined_per_real,
            imagine_until=s.imagine_until,
            temperature=s.temperature,
            gate_quantile=s.gate_quantile,
            imagine_epsilon=s.imagine_epsilon,
            act_depth=s.act_plan,
            act_samples=s.act_plan_samples,
            optimism=s.optimism,
            optimism_where=s.optimism_where,
            reward=s.imagined_reward,
        )
    env = HRIEnv(task=bank.task, image_bank=bank)
    curve, imagined, audit = train_in_env(
        agent,
        env,
        observer,
        s.episodes,
        s.seed,
        online,
        dyna,
        bar,
        probe,
        s.probe_every,
        fixed,
        tried,
        explore=s.explore,
    )
    return Learnt(agent, curve, imagined, online, audit)


def learn_best(
    s: Settings,
    v: VAE,
    bank: ImageBank,
    device: torch.device,
    model: WorldModel | RecurrentM,
    initial: np.ndarray,
    bar: Callable[[int], Callable | None] = lambda k: None,
    known: tuple[np.ndarray, np.ndarray] | None = None,
) -> Learnt:
    """Dream with `s.restarts` K: K C's, of seeds s.seed .. s.seed + K - 1, each trained as
    `train-controller --seed` that seed alone would train it, and the one with the highest
    greedy success inside M kept (ties: the lower seed). No label is read. Torch's global
    generator is seeded here, before each C, because a lone run's C starts from the stage
    seeding it (its initial weights are drawn from it). `bar(k)` is the progress bar of the
    k-th C. The kept run records every C tried (seed, greedy success in M, training
    success, imagined transitions) and its own seed."""
    best, tried = None, []
    for k in range(s.restarts):
        one = dataclasses.replace(s, seed=s.seed + k, restarts=1)
        run = learn(one, v, bank, seed_everything(one.seed), device, model, initial, bar(k), known)
        tried.append(
            {
                "seed": one.seed,
                "imagined_success": run.in_model,
                "final_success_rate": run.final_success_rate,
                "imagined": run.imagined,
            }
        )
        if best is None or run.in_model > best.in_model:  # strict: ties keep the lower seed
            best = run
            best.kept_seed = one.seed
    best.restarts = tried
    return best


def check_imagines(s: Settings) -> None:
    """Refuse a mixed run that would learn from real steps alone: M is first used after
    the warm-up episodes, imagination stops after `imagine_until` of the episodes, and
    `imagined_per_real` 0 imagines nothing (planning real actions in M uses it too)."""
    warmup, until, n = DynaConfig.warmup_episodes, s.imagine_until, s.episodes
    imagines = s.imagined_per_real > 0 and until * n > warmup
    if n > warmup and (s.act_plan > 0 or imagines):
        return
    fix = _imagining_fix(s, warmup)
    raise UsageError(
        f"--source mixed uses M only after {warmup} warm-up episodes and imagines until "
        f"--imagine-until {until:g} of --episodes {n}, {s.imagined_per_real} imagined "
        f"updates a real step: this run would learn from real steps alone; {fix}"
    )


def _imagining_fix(s: Settings, warmup: int) -> str:
    """What to change so that a mixed run uses M (`check_imagines`)."""
    if s.imagined_per_real == 0 and s.act_plan == 0:
        return "give --imagined-per-real 1 or more"
    if s.act_plan > 0:  # planning uses M from the first episode after the warm-up
        return f"give --episodes {warmup + 1} or more"
    if s.imagine_until == 0:
        return f"give --imagine-until 1.0 and --episodes {warmup + 1} or more"
    return (
        f"give --episodes {int(warmup / s.imagine_until) + 1} or more (or a larger --imagine-until)"
    )


def check_needs(path, params: dict[str, Any], source: str, arch: str, mdn) -> None:
    """With the rnn arch the real and mixed sources read M's h, so DVC must train M before
    them: their `needs` in the params file must be M's path (compared as absolute paths)."""
    needs = params["controller"]["sources"].get(source, {}).get("needs")
    if arch == "rnn" and source in READS_M and os.path.abspath(needs) != os.path.abspath(mdn):
        raise UsageError(
            f"{path}: with mdn.arch rnn the {source} source reads {mdn} (C reads M's "
            f"h); set controller.sources.{source}.needs: {mdn} so DVC trains M first "
            f"(dvc exp run -S controller.sources.{source}.needs={mdn})"
        )


def check_matched_baseline(path, params: dict[str, Any]) -> None:
    """The baseline is mixed's matched model-free DQN: the report divides mixed's episodes
    to solve by the baseline's, which means something only if both get the same episodes
    and ε schedule, and the baseline as many updates per real step as mixed makes (its own
    real replay plus `imagined_per_real`). A variant that changes mixed's budget must
    change the baseline's with it."""
    c = params["controller"]
    mixed, base = c["sources"]["mixed"], c["sources"]["baseline"]
    for key in ("episodes", "epsilon_decay", "epsilon_end"):
        if base[key] != mixed[key]:
            raise UsageError(
                f"{path}: controller.sources.baseline.{key} is {base[key]} but mixed's is "
                f"{mixed[key]}; the baseline is mixed's matched DQN, so set both "
                f"(dvc exp run -S controller.sources.baseline.{key}={mixed[key]})"
            )
    updates = mixed["replay_ratio"] + c["imagined_per_real"]
    if abs(base["replay_ratio"] - updates) > 1e-9:
        raise UsageError(
            f"{path}: controller.sources.baseline.replay_ratio is {base['replay_ratio']:g} but "
            f"mixed makes {updates:g} updates a real step (its replay_ratio "
            f"{mixed['replay_ratio']:g} + imagined_per_real {c['imagined_per_real']}); set "
            f"the baseline's to {updates:g}"
        )


def check_source_params(path, params: dict[str, Any], mdn) -> None:
    """Every source's settings as a params file gives them, checked as train-controller
    would check them (ranges, combinations, `needs`), before any stage runs; then the
    baseline against mixed (`check_matched_baseline`)."""
    arch = params["mdn"]["arch"]
    for source in SOURCES:
        check_needs(path, params, source, arch, mdn)
        s = Settings(source=source, **from_params(params, source))
        try:
            if arch == "rnn" and source == "mixed":
                check_recurrent_mixed(s)
            s.resolved()
        except UsageError as exc:
            raise UsageError(f"{path}: controller.sources.{source}: {exc}") from None
    check_matched_baseline(path, params)
    check_restarts_apart(path, params)


def check_restarts_apart(path, params: dict[str, Any]) -> None:
    """With `controller.restarts` K, the dream C of pipeline seed S is the best of seeds
    S .. S + K - 1, so `seeds` closer than K apart would train shared C's (and could keep
    the same one twice): refused (the file's fault, exit 1), as the report takes the seeds
    as independent."""
    k, seeds = params["controller"]["restarts"], sorted(params["seeds"])
    for a, b in zip(seeds, seeds[1:], strict=False):
        if b - a < k:
            raise WmhriError(
                f"{path}: controller.restarts {k} trains dream seeds {a}..{a + k - 1} for "
                f"seed {a}, overlapping seed {b}'s; space `seeds` at least {k} apart "
                f"(e.g. {[seeds[0] + k * i for i in range(len(seeds))]})"
            )


def check_recurrent_mixed(s: Settings) -> None:
    """Mixed learning with a recurrent M imagines in that M as trained (no online M), so
    what needs an online or an ensemble M is refused by name (the online M's own settings,
    `model_epochs`, `model_refit_steps`, `model_lr`, `model_batch_size`, are unused)."""
    wanted = {"--gate-quantile": s.gate_quantile > 0, "--act-plan": s.act_plan > 0,
              "--model-ensemble": s.model_ensemble > 1}  # fmt: skip
    for option, given in wanted.items():
        if given:
            raise UsageError(
                f"{option} needs mixed's online MLP M; with --arch rnn mixed imagines in "
                f"--mdn's recurrent M as trained: leave {option} at its default"
            )
