"""The fast path of M's imagined step: fused weights, inverse-CDF sampling, block threads.

`WorldModel.sample` in `wmhri/model.py` is the readable definition of one imagined step;
`step` here computes the same function (a test holds them equal) several times faster on
a CPU, because imagination steps thousands of small rows at a time:

- the three MLPs run as four bias-free matmuls (`fuse`), rebuilt only when a weight changes;
- only the drawn component's mean and scale are gathered and squashed;
- batches over `STEP_BLOCK` rows run in blocks, one per core, each in a core's cache;
- `step_samples` (the planner's K draws of each branch) runs the MLPs once per distinct
  row, in one block.
"""

from __future__ import annotations

import contextlib
import math
import os
import threading
import weakref
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from typing import TYPE_CHECKING, NamedTuple

import torch

from wmhri.task import N_ACTIONS, REWARD_VALUES

if TYPE_CHECKING:
    from wmhri.model import Step, WorldModel

REWARDS = torch.tensor(REWARD_VALUES)
STEP_BLOCK = 2048  # rows per block of a batched imagined step (fits a core's L2 cache)
_POOL: tuple[int, ThreadPoolExecutor] | None = None  # (threads, pool), made on first use
_POOL_LOCK = threading.Lock()  # torch's thread count is process-wide: one caller at a time


def _forget_pool() -> None:
    """A forked child has none of the pool's threads: it makes its own on first use."""
    global _POOL
    _POOL = None


os.register_at_fork(after_in_child=_forget_pool)


class FusedWeights(NamedTuple):
    """M's three MLPs laid out for inference.

    Each MLP's hidden layer gets a block of `width` = H + 1, rounded up to a multiple of 4,
    units: its H units, one unit that is always 1, and zero padding. The constant unit
    carries each next layer's bias, so no matmul needs a separate bias pass over its
    output; the one-hot action input carries the first layer's bias. The first layers of
    the three MLPs run as one matmul.
    """

    width: int
    first: torch.Tensor  # (D + A, 3 * width)
    second: tuple[torch.Tensor, ...]  # 3 x (width, width)
    third: tuple[torch.Tensor, ...]  # (width, K(1+2D)), (width, 4), (width, 1)


def step(
    model: WorldModel,
    z: torch.Tensor,
    a: torch.Tensor,
    u: torch.Tensor,
    noise: torch.Tensor,
    temperature: float,
) -> Step:
    """`model.sample(z, a, u, noise, temperature)`, fast: z (B, D), a (B,), u (B, 1)."""
    from wmhri.model import Step

    if temperature != 1.0:
        noise = noise * math.sqrt(temperature)
    a, back = a.long(), z.device
    device = _cache(model)[0][0].device
    if device.type != "cpu":  # one block: a GPU wants the whole batch at once
        u, noise, z, a = (t.to(device) for t in (u, noise, z, a))
        return Step(*(t.to(back) for t in _step_block(model, z, a, u, noise, temperature)))
    if len(z) <= STEP_BLOCK:
        return _step_block(model, z, a, u, noise, temperature)
    fused_weights(model)  # build the shared weights once, before the threads read them

    def block(i: int) -> Step:
        rows = slice(i, i + STEP_BLOCK)
        with torch.inference_mode():  # inference mode is per thread
            return _step_block(model, z[rows], a[rows], u[rows], noise[rows], temperature)

    parts = run_blocks(block, len(z), STEP_BLOCK)
    return Step(*(torch.cat(t) for t in zip(*parts, strict=True)))


def run_blocks(block, rows: int, size: int) -> list:
    """`block(i)` for every block start i of `rows` rows in blocks of `size`, in order,
    on the pool's threads (`_block_pool`)."""
    with _block_pool() as pool:
        return list(pool.map(block, range(0, rows, size)))


