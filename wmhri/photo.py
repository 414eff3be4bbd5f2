"""A second scene style, `photo`: the task as another robot's camera might see it.

Written apart from `render.py` on purpose: it exists to test whether V holds on images it
was not designed around. The camera looks at the table from the side, so the three slots
run diagonally into the distance and shrink with depth; the objects are a star, a hexagon
and a ring; the robot's gripper reaches in from the left edge and holds its object between
two fingers; the human's arm enters from the right edge and points with a finger, or holds
up an open palm for a handover. Every image has strong nuisance that carries no task
information: a procedural, colour-shifting wall and table texture with clutter, other skin
and sleeve colours, vignetting, a camera shift and zoom, blur, white balance, sensor noise
and JPEG compression.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from wmhri.task import HANDOVER, N_OBJECTS, NEUTRAL, STATES, State

NATIVE = 96  # the camera's resolution; drawn at 2x, then degraded at 96, then resized
SLOTS = ((0.26, 0.80, 0.10), (0.47, 0.64, 0.085), (0.67, 0.50, 0.07))  # x, y, radius
HUES = (28, 150, 95)  # OpenCV hue (0..180) of the star, the hexagon and the ring
WALL, TABLE = np.array([180.0, 175.0, 165.0]), np.array([150.0, 110.0, 80.0])  # RGB bases
SKINS = ((224, 172, 136), (198, 134, 94), (141, 85, 54), (241, 194, 167), (110, 66, 40))


@dataclass(frozen=True)
class PhotoConfig:
    """How much each nuisance varies (all drawn uniformly per image)."""

    size: int = 64  # output height and width in pixels
    shift: float = 0.06  # camera shift, fraction of the frame per axis
    zoom: float = 0.12  # camera zoom 1 +/- this
    blur: float = 1.0  # largest Gaussian blur sigma, in camera pixels
    vignette: float = 0.5  # largest darkening at the corners
    white_balance: float = 0.15  # per-channel gain 1 +/- this
    noise: float = 6.0  # std of sensor noise, in 0..255 units
    jpeg: tuple[int, int] = (30, 80)  # JPEG quality range


class PhotoRenderer:
    """Draws RGB uint8 `photo`-style images of task states."""

    def __init__(self, cfg: PhotoConfig | None = None) -> None:
        self.cfg = cfg or PhotoConfig()
        self._side = 2 * NATIVE

    def render(self, state: int | State, rng: np.random.Generator) -> np.ndarray:
        """One randomised (size, size, 3) uint8 image of state index `state` (or a scene)."""
        nuisance, pose = rng.integers(0, 2**63, 2)
        return self.render_seeded(state, int(nuisance), int(pose))

    def render_seeded(self, state: int | State, nuisance: int, pose: int) -> np.ndarray:
        """The image of `state` under the nuisance (background, light, camera, skin) drawn
        from seed `nuisance` and the object and body poses drawn from seed `pose`: two states
        rendered with the same seeds differ only in what the task state changes."""
        look = np.random.default_rng(nuisance)

        def where(part: int) -> np.random.Generator:  # one stream per body part and object
            return np.random.default_rng([pose, part])

        img = self._backdrop(look)
        skin = np.array(SKINS[look.integers(len(SKINS))], np.float32) * look.uniform(0.85, 1.1)
        sleeve = look.uniform(20, 235, 3)
        s = state if isinstance(state, State) else STATES[state]
        for k in range(N_OBJECTS):
            if k != s.held:
                x, y, r = SLOTS[k]
                jitter = where(k)
                dx, dy = jitter.uniform(-0.02, 0.02), jitter.uniform(-0.015, 0.015)
                self._object(img, k, x + dx, y + dy, r, jitter)
        self._gripper(img, s.held, where(3))
        if s.gesture == HANDOVER:
            self._palm(img, skin, sleeve, where(4))
        elif s.gesture == NEUTRAL:
            self._rest(img, skin, sleeve, where(4))
        else:
            self._point(img, s.gesture, skin, sleeve, where(4))
        return self._camera(img, look)

    def render_many(self, states: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """(N, size, size, 3) uint8 images, one per state index in `states`."""
        return np.stack([self.render(int(s), rng) for s in states])

    def _pt(self, x: float, y: float) -> tuple[int, int]:
        return int(round(x * self._side)), int(round(y * self._side))

    def _len(self, v: float) -> int:
        return max(1, int(round(v * self._side)))

    def _backdrop(self, rng: np.random.Generator) -> np.ndarray:
        """A textured, colour-shifting wall, a table in perspective, and clutter."""
        side = self._side
        img = _texture(side, rng) * (WALL + rng.uniform(-50, 50, 3)).astype(np.float32)
        table = np.array([[0.0, 0.42], [0.85, 0.3], [1.0, 0.55], [1.0, 1.0], [0.0, 1.0]])
        table += rng.uniform(-0.04, 0.04, table.shape)
        mask = np.zeros((side, side), np.uint8)
        cv2.fillPoly(mask, [(table * side).astype(np.int32)], 1)
        wood = _stripes(side, rng) * (TABLE + rng.uniform(-45, 45, 3)).astype(np.float32)
        img[mask > 0] = wood[mask > 0]
        for _ in range(rng.integers(1, 4)):  # clutter on the wall, in random colours
            centre = self._pt(rng.uniform(0.45, 1), rng.uniform(0, 0.25))
            axes = (self._len(rng.uniform(0.03, 0.12)), self._len(rng.uniform(0.03, 0.12)))
            colour = tuple(float(c) for c in rng.uniform(0, 255, 3))
            cv2.ellipse(img, centre, axes, rng.uniform(0, 180), 0, 360, colour, -1, cv2.LINE_AA)
        return img

    def _object(self, img, k: int, x: float, y: float, r: float, rng) -> None:
        """Object 1 a star, 2 a hexagon, 3 a ring, each of its own hue with a dark rim."""
        hsv = np.uint8([[[(HUES[k] + rng.integers(-6, 7)) % 180, rng.integers(170, 256), 230]]])
        colour = tuple(float(c) for c in cv2.cvtColor(hsv, cv2.COLOR_HSV2RGB)[0, 0])
        spin = rng.uniform(0, 2 * np.pi)
        if k == 1:
            angles = spin + np.arange(6) * np.pi / 3
            radii = np.full(6, r)
        elif k == 0:
            angles = spin + np.arange(10) * np.pi / 5
            radii = np.where(np.arange(10) % 2 == 0, r * 1.15, r * 0.5)
        else:
            cv2.circle(img, self._pt(x, y), self._len(r), colour, self._len(r * 0.45), cv2.LINE_AA)
            return
        poly = np.stack([x + radii * np.cos(angles), y + 0.8 * radii * np.sin(angles)], 1)
        pts = (poly * self._side).astype(np.int32)
        cv2.fillPoly(img, [pts], colour, cv2.LINE_AA)
        cv2.polylines(img, [pts], True, (30, 30, 30), self._len(0.006), cv2.LINE_AA)

    def _gripper(self, img, held: int, rng) -> None:
        """A metal arm from the left edge, two fingers, and the held object between them."""
        y = 0.24 + rng.uniform(-0.03, 0.03)
        tip = 0.3 + rng.uniform(-0.03, 0.03)
        metal = tuple(float(c) for c in rng.uniform(150, 215) * np.array([1, 1, 1.05]))
        cv2.line(img, self._pt(-0.05, y - 0.05), self._pt(tip - 0.08, y), metal, self._len(0.06))
        for side in (-1, 1):
            cv2.line(
                img,
                self._pt(tip - 0.08, y + side * 0.06),
                self._pt(tip + 0.03, y + side * 0.06),
                metal,
                self._len(0.025),
            )
        if held >= 0:
            self._object(img, held, tip - 0.01, y, 0.065, rng)

    def _point(self, img, target: int, skin, sleeve, rng) -> None:
        """An arm from the right edge whose finger stops just right of the target."""
        x, y, r = SLOTS[target]
        hx, hy = x + r + 0.07 + rng.uniform(-0.015, 0.015), y - 0.02 + rng.uniform(-0.03, 0.03)
        ex, ey = 1.08, hy + rng.uniform(0.05, 0.3)
        cv2.line(img, self._pt(ex, ey), self._pt(hx + 0.04, hy), tuple(sleeve), self._len(0.09))
        sk = tuple(float(c) for c in np.clip(skin, 0, 255))
        cv2.circle(img, self._pt(hx + 0.04, hy), self._len(0.055), sk, -1, cv2.LINE_AA)
        cv2.line(img, self._pt(hx + 0.02, hy), self._pt(hx - 0.05, hy - 0.005), sk, self._len(0.03))

    def _rest(self, img, skin, sleeve, rng) -> None:
        """The arm lowered: a forearm from the lower right edge, a fist off the table."""
        hx, hy = 0.88 + rng.uniform(-0.03, 0.03), 0.9 + rng.uniform(-0.03, 0.03)
        cv2.line(img, self._pt(1.08, hy + 0.12), self._pt(hx, hy), tuple(sleeve), self._len(0.09))
        sk = tuple(float(c) for c in np.clip(skin, 0, 255))
        cv2.circle(img, self._pt(hx, hy), self._len(0.055), sk, -1, cv2.LINE_AA)

    def _palm(self, img, skin, sleeve, rng) -> None:
        """An open palm held up, fingers spread, over the far end of the table."""
        cx, cy = 0.72 + rng.uniform(-0.04, 0.04), 0.22 + rng.uniform(-0.04, 0.04)
        cv2.line(
            img, self._pt(1.08, cy + 0.35), self._pt(cx, cy + 0.05), tuple(sleeve), self._len(0.09)
        )
        sk = tuple(float(c) for c in np.clip(skin, 0, 255))
        cv2.ellipse(img, self._pt(cx, cy), (self._len(0.07), self._len(0.08)), 0, 0, 360, sk, -1)
        for a in np.deg2rad([-150, -120, -90, -60, -25]):
            tip = (cx + 0.15 * np.cos(a), cy + 0.15 * np.sin(a))
            cv2.line(img, self._pt(cx, cy), self._pt(*tip), sk, self._len(0.028))

    def _camera(self, img: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Shift and zoom, vignette, white balance, blur, noise, JPEG, resize to `size`."""
        cfg, n = self.cfg, NATIVE
        small = cv2.resize(img, (n, n), interpolation=cv2.INTER_AREA)
        zoom = 1 + rng.uniform(-cfg.zoom, cfg.zoom)
        warp = cv2.getRotationMatrix2D((n / 2, n / 2), rng.uniform(-3, 3), zoom)
        warp[:, 2] += rng.uniform(-cfg.shift, cfg.shift, 2) * n
        small = cv2.warpAffine(small, warp, (n, n), borderMode=cv2.BORDER_REFLECT)
        yy, xx = np.mgrid[0:n, 0:n] / (n - 1) - 0.5
        centre = rng.uniform(-0.15, 0.15, 2)
        dist = ((xx - centre[0]) ** 2 + (yy - centre[1]) ** 2) / 0.5
        small *= (1 - rng.uniform(0, cfg.vignette) * dist)[..., None]
        small *= 1 + rng.uniform(-cfg.white_balance, cfg.white_balance, 3)
        sigma = rng.uniform(0, cfg.blur)
        if sigma > 0.3:
            small = cv2.GaussianBlur(small, (0, 0), sigma)
        small += rng.normal(0, cfg.noise, small.shape)
        bgr = np.clip(small, 0, 255).astype(np.uint8)[..., ::-1]
        quality = int(rng.integers(cfg.jpeg[0], cfg.jpeg[1] + 1))
        ok, buf = cv2.imencode(".jpg", bgr, [cv2.IMWRITE_JPEG_QUALITY, quality])
        rgb = cv2.imdecode(buf, cv2.IMREAD_COLOR)[..., ::-1]
        out = cv2.resize(rgb, (cfg.size, cfg.size), interpolation=cv2.INTER_AREA)
        return np.ascontiguousarray(out)


