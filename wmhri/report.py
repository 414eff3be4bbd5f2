"""Seeds -> results: every controller's evaluation and learning curve, summed up per source.

`summarize` turns per-seed records into `results.json`'s numbers (mean and std over seeds,
a bootstrap 95% interval, episodes to solve with unsolved runs counted at their budget);
`missed` checks them against targets; `markdown` writes the README's table; `curve_bands`
gives the mean learning curve and its 95% band for the figure.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

BOOTSTRAP = 10_000  # resamples of the seeds for each interval
WINDOW = 20  # the learning curve is the success rate over the last 20 episodes


@dataclass(frozen=True)
class SeedRun:
    """One controller seed: its training summary, its evaluation and its learning curve."""

    seed: int
    train: dict[str, Any]  # train-controller's metrics JSON
    evaluation: dict[str, Any]  # evaluate's JSON
    curve: np.ndarray  # (episodes, 5): episode, return, success, success_rate20, real_steps


def bootstrap_ci(values: np.ndarray, rng: np.random.Generator, level: float = 0.95) -> list:
    """Percentile bootstrap interval of the mean over `values` (resampled with replacement)."""
    values = np.asarray(values, np.float64)
    means = values[rng.integers(0, len(values), (BOOTSTRAP, len(values)))].mean(1)
    lo, hi = np.quantile(means, [(1 - level) / 2, (1 + level) / 2])
    return [float(lo), float(hi)]


def summarize(runs: list[SeedRun], rng: np.random.Generator) -> dict[str, Any]:
    """One source's figures over its seeds (success on the bank that evaluate showed)."""
    success = np.array([r.evaluation["success_rate"] for r in runs])
    solved = [r.train["episodes_to_solve"] for r in runs]
    budget = [r.train["episodes"] for r in runs]
    # a run that never solves counts as its whole budget, so the mean cannot flatter it
    to_solve = [s if s is not None else b for s, b in zip(solved, budget, strict=True)]
    steps = [
        r.train["real_steps_to_solve"]
        if r.train["real_steps_to_solve"] is not None
        else r.train["real_steps"]
        for r in runs
    ]
    accuracy = [r.evaluation["policy_accuracy"] for r in runs]
    own = [r.evaluation.get("own_bank", {}).get("success_rate") for r in runs]
    return {
        "success_mean": float(success.mean()),
        "success_std": float(success.std(ddof=1)) if len(runs) > 1 else 0.0,
        "success_ci95": bootstrap_ci(success, rng),
        "success_worst": float(success.min()),
        "per_seed": [float(x) for x in success],
        "episodes_to_solve_mean": float(np.mean(to_solve)),
        "episodes_to_solve_per_seed": solved,
        "solved_fraction": float(np.mean([s is not None for s in solved])),
        "real_steps_to_solve_mean": float(np.mean(steps)),
        "policy_accuracy": float(np.mean(accuracy)),
        "policy_accuracy_per_seed": [float(a) for a in accuracy],
        "episodes_to_accurate_per_seed": [r.train.get("episodes_to_accurate") for r in runs],
        "own_bank_success_mean": float(np.mean(own)) if None not in own else None,
        "bank": runs[0].evaluation.get("bank"),
        "seeds": [r.seed for r in runs],
    }


def build(params: dict[str, Any], runs: dict[str, list[SeedRun]], rng) -> dict[str, Any]:
    """`results.json`: every source summed up over its seeds, the comparisons, the targets
    (from a validated params file) and the lines naming those missed."""
    sources = {name: summarize(r, rng) for name, r in runs.items()}
    ratio = compare(sources, "mixed", "baseline")
    e = params["evaluate"]
    results = {
        "task": "pickplace",
        "bank": next(iter(sources.values()))["bank"],
        "seeds": params["seeds"],
        "tuning_seeds": params["tuning_seeds"],
        "collect_policy": params["collect"]["policy"],
        "protocol": f"{e['runs']} runs x {e['episodes']} episodes",
        "evaluation_seed": e["seed"],
        "sources": sources,
        "comparisons": {} if ratio is None else {"mixed": {"episodes_to_solve_vs_baseline": ratio}},
        "targets": params["report"]["targets"],
    }
    results["missed"] = missed(results, results["targets"])
    return results


