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
