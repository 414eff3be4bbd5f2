"""Splice `data/results.md` (written by `wmhri report`) into README.md's Results section,
between its `<!-- data/results.md -->` markers. Run after `make repro`:

    .venv/bin/python scripts/readme_results.py
"""

from __future__ import annotations

import re
from pathlib import Path

START, END = "<!-- data/results.md -->\n", "<!-- end data/results.md -->"


def splice(readme: str, table: str) -> str:
    pattern = re.compile(re.escape(START) + ".*?" + re.escape(END), re.S)
    if not pattern.search(readme):
        raise SystemExit("README.md: the data/results.md markers are missing")
    return pattern.sub(lambda _: START + table + END, readme)


if __name__ == "__main__":
    readme = Path("README.md")
    readme.write_text(splice(readme.read_text(), Path("data/results.md").read_text()))
