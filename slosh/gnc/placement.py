"""Where the adaptive notch goes relative to its estimate: a rule designed for damping.

A notch exactly on a slosh mode gain-stabilizes it: the loop no longer sees the
mode, whose damping falls back to the tank's passive value. Where the rigid loop
*destabilizes* the slosh that is the right choice (the paper's). Where the PID's
own phase adds damping, a notch placed *below* the mode keeps the loop's gain at
the mode and adds phase lead there (phase stabilization); no filter at all may
also be best. But a notch has closed-loop poles of its own: placed too low it
sits in the rate loop's crossover region (about 1 Hz on the default vehicle)
and its own pole pair, near 0.4 Hz, goes lightly damped or unstable, and the
flight then excites more slosh than the added damping removes (measured on the
default scenario: offset 0.6 flies 23.8 dB of slosh energy, 1.0 flies 7.3 dB).

So the rule is designed as the gains are: offline, from the linear model over
the flight (frozen-time points up to 5 s before burnout), the applied notch at
``offset * f_est`` with the ``offset`` that maximises the damping of the
lightest closed-loop pole below twice the band's top (slosh modes, the notch's
own poles and the rigid loop alike) over the flight, and likewise its width
(a wider notch also covers a second tank whose mode separates late in flight), the estimate taken as the
prior (:mod:`slosh.gnc.prior`). Because the rule is relative to the estimate,
the notch follows the true mode when dispersions move it. ``offset = 0`` is "no
filter". Every offset keeps ``|K0| < 1`` (the estimate is clamped to the band),
so the digital filter is stable for every value the estimator can produce.
"""

from dataclasses import dataclass

import control
import numpy as np

from slosh.gnc.linear import linearize
from slosh.gnc.stability import open_loop

__all__ = ["Placement", "design_placement", "lightest_damping", "OFFSETS", "WIDTHS", "POINTS"]

OFFSETS = (0.0, 0.5, 0.6, 0.7, 0.75, 0.8, 0.85, 0.9, 0.95, 1.0)
"""Candidate offsets of the applied notch over the estimate; 0 is no filter."""

WIDTHS = (0.95, 0.97, 0.98)
"""Candidate width parameters ``rho`` of the applied notch (-3 dB width 0.82, 0.49, 0.32 Hz)."""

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
    rho : float
        Width parameter of the applied notch.
    candidates : tuple of (float, float), length ``K``
        The ``(offset, rho)`` pairs tried.
    t : ndarray, shape ``(P,)``
        Design points, s.
    damping : ndarray, shape ``(K, P)``
        Damping of the lightest closed-loop pole below ``f_top``, per candidate and point.
    f_top : float
        Hz.
    """

    offset: float
    rho: float
    candidates: tuple
    t: np.ndarray
    damping: np.ndarray
    f_top: float


def lightest_damping(loop, dt, f_top):
    """Damping ratio of the lightest complex closed-loop pole below ``f_top``.

    Parameters
    ----------
    loop : control.StateSpace
        Discrete open loop (:func:`slosh.gnc.stability.open_loop`); the closed
        loop is ``feedback(loop, 1)``.
    dt : float
        Sample time, s.
    f_top : float
        Hz.

    Returns
    -------
    float
        Negative if that pole is unstable; ``inf`` if there is none.
    """
    s = np.log(control.feedback(loop, 1).poles().astype(complex)) / dt
    s = s[(s.imag > 1e-9) & (np.abs(s) < 2 * np.pi * f_top)]
    return float(np.min(-s.real / np.abs(s))) if s.size else np.inf


def design_placement(schedule, gains, config, prior, offsets=OFFSETS, widths=WIDTHS, points=POINTS):
    """Choose the offset and width that maximise the flight's lightest closed-loop damping.

    Parameters
    ----------
    schedule : slosh.vehicle.schedule.Schedule
    gains : slosh.gnc.design.GainSchedule
    config : slosh.gnc.autopilot.LoopConfig
    prior : slosh.gnc.prior.SloshPrior
    offsets : sequence of float
        Candidate offsets (0: no filter).
    widths : sequence of float
        Candidate width parameters of the applied notch.
    points : int
        Number of design points ``P``.

    Returns
    -------
    Placement
        Ties go to the earlier candidate (no filter first, narrower width last).
    """
    t = np.linspace(schedule.t_start, schedule.t_end - END_MARGIN_S, points)
    f = prior.at(t)
    lin = linearize(schedule, t)
    f_top = 2 * prior.f_max
    candidates = [(0.0, widths[-1])] * (0.0 in offsets) + [(r, w) for r in offsets if r > 0 for w in widths]
    table = np.array([[lightest_damping(open_loop(lin.pitch_tf[k], schedule.vehicle.actuator, gains.at(t[k]), config,
                                                  (r * f[k],) if r > 0 else (), w), config.dt, f_top)
                       for k in range(t.size)] for r, w in candidates])
    best = int(np.argmax(table.min(axis=1)))
    return Placement(offset=float(candidates[best][0]), rho=float(candidates[best][1]), candidates=tuple(candidates),
                     t=t, damping=table, f_top=f_top)
