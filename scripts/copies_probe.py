"""V's nearest-centroid probe read with test-time copies (vae.copies) against the image
alone, one row per V: for each K, the centroids come from V's training split read with K
copies, and the probe reads the validation split and every image of BANK the same way.
BANK may be a test bank: this is a reporting script, and its figures must never choose a
setting (choose K with a tuning bank, as the pre-registration does).

    OMP_NUM_THREADS=1 .venv/bin/python scripts/copies_probe.py OUT.json NAME BANK K,K,... \
        VAE:TRAIN_BANK [VAE:TRAIN_BANK ...]
"""

from __future__ import annotations

import sys
import time
from dataclasses import replace
from pathlib import Path

from _runs import append_run, probe_fields

from wmhri import artefacts
from wmhri.env import ImageBank
from wmhri.runtime import set_threads
from wmhri.vision import load_vae, probe_predictions


def probe_row(vae_path: str, train_path: str, bank_path: str, ks: list[int]) -> dict:
    """One V's probes on its validation split and on BANK for each K in `ks`."""
    vae, _ = load_vae(vae_path)
    train, val = ImageBank.load(train_path, split=0), ImageBank.load(train_path, split=1)
    bank = ImageBank.load(bank_path)
    row = {"vae": vae_path, "vae_sha256": artefacts.sha256(vae_path), "train_bank": train_path,
           "bank": bank_path, "bank_role": bank.role, "bank_images": len(bank.states),
           "by_copies": {}}  # fmt: skip
    for k in ks:
        vae.cfg = replace(vae.cfg, copies=k)
        start = time.perf_counter()
        figures = {}
        for name, images in (("val", val), ("bank", bank)):
            predicted = probe_predictions(vae, images.images, train.images, train.states)
            f = probe_fields(predicted, images.states, images.names)
            figures[f"{name}_probe"] = round(f["val_probe"], 5)
            figures[f"{name}_confusions"] = f["confusions"]
        figures["seconds"] = round(time.perf_counter() - start, 1)
        row["by_copies"][str(k)] = figures
    return row


def main() -> None:
    if len(sys.argv) < 6:
        raise SystemExit(__doc__)
    set_threads()
    out, name, bank, ks = Path(sys.argv[1]), sys.argv[2], sys.argv[3], sys.argv[4]
    for pair in sys.argv[5:]:
        vae_path, train_path = pair.split(":")
        row = probe_row(vae_path, train_path, bank, [int(k) for k in ks.split(",")])
        append_run(out, {"name": name, **row})


if __name__ == "__main__":
    main()