def step_samples(
    model: WorldModel,
    z: torch.Tensor,
    a: torch.Tensor,
    samples: int,
    u: torch.Tensor,
    noise: torch.Tensor,
    temperature: float,
) -> Step:
    """`step` of the rows of z (B, D), a (B,) each repeated `samples` times, given the
    repeated batch's u (B S, 1) and noise (B S, D): the MLPs run on the B distinct rows
    (in one block: B S draws hold (B S, K) floats, not the (B S, K(1 + 2D)) head), only
    the draws on all B S."""
    from wmhri.model import Step

    if temperature != 1.0:
        noise = noise * math.sqrt(temperature)
    back, device = z.device, _cache(model)[0][0].device
    u, noise, z, a = (t.to(device) for t in (u, noise, z, a.long()))
    pair = torch.arange(len(z), device=device).repeat_interleave(samples)  # (B S,)
    return Step(*(t.to(back) for t in _step_block(model, z, a, u, noise, temperature, pair)))


def _step_block(
    model: WorldModel,
    z: torch.Tensor,
    a: torch.Tensor,
    u: torch.Tensor,
    noise: torch.Tensor,
    temperature: float,
    pair: torch.Tensor | None = None,
) -> Step:
    """`step` on one block, given its uniforms u (N, 1) and scaled noise (N, D): one draw
    per row (N = B), or with `pair` draw i from row `pair[i]` (`step_samples`)."""
    from wmhri.model import Step

    out, reward_logits, done_logit = fused_forward(model, z, a)
    reward, done = REWARDS.to(z.device, z.dtype)[reward_logits.argmax(-1)], done_logit > 0
    if pair is not None:
        reward, done = reward[pair], done[pair]
    return Step(draw(out, u, noise, temperature, model.cfg, pair), reward, done)


def draw(
    out: torch.Tensor,
    u: torch.Tensor,
    noise: torch.Tensor,
    temperature: float,
    cfg,
    pair: torch.Tensor | None = None,
    order: str = "kd",
) -> torch.Tensor:
    """Next latents (N, D) from raw MDN outputs (B, K(1 + 2D)), given each draw's uniform
    u (N, 1) and its noise (N, D), already scaled by sqrt(temperature). Draw i reads row
    `pair[i]` of `out` (several draws from one row: `step_samples`); without `pair`, row i
    (N = B). `order` is the layout of the means' (and the scales') K D columns: "kd", the
    MDN's own (component-major), or "dk" (dimension-major: `wmhri.fast_members`)."""
    k, d = cfg.components, cfg.latent
    # Inverse-CDF draw of each row's component: one uniform per row and a binary
    # search; several times cheaper than torch.multinomial's B*K exponentials.
    logits = out[:, :k] if temperature == 1.0 else out[:, :k] / temperature
    cdf = torch.softmax(logits, -1).cumsum_(-1)  # (B, K)
    if pair is not None:
        cdf = cdf[pair]  # (N, K): the draws' rows, never the whole (N, K(1 + 2D)) head
    pick = torch.searchsorted(cdf, u * cdf[:, -1:], right=True).clamp_max_(k - 1)  # (N, 1)
    # Only the picked component's mean and scale are gathered (one gather) and squashed.
    dims = torch.arange(d, device=out.device)
    cols = k + (pick * d + dims if order == "kd" else pick + dims * k)  # (N, D): mu_k's
    cols = torch.cat([cols, cols + k * d], 1)  # (N, 2D): mu_k's and its scale's
    picked = out.gather(1, cols) if pair is None else out[pair[:, None], cols]
    mu, raw = picked.split(d, 1)
    lo, hi = cfg.min_log_sigma, cfg.max_log_sigma
    sigma = (lo + (hi - lo) * raw.sigmoid()).exp_()
    return torch.addcmul(mu, sigma, noise)


