"""wmhri: world models for a stochastic human-robot interaction task."""

__version__ = "0.1.0"

from wmhri.env import register_env  # noqa: E402

register_env()