def compare(results: dict[str, dict[str, Any]], model: str, baseline: str) -> float | None:
    """`model`'s mean episodes to solve as a fraction of `baseline`'s (lower is better)."""
    if model not in results or baseline not in results:
        return None
    return results[model]["episodes_to_solve_mean"] / results[baseline]["episodes_to_solve_mean"]


def check_targets(results: dict[str, Any], targets: list[dict[str, Any]]) -> list[tuple]:
    """(target, value, met) for each target: a source (or comparison) and a metric with a
    `min` or a `max`."""
    checked = []
    for t in targets:
        where = results["sources"].get(t["source"], {}) | results["comparisons"].get(
            t["source"], {}
        )
        value = where.get(t["metric"])
        met = value is not None and not (
            ("min" in t and value < t["min"]) or ("max" in t and value > t["max"])
        )
        checked.append((t, value, met))
    return checked


def describe(t: dict[str, Any]) -> str:
    bound = f">= {t['min']:g}" if "min" in t else f"<= {t['max']:g}"
    return f"{t['source']} {t['metric']} {bound}"


def missed(results: dict[str, Any], targets: list[dict[str, Any]]) -> list[str]:
    """One line for each target the results miss."""
    return [
        f"target missed: {describe(t)}, measured "
        + ("nothing" if value is None else f"{value:.4g}")
        for t, value, met in check_targets(results, targets)
        if not met
    ]


def curve_bands(curves: list[np.ndarray], rng: np.random.Generator) -> np.ndarray:
    """(episodes, 4): episode, mean 20-episode success over seeds, and its 95% band
    (bootstrap over seeds), cut to the shortest curve."""
    n = min(len(c) for c in curves)
    rates = np.stack([c[:n, 3] for c in curves])  # (seeds, episodes)
    pick = rng.integers(0, len(curves), (2000, len(curves)))
    means = rates[pick].mean(1)  # (resamples, episodes)
    lo, hi = np.quantile(means, [0.025, 0.975], axis=0)
    return np.column_stack([np.arange(1, n + 1), rates.mean(0), lo, hi])


def _pct(x: float | None) -> str:
    return "—" if x is None else f"{100 * x:.1f}%"


def markdown(results: dict[str, Any]) -> str:
    """The README's Results table, one row per source, and the targets met or missed."""
    lines = [
        f"Controllers over seeds {results['seeds']} (mean ± std over seeds, bootstrap 95% "
        f"interval); each evaluated with the paper's protocol ({results['protocol']}) on the "
        f"**{results['bank']} bank**, images no stage trained on. M's data: "
        f"`collect --policy {results['collect_policy']}`.",
        "",
        "| source | success | 95% interval | worst seed | per seed | own bank | "
        "policy accuracy | episodes to solve¹ | solved | real steps to solve¹ |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for name, r in results["sources"].items():
        lo, hi = r["success_ci95"]
        seeds = ", ".join(f"{100 * x:.1f}" for x in r["per_seed"])
        solve = ", ".join("never" if e is None else str(e) for e in r["episodes_to_solve_per_seed"])
        lines.append(
            f"| {name} | {_pct(r['success_mean'])} ± {100 * r['success_std']:.1f} | "
            f"[{_pct(lo)}, {_pct(hi)}] | {_pct(r['success_worst'])} | {seeds} | "
            f"{_pct(r['own_bank_success_mean'])} | {100 * r['policy_accuracy']:.2f}% | "
            f"{r['episodes_to_solve_mean']:.0f} ({solve}) | {r['solved_fraction']:.0%} | "
            f"{r['real_steps_to_solve_mean']:.0f} |"
        )
    lines += [
        "",
        "¹ The training episode that closes the first run of 20 successes in a row (behaviour "
        "policy, with its exploration; imagined episodes for dream); a seed that never gets "
        "there counts as its whole budget.",
    ]
    for name, c in results["comparisons"].items():
        for metric, value in c.items():
            lines += ["", f"{name}: {metric} = {value:.3f}"]
    checked = check_targets(results, results["targets"])
    if checked:
        lines += ["", "| target | measured | met |", "| --- | --- | --- |"]
    for t, value, met in checked:
        shown = "—" if value is None else f"{value:.4g}"
        lines.append(f"| {describe(t)} | {shown} | {'yes' if met else '**no**'} |")
    return "\n".join(lines) + "\n"
