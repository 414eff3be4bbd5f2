"""Benchmarks of wmhri (not part of the test suite): `python -m bench`."""

from __future__ import annotations

import statistics


def print_ratio_table(times: dict, what: str, base, unit: str = ".2f") -> None:
    """A markdown table of each arm's median seconds over its rounds and its ratio to the
    `base` arm's median, from the same rounds (`times`: arm -> seconds per round)."""
    rounds = len(next(iter(times.values())))
    base_s = statistics.median(times[base])
    print(f"\n| arm | {what} (median of {rounds}) | × {base} |")
    print("| --- | --- | --- |")
    for arm, got in times.items():
        med = statistics.median(got)
        print(f"| {arm} | {med:{unit}} s | {med / base_s:.2f} |")
