"""The one training loop, for the VAE and the world model alike.

It knows nothing of the model: it shuffles a dict of tensors into minibatches, calls
`loss_fn(batch) -> loss`, steps Adam, and records per-epoch train and validation loss.
"""

from __future__ import annotations

import copy
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

from wmhri.console import progress
from wmhri.errors import WmhriError
from wmhri.optim import Adam
from wmhri.runtime import device_of

Batch = dict[str, torch.Tensor]


@dataclass(frozen=True)
class FitConfig:
    """Optimisation settings shared by every trained module."""

    epochs: int
    batch_size: int
    lr: float
    # At most this many minibatches in all (0: every epoch in full). Online M's refits use
    # it so a refit's cost stops growing with the data: the last epoch run is cut short.
    max_steps: int = 0


def batches(data: Batch, batch_size: int, gen: torch.Generator | None):
    """Minibatches of `data` (all tensors share their first axis); shuffled if `gen` given."""
    n = len(next(iter(data.values())))
    order = torch.randperm(n, generator=gen) if gen is not None else torch.arange(n)
    for start in range(0, n, batch_size):
        idx = order[start : start + batch_size]
        yield {k: v[idx.to(v.device)] for k, v in data.items()}


def fit(
    module: nn.Module,
    loss_fn: Callable[[Batch], torch.Tensor],
    train: Batch,
    val: Batch | None,
    cfg: FitConfig,
    gen: torch.Generator,
    description: str,
    show_progress: bool = True,
    keep_best: bool = False,
    opt: Adam | None = None,
) -> np.ndarray:
    """Train `module` in place; returns the (epochs, 3) curve: epoch, train loss, val loss
    (with `cfg.max_steps`, a row per epoch run, the last one perhaps cut short).

    Losses are per-sample means. With `keep_best` the module ends with the weights of its
    best validation epoch (early stopping without cutting the curve short). Without `val`
    the validation column is NaN; pass `opt` to keep Adam's state across calls (online
    training). A non-finite loss stops training with an error naming the epoch, so no
    broken model is written.
    """
    opt = opt or Adam(module.parameters(), lr=cfg.lr)
    device = device_of(module)  # the data moves to the model, once
    train = {k: v.to(device) for k, v in train.items()}
    val = None if val is None else {k: v.to(device) for k, v in val.items()}
    keep_best = keep_best and val is not None
    best, best_loss = copy.deepcopy(module.state_dict()), float("inf")
    curve = np.zeros((cfg.epochs, 3), np.float32)
    epochs, steps = range(cfg.epochs), 0
    for epoch in progress(epochs, cfg.epochs, description) if show_progress else epochs:
        module.train()
        total, seen = 0.0, 0
        for batch in batches(train, cfg.batch_size, gen):
            loss = loss_fn(batch)
            if not torch.isfinite(loss):
                raise WmhriError(
                    f"{description}: loss became {loss.item()} at epoch "
                    f"{epoch + 1}; lower --lr or check the input data"
                )
            opt.zero_grad()
            loss.backward()
            opt.step()
            m = len(next(iter(batch.values())))
            total, seen, steps = total + loss.item() * m, seen + m, steps + 1
            if cfg.max_steps and steps >= cfg.max_steps:
                break
        curve[epoch] = (epoch + 1, total / seen, evaluate(module, loss_fn, val, cfg))
        if keep_best and np.isfinite(curve[epoch, 2]) and curve[epoch, 2] <= best_loss:
            best, best_loss = copy.deepcopy(module.state_dict()), float(curve[epoch, 2])
        if cfg.max_steps and steps >= cfg.max_steps:
            curve = curve[: epoch + 1]
            break
    if keep_best:
        module.load_state_dict(best)
    module.eval()
    return curve


@torch.no_grad()
def evaluate(
    module: nn.Module, loss_fn: Callable[[Batch], torch.Tensor], data: Batch | None, cfg: FitConfig
) -> float:
    """Mean per-sample loss over `data` in eval mode (NaN without data)."""
    if data is None or len(next(iter(data.values()))) == 0:
        return float("nan")
    module.eval()
    total, n = 0.0, 0
    for batch in batches(data, max(cfg.batch_size, 256), None):
        m = len(next(iter(batch.values())))
        total, n = total + loss_fn(batch).item() * m, n + m
    return total / n


def class_weights(classes: torch.Tensor, n: int, balance: float) -> torch.Tensor:
    """Per-class weights (n,) of observed `classes`, proportional to frequency ** -balance
    and scaled so the weights average 1 over the observations: 0 weighs every observation
    alike; 1 gives every class that occurs the same total weight, so the rare outcomes that
    tell states apart (a handover's +5, a put-back's 0) are not drowned by the commonest
    one (random play's -5). A class never observed gets 0."""
    counts = torch.bincount(classes, minlength=n).to(torch.float64)
    seen = counts > 0
    w = torch.zeros(n, dtype=torch.float64)
    w[seen] = counts[seen] ** -balance
    w *= counts.sum() / (w * counts).sum()
    return w.to(torch.float32)
