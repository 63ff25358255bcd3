"""Experiments, evaluation and training on top of :mod:`hexapod_env` (not imported by it)."""
