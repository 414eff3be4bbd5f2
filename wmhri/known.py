"""R-MAX's known pairs: which imagined (input, action) pairs some real step already tried.

The dream and mixed sources' pessimism (`--optimism`) asks, for every batch of imagined
inputs, whether a real input near each one took the same action. M's recorded inputs can
be many (81,799 [z, h] rows on the `sequence` variant), so `KnownInputs` groups them by
action once and checks them in blocks, dropping each imagined row as soon as one block
holds a neighbour: the same answer as comparing every row with every input. Each block
is compared through `torch.cdist`'s own matrix product, padded once (`Blocks`), so the
answers are those of cdist on the same blocks to the last bit.
"""

from __future__ import annotations

from functools import cache
from math import inf

import torch

# Optimism: an imagined (z, a) is untried when no real latent this close to z took a (on
# the render bank 98% of latent pairs this close show one state, covering 43% of a state's;
# on the sequence task's [z, h] it flags the right give M's data never held on 98% of its
# visits, and the optimal action elsewhere on 0.7%: scripts/known_pairs.py).
KNOWN_RADIUS = 1.0
# Where an untried pair counts: at any input (pair), or only at inputs near a recorded one
# (state: an input M dreamt away from them all keeps M's guess)
OPTIMISM_WHERE = ("pair", "state")
# Known inputs compared with a batch at a time: bounds the (B, block) distance matrix, and
# a row with a neighbour in the first block skips the rest
BLOCK = 4096
# torch.cdist's default compute mode uses its matrix-product formula once either input
# has more rows than this
MM_ABOVE = 25


def check_where(where: str) -> None:
    """A ValueError unless `where` is one of OPTIMISM_WHERE."""
    if where not in OPTIMISM_WHERE:
        raise ValueError(f"where must be one of {OPTIMISM_WHERE}, got {where!r}")


def any_within(z: torch.Tensor, known: torch.Tensor, radius: float, block: int = BLOCK):
    """(B,) bool: whether some row of `known` (N, D) lies within `radius` of each z (B, D).

    Blocks of `block` known rows at a time; the rows already answered leave the batch."""
    return Blocks(known, block).any_within(z, radius)


class Blocks:
    """Known rows (N, D) in blocks of `block`, each padded once (on first use) as
    `torch.cdist` pads its second input for its matrix-product formula.

    `any_within` answers exactly as `(torch.cdist(z_open, block) <= radius).any(1)` block
    after block did (the open rows and blocks, so every product's shape, are the same), but
    it reuses the padding, compares each row's smallest squared distance with the largest
    one whose rounded square root is within the radius (square root is correctly rounded
    and monotone, so one comparison a row replaces a square root and a comparison an
    entry), and skips cdist's square roots. Inputs cdist would not send to that formula
    (both sides at most `MM_ABOVE` rows), non-float32 ones and known rows whose squares are
    not all finite (a NaN entry would hide a row's other distances from its smallest) take
    cdist; a query row that is not finite has no entry within the radius either way. (Rows
    of finite squares whose products overflow, coordinates near 1e19, could still give a
    NaN entry; V's latents and M's state are a few units.) The pairwise branch calls cdist
    itself, so a larger `MM_ABOVE` would only be slower, never different.
    """

    def __init__(self, known: torch.Tensor, block: int = BLOCK) -> None:
        self.known, self.block = known, block
        squares = known.pow(2).sum(-1)  # finite only where the row and its |y|^2 both are
        self.fast = known.dtype == torch.float32 and bool(torch.isfinite(squares).all())
        self.padded: dict[int, torch.Tensor] = {}

    def any_within(self, z: torch.Tensor, radius: float) -> torch.Tensor:
        """(B,) bool: whether some known row lies within `radius` of each row of z."""
        found = torch.zeros(len(z), dtype=torch.bool)
        open_rows = torch.arange(len(z))
        fast = self.fast and z.dtype == torch.float32  # a non-finite z row: False both ways
        limit = squared_limit(radius) if fast else None
        for start in range(0, len(self.known), self.block):
            if not len(open_rows):
                break
            near = self._near(z[open_rows], start, radius, limit)
            found[open_rows[near]] = True
            open_rows = open_rows[~near]
        return found

    def _near(self, x: torch.Tensor, start: int, radius: float, limit: float | None):
        """(P,) bool: rows of x (P, D) within the radius of some row of block `start`."""
        rows = self.known[start : start + self.block]  # (R, D)
        if limit is None:
            return (torch.cdist(x, rows) <= radius).any(1)
        if len(x) <= MM_ABOVE and len(rows) <= MM_ABOVE:  # cdist's pairwise formula
            return torch.cdist(x, rows).amin(1) <= radius
        if start not in self.padded:  # [y, 1, |y|^2], as cdist pads it
            norm = rows.pow(2).sum(-1, keepdim=True)
            self.padded[start] = torch.cat([rows, torch.ones_like(norm), norm], -1)
        norm = x.pow(2).sum(-1, keepdim=True)
        padded = torch.cat([x.mul(-2), norm, torch.ones_like(norm)], -1)  # [-2x, |x|^2, 1]
        return padded.matmul(self.padded[start].mT).amin(1) <= limit  # (P, R) -> (P,)


