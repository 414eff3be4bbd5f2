import sys

import pytest
import torch
from torch import nn

from wmhri.optim import Adam


def _net(seed: int) -> nn.Module:
    torch.manual_seed(seed)
    return nn.Sequential(nn.Linear(5, 7), nn.ReLU(), nn.Linear(7, 3))


@pytest.mark.parametrize("foreach", [False, True])
def test_adam_is_bit_identical_to_torch_adam(foreach):
    ours, theirs = _net(0), _net(0)
    opt_ours = Adam(ours.parameters(), lr=3e-3)
    opt_theirs = torch.optim.Adam(theirs.parameters(), lr=3e-3, foreach=foreach)
    gen = torch.Generator().manual_seed(1)
    for step in range(30):
        x = torch.randn(16, 5, generator=gen)
        for net, opt in ((ours, opt_ours), (theirs, opt_theirs)):
            opt.zero_grad()
            loss = net(x).square().mean()
            if step % 7 == 3:  # a step where one parameter gets no gradient
                loss = net[2](net[1](net[0](x).detach())).square().mean()
            loss.backward()
            opt.step()
    for a, b in zip(ours.parameters(), theirs.parameters(), strict=True):
        assert torch.equal(a, b)


def test_adam_does_not_import_the_compiler():
    # the reason the class exists: torch.optim's first optimiser imports torch._dynamo
    import subprocess

    code = (
        "import sys, torch; from wmhri.optim import Adam; "
        "p = [torch.nn.Parameter(torch.ones(2))]; o = Adam(p, 0.1); "
        "p[0].sum().backward(); o.step(); print('torch._dynamo' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.stdout.strip() == "False", out.stderr


STAGE_THEN_CHECK = """
import sys
from wmhri.cli import main
try:
    main()
except SystemExit as exc:
    assert exc.code in (0, None), exc.code
print("torch._dynamo" in sys.modules)
"""


def test_a_training_stage_never_imports_the_compiler(chain, tmp_path):
    import subprocess

    args = ["train-controller", "--source", "dream", "--episodes", "20"]
    args += ["--images", chain["images"], "--vae", chain["vae"], "--mdn", chain["mdn"]]
    args += ["--out", tmp_path / "c.h5", "--metrics", tmp_path / "c.json", "--plots", tmp_path]
    cmd = [sys.executable, "-c", STAGE_THEN_CHECK, *map(str, args)]
    out = subprocess.run(cmd, capture_output=True, text=True)
    assert out.stdout.strip().splitlines()[-1] == "False", out.stderr
