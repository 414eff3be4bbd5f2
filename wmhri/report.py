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
# Student's t at 0.975 for 1..30 degrees of freedom: the t interval beside the bootstrap one
T975 = (
    12.706,
    4.303,
    3.182,
    2.776,
    2.571,
    2.447,
    2.365,
    2.306,
    2.262,
    2.228,
    2.201,
    2.179,
    2.160,
    2.145,
    2.131,
    2.120,
    2.110,
    2.101,
    2.093,
    2.086,
    2.080,
    2.074,
    2.069,
    2.064,
    2.060,
    2.056,
    2.052,
    2.048,
    2.045,
    2.042,
)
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


def t_interval(values: np.ndarray) -> list:
    """Student-t 95% interval of the mean (wider than the percentile bootstrap at few
    seeds, whose coverage at 5 seeds is nearer 85% than 95%)."""
    values = np.asarray(values, np.float64)
    n = len(values)
    if n < 2:
        return [float(values.mean())] * 2
    half = T975[min(n - 1, len(T975)) - 1] * values.std(ddof=1) / np.sqrt(n)
    return [float(values.mean() - half), float(values.mean() + half)]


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
    in_m = [r.train.get("imagined_success") for r in runs]  # a dream C's, label-free
    return {
        "success_mean": float(success.mean()),
        "success_std": float(success.std(ddof=1)) if len(runs) > 1 else 0.0,
        "success_ci95": bootstrap_ci(success, rng),
        "success_ci95_t": t_interval(success),
        "success_worst": float(success.min()),
        "per_seed": [float(x) for x in success],
        "episodes_to_solve_mean": float(np.mean(to_solve)),
        "episodes_to_solve_per_seed": solved,
        "solved_fraction": float(np.mean([s is not None for s in solved])),
        "real_steps_to_solve_mean": float(np.mean(steps)),
        # None where no image alone says the right action (a hidden state, a C with memory)
        "policy_accuracy": float(np.mean(accuracy)) if None not in accuracy else None,
        "policy_accuracy_per_seed": [None if a is None else float(a) for a in accuracy],
        "episodes_to_accurate_per_seed": [r.train.get("episodes_to_accurate") for r in runs],
        "own_bank_success_mean": float(np.mean(own)) if None not in own else None,
        # a dream C's greedy success inside its M (no label read; as good as M is)
        "imagined_success_mean": float(np.mean(in_m)) if None not in in_m else None,
        "imagined_success_per_seed": in_m,
        "bank": runs[0].evaluation.get("bank"),
        "seeds": [r.seed for r in runs],
    }


def _iterated(results: dict[str, Any]) -> str:
    """The rounds of `iterate` M also learnt from, if any."""
    total = results.get("model_data_real_steps", results["collect_real_steps"])
    if total == results["collect_real_steps"]:
        return ""
    episodes = results["model_data_real_episodes"]
    return f", then `iterate`'s rounds: {total} in all ({episodes} episodes)"


def build(
    params: dict[str, Any],
    runs: dict[str, list[SeedRun]],
    rng,
    collect: dict[str, Any],
    model_data: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """`results.json`: every source summed up over its seeds, the comparisons, the targets
    (from a validated params file) and the lines naming those missed. `collect` (its
    metrics) is the first collector's data; `model_data` (`episodes`, `real_steps`) all
    the real data M learnt from, when it learnt from more (iterate's rounds): the dream
    source's real cost."""
    data = model_data or collect
    sources = {name: summarize(r, rng) for name, r in runs.items()}
    # dream C never acts in the env, but its M learnt from real episodes; with the rnn arch
    # the real and mixed C's read that M's h as they act (mixed also imagines in it), so
    # M's data is part of their cost too
    reads_m = ("dream", "real", "mixed") if params["mdn"]["arch"] == "rnn" else ("dream",)
    for name in set(reads_m) & set(sources):
        sources[name]["model_data_real_steps"] = data["real_steps"]
        sources[name]["model_data_real_episodes"] = data["episodes"]
    ratio = compare(sources, "mixed", "baseline")
    e = params["evaluate"]
    results = {
        "task": params["task"],
        "arch": params["mdn"]["arch"],
        "bank": next(iter(sources.values()))["bank"],
        "seeds": params["seeds"],
        "tuning_seeds": params["tuning_seeds"],
        "collect_policy": params["collect"]["policy"],
        "collect_real_steps": collect["real_steps"],
        "model_data_real_steps": data["real_steps"],
        "model_data_real_episodes": data["episodes"],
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


def _accuracy(x: float | None) -> str:
    return "—" if x is None else f"{100 * x:.2f}%"


def markdown(results: dict[str, Any]) -> str:
    """The README's Results table, one row per source, and the targets met or missed."""
    lines = [
        (
            ""
            if (results.get("task"), results.get("arch")) == ("pickplace", "mlp")
            else f"Task `{results['task']}`, M `{results['arch']}`. "
        )
        + f"Controllers over seeds {results['seeds']} (mean ± std over seeds; 95% intervals "
        f"over seeds, percentile bootstrap and Student t); each evaluated with the paper's "
        f"protocol ({results['protocol']}) on the **{results['bank']} bank**, images no stage "
        f"trained on. M's data: `collect --policy {results['collect_policy']}`, "
        f"{results['collect_real_steps']} real steps{_iterated(results)}.",
        "",
        "| source | success | 95% bootstrap | 95% t | worst seed | per seed | own bank | "
        "policy accuracy | episodes to solve¹ | solved | real steps to solve² |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for name, r in results["sources"].items():
        (lo, hi), (tlo, thi) = r["success_ci95"], r["success_ci95_t"]
        seeds = ", ".join(f"{100 * x:.1f}" for x in r["per_seed"])
        solve = ", ".join("never" if e is None else str(e) for e in r["episodes_to_solve_per_seed"])
        steps = f"{r['real_steps_to_solve_mean']:.0f}"  # dream's: 0
        if "model_data_real_steps" in r:
            steps += f" + {r['model_data_real_steps']} (M's data)"
        lines.append(
            f"| {name} | {_pct(r['success_mean'])} ± {100 * r['success_std']:.1f} | "
            f"[{_pct(lo)}, {_pct(hi)}] | [{_pct(max(tlo, 0))}, {_pct(min(thi, 1))}] | "
            f"{_pct(r['success_worst'])} | {seeds} | "
            f"{_pct(r['own_bank_success_mean'])} | {_accuracy(r['policy_accuracy'])} | "
            f"{r['episodes_to_solve_mean']:.0f} ({solve}) | {r['solved_fraction']:.0%} | "
            f"{steps} |"
        )
    lines += [
        "",
        "¹ The training episode that closes the first run of 20 successes in a row (behaviour "
        "policy, with its exploration; imagined episodes for dream); a seed that never gets "
        "there counts as its whole budget. ² Real env steps up to that episode (a seed that "
        "never solves: all its steps); the dream source takes none itself, but its M learnt "
        "from collect's"
        + (
            "; with the rnn arch the real and mixed sources' C's read that M's h (mixed also "
            "imagines in it), so M's data is added to theirs, and mixed's comparison with "
            "baseline, which reads z alone, is one of memory and imagination together."
            if results.get("arch") == "rnn"
            else "."
        ),
    ]
    for name, r in results["sources"].items():
        in_m = r.get("imagined_success_per_seed") or []
        if in_m and None not in in_m:
            seeds = ", ".join(f"{100 * x:.1f}" for x in in_m)
            lines += ["", f"{name}: greedy success inside M (label-free; only as good as M) "
                      f"{_pct(r['imagined_success_mean'])} (per seed {seeds})"]  # fmt: skip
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
