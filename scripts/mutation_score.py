"""The mutation score of `make mutate`: read mutmut's results under mutants/ and print
the counts per module, the score, and every surviving mutant's name.

Score = detected / (detected + survived + no tests), where detected is killed by a
failing test, a timeout or a crash; a mutant that no selected test reaches counts
against the score.
"""

from __future__ import annotations

import json
import sys
from collections import Counter
from pathlib import Path

from mutmut.stats import status_by_exit_code

DETECTED = {"killed", "timeout", "segfault"}


def main(root: Path = Path("mutants")) -> int:
    metas = sorted(root.glob("wmhri/*.py.meta"))
    if not metas:
        print(f"error: no mutmut results under {root}/; run `make mutate`", file=sys.stderr)
        return 1
    total, survivors = Counter(), []
    for meta in metas:
        codes = json.loads(meta.read_text())["exit_code_by_key"]
        status = {name: status_by_exit_code[code] for name, code in codes.items()}
        c = Counter("detected" if s in DETECTED else s for s in status.values())
        total.update(c)
        survivors += [name for name, s in status.items() if s == "survived"]
        print(f"{meta.name[:-5]:<18} " + ", ".join(f"{k} {c[k]}" for k in sorted(c)))
    judged = total["detected"] + total["survived"] + total["no tests"]
    print(f"score: {total['detected']}/{judged} = {total['detected'] / max(judged, 1):.1%}")
    print("survivors:", *survivors, sep="\n  ")
    return 0


if __name__ == "__main__":
    sys.exit(main())
