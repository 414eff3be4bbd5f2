"""`wmhri iterate`: World Models' iterative procedure, as one stage DVC can cache.

Where the first collector (no memory, no model) cannot reach what M must learn (the
sequence task's rewarded orders), the C that M taught collects again. Each round trains
M on all transitions so far (`train-mdn`), C inside that M (`train-controller --source
dream`), and lets C act in the real env (`recollect`); the last round's transitions,
`OUT/transitions.h5`, are what the pipeline's train-mdn then learns from
(`mdn.transitions`). Every round's M, C and transitions stay in OUT, each written by its
own command (atomically), so an interrupted run keeps the rounds it finished.
"""

from __future__ import annotations

import json
import shlex
import subprocess
import sys
from pathlib import Path
from typing import Annotated

import typer

from stages import recollect, train_controller, train_mdn  # each round's commands (dvc deps)
from wmhri import artefacts
from wmhri.console import err
from wmhri.errors import UsageError, WmhriError
from wmhri.params import check_options, load_params
from wmhri.plots import save_json

WMHRI = [sys.executable, "-c", "from wmhri.cli import main; main()"]
MDN_OPTIONS = (
    "components", "hidden", "epochs", "batch_size", "lr", "val_fraction", "fit_on", "balance",
    "ensemble", "uncertainty", "dropout", "resample", "arch", "rnn_state",
)  # fmt: skip


def command(
    rounds: Annotated[int, typer.Option(help="Rounds of train-mdn -> dream C -> recollect.")] = 4,
    params: Annotated[
        Path, typer.Option(help="Params file: M's settings (mdn), C's (controller), the task.")
    ] = Path("params.yaml"),
    transitions: Annotated[
        Path, typer.Option(help="The first collector's transitions (collect).")
    ] = Path("data/transitions.h5"),
    out: Annotated[
        Path, typer.Option(help="Folder for every round's M, C and transitions.")
    ] = Path("data/iterate"),
    episodes: Annotated[int, typer.Option(help="recollect: new real episodes a round.")] = 2000,
    epsilon: Annotated[float, typer.Option(help="recollect: random-action probability.")] = 0.1,
    imagined_episodes: Annotated[
        int, typer.Option(help="Each round's dream C: imagined episodes.")
    ] = 5000,
    epsilon_decay: Annotated[
        int, typer.Option(help="Each round's dream C: episodes over which epsilon decays.")
    ] = 2500,
    first_imagined_episodes: Annotated[
        int,
        typer.Option(
            help="Round 1's dream C, whose M knows collect's data only: imagined episodes."
        ),
    ] = 10000,
    first_epsilon_decay: Annotated[
        int, typer.Option(help="Round 1's dream C: episodes over which epsilon decays.")
    ] = 5000,
    optimism: Annotated[
        float,
        typer.Option(
            help="Each round's dream C: R-MAX optimism, the reward of an imagined action no "
            "real step so far took near there (train-controller --optimism; 0: M's guess), "
            "so the C that recollects tries what M's data lack. Below 0 (above -5), C tries "
            "one only where everything it knows from there ends in -5."
        ),
    ] = 0.0,
    images: Annotated[Path, typer.Option(help="Image bank.")] = Path("data/images.h5"),
    vae: Annotated[Path, typer.Option(help="Trained V.")] = Path("data/vae.h5"),
    seed: Annotated[
        int,
        typer.Option(help="Seed of every round's M and C; round K recollects with 100 SEED + K."),
    ] = 0,
) -> None:
    """Collect again with the C that M taught, retrain M on everything, and repeat."""
    check_options("", seed=seed)
    check_options("collect", episodes=episodes, epsilon=epsilon)
    if rounds < 1:
        raise UsageError(f"--rounds must be >= 1, got {rounds}")
    check_options("iterate", imagined_episodes=imagined_episodes, epsilon_decay=epsilon_decay,
                  first_imagined_episodes=first_imagined_episodes,
                  first_epsilon_decay=first_epsilon_decay, optimism=optimism)  # fmt: skip
    p = load_params(params)
    _check_files(transitions, images, vae, out)
    out.mkdir(parents=True, exist_ok=True)
    common = ["--images", images, "--vae", vae]
    mdn = [a for k in MDN_OPTIONS for a in (f"--{k.replace('_', '-')}", p["mdn"][k])]
    made, summary = transitions, []
    budgets = [(first_imagined_episodes, first_epsilon_decay)]
    budgets += [(imagined_episodes, epsilon_decay)] * (rounds - 1)
    for k, budget in enumerate(budgets):
        m, c = out / f"mdn-{k}.h5", out / f"dream-{k}.h5"
        last = k == rounds - 1
        t = out / ("transitions.h5" if last else f"transitions-{k + 1}.h5")
        _run(train_mdn, "--transitions", made, *common, *mdn, "--seed", seed, "--out", m,
             "--metrics", out / f"mdn-{k}.json", "--plots", out / f"plots-{k}")  # fmt: skip
        # optimism at any untried pair, as the rounds were measured (the dream default is state)
        hope = ["--optimism", optimism, "--optimism-where", "pair", "--transitions", made]
        _run(train_controller, "--params", params, "--source", "dream", "--seed", seed,
             "--episodes", budget[0], "--epsilon-decay", budget[1], *common, *hope,
             "--mdn", m, "--out", c, "--metrics", out / f"dream-{k}.json",
             "--plots", out / f"plots-{k}")  # fmt: skip
        _run(recollect, "--controller", c, "--mdn", m, "--transitions", made, "--out", t,
             "--episodes", episodes, "--epsilon", epsilon, "--seed", 100 * seed + k + 1,
             *common)  # fmt: skip
        got = json.loads(t.with_suffix(".json").read_text())
        summary.append({"round": k + 1, **got})
        made = t
    save_json(out / "iterate.json", {"rounds": summary})
    err.print(
        f"wrote {made}: {summary[-1]['real_steps']} real transitions after {rounds} rounds; "
        f"C succeeded in {summary[-1]['success_rate']:.1%} of the last round's episodes"
    )


def _check_files(transitions: Path, images: Path, vae: Path, out: Path) -> None:
    """A one-line error for a missing or wrong input, or an --out that would clobber one,
    before any round starts."""
    for path, kind in ((transitions, "transitions"), (images, "images"), (vae, "vae")):
        artefacts.read(path, kind)
    if out.exists() and not out.is_dir():
        raise WmhriError(f"{out}: is a file; give a folder for --out")
    if out.resolve() == transitions.resolve().parent:  # its rounds would overwrite the input
        raise UsageError(f"--out {out} holds --transitions; give iterate a folder of its own")


def _run(stage, *args: object) -> None:
    """The command of `stage` (a module of stages/) in its own process, so each writes and
    commits its outputs as it would alone; its messages are passed on, its error is ours."""
    words = [stage.__name__.rpartition(".")[2].replace("_", "-"), *map(str, args)]
    err.print(f"iterate: wmhri {shlex.join(words)}")
    why = ""
    with subprocess.Popen([*WMHRI, *words], stderr=subprocess.PIPE, text=True) as child:
        for line in child.stderr:
            sys.stderr.write(line)
            why = line.strip().removeprefix("error: ") if line.startswith("error:") else why
    if child.returncode:
        raise WmhriError(f"iterate: wmhri {words[0]} failed: {why or f'exit {child.returncode}'}")
