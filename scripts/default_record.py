"""The records of pickplace-mixed-default-prereg.md, pickplace-dream-default-prereg.md and
pickplace-mixed-draw3-prereg.md.

    .venv/bin/python scripts/default_record.py mixed RUN_DIR OUT.json
    .venv/bin/python scripts/default_record.py dream RUN_DIR OUT.json
    .venv/bin/python scripts/default_record.py draw3 RUN_DIR OUT.json

RUN_DIR holds one folder per arm (mixed: `default/`, `plain-end/`, `pessimism-end/`; dream:
`plain/`, `pessimism/`; draw3: `old/`, `now/`, both mixed), each with `SOURCE-N.json`
(train-controller's metrics) and `eval-N.json` (`wmhri evaluate --json` on the test bank)
for N = 10..14, and `times`, one "ARM SEED SECONDS" line per training run. Applies the
pre-registered decision rule.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
from _runs import success_spread

from wmhri.report import t_interval

SEEDS = range(10, 15)
ARMS = {
    "mixed": ("default", "plain-end", "pessimism-end"),
    "dream": ("plain", "pessimism"),
    "draw3": ("old", "now"),
}
SOURCE = {"mixed": "mixed", "dream": "dream", "draw3": "mixed"}


def write_verdict(out: Path, record: dict, key: str, verdict: bool, shown: list) -> None:
    """Set the record's verdict `key`, write it as JSON to `out`, and print each
    (label, value) of `shown`, the verdict last."""
    record[key] = verdict
    out.write_text(json.dumps(record, indent=2) + "\n")
    for label, value in shown:
        print(f"{label}:", value)


def times(run: Path) -> dict[str, dict[int, float]]:
    """{arm: {seed: seconds}} from the run's `times` file."""
    out: dict[str, dict[int, float]] = {}
    for line in (run / "times").read_text().split("\n"):
        if line.strip():
            arm, seed, seconds = line.split()
            out.setdefault(arm, {})[int(seed)] = float(seconds)
    return out


def arm(folder: Path, source: str, seconds: dict[int, float]) -> dict:
    """One arm's seeds: test-bank success, episodes to solve (an unsolved run counted at its
    budget, as `wmhri report` does), and training time."""
    rows = []
    for n in SEEDS:
        e = json.loads((folder / f"eval-{n}.json").read_text())
        m = json.loads((folder / f"{source}-{n}.json").read_text())
        solve = m.get("episodes_to_solve")
        rows.append(
            {
                "seed": n,
                "success": e["success_rate"],
                "episodes_to_solve": solve,
                "episodes_to_solve_counted": solve if solve is not None else m["episodes"],
                "real_steps_to_solve": m.get("real_steps_to_solve"),
                "seconds": seconds.get(n),
            }
        )
    s = np.array([r["success"] for r in rows])
    return {
        "per_seed": rows,
        **success_spread(s),
        "episodes_to_solve_mean": float(np.mean([r["episodes_to_solve_counted"] for r in rows])),
        "seconds_mean": float(np.mean([r["seconds"] for r in rows])),
    }


def paired(a: dict, b: dict) -> dict:
    pairs = zip(a["per_seed"], b["per_seed"], strict=True)
    d = np.array([x["success"] - y["success"] for x, y in pairs])
    return {"diffs": d.tolist(), "mean": float(d.mean()), "t95": t_interval(d)}


def two_arms(run: Path, source: str) -> dict:
    """OLD and NEW of one source in a RUN_DIR of `scripts/arms.sh` (`SOURCE-old/`,
    `SOURCE-new/`, `times`), with NEW's paired success difference and time ratio."""
    secs = times(run)
    arms = {a: arm(run / f"{source}-{a}", source, secs.get(f"{source}-{a}", {}))
            for a in ("old", "new")}  # fmt: skip
    return {
        **arms,
        "paired_new_minus_old": paired(arms["new"], arms["old"]),
        "time_new_over_old": arms["new"]["seconds_mean"] / arms["old"]["seconds_mean"],
    }