def _texture(side: int, rng: np.random.Generator) -> np.ndarray:
    """(side, side, 1) smooth random texture in [0.55, 1]: noise at two scales."""
    coarse = cv2.resize(rng.random((4, 4)).astype(np.float32), (side, side), cv2.INTER_CUBIC)
    fine = cv2.resize(rng.random((24, 24)).astype(np.float32), (side, side), cv2.INTER_CUBIC)
    tex = 0.6 * coarse + 0.4 * fine
    tex = (tex - tex.min()) / max(float(tex.max() - tex.min()), 1e-6)
    return (0.55 + 0.45 * tex)[..., None]


def _stripes(side: int, rng: np.random.Generator) -> np.ndarray:
    """(side, side, 1) wood-like stripes at a random angle and spacing, in [0.7, 1]."""
    yy, xx = np.mgrid[0:side, 0:side].astype(np.float32) / side
    angle = rng.uniform(0, np.pi)
    freq = rng.uniform(8, 30)
    u = xx * np.cos(angle) + yy * np.sin(angle)
    wobble = 0.03 * np.sin(yy * rng.uniform(3, 9) + rng.uniform(0, 6))
    return (0.85 + 0.15 * np.sin(2 * np.pi * freq * (u + wobble)))[..., None].astype(np.float32)
