"""A copy of a trained V that reads every image through K fixed jittered copies, as
`train-vae --copies K` would have saved it, without training it again (V's weights, loss
curve, health record and provenance are kept, so the health record's probe is still the
one read without copies; its config and params say copies K). For trying test-time copies
on a V that took long to train, such as the photo recipe's.

    .venv/bin/python scripts/set_copies.py VAE K OUT
"""

from __future__ import annotations

import sys
from dataclasses import replace
from pathlib import Path

from wmhri import artefacts, checkpoints
from wmhri.params import check_options
from wmhri.vision import load_vae


def set_copies(vae_path: Path, copies: int, out: Path) -> Path:
    """Write OUT: the V of `vae_path` reading images through `copies` fixed copies."""
    check_options("vae", copies=copies)
    if out.resolve() == vae_path.resolve():
        raise SystemExit(f"{out}: give another path than the V it copies")
    vae, art = load_vae(vae_path)
    vae.cfg = replace(vae.cfg, copies=copies)
    keep = {
        k: v
        for k, v in art.attrs.items()
        if k not in ("params", "inputs", "config", *artefacts.PLAIN)
    }
    return artefacts.write(
        out,
        "vae",
        art.data,
        params={**art.params, "copies": copies},
        inputs=art.inputs,
        attrs={**keep, "config": checkpoints.config_to_json(vae.cfg)},
        weights=checkpoints.weights_of(vae),
    )


def main() -> None:
    if len(sys.argv) != 4:
        raise SystemExit(__doc__)
    print(set_copies(Path(sys.argv[1]), int(sys.argv[2]), Path(sys.argv[3])))


if __name__ == "__main__":
    main()
