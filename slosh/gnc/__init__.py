"""Guidance, navigation and control: the linear models of the plant, the
gain-scheduled autopilot, the notch filters and the loop analysis.

Builds on :mod:`slosh.vehicle`; never imports :mod:`slosh.sim` or
:mod:`slosh.campaign`.
"""

__all__ = []
