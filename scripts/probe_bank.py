"""V's nearest-centroid state probe on every image of another bank, a tuning diagnostic.

    OMP_NUM_THREADS=1 .venv/bin/python scripts/probe_bank.py EVAL_BANK TAG:TRAIN_BANK:V ...

Each V's centroids come from its own training bank's training split (as train-vae's probe
takes them); the probe then reads all of EVAL_BANK's images. Vs trained on banks of other
sizes, whose validation splits differ, are so scored on the same images. EVAL_BANK should be
a bank made for tuning (its own seed): a test bank is refused. The labels only score V.
Prints one row per V and its three worst confusions.
"""

from __future__ import annotations

import sys

from _runs import probe_fields

from stages._shared import load_vae_and_bank
from wmhri.env import ImageBank
from wmhri.runtime import set_threads
from wmhri.vision import probe_predictions


def main() -> None:
    if len(sys.argv) < 3:
        raise SystemExit(__doc__)
    set_threads()
    for spec in sys.argv[2:]:
        tag, train_path, vae_path = spec.split(":")
        vae, common = load_vae_and_bank(vae_path, sys.argv[1])  # refuses a test bank
        train = ImageBank.load(train_path, split=0)
        predicted = probe_predictions(vae, common.images, train.images, train.states)
        fields = probe_fields(predicted, common.states, common.names)
        print(f"{tag}: probe {fields['val_probe']:.4f} on {len(common.states)} images, "
              f"most confused {fields['confusions']}", flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
