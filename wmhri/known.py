"""R-MAX's known pairs: which imagined (input, action) pairs some real step already tried.

The dream and mixed sources' pessimism (`--optimism`) asks, for every batch of imagined
inputs, whether a real input near each one took the same action. M's recorded inputs can
be many (81,799 [z, h] rows on the `sequence` variant), so `KnownInputs` groups them by
action once and checks them in blocks, dropping each imagined row as soon as one block
holds a neighbour: the same answer as comparing every row with every input.
"""

from __future__ import annotations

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


def check_where(where: str) -> None:
    """A ValueError unless `where` is one of OPTIMISM_WHERE."""
    if where not in OPTIMISM_WHERE:
        raise ValueError(f"where must be one of {OPTIMISM_WHERE}, got {where!r}")


def any_within(z: torch.Tensor, known: torch.Tensor, radius: float, block: int = BLOCK):
    """(B,) bool: whether some row of `known` (N, D) lies within `radius` of each z (B, D).

    Blocks of `block` known rows at a time; the rows already answered leave the batch."""
    found = torch.zeros(len(z), dtype=torch.bool)
    open_rows = torch.arange(len(z))
    for start in range(0, len(known), block):
        if not len(open_rows):
            break
        near = (torch.cdist(z[open_rows], known[start : start + block]) <= radius).any(1)
        found[open_rows[near]] = True
        open_rows = open_rows[~near]
    return found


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
            took = self.by_action.get(action)
            if took is not None:
                rows = a == action
                out[rows] = ~any_within(z[rows], took, self.radius, self.block)
        if where == "state":  # a tried pair's input is near a known one: check the rest
            rest = out.nonzero().squeeze(1)
            out[rest] = any_within(z[rest], self.inputs, self.radius, self.block)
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
