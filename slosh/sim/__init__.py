"""Closed-loop flights: scenario files, the closed-loop step, the flown cases,
their metrics and figures.

Builds on :mod:`slosh.vehicle` and :mod:`slosh.gnc`.
"""

__all__ = []
