"""Regenerate docs/errors.md: every bad input the CLI guards against, and what a user sees.

Each case runs the real `wmhri` command on a crafted input in a scratch folder and records
the exit code and the one line it prints. Needs the pipeline's artefacts (`make repro`).
Run: `.venv/bin/python scripts/error_catalogue.py`.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import h5py
import numpy as np

WMHRI = str(Path(sys.executable).with_name("wmhri"))
D = Path("data")


def craft(tmp: Path) -> dict[str, Path]:
    p = {k: tmp / f"{k}.h5" for k in ("notdata", "truncated", "newer", "nan", "empty")}
    p["notdata"].write_text("hello")
    raw = (D / "mdn.h5").read_bytes()
    p["truncated"].write_bytes(raw[: len(raw) // 2])
    for name in ("newer", "nan", "empty"):
        shutil.copy(D / ("mdn.h5" if name != "empty" else "transitions.h5"), p[name])
    with h5py.File(p["newer"], "a") as f:
        f.attrs["schema_version"] = "99"
    with h5py.File(p["nan"], "a") as f:
        f["centroids"][0, 0] = np.nan
    with h5py.File(p["empty"], "a") as f:
        for name in list(f):
            data = f[name][()]
            del f[name]
            f[name] = data[:0] if name != "coverage" else data
    from wmhri import checkpoints
    from wmhri.controller import ControllerConfig, QNet

    p["untrained"] = tmp / "untrained.h5"
    curve = {
        "curve_return": np.zeros(1, np.float32),
        "curve_success": np.zeros(1, bool),
        "curve_real_steps": np.zeros(1, np.int64),
    }
    checkpoints.save(
        p["untrained"],
        "controller",
        QNet(ControllerConfig()),
        curve,
        params={},
        inputs={"vae": D / "vae.h5"},
    )
    (tmp / "photos" / "pointing").mkdir(parents=True)
    (tmp / "params.yaml").write_text("mdn: [unclosed\n")
    seeds = Path("params.yaml").read_text().replace("seeds: [10, 11, 12, 13, 14]", "seeds: 10")
    (tmp / "seeds.yaml").write_text(seeds)
    return p


def cases(t: Path, p: dict[str, Path]) -> list[tuple[str, list[str]]]:
    return [
        ("missing file", ["train-vae", "--images", str(t / "nope.h5")]),
        ("not HDF5", ["inspect", str(p["notdata"])]),
        ("truncated HDF5", ["dream", "--mdn", str(p["truncated"])]),
        ("wrong kind (a VAE where an MDN is expected)", ["dream", "--mdn", "data/vae.h5"]),
        ("newer schema_version", ["dream", "--mdn", str(p["newer"])]),
        ("NaN in a dataset", ["dream", "--mdn", str(p["nan"])]),
        ("empty transitions", ["train-mdn", "--transitions", str(p["empty"])]),
        ("M trained on another V", ["dream", "--mdn", "data/mdn-online-other.h5"]),
        ("unknown --policy", ["collect", "--policy", "greedy"]),
        ("unknown --source", ["train-controller", "--source", "imagined"]),
        ("--components 0", ["train-mdn", "--components", "0"]),
        ("--episodes -1", ["collect", "--episodes", "-1"]),
        ("--temperature 0", ["dream", "--temperature", "0"]),
        ("--runs 0", ["evaluate", "--runs", "0"]),
        ("--latent -1", ["train-vae", "--latent", "-1"]),
        ("not a number", ["train-vae", "--epochs", "ten"]),
        ("unknown --device", ["train-mdn", "--device", "tpu"]),
        ("--device cuda without a GPU", ["evaluate", "--device", "cuda"]),
        (
            "unknown state folder under --from-dir",
            ["generate-images", "--from-dir", str(t / "photos")],
        ),
        ("malformed params.yaml", ["check-params", str(t / "params.yaml")]),
        ("seeds not a list", ["check-params", str(t / "seeds.yaml")]),
        (
            "the test bank given to a training stage",
            ["train-vae", "--images", "data/test-images.h5"],
        ),
        ("report before a seed was evaluated", ["report", "--evaluations", str(t / "none")]),
        (
            "evaluate --params with a --controller",
            ["evaluate", "--params", "params.yaml", "--controller", "data/controllers/real-10.h5"],
        ),
        (
            "success below --min-success (an untrained controller)",
            [
                "evaluate",
                "--controller",
                str(p["untrained"]),
                "--runs",
                "2",
                "--episodes",
                "20",
                "--min-success",
                "0.95",
                "--out",
                str(t / "e.json"),
            ],
        ),
    ]


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        t = Path(tmp)
        p = craft(t)
        rows = []
        for what, args in cases(t, p):
            if "mdn-online-other" in args[-1]:
                other = t / "other-vae.h5"
                subprocess.run(
                    [
                        WMHRI,
                        "train-vae",
                        "--epochs",
                        "1",
                        "--out",
                        str(other),
                        "--metrics",
                        str(t / "m.json"),
                        "--plots",
                        str(t),
                    ],
                    capture_output=True,
                    check=True,
                )
                args = ["dream", "--vae", str(other)]
            done = subprocess.run([WMHRI, *args], capture_output=True, text=True)
            line = done.stderr.strip().splitlines()[-1] if done.stderr.strip() else ""
            rows.append(
                (
                    what,
                    "wmhri " + " ".join(args).replace(tmp, "/tmp/x"),
                    done.returncode,
                    line.replace(tmp, "/tmp/x"),
                )
            )
    out = [
        "# Bad input: what wmhri says",
        "",
        "Generated by `scripts/error_catalogue.py` from real runs. Every case exits 1 (bad "
        "input) or 2 (bad usage), prints one line on stderr (a traceback only with "
        "`wmhri --verbose`), and writes nothing (the `--min-success` gate alone writes its "
        "evaluation before it fails, so CI keeps the numbers).",
        "",
        "| case | command | exit | message |",
        "| --- | --- | --- | --- |",
    ]
    out += [f"| {w} | `{c}` | {code} | `{m}` |" for w, c, code, m in rows]
    Path("docs/errors.md").write_text("\n".join(out) + "\n")
    print("\n".join(out))


if __name__ == "__main__":
    main()
