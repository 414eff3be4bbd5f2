"""Image banks: rendered scenes or a user's own photos, with a train/validation split."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from wmhri.errors import WmhriError
from wmhri.task import N_STATES, STATE_NAMES

PHOTO_SUFFIXES = (".png", ".jpg", ".jpeg")
ROLES = ("train", "test")  # a bank's `role` attribute: a test bank is for evaluation only


def refuse_test_bank(role: str, images: str | Path) -> None:
    """A stage that learns must never see the test bank, or its figures are not unseen."""
    if role == "test":
        raise WmhriError(
            f"{images}: is a test bank (generate-images --role test), which only evaluate "
            "may read; give the training bank (data/images.h5)"
        )


def split_per_state(
    states: np.ndarray, val_fraction: float, rng: np.random.Generator
) -> np.ndarray:
    """0 (train) / 1 (validation) per image, `val_fraction` of each state's images held out."""
    split = np.zeros(len(states), np.uint8)
    for s in np.unique(states):
        idx = rng.permutation(np.flatnonzero(states == s))
        n_val = int(round(val_fraction * len(idx)))
        if 0 < val_fraction and len(idx) > 1:
            n_val = min(max(n_val, 1), len(idx) - 1)
        split[idx[:n_val]] = 1
    return split


def import_folder(root: str | Path, size: int) -> tuple[np.ndarray, np.ndarray]:
    """Read `root/<state-name>/*.png|*.jpg` into (images (N,size,size,3) RGB, states (N,)).

    Every state needs a folder with at least one image; any other folder, or a file that is
    not a readable image, is an error naming the path.
    """
    root = Path(root)
    if not root.is_dir():
        raise WmhriError(f"--from-dir {root}: not a folder; give DIR/<state-name>/*.png")
    unknown = sorted(p.name for p in root.iterdir() if p.is_dir() and p.name not in STATE_NAMES)
    if unknown:
        raise WmhriError(
            f"--from-dir {root}: unknown state folder '{unknown[0]}'; "
            f"folders must be named {', '.join(STATE_NAMES[:2])}, ..."
        )
    images, states = [], []
    for s, name in enumerate(STATE_NAMES):
        folder = root / name
        files = sorted(p for p in folder.iterdir() if p.is_file()) if folder.is_dir() else []
        if not files:
            raise WmhriError(
                f"--from-dir {folder}: missing or empty; every one of the "
                f"{N_STATES} states needs at least one image"
            )
        for f in files:
            images.append(_read_photo(f, size))
            states.append(s)
    return np.stack(images), np.array(states, np.int64)


def _read_photo(path: Path, size: int) -> np.ndarray:
    if path.suffix.lower() not in PHOTO_SUFFIXES:
        raise WmhriError(f"--from-dir {path}: not a .png or .jpg file; remove it")
    bgr = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if bgr is None:
        raise WmhriError(f"--from-dir {path}: unreadable image; replace or remove it")
    return cv2.resize(bgr, (size, size), interpolation=cv2.INTER_AREA)[..., ::-1].copy()


def contact_rows(images: np.ndarray, states: np.ndarray, per_row: int) -> list[np.ndarray]:
    """The first `per_row` images of each state, one row per state."""
    return [images[states == s][:per_row] for s in range(N_STATES)]
