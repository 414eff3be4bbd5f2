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


def save_text(path: str | Path, text: str) -> Path:
    """Write a text file (a Markdown table), atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(text)
    return Path(path)


def save_csv(path: str | Path, header: list[str], rows: np.ndarray) -> Path:
    """Write a numeric table as CSV (for `dvc plots`), atomically."""
    lines = [",".join(header)] + [",".join(f"{v:.6g}" for v in row) for row in rows]
    with atomic_path(path) as tmp:
        tmp.write_text("\n".join(lines) + "\n")
    return Path(path)


COLOURS = [(31, 119, 180), (214, 39, 40), (44, 160, 44), (148, 103, 189), (255, 127, 14)]


def line_chart(
    series: dict[str, np.ndarray],
    title: str,
    xlabel: str,
    ylabel: str,
    size: tuple[int, int] = (900, 520),
) -> np.ndarray:
    """An RGB chart of lines with shaded bands: each series is (N, 4) x, mean, lo, hi; y in
    [0, 1]. Drawn with OpenCV, so no plotting library is needed."""
    w, h = size
    left, right, top, bottom = 70, 170, 40, 60
    img = np.full((h, w, 3), 255, np.uint8)
    x_max = max(float(s[:, 0].max()) for s in series.values())

    def px(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        u = left + (np.asarray(x) / x_max) * (w - left - right)
        v = top + (1 - np.asarray(y)) * (h - top - bottom)
        return np.column_stack([u, v]).astype(np.int32)

    font = cv2.FONT_HERSHEY_SIMPLEX
    for frac in np.linspace(0, 1, 6):  # grid and axis ticks
        (u0, v), (u1, _) = px([0, x_max], [frac, frac])
        cv2.line(img, (u0, v), (u1, v), (225, 225, 225), 1)
        cv2.putText(img, f"{frac:.0%}", (left - 45, v + 4), font, 0.4, (0, 0, 0), 1, cv2.LINE_AA)
        u = int(left + frac * (w - left - right))
        cv2.putText(img, f"{frac * x_max:.0f}", (u - 12, h - bottom + 18), font, 0.4, (0, 0, 0), 1)
    cv2.rectangle(img, (left, top), (w - right, h - bottom), (0, 0, 0), 1)
    for i, s in enumerate(series.values()):  # bands first, so no band hides a line
        band = np.concatenate([px(s[:, 0], s[:, 3]), px(s[::-1, 0], s[::-1, 2])])
        shade = img.copy()
        cv2.fillPoly(shade, [band], COLOURS[i % len(COLOURS)])
        img = cv2.addWeighted(shade, 0.18, img, 0.82, 0)
    for i, (name, s) in enumerate(series.items()):
        colour = COLOURS[i % len(COLOURS)]
        cv2.polylines(img, [px(s[:, 0], s[:, 1])], False, colour, 2, cv2.LINE_AA)
        y = top + 20 + 22 * i
        cv2.line(img, (w - right + 12, y), (w - right + 36, y), colour, 3)
        cv2.putText(img, name, (w - right + 42, y + 5), font, 0.45, (0, 0, 0), 1, cv2.LINE_AA)
    cv2.putText(img, title, (left, 25), font, 0.55, (0, 0, 0), 1, cv2.LINE_AA)
    cv2.putText(img, xlabel, (w // 2 - 120, h - 15), font, 0.45, (0, 0, 0), 1, cv2.LINE_AA)
    cv2.putText(img, ylabel, (5, top - 10), font, 0.45, (0, 0, 0), 1, cv2.LINE_AA)
    return img


# 12 distinguishable colours (RGB), one per class of a scatter plot
PALETTE = [
    (31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189),
    (140, 86, 75), (227, 119, 194), (127, 127, 127), (188, 189, 34), (23, 190, 207),
    (0, 0, 128), (0, 0, 0),
]  # fmt: skip


def scatter(
    points: np.ndarray, labels: np.ndarray, names: list[str], title: str, side: int = 520
) -> np.ndarray:
    """An RGB scatter plot of 2-d `points` (N, 2), one colour per label, with a legend."""
    legend = 170
    img = np.full((side, side + legend, 3), 255, np.uint8)
    lo, hi = points.min(0), points.max(0)
    span = np.where(hi - lo > 0, hi - lo, 1.0)
    uv = (30 + (points - lo) / span * (side - 60)).astype(np.int32)
    uv[:, 1] = side - uv[:, 1]  # y up
    cv2.rectangle(img, (20, 20), (side - 20, side - 20), (0, 0, 0), 1)
    font = cv2.FONT_HERSHEY_SIMPLEX
    for k, name in enumerate(names):
        colour = PALETTE[k % len(PALETTE)]
        for u, v in uv[labels == k]:
            cv2.circle(img, (int(u), int(v)), 3, colour, -1, cv2.LINE_AA)
        y = 40 + 20 * k
        cv2.circle(img, (side + 8, y - 4), 5, colour, -1, cv2.LINE_AA)
        cv2.putText(img, name, (side + 18, y), font, 0.4, (0, 0, 0), 1, cv2.LINE_AA)
    cv2.putText(img, title, (24, 14), font, 0.45, (0, 0, 0), 1, cv2.LINE_AA)
    return img