@cache
def squared_limit(radius: float) -> float:
    """The largest float32 v with sqrt(max(v, 0)) <= radius in float32 (as cdist's
    distances meet the radius in `(d <= radius)`): v <= it exactly when d <= radius."""
    r, up, down = (torch.tensor(x, dtype=torch.float32) for x in (radius, inf, -inf))
    if r < 0:
        return -inf
    v = r * r
    while torch.isfinite(v) and torch.sqrt(torch.nextafter(v, up)) <= r:
        v = torch.nextafter(v, up)
    while v > 0 and torch.sqrt(v) > r:
        v = torch.nextafter(v, down)
    return float(v)


class KnownInputs:
    """Real inputs (N, D) and the actions taken at them (N,), grouped by action once.

    Built once per training run from M's recorded inputs (or per call from C's growing
    replay buffer, where N is small); `untried` then answers each imagined batch. The
    inputs keep their order within each action, so a batch smaller than `block` compares
    exactly the rows, in the order, the one-shot check did."""

    def __init__(
        self,
        inputs: torch.Tensor,
        actions: torch.Tensor,
        radius: float = KNOWN_RADIUS,
        block: int = BLOCK,
    ) -> None:
        self.inputs, self.radius, self.block = inputs.float(), radius, block
        self.by_action = {int(k): self.inputs[actions == k] for k in torch.unique(actions)}
        self.blocks = {k: Blocks(rows, block) for k, rows in self.by_action.items()}
        self.everything = Blocks(self.inputs, block)

    def __len__(self) -> int:
        return len(self.inputs)

    def untried(self, z: torch.Tensor, a: torch.Tensor, where: str = "pair") -> torch.Tensor:
        """(B,) bool: the pairs (z, a) for which no known input within the radius of z took
        a. With `where` "state", only where z itself lies within the radius of some known
        input (R-MAX's untried action at a known state): an input M dreamt away from every
        recorded one keeps M's guess, so pessimism does not fire on the right action there.
        """
        check_where(where)
        z, out = z.float(), torch.ones(len(a), dtype=torch.bool)
        for action in torch.unique(a).tolist():
            took = self.blocks.get(action)
            if took is not None:
                rows = a == action
                out[rows] = ~took.any_within(z[rows], self.radius)
        if where == "state":  # a tried pair's input is near a known one: check the rest
            rest = out.nonzero().squeeze(1)
            out[rest] = self.everything.any_within(z[rest], self.radius)
        return out


def untried_pairs(
    known: torch.Tensor,
    known_actions: torch.Tensor,
    z: torch.Tensor,
    a: torch.Tensor,
    radius: float = KNOWN_RADIUS,
    where: str = "pair",
) -> torch.Tensor:
    """(B,) bool: `KnownInputs(known, known_actions, radius).untried(z, a, where)`, for a
    known set used once."""
    return KnownInputs(known, known_actions, radius).untried(z, a, where)
