"""Decision-time planning against C alone, per M, on a sequence draw (README: "Who loses
the order"): the five dream C's of each M evaluated alone (scripts/sequence_m.sh's
eval-dream-S.json) and with `evaluate --plan ...` (PLANDIR/<PREFIX>M-cS.json).

    [PREFIX=m] .venv/bin/python scripts/plan_arms.py OUT.json PREREG.md PLANDIR M_DIR ...

M_DIR is a scripts/sequence_m.sh output (summary.json names its M's seed). Writes per M
both arms' per-C success, their stats over the five C's, the paired (planned − alone)
differences per C and the per-M rule (planned mean >= alone's and worst C not lower: the
session-26 held-out rule); over the M's each arm's mean ± std with a 95% t interval, the
worst M, the paired differences and the over-M rule (the depth-2 rule); with the
pre-registration's text; prints the table rows. PREFIX: the planned files' prefix
(session 26: "m" for the depth-2 arms, "e-d8m" for the expected-reward planner on draw 8).
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import numpy as np
from restarts_arms import stats

SEEDS = range(10, 15)


def success(path: Path) -> float:
    return json.loads(path.read_text())["success_rate"]


def main(out: Path, prereg: Path, plan_dir: Path, m_dirs: list[Path]) -> None:
    per_m = {}
    for d in m_dirs:
        m = json.loads((d / "summary.json").read_text())["mdn_seed"]
        alone = [success(d / f"eval-dream-{s}.json") for s in SEEDS]
        prefix = os.environ.get("PREFIX", "m")
        planned = [success(plan_dir / f"{prefix}{m}-c{s}.json") for s in SEEDS]
        per_c = {"alone": stats(alone), "planned": stats(planned)}
        per_c["paired_diff"] = stats(np.asarray(planned) - np.asarray(alone))
        per_c["rule_passed"] = bool(
            np.mean(planned) >= np.mean(alone) and min(planned) >= min(alone)
        )
        per_m[m] = {"alone": alone, "planned": planned, "over_cs": per_c}
        print(
            f"| {m} | {', '.join(f'{100 * x:.1f}' for x in alone)} | {100 * np.mean(alone):.1f}%"
            f" | {', '.join(f'{100 * x:.1f}' for x in planned)} | {100 * np.mean(planned):.1f}% |"
        )
    alone = [float(np.mean(r["alone"])) for r in per_m.values()]
    planned = [float(np.mean(r["planned"])) for r in per_m.values()]
    diff = np.asarray(planned) - np.asarray(alone)
    summary = {"alone": stats(alone), "planned": stats(planned), "paired_diff": stats(diff)}
    passed = planned and np.mean(planned) >= np.mean(alone) and min(planned) >= min(alone)
    summary["rule_passed"] = bool(passed)
    summary["per_m_rule_passed"] = {m: r["over_cs"]["rule_passed"] for m, r in per_m.items()}
    for k, v in summary.items():
        print(k, v)
    doc = {"prereg": prereg.read_text(), "per_m": per_m, "summary": summary}
    out.write_text(json.dumps(doc, indent=1) + "\n")


if __name__ == "__main__":
    if len(sys.argv) < 5:
        raise SystemExit(__doc__)
    main(Path(sys.argv[1]), Path(sys.argv[2]), Path(sys.argv[3]), [Path(p) for p in sys.argv[4:]])