def print_arms(draw: str, source: str, row: dict) -> None:
    """One line per arm: success per seed, mean, worst, episodes to solve, seconds."""
    for a in ("old", "new"):
        r = row[a]
        print(
            f"{draw} {source} {a}: "
            f"{[round(100 * x['success'], 1) for x in r['per_seed']]} "
            f"mean {100 * r['success_mean']:.2f} worst {100 * r['success_worst']:.1f} "
            f"episodes {r['episodes_to_solve_mean']:.1f} "
            f"{[x['episodes_to_solve'] for x in r['per_seed']]} s {r['seconds_mean']:.1f}"
        )


def ruled_draws(source: str, rule) -> tuple[Path, dict, list[bool]]:
    """The command line `OUT.json DRAW=RUN_DIR ...` of a one-source record: each draw's two
    arms of `source` (`two_arms`) with `rule(old, new)`'s clauses, printed. Returns OUT, the
    record so far and each draw's verdict."""
    out, draws = Path(sys.argv[1]), dict(a.split("=", 1) for a in sys.argv[2:])
    record, passed = {"draws": {}}, []
    for draw, folder in draws.items():
        row = record["draws"][draw] = two_arms(Path(folder), source)
        row["rule"] = rule(row["old"], row["new"])
        passed.append(all(row["rule"].values()))
        print_arms(draw, source, row)
    return out, record, passed


def decide(kind: str, arms: dict[str, dict]) -> dict:
    """The pre-registered rule, clause by clause."""
    if kind == "mixed":
        new, old = arms["pessimism-end"], arms["default"]
        rules = {
            "mean_no_lower": new["success_mean"] >= old["success_mean"],
            "worst_no_lower": new["success_worst"] >= old["success_worst"],
            "episodes_within_10": new["episodes_to_solve_mean"]
            <= old["episodes_to_solve_mean"] + 10,
        }
    elif kind == "draw3":  # the default stands unless it loses 0.2 points or its worst 1
        new, old = arms["now"], arms["old"]
        rules = {
            "mean_within_0.2": new["success_mean"] >= old["success_mean"] - 0.002 - 1e-9,
            "worst_within_1": new["success_worst"] >= old["success_worst"] - 0.01 - 1e-9,
        }
        return rules | {"default_stands": all(rules.values())}
    else:
        new, old = arms["pessimism"], arms["plain"]
        pairs = zip(new["per_seed"], old["per_seed"], strict=True)
        gaps = [y["success"] - x["success"] for x, y in pairs]
        rules = {
            "mean_no_lower": new["success_mean"] >= old["success_mean"],
            "no_seed_1_point_below": max(gaps) <= 0.01 + 1e-9,
        }
    return rules | {"becomes_default": all(rules.values())}


def main() -> None:
    kind, run, out = sys.argv[1], Path(sys.argv[2]), Path(sys.argv[3])
    if kind not in ARMS:
        raise SystemExit(f"first argument must be one of {sorted(ARMS)}, got {kind!r}")
    secs = times(run)
    arms = {a: arm(run / a, SOURCE[kind], secs.get(a, {})) for a in ARMS[kind]}
    names = ARMS[kind]
    record = {
        "arms": arms,
        "paired_vs_first": {a: paired(arms[a], arms[names[0]]) for a in names[1:]},
        "time_vs_first": {
            a: arms[a]["seconds_mean"] / arms[names[0]]["seconds_mean"] for a in names[1:]
        },
        "decision": decide(kind, arms),
    }
    out.write_text(json.dumps(record, indent=2) + "\n")
    print(json.dumps({k: v for k, v in record.items() if k != "arms"}, indent=1))
    for a in names:
        r = arms[a]
        print(
            f"{a}: {[round(100 * x['success'], 1) for x in r['per_seed']]} "
            f"mean {100 * r['success_mean']:.1f} worst {100 * r['success_worst']:.1f} "
            f"episodes {r['episodes_to_solve_mean']:.1f} s {r['seconds_mean']:.1f}"
        )


if __name__ == "__main__":
    main()
