"""What the tuning scripts share: each appends its run as one row of a JSON file."""

from __future__ import annotations

import json
from pathlib import Path


def append_run(path: Path, row: dict) -> None:
    """Add `row` to the {"runs": [...]} file at `path` (created when absent) and print it."""
    rows = json.loads(path.read_text())["runs"] if path.exists() else []
    path.write_text(json.dumps({"runs": [*rows, row]}, indent=2) + "\n")
    print(json.dumps(row))
