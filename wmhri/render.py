"""An OpenCV renderer of the HRI scene, with domain randomisation.

Layout (in a 64x64 frame, scaled to any size): the robot's gripper hangs from the top edge,
three objects stand in slots on a table, and the human's arm reaches in from the bottom
edge, ending in a hand over the slot it points at; for a handover, two large open hands
are held out. A held object is missing from its slot and shown in the gripper.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from wmhri.task import HANDOVER, N_OBJECTS, N_STATES, NEUTRAL, STATES, State

SUPERSAMPLE = 4  # draw at 4x and downsample with area interpolation, for smooth edges
SLOT_X = (12.0, 32.0, 52.0)
SLOT_Y = 34.0
GRIPPER_XY = (32.0, 12.0)
OBJECT_COLOURS = ((220, 40, 40), (40, 170, 60), (40, 80, 220))  # RGB: red, green, blue
SKIN = (235, 190, 150)


@dataclass(frozen=True)
class RenderConfig:
    """How scene images are drawn and how much each is randomised."""

    size: int = 64  # image height and width in pixels
    brightness: float = 0.07  # lighting: brightness scaled by 1 +/- this
    colour_jitter: float = 10.0  # per-channel colour jitter, in 0..255 units
    position_jitter: float = 1.5  # object, gripper and hand position jitter, in 64-px units
    angle_jitter: float = 10.0  # arm angle jitter, degrees
    noise: float = 4.0  # std of Gaussian sensor noise, in 0..255 units


class Renderer:
    """Draws RGB uint8 images of task states."""

    def __init__(self, cfg: RenderConfig | None = None) -> None:
        self.cfg = cfg or RenderConfig()
        self._scale = self.cfg.size * SUPERSAMPLE / 64.0

    def render(self, state: int | State, rng: np.random.Generator) -> np.ndarray:
        """One randomised (size, size, 3) uint8 image of state index `state` (or of a scene,
        a `State` another task shows)."""
        cfg, side = self.cfg, self.cfg.size * SUPERSAMPLE
        img = np.empty((side, side, 3), np.float32)
        img[:] = self._jitter_colour((200, 200, 205), rng)  # wall
        table_top = int(self._px(22 + rng.uniform(-1, 1)))
        img[table_top:] = self._jitter_colour((150, 110, 75), rng)
        s = state if isinstance(state, State) else STATES[state]
        for k in range(N_OBJECTS):
            if k != s.held:
                self._object(img, k, SLOT_X[k], SLOT_Y, rng)
        self._gripper(img, s.held, rng)
        if s.gesture == HANDOVER:
            self._handover(img, rng)
        elif s.gesture == NEUTRAL:
            self._rest(img, rng)
        else:
            self._point(img, s.gesture, rng)
        img = cv2.resize(img, (cfg.size, cfg.size), interpolation=cv2.INTER_AREA)
        img *= 1 + rng.uniform(-cfg.brightness, cfg.brightness)
        img += rng.normal(0, cfg.noise, img.shape).astype(np.float32)
        return np.clip(img, 0, 255).astype(np.uint8)

    def render_many(self, states: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """(N, size, size, 3) uint8 images, one per state index in `states`."""
        out = np.empty((len(states), self.cfg.size, self.cfg.size, 3), np.uint8)
        for i, s in enumerate(states):
            out[i] = self.render(int(s), rng)
        return out

    def _px(self, v: float) -> float:
        return v * self._scale

    def _pt(self, x: float, y: float) -> tuple[int, int]:
        return int(round(self._px(x))), int(round(self._px(y)))

    def _jitter(self, rng: np.random.Generator) -> float:
        return rng.uniform(-self.cfg.position_jitter, self.cfg.position_jitter)

    def _jitter_colour(self, rgb: tuple[int, int, int], rng: np.random.Generator) -> tuple:
        j = rng.uniform(-self.cfg.colour_jitter, self.cfg.colour_jitter, 3)
        return tuple(float(np.clip(c + d, 0, 255)) for c, d in zip(rgb, j, strict=True))

    def _object(self, img: np.ndarray, k: int, x: float, y: float, rng) -> None:
        """Object 1 a square, 2 a disc, 3 a triangle, each in its own colour."""
        x, y, r = x + self._jitter(rng), y + self._jitter(rng), 5.0
        colour = self._jitter_colour(OBJECT_COLOURS[k], rng)
        if k == 0:
            cv2.rectangle(img, self._pt(x - r, y - r), self._pt(x + r, y + r), colour, -1)
        elif k == 1:
            cv2.circle(img, self._pt(x, y), int(self._px(r + 0.5)), colour, -1)
        else:
            tri = np.array(
                [self._pt(x, y - r - 1), self._pt(x - r - 1, y + r), self._pt(x + r + 1, y + r)],
                np.int32,
            )
            cv2.fillPoly(img, [tri], colour)

    def _gripper(self, img: np.ndarray, held: int, rng) -> None:
        x, y = GRIPPER_XY[0] + self._jitter(rng), GRIPPER_XY[1] + self._jitter(rng)
        grey = self._jitter_colour((90, 90, 100), rng)
        cv2.line(img, self._pt(x, -2), self._pt(x, y - 4), grey, int(self._px(3)))
        cv2.rectangle(img, self._pt(x - 9, y - 5), self._pt(x + 9, y - 3), grey, -1)
        for side in (-1, 1):
            cv2.rectangle(
                img,
                self._pt(x + side * 9 - 1.5, y - 5),
                self._pt(x + side * 9 + 1.5, y + 7),
                grey,
                -1,
            )
        if held >= 0:
            self._object(img, held, x, y + 2, rng)

    def _hand(self, img: np.ndarray, x: float, y: float, radius: float, colour) -> None:
        cv2.circle(img, self._pt(x, y), int(self._px(radius)), colour, -1)

    def _point(self, img: np.ndarray, target: int, rng) -> None:
        """A thick arm from the bottom edge, its hand just below the target slot."""
        skin = self._jitter_colour(SKIN, rng)
        hx, hy = SLOT_X[target] + self._jitter(rng), SLOT_Y + 13 + self._jitter(rng)
        angle = np.deg2rad(rng.uniform(-self.cfg.angle_jitter, self.cfg.angle_jitter))
        bx, by = hx + 0.35 * (32 - hx) + 20 * np.sin(angle), 70.0
        sleeve = self._jitter_colour((60, 60, 70), rng)
        cv2.line(img, self._pt(bx, by), self._pt(hx, hy), sleeve, int(self._px(7)))
        self._hand(img, hx, hy, 4.5, skin)
        cv2.line(img, self._pt(hx, hy), self._pt(hx, hy - 6), skin, int(self._px(2.5)))

    def _rest(self, img: np.ndarray, rng) -> None:
        """The arm lowered: a short forearm from the bottom-right corner, a closed fist."""
        skin = self._jitter_colour(SKIN, rng)
        sleeve = self._jitter_colour((60, 60, 70), rng)
        hx, hy = 50 + self._jitter(rng), 58 + self._jitter(rng)
        cv2.line(img, self._pt(70, 70), self._pt(hx, hy), sleeve, int(self._px(7)))
        self._hand(img, hx, hy, 4.5, skin)

    def _handover(self, img: np.ndarray, rng) -> None:
        """Two large open hands held out over the middle of the table."""
        skin = self._jitter_colour(SKIN, rng)
        sleeve = self._jitter_colour((60, 60, 70), rng)
        y = 52 + self._jitter(rng)
        for x in (20 + self._jitter(rng), 44 + self._jitter(rng)):
            cv2.line(img, self._pt(x, 70), self._pt(x, y), sleeve, int(self._px(7)))
            self._hand(img, x, y, 7.5, skin)
            for dx in (-4, -1.5, 1.5, 4):
                cv2.line(
                    img, self._pt(x + dx, y), self._pt(x + 1.3 * dx, y - 10), skin, int(self._px(2))
                )


def render_dataset(per_state: int, cfg: RenderConfig, rng: np.random.Generator) -> tuple:
    """`per_state` images of each of the 12 states: (images (N,H,W,3) uint8, states (N,))."""
    states = np.repeat(np.arange(N_STATES), per_state).astype(np.int64)
    return Renderer(cfg).render_many(states, rng), states
