"""R-MAX's known pairs (`wmhri.known`): the blocked check answers as the one-shot one."""

from math import inf

import pytest
import torch

from bench.known import blocked_cdist
from wmhri.known import KNOWN_RADIUS, Blocks, KnownInputs, any_within, squared_limit, untried_pairs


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


def at_the_radius(n_known: int, n_z: int, dim: int, radius: float, gen: torch.Generator):
    """Known rows, and queries each at `radius` from one of them give or take 1e-7 (so
    float32 rounding decides many answers), with a tenth of the queries far from all."""
    known = 2.0 * torch.randn(n_known, dim, generator=gen)
    u = torch.randn(n_z, dim, generator=gen)
    u /= u.norm(dim=1, keepdim=True)
    stretch = radius * (1 + 1e-7 * torch.randn(n_z, 1, generator=gen))
    z = known[torch.randint(n_known, (n_z,), generator=gen)] + u * stretch
    z[: n_z // 10] = 20.0 + torch.randn(n_z // 10, dim, generator=gen)
    return known, z


@pytest.mark.parametrize("dim", [1, 4, 36])
@pytest.mark.parametrize("block", [25, 26, 4096])
@pytest.mark.parametrize("radius", [0.3, 1.0])
def test_blocks_answer_as_cdist_block_by_block_to_the_last_bit(dim, block, radius):
    """Session 37's check (`torch.cdist`, then a comparison per entry) is the reference:
    the padded products and one comparison a row must give its answer on rows whose
    distance rounds either side of the radius, with wide and narrow batches (cdist's
    pairwise formula at 25 rows or fewer on both sides) and uneven last blocks."""
    g = torch.Generator().manual_seed(dim * 100 + block)
    for n_known, n_z in [(5000, 200), (30, 20), (20, 300), (7, 3)]:
        known, z = at_the_radius(n_known, n_z, dim, radius, g)
        want = blocked_cdist(z, known, radius, block)
        assert Blocks(known, block).any_within(z, radius).tolist() == want.tolist()
        assert any_within(z, known, radius, block).tolist() == want.tolist()
    if dim > 1:  # (on a line 5,000 known rows leave no query alone at the radius)
        known, z = at_the_radius(5000, 200, dim, radius, g)
        exact = (torch.cdist(z.double(), known.double()) <= radius).any(1)
        assert (exact != blocked_cdist(z, known, radius, block)).any()  # rounding decides


def test_blocks_switch_formula_where_cdist_does_at_25_rows():
    """Blocks of 26 and 25 rows against 25 queries: cdist's matrix-product formula (26) and
    its pairwise one (25) round many of these at-the-radius rows differently, so the switch
    must sit exactly where cdist's does."""
    g, disagree = torch.Generator().manual_seed(5), 0
    for rows in (25, 26) * 20:
        known, z = at_the_radius(rows, 25, 4, 1.0, g)
        want = blocked_cdist(z, known, 1.0, rows)
        assert Blocks(known, rows).any_within(z, 1.0).tolist() == want.tolist()
        mm = (torch.cdist(z, known, compute_mode="use_mm_for_euclid_dist") <= 1.0).any(1)
        disagree += int((mm != want).sum()) if rows == 25 else 0
    assert disagree > 0  # the other formula would answer otherwise: the switch matters


def test_blocks_on_lattice_points_and_non_finite_or_double_inputs():
    """Integer points lie exactly at the radius; a NaN known row (where one comparison a
    row would miss the other rows' neighbours) and float64 inputs take cdist itself."""
    g = torch.Generator().manual_seed(3)
    known = torch.randint(-2, 3, (3000, 3), generator=g).float()
    z = torch.randint(-3, 4, (400, 3), generator=g).float() + 0.5 * (torch.arange(400) % 2)[:, None]
    want = blocked_cdist(z, known, 1.0, 64)
    assert Blocks(known, 64).any_within(z, 1.0).tolist() == want.tolist()
    assert 0 < int(want.sum()) < len(want)
    known[0] = float("nan")  # in each query's only block: its smallest distance is NaN
    assert Blocks(known, 4096).any_within(z, 1.0).tolist() == want.tolist()
    z[1] = float("nan")
    assert Blocks(known[1:], 4096).any_within(z, 1.0).tolist() == (
        blocked_cdist(z, known[1:], 1.0, 4096).tolist()
    )
    twice = known.double(), z.double()
    assert Blocks(twice[0], 64).any_within(twice[1], 1.0).tolist() == (
        blocked_cdist(twice[1], twice[0], 1.0, 64).tolist()
    )


@pytest.mark.parametrize("radius", [0.0, 1e-3, 0.3, 1.0, 2.5, 7.0])
def test_squared_limit_is_the_last_square_within_the_radius(radius):
    limit = torch.tensor(squared_limit(radius))
    r = torch.tensor(radius)
    assert torch.sqrt(limit) <= r < torch.sqrt(torch.nextafter(limit, torch.tensor(inf)))
    assert squared_limit(-1.0) == -inf
