"""PNG figures: contact sheets of image grids with labels."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from wmhri.atomic import atomic_path


def grid(
    rows: list[np.ndarray],
    labels: list[str],
    *,
    scale: int = 2,
    label_width: int = 150,
    gap: int = 2,
) -> np.ndarray:
    """Stack image rows (each (n, H, W, 3) RGB) into one labelled RGB sheet."""
    cols = max(len(r) for r in rows)
    h, w = rows[0].shape[1] * scale, rows[0].shape[2] * scale
    sheet = np.full(
        (len(rows) * (h + gap) + gap, label_width + cols * (w + gap) + gap, 3), 255, np.uint8
    )
    for i, (row, label) in enumerate(zip(rows, labels, strict=True)):
        y = gap + i * (h + gap)
        cv2.putText(
            sheet,
            label,
            (4, y + h // 2 + 4),
            cv2.FONT_HERSHEY_SIMPLEX,
            0.4,
            (0, 0, 0),
            1,
            cv2.LINE_AA,
        )
        for j, img in enumerate(row):
            x = label_width + gap + j * (w + gap)
            big = cv2.resize(img, (w, h), interpolation=cv2.INTER_NEAREST)
            sheet[y : y + h, x : x + w] = big
    return sheet


def save_png(path: str | Path, rgb: np.ndarray) -> Path:
    """Write an RGB uint8 array as a PNG, atomically."""
    with atomic_path(path) as tmp:
        ok, buf = cv2.imencode(".png", np.ascontiguousarray(rgb[..., ::-1]))
        if not ok:
            raise OSError(f"could not encode {path} as PNG")
        tmp.write_bytes(buf.tobytes())
    return Path(path)


def save_json(path: str | Path, obj: object) -> Path:
    """Write JSON (metrics, DVC plot data), atomically."""
    import json

    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(obj, indent=2) + "\n")
    return Path(path)


def save_csv(path: str | Path, header: list[str], rows: np.ndarray) -> Path:
    """Write a numeric table as CSV (for `dvc plots`), atomically."""
    lines = [",".join(header)] + [",".join(f"{v:.6g}" for v in row) for row in rows]
    with atomic_path(path) as tmp:
        tmp.write_text("\n".join(lines) + "\n")
    return Path(path)
