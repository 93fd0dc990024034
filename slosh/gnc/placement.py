"""Where the adaptive notch goes relative to its estimate: a rule designed for damping.

A notch exactly on a slosh mode gain-stabilizes it: the loop no longer sees the
mode, whose damping falls back to the tank's passive value. Where the rigid loop
*destabilizes* the slosh that is the right choice (the paper's). Where the PID's
own phase adds damping, a notch placed *below* the mode keeps the loop's gain at
the mode and adds phase lead there (phase stabilization); no filter at all may
also be best. The rule here is the one the gains get: designed offline from the
linear model over the flight (frozen-time points up to 5 s before burnout), the
applied notch at ``offset * f_est`` with the ``offset`` that maximises the
smallest closed-loop slosh damping (:func:`slosh.gnc.stability.slosh_damping`)
over the flight, the estimate taken as the prior (:mod:`slosh.gnc.prior`).
Because the rule is relative to the estimate, the notch follows the true mode
when dispersions move it. ``offset = 0`` is "no filter". Every offset keeps
``|K0| < 1`` (the estimate is clamped to the band), so the digital filter is
stable for every value the estimator can produce.
"""

from dataclasses import dataclass

import numpy as np

from slosh.gnc.stability import slosh_damping

__all__ = ["Placement", "design_placement", "OFFSETS", "POINTS"]

OFFSETS = (0.0, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0)
"""Candidate offsets of the applied notch over the estimate; 0 is no filter."""

POINTS = 11
"""Frozen-time design points along the flight."""

END_MARGIN_S = 5.0


@dataclass(frozen=True)
class Placement:
    """The designed rule and the analysis behind it.

    Attributes
    ----------
    offset : float
        Applied notch frequency over the estimate (0: no filter).
    offsets : tuple of float, length ``K``
        The candidates.
    t : ndarray, shape ``(P,)``
        Design points, s.
    damping : ndarray, shape ``(K, P)``
        Smallest closed-loop slosh damping over the modes, per candidate and point.
    """

    offset: float
    offsets: tuple
    t: np.ndarray
    damping: np.ndarray


def design_placement(schedule, gains, config, prior, rho, offsets=OFFSETS, points=POINTS):
    """Choose the offset that maximises the flight's smallest slosh damping.

    Parameters
    ----------
    schedule : slosh.vehicle.schedule.Schedule
    gains : slosh.gnc.design.GainSchedule
    config : slosh.gnc.autopilot.LoopConfig
    prior : slosh.gnc.prior.SloshPrior
    rho : float
        Width parameter of the applied notch.
    offsets : sequence of float, length ``K``
    points : int
        Number of design points ``P``.

    Returns
    -------
    Placement
    """
    t = np.linspace(schedule.t_start, schedule.t_end - END_MARGIN_S, points)
    f = prior.at(t)
    table = np.array([slosh_damping(schedule, gains, config, t, [(r * fk,) for fk in f], rho).damping.min(axis=1)
                      for r in offsets])
    best = int(np.argmax(np.nanmin(table, axis=1)))
    return Placement(offset=float(offsets[best]), offsets=tuple(offsets), t=t, damping=table)
