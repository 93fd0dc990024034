"""Closed-loop flights: scenario files, the closed-loop step, its per-step inputs, the flown cases,
their metrics and figures.

Builds on :mod:`slosh.vehicle` and :mod:`slosh.gnc`.
"""

__all__ = []
