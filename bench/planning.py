"""Decision-time planning: milliseconds per expectimax decision in default-size M's (the
MLP M on z, the rnn M on C's input [z, h] through `WithState`, an ensemble of 5 and MC
dropout with 5 masks).

Run `.venv/bin/python -m bench.planning` from the project root; needs no artefacts (M and
C are randomly initialised: the cost does not depend on their weights). Each decision plans
from one latent, as `planning_policy` does inside an episode; a greedy decision (one call of
C) is timed beside it for scale. Each M's planner is also timed without `step_samples`
(`EveryCopy`: its networks run on all K copies of each branch), alternated with it in
rounds, so their ratio is measured side by side.
"""

from __future__ import annotations

import os
import platform
import statistics
import time

import numpy as np
import torch

from wmhri.controller import ControllerConfig, QNet, greedy_policy
from wmhri.imagination import Dynamics
from wmhri.model import MDNConfig, Step, WorldModel, build_world_model
from wmhri.planning import PlanConfig, planning_policy
from wmhri.rnn import RecurrentWorldModel, RNNConfig, WithState
from wmhri.runtime import set_threads
from wmhri.task import N_ACTIONS

DECISIONS = 200  # timed decisions per policy, after as many warm-up ones
ROUNDS = 5  # alternations of the two planners; each figure is the best round's median


class EveryCopy:
    """M through `step` and `reward_probs` only (no `step_samples`): the planner then steps
    every (node, action, sample) row, the definition of what `step_samples` shortens."""

    def __init__(self, model: Dynamics) -> None:
        self.model = model

    def step(
        self,
        z: torch.Tensor,
        a: torch.Tensor,
        temperature: float = 1.0,
        generator: torch.Generator | None = None,
    ) -> Step:
        return self.model.step(z, a, temperature, generator)

    def reward_probs(
        self, z: torch.Tensor, a: torch.Tensor, generator: torch.Generator | None = None
    ) -> torch.Tensor:
        return self.model.reward_probs(z, a, generator)


def ms_per_decision(policy, latents: np.ndarray) -> float:
    """Median wall time of one decision, in milliseconds, over `latents` (N, D)."""
    for x in latents:  # warm-up: the fused weights, the allocator, the caches
        policy(x)
    times = []
    for x in latents:
        start = time.perf_counter()
        policy(x)
        times.append(time.perf_counter() - start)
    return 1e3 * statistics.median(times)


def rows_per_decision(cfg: PlanConfig) -> int:
    """Rows M steps in one decision: 4K + (4K)^2 + ... + (4K)^depth."""
    return sum((N_ACTIONS * cfg.samples) ** level for level in range(1, cfg.depth + 1))


def side_by_side(model, q, cfg: PlanConfig, latents: np.ndarray) -> tuple[float, float]:
    """ms per decision with `step_samples` and stepping every copy, alternated in rounds."""
    gen = torch.Generator().manual_seed(0)
    plans = {"step_samples": [], "every copy": []}
    for _ in range(ROUNDS):
        plans["step_samples"].append(ms_per_decision(planning_policy(model, q, cfg, gen), latents))
        every = planning_policy(EveryCopy(model), q, cfg, gen)
        plans["every copy"].append(ms_per_decision(every, latents))
    return min(plans["step_samples"]), min(plans["every copy"])


def main() -> None:
    set_threads()
    torch.manual_seed(0)
    model, q = WorldModel(MDNConfig(latent=4)), QNet(ControllerConfig(obs_dim=4))
    cfg, gen = PlanConfig(depth=2, samples=8), torch.Generator().manual_seed(0)
    latents = torch.randn(DECISIONS, 4, generator=gen).numpy()
    plan, plain = side_by_side(model, q, cfg, latents)
    greedy = ms_per_decision(greedy_policy(q), latents)
    rows = rows_per_decision(cfg)
    print(
        f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"{torch.get_num_threads()} torch threads, torch {torch.__version__}"
    )
    print(f"expectimax depth {cfg.depth}, K = {cfg.samples}: {plan:.2f} ms per decision")
    leaves = (N_ACTIONS * cfg.samples) ** cfg.depth
    pairs = rows // cfg.samples
    print(f"  M's networks run on {pairs:,} (node, action) pairs, draws on {rows:,} rows;")
    print(f"  leaves: {leaves:,}")
    print(f"  {rows / plan * 1e3:,.0f} drawn rows/s; greedy C alone: {greedy:.3f} ms per decision")
    print(f"  stepping every copy of a branch: {plain:.2f} ms per decision ({plain / plan:.2f}x)")
    rnn = WithState(RecurrentWorldModel(RNNConfig(latent=4)).eval())
    inputs = np.concatenate([latents, np.zeros((DECISIONS, rnn.model.memory), np.float32)], 1)
    q_rnn = QNet(ControllerConfig(obs_dim=inputs.shape[1]))  # C on [z, h]
    plan, plain = side_by_side(rnn, q_rnn, cfg, inputs)
    print(f"rnn M ([z, h], GRU of {rnn.model.memory}): {plan:.2f} ms per decision; stepping")
    print(f"  every copy: {plain:.2f} ms per decision ({plain / plan:.2f}x)")
    for uncertainty in ("ensemble", "dropout"):
        members = build_world_model(MDNConfig(latent=4, ensemble=5, uncertainty=uncertainty))
        plan, plain = side_by_side(members.eval(), q, cfg, latents)
        print(f"{uncertainty} M of 5: {plan:.2f} ms per decision; stepping every copy:")
        print(f"  {plain:.2f} ms per decision ({plain / plan:.2f}x)")


if __name__ == "__main__":
    main()
