import numpy as np
import pytest
import torch
from torch import nn

from wmhri.errors import WmhriError
from wmhri.training import FitConfig, fit


def test_nan_loss_stops_with_the_epoch():
    module = nn.Linear(2, 1)
    data = {"x": torch.ones(8, 2)}
    calls = []

    def loss_fn(batch):
        calls.append(1)
        out = module(batch["x"]).mean()
        return out * float("nan") if len(calls) > 2 else out

    with pytest.raises(WmhriError, match="epoch 2"):
        fit(
            module,
            loss_fn,
            data,
            data,
            FitConfig(3, 4, 1e-3),
            torch.Generator(),
            "t",
            show_progress=False,
        )


def test_keep_best_restores_the_best_epoch():
    torch.manual_seed(0)
    module = nn.Linear(1, 1)
    train = {"x": torch.randn(64, 1)}
    train["y"] = 3 * train["x"]
    val = {"x": torch.randn(16, 1), "y": torch.zeros(16, 1)}  # the best val is at the start

    def loss_fn(b):
        return ((module(b["x"]) - b["y"]) ** 2).mean()

    curve = fit(
        module,
        loss_fn,
        train,
        val,
        FitConfig(30, 8, 0.05),
        torch.Generator(),
        "t",
        show_progress=False,
        keep_best=True,
    )
    best = curve[:, 2].min()
    with torch.no_grad():
        assert loss_fn(val).item() == pytest.approx(best, rel=1e-5)
    assert curve[-1, 2] > best and np.all(curve[:, 0] == np.arange(1, 31))


def test_keep_best_survives_a_nan_validation_epoch():
    module = nn.Linear(1, 1)
    data = {"x": torch.ones(8, 1)}
    calls = {"n": 0}

    def loss_fn(b):
        out = (module(b["x"]) ** 2).mean()
        if not module.training:  # validation: NaN at the first epoch only
            calls["n"] += 1
            return out * float("nan") if calls["n"] == 1 else out
        return out

    curve = fit(
        module,
        loss_fn,
        data,
        data,
        FitConfig(3, 4, 1e-2),
        torch.Generator(),
        "t",
        show_progress=False,
        keep_best=True,
    )
    assert np.isnan(curve[0, 2]) and np.isfinite(curve[1:, 2]).all()


def _counting_fit(n: int, cfg: FitConfig, seed: int = 0):
    """fit() of a linear model on n rows: the curve, each training minibatch's rows and
    loss, and the module."""
    torch.manual_seed(seed)
    module = nn.Linear(1, 1)
    data = {"x": torch.arange(n, dtype=torch.float32)[:, None]}
    seen: list[int] = []
    losses: list[float] = []

    def loss_fn(b):
        loss = ((module(b["x"]) - 1) ** 2).mean()
        if module.training:
            seen.append(len(b["x"]))
            losses.append(loss.item())
        return loss

    curve = fit(module, loss_fn, data, None, cfg, torch.Generator().manual_seed(seed), "t", False)
    return curve, seen, losses, module


def test_max_steps_caps_the_minibatches_and_cuts_the_curve():
    # 10 rows in minibatches of 4 make 3 steps an epoch: 7 steps are 2 epochs and 1 step
    curve, seen, losses, _ = _counting_fit(10, FitConfig(5, 4, 1e-2, max_steps=7))
    assert seen == [4, 4, 2, 4, 4, 2, 4]
    assert curve.shape == (3, 3) and list(curve[:, 0]) == [1, 2, 3]
    # the cut epoch's train loss is the mean over the one minibatch it ran, not over all 10
    assert curve[2, 1] == pytest.approx(losses[-1], rel=1e-6)
    # a whole epoch's is the mean over its rows (the short minibatch weighs 2 of 10)
    first = (4 * losses[0] + 4 * losses[1] + 2 * losses[2]) / 10
    assert curve[0, 1] == pytest.approx(first, rel=1e-6)


def test_max_steps_above_the_epochs_changes_nothing():
    full, seen_full, _, m_full = _counting_fit(10, FitConfig(3, 4, 1e-2))
    capped, seen_cap, _, m_cap = _counting_fit(10, FitConfig(3, 4, 1e-2, max_steps=100))
    assert seen_full == seen_cap == [4, 4, 2] * 3
    assert np.array_equal(full, capped, equal_nan=True)
    assert torch.equal(m_full.weight, m_cap.weight) and torch.equal(m_full.bias, m_cap.bias)


def test_max_steps_on_an_exact_epoch_boundary_stops_there():
    curve, seen, _, _ = _counting_fit(8, FitConfig(4, 4, 1e-2, max_steps=4))
    assert seen == [4, 4, 4, 4] and curve.shape == (2, 3)
