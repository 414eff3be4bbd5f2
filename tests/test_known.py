"""R-MAX's known pairs (`wmhri.known`): the blocked check answers as the one-shot one."""

import pytest
import torch

from wmhri.known import KNOWN_RADIUS, KnownInputs, any_within, untried_pairs


def one_shot(known, took, z, a, where="pair"):
    """The check as written before the blocks: every row against every known input."""
    near = torch.cdist(z, known) <= KNOWN_RADIUS  # (B, N)
    out = torch.tensor([not (near[i] & (took == a[i])).any() for i in range(len(z))])
    return out & near.any(1) if where == "state" else out


def clustered(n: int, centres: torch.Tensor, gen: torch.Generator) -> torch.Tensor:
    """Inputs in tight clusters around `centres`, as V's latents of the task's states lie."""
    pick = torch.randint(0, len(centres), (n,), generator=gen)
    return centres[pick] + 0.2 * torch.randn(n, centres.shape[1], generator=gen)


def test_untried_pairs_compares_each_action_with_its_own_known_inputs():
    g = torch.Generator().manual_seed(0)
    known, took = torch.randn(200, 3, generator=g), torch.randint(0, 4, (200,), generator=g)
    z, a = 1.5 * torch.randn(64, 3, generator=g), torch.randint(0, 4, (64,), generator=g)
    brute = one_shot(known, took, z, a).tolist()
    assert untried_pairs(known, took, z, a).tolist() == brute
    assert 0 < sum(brute) < 64  # both kinds present
    assert untried_pairs(known[:0], took[:0], z, a).all()  # nothing known: all untried
    # where "state": only at inputs near some known one, whatever action it took
    at_known = untried_pairs(known, took, z, a, where="state")
    assert at_known.tolist() == one_shot(known, took, z, a, "state").tolist()
    assert 0 < int(at_known.sum()) < sum(brute)  # some untried pairs lie at unknown inputs
    assert not untried_pairs(known[:0], took[:0], z, a, where="state").any()  # none known
    with pytest.raises(ValueError, match="where must be one of"):
        untried_pairs(known, took, z, a, where="anywhere")


@pytest.mark.parametrize("where", ["pair", "state"])
@pytest.mark.parametrize("block", [7, 64, 100_000])
def test_blocked_check_answers_as_the_one_shot_check(where, block):
    """Blocks smaller than the known set, uneven last blocks and an action no known input
    took: the index drops answered rows between blocks, and must lose none."""
    g = torch.Generator().manual_seed(1)
    centres = 3.0 * torch.randn(6, 5, generator=g)
    known, took = clustered(500, centres, g), torch.randint(0, 3, (500,), generator=g)  # no 3
    z = torch.cat([clustered(150, centres, g), 6.0 * torch.randn(50, 5, generator=g)])
    a = torch.randint(0, 4, (200,), generator=g)
    index = KnownInputs(known, took, block=block)
    want = one_shot(known, took, z, a, where)
    assert index.untried(z, a, where).tolist() == want.tolist()
    if where == "pair":
        assert want[a == 3].all()  # an action no known input took: untried everywhere
    assert 0 < int(want.sum()) < len(want)
    assert len(index) == 500 and sum(len(x) for x in index.by_action.values()) == 500


def test_any_within_finds_a_neighbour_in_any_block():
    """Block 1 holds the first input only: rows answered there leave, the others go on."""
    known = torch.tensor([[0.0], [10.0], [20.0]])
    z = torch.tensor([[0.5], [19.5], [5.0], [10.2]])
    assert any_within(z, known, 1.0, block=1).tolist() == [True, True, False, True]
    assert any_within(z, known[:0], 1.0).tolist() == [False] * 4
    assert any_within(z[:0], known, 1.0).tolist() == []
