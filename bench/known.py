"""R-MAX's untried check (`wmhri.known`): milliseconds per imagined batch, blocked and
grouped by action once (`KnownInputs`) against the one-shot check it replaced (every
imagined row against every known input, the known inputs split by action on each call)
and against session 37's blocks (`blocked_cdist`: `torch.cdist` and a comparison per entry
on every block, the reference whose answers `KnownInputs` must repeat exactly).

Run `.venv/bin/python -m bench.known [TRANSITIONS_H5 MDN_H5 VAE_H5]` from the project root. With no
arguments the known inputs are synthetic: clustered rows the size of the `sequence`
variant's (81,799 [z, h] rows of 36 numbers) and of the default pickplace M's (3,917
latents of 4). With a collect's `transitions.h5`, its train-mdn `mdn.h5` and their `vae.h5`, the
known inputs are M's recorded ones (`stages._mdn.known_pairs`, as `train-controller` reads
them) and the imagined batches are M's own one-step dreams from them. Both checks are
alternated in rounds and each figure is the best round's median, so their ratio is measured
side by side; every batch's answers are compared and must be equal.
"""

from __future__ import annotations

import json
import platform
import statistics
import sys
import time
from pathlib import Path

import torch

from wmhri.known import BLOCK, KNOWN_RADIUS, OPTIMISM_WHERE, KnownInputs
from wmhri.runtime import set_threads
from wmhri.task import N_ACTIONS

BATCH = 256  # imagined rows per call, the dream and mixed sources' default batch
CALLS = 20  # timed calls per check and round
ROUNDS = 5


def one_shot(known, known_actions, z, a, radius=KNOWN_RADIUS, where="pair"):
    """The check as it was before `KnownInputs` (session 36): the reference."""
    out = torch.ones(len(a), dtype=torch.bool)
    for action in torch.unique(a).tolist():
        rows, took = a == action, known[known_actions == action]
        if len(took):
            out[rows] = ~(torch.cdist(z[rows].float(), took.float()) <= radius).any(1)
    if where == "state":
        out &= len(known) > 0 and torch.cdist(z.float(), known.float()).amin(1) <= radius
    return out


def blocked_cdist(z, known, radius=KNOWN_RADIUS, block=BLOCK):
    """Session 37's `any_within`: `torch.cdist` block after block, the rows answered leaving
    the batch. `wmhri.known.Blocks` must answer as this does, bit for bit."""
    found = torch.zeros(len(z), dtype=torch.bool)
    open_rows = torch.arange(len(z))
    for start in range(0, len(known), block):
        if not len(open_rows):
            break
        near = (torch.cdist(z[open_rows], known[start : start + block]) <= radius).any(1)
        found[open_rows[near]] = True
        open_rows = open_rows[~near]
    return found


def blocked_untried(index: KnownInputs, z, a, where="pair"):
    """Session 37's `KnownInputs.untried`, on `blocked_cdist`: the timing reference."""
    z, out = z.float(), torch.ones(len(a), dtype=torch.bool)
    for action in torch.unique(a).tolist():
        took = index.by_action.get(action)
        if took is not None:
            rows = a == action
            out[rows] = ~blocked_cdist(z[rows], took, index.radius, index.block)
    if where == "state":
        rest = out.nonzero().squeeze(1)
        out[rest] = blocked_cdist(z[rest], index.inputs, index.radius, index.block)
    return out


def synthetic(n: int, dim: int, gen: torch.Generator):
    """Known inputs around 400 centres (spread 0.3 a coordinate), random actions; imagined
    batches: 9 in 10 rows near a centre, 1 in 10 a random point far from them all."""
    centres = torch.randn(400, dim, generator=gen) * 3
    known = centres[torch.randint(400, (n,), generator=gen)]
    known += 0.3 / dim**0.5 * torch.randn(n, dim, generator=gen)
    actions = torch.randint(N_ACTIONS, (n,), generator=gen)

    def batch():
        z = centres[torch.randint(400, (BATCH,), generator=gen)]
        z += 0.3 / dim**0.5 * torch.randn(BATCH, dim, generator=gen)
        far = torch.rand(BATCH, generator=gen) < 0.1
        z[far] = 10 * torch.randn(int(far.sum()), dim, generator=gen)
        return z, torch.randint(N_ACTIONS, (BATCH,), generator=gen)

    return known, actions, [batch() for _ in range(CALLS)]


