"""Pipeline stages: each a thin command that reads artefacts, calls `wmhri`, writes artefacts."""
