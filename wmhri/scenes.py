"""Image banks: rendered scenes or a user's own photos, with a train/validation split."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from wmhri.errors import WmhriError
from wmhri.task import STATE_NAMES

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


CROPS = ("center", "none")  # centre-crop to a square, or letterbox (pad) to one


def import_folder(
    root: str | Path,
    size: int,
    crop: str = "center",
    min_per_state: int = 2,
    names: tuple[str, ...] = STATE_NAMES,
) -> tuple[np.ndarray, np.ndarray]:
    """Read `root/<state-name>/*.png|*.jpg` into (images (N,size,size,3) RGB, states (N,)),
    one folder per name in `names` (the task's views; pickplace's 12 states by default).

    Photos may have any size and aspect (`crop`: centre-crop or letterbox to a square), any
    suffix case (`.JPG`), greyscale, 16-bit or an alpha channel (composited over white);
    a JPEG's EXIF orientation is applied. Every state needs a folder with at least
    `min_per_state` images; any other folder, or a file that is not a readable image, is an
    error naming the path.
    """
    root = Path(root)
    if not root.is_dir():
        raise WmhriError(f"--from-dir {root}: not a folder; give DIR/<state-name>/*.png")
    unknown = sorted(p.name for p in root.iterdir() if p.is_dir() and p.name not in names)
    if unknown:
        raise WmhriError(
            f"--from-dir {root}: unknown state folder '{unknown[0]}'; "
            f"folders must be named {', '.join(names[:2])}, ..."
        )
    images, states = [], []
    for s, name in enumerate(names):
        folder = root / name
        files = sorted(p for p in folder.iterdir() if p.is_file()) if folder.is_dir() else []
        if len(files) < min_per_state:
            raise WmhriError(
                f"--from-dir {folder}: {'missing' if not folder.is_dir() else len(files)} "
                f"image(s); every one of the {len(names)} states needs at least "
                f"--min-per-state {min_per_state} (one to train V on, one to validate it)"
            )
        for f in files:
            images.append(_square(_read_photo(f), size, crop))
            states.append(s)
    return np.stack(images), np.array(states, np.int64)


def _read_photo(path: Path) -> np.ndarray:
    """An RGB uint8 image of any shape from a PNG or JPEG file."""
    if path.suffix.lower() not in PHOTO_SUFFIXES:
        raise WmhriError(f"--from-dir {path}: not a .png or .jpg file; remove it")
    raw = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if raw is None or raw.size == 0:
        raise WmhriError(f"--from-dir {path}: unreadable image; replace or remove it")
    if raw.ndim == 3 and raw.shape[2] == 4:  # alpha: composite over white
        rgba = raw.astype(np.float32) / (65535.0 if raw.dtype == np.uint16 else 255.0)
        alpha = rgba[..., 3:]
        bgr = (rgba[..., :3] * alpha + (1 - alpha)) * 255.0
        return np.round(bgr[..., ::-1]).astype(np.uint8)
    # IMREAD_COLOR applies EXIF orientation and turns greyscale and 16-bit into 8-bit BGR
    return cv2.imread(str(path), cv2.IMREAD_COLOR)[..., ::-1].copy()


def _square(rgb: np.ndarray, size: int, crop: str) -> np.ndarray:
    """Centre-crop (`center`) or letterbox with black (`none`) to a square, then resize."""
    h, w = rgb.shape[:2]
    side = min(h, w) if crop == "center" else max(h, w)
    if crop == "center":
        top, left = (h - side) // 2, (w - side) // 2
        square = rgb[top : top + side, left : left + side]
    else:
        square = np.zeros((side, side, 3), np.uint8)
        top, left = (side - h) // 2, (side - w) // 2
        square[top : top + h, left : left + w] = rgb
    shrink = side > size
    interp = cv2.INTER_AREA if shrink else cv2.INTER_LINEAR
    return np.ascontiguousarray(cv2.resize(square, (size, size), interpolation=interp))


def contact_rows(images: np.ndarray, states: np.ndarray, per_row: int) -> list[np.ndarray]:
    """The first `per_row` images of each state, one row per state."""
    return [images[states == s][:per_row] for s in range(int(states.max()) + 1)]