def recorded(transitions: Path, mdn: Path, vae: Path, gen: torch.Generator):
    """M's recorded inputs and actions, as `train-controller` reads them for pessimism, and
    batches of M's one-step dreams from random recorded inputs with random actions."""
    from stages._mdn import known_pairs, load_mdn_for
    from wmhri.rnn import RECURRENT, WithState
    from wmhri.vision import load_vae

    v, _ = load_vae(vae)
    model, art = load_mdn_for(mdn, vae, v)
    inputs, taken = known_pairs(transitions, art, mdn, model, vae, v)
    known, actions = torch.from_numpy(inputs), torch.from_numpy(taken)
    dynamics = WithState(model) if isinstance(model, RECURRENT) else model
    batches = []
    with torch.no_grad():
        for _ in range(CALLS):
            rows = torch.randint(len(known), (BATCH,), generator=gen)
            a = torch.randint(N_ACTIONS, (BATCH,), generator=gen)
            z = dynamics.step(known[rows], a, 1.0, gen).z
            batches.append((z, torch.randint(N_ACTIONS, (BATCH,), generator=gen)))
    return known, actions, batches


def compare(name: str, known, actions, batches) -> list[dict]:
    """Each rule's ms per call for the three checks, best round's median; `KnownInputs`
    must answer as session 37's blocks on every batch (the one-shot check's single
    distance matrix may round a row at the radius the other way: counted, not required)."""
    index = KnownInputs(known, actions)
    checks = {
        "one_shot": lambda z, a, where: one_shot(known, actions, z, a, where=where),
        "blocked": lambda z, a, where: blocked_untried(index, z, a, where),
        "known_inputs": lambda z, a, where: index.untried(z, a, where),
    }
    rows = []
    for where in OPTIMISM_WHERE:
        times = {key: [] for key in checks}
        for _ in range(ROUNDS):
            for key, check in checks.items():
                laps = []
                for z, a in batches:
                    t = time.perf_counter()
                    check(z, a, where)
                    laps.append(time.perf_counter() - t)
                times[key].append(statistics.median(laps))
        answers = {key: [check(z, a, where) for z, a in batches] for key, check in checks.items()}
        if not all(map(torch.equal, answers["blocked"], answers["known_inputs"])):
            raise SystemExit(f"{name}, {where}: KnownInputs disagrees with session 37's blocks")
        ms = {key: 1000 * min(t) for key, t in times.items()}
        rows.append(
            {
                "inputs": name,
                "known": len(known),
                "dim": known.shape[1],
                "where": where,
                "one_shot_ms": ms["one_shot"],
                "blocked_ms": ms["blocked"],
                "known_inputs_ms": ms["known_inputs"],
                "speedup_vs_one_shot": ms["one_shot"] / ms["known_inputs"],
                "speedup_vs_blocked": ms["blocked"] / ms["known_inputs"],
                "one_shot_differs": int(
                    (torch.cat(answers["one_shot"]) != torch.cat(answers["known_inputs"])).sum()
                ),
                "untried_share": float(torch.cat(answers["known_inputs"]).float().mean()),
            }
        )
    return rows


def main() -> None:
    set_threads()
    gen = torch.Generator().manual_seed(0)
    if len(sys.argv) == 4:
        sets = [("recorded", *recorded(*map(Path, sys.argv[1:]), gen))]
    else:
        sets = [
            ("synthetic", *synthetic(81_799, 36, gen)),
            ("synthetic", *synthetic(3_917, 4, gen)),
        ]
    rows = [row for name, *data in sets for row in compare(name, *data)]
    print(
        f"{platform.processor() or platform.machine()}, torch {torch.__version__}, "
        f"{torch.get_num_threads()} thread(s), batch {BATCH}"
    )
    print(
        "| inputs | known | dim | where | one-shot ms | session 37 blocks ms | KnownInputs ms "
        "| speed-up over the blocks | untried |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for r in rows:
        print(
            f"| {r['inputs']} | {r['known']:,} | {r['dim']} | {r['where']} | "
            f"{r['one_shot_ms']:.2f} | {r['blocked_ms']:.2f} | {r['known_inputs_ms']:.2f} | "
            f"{r['speedup_vs_blocked']:.1f}× | {r['untried_share']:.1%} |"
        )
    Path("bench-known.json").write_text(json.dumps(rows, indent=2) + "\n")


if __name__ == "__main__":
    main()
