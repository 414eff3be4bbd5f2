"""Benchmarks of wmhri (not part of the test suite): `python -m bench`."""
