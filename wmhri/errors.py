"""The one exception type the CLI turns into a one-line `error: ...` message."""

from __future__ import annotations

import math


class WmhriError(Exception):
    """A problem the user can fix: bad input (exit code 1) or bad usage (exit code 2)."""

    def __init__(self, message: str, exit_code: int = 1) -> None:
        super().__init__(message)
        self.exit_code = exit_code


class GateFailure(WmhriError):
    """A result below a required threshold: the outputs are kept (CI wants the numbers),
    then the command fails with exit code 1."""


class UsageError(WmhriError):
    """An option value out of range or a contradictory combination of options."""

    def __init__(self, message: str) -> None:
        super().__init__(message, exit_code=2)


def check_range(
    name: str,
    value: float,
    low: float | None = None,
    high: float | None = None,
    *,
    low_open: bool = False,
) -> None:
    """Raise a `UsageError` naming option `name` unless `low <= value <= high` (and, for
    a float, unless it is finite: NaN passes every comparison)."""
    if isinstance(value, float) and not math.isfinite(value):
        raise UsageError(f"{name} must be a finite number, got {value}")
    if low is not None and (value <= low if low_open else value < low):
        bound = f"> {low}" if low_open else f">= {low}"
        raise UsageError(f"{name} must be {bound}, got {value}")
    if high is not None and value > high:
        raise UsageError(f"{name} must be <= {high}, got {value}")