def fused_forward(
    model: WorldModel, z: torch.Tensor, a: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """M's three MLPs at inference in four bias-free matmuls (see `FusedWeights`).

    Returns the MDN's raw output (B, K(1+2D)), reward logits (B, 4) and the
    termination logit (B,).
    """
    fused = fused_weights(model)
    x = one_hot_input(z, a, model.cfg.latent)
    hidden = torch.mm(x, fused.first).relu_()  # (B, 3P)
    p = fused.width
    outs = []
    for i, (second, third) in enumerate(zip(fused.second, fused.third, strict=True)):
        h = torch.mm(hidden[:, i * p : (i + 1) * p], second).relu_()  # (B, P)
        outs.append(torch.mm(h, third))
    return outs[0], outs[1], outs[2].squeeze(-1)


def one_hot_input(z: torch.Tensor, a: torch.Tensor, d: int) -> torch.Tensor:
    """M's input [z, one-hot a] (B, D + A), from z (B, D) and integer actions a (B,)."""
    x = torch.zeros(len(z), d + N_ACTIONS, dtype=z.dtype, device=z.device)
    x[:, :d] = z
    x.scatter_(1, d + a.long()[:, None], 1.0)
    return x


_CACHE: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()  # model -> (params, key, fused)


def _cache(model: WorldModel) -> list:
    if model not in _CACHE:
        _CACHE[model] = [list(model.parameters()), None, None]  # walked on every step
    return _CACHE[model]


def fused_weights(model, build=None):
    """The fused inference weights of `model` (`build(model)`, by default `fuse`: the
    single M's `FusedWeights`), rebuilt only when a parameter has changed."""
    entry = _cache(model)
    # Every in-place update (optimiser step, load_state_dict) bumps a tensor's version
    # counter, the one autograd uses to detect stale saved tensors; a moved or replaced
    # tensor changes its data pointer. Hashing the weights instead would cost a pass over
    # them on every step. The parameter objects themselves are those of the first call
    # (walking them again costs about 9x the key, some 30 us a step): a parameter replaced
    # by a new object (`load_state_dict(..., assign=True)`, attribute assignment), which
    # no code here does, goes unseen.
    build = build or fuse  # part of the key: one model, one layout at a time
    key = (build, *((p.data_ptr(), p._version) for p in entry[0]))
    if entry[1] != key:
        entry[1], entry[2] = key, build(model)
    return entry[2]


@torch.no_grad()
def fuse(model: WorldModel) -> FusedWeights:
    """Lay out M's weights as `FusedWeights` (exactly the same function as the MLPs)."""
    d, h = model.cfg.latent, model.cfg.hidden
    p = -(-(h + 1) // 4) * 4
    nets = (model.mdn, model.reward, model.done)
    weight = nets[0][0].weight
    first = torch.zeros(d + N_ACTIONS, 3 * p, device=weight.device, dtype=weight.dtype)
    second, third = [], []
    for i, net in enumerate(nets):
        w1, b1 = net[0].weight, net[0].bias  # (H, D + A), (H,)
        first[:, i * p : i * p + h] = w1.t()
        first[d:, i * p : i * p + h] += b1  # exactly one action input is 1
        first[d:, i * p + h] = 1.0  # the constant unit
        w2 = first.new_zeros(p, p)
        w2[:h, :h], w2[h, :h], w2[h, h] = net[2].weight.t(), net[2].bias, 1.0
        w3 = first.new_zeros(p, net[4].out_features)
        w3[:h], w3[h] = net[4].weight.t(), net[4].bias
        second.append(w2)
        third.append(w3)
    return FusedWeights(p, first, tuple(second), tuple(third))


@contextlib.contextmanager
def _block_pool() -> Iterator[ThreadPoolExecutor]:
    """Threads that each run whole blocks, with torch's own intra-op threading off.

    For matrices this small one core per block beats splitting every op across cores:
    no fork-join per op, and each block stays in one core's cache (about 10% faster on
    2 cores). Torch ops release the GIL, so the threads run in parallel.
    """
    global _POOL
    with _POOL_LOCK:
        threads = torch.get_num_threads()
        if _POOL is None or _POOL[0] != threads:
            if _POOL is not None:
                _POOL[1].shutdown()
            _POOL = (threads, ThreadPoolExecutor(threads, thread_name_prefix="wmhri-step"))
        torch.set_num_threads(1)
        try:
            yield _POOL[1]
        finally:
            torch.set_num_threads(threads)
