"""Run every stage of dvc.lock as DVC would; record wall time and peak RSS of each.

Kept free of torch and numpy imports: a forked child counts its parent's resident pages
until it execs, so the parent must stay small for the children's peak RSS to be theirs.
Usage: python -m bench.pipeline OUT.json
"""

from __future__ import annotations

import json
import os
import shlex
import subprocess
import sys
import time
from pathlib import Path

import yaml


def main(out: Path) -> None:
    bindir = Path(sys.executable).parent
    env = {**os.environ, "PATH": f"{bindir}{os.pathsep}{os.environ['PATH']}"}
    rows = {}
    for name, stage in yaml.safe_load(Path("dvc.lock").read_text())["stages"].items():
        args = shlex.split(stage["cmd"])
        start = time.perf_counter()
        proc = subprocess.Popen(
            [str(bindir / args[0]), *args[1:]],
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        _, status, usage = os.wait4(proc.pid, 0)
        rows[name] = {
            "wall_s": time.perf_counter() - start,
            "peak_rss_mb": usage.ru_maxrss / 1024,
            "ok": status == 0,
        }
    rows["total"] = {
        "wall_s": sum(r["wall_s"] for r in rows.values()),
        "peak_rss_mb": max(r["peak_rss_mb"] for r in rows.values()),
        "ok": all(r["ok"] for r in rows.values()),
    }
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(rows, indent=2))


if __name__ == "__main__":
    main(Path(sys.argv[1]))
