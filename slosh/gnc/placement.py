"""Where the adaptive notch goes relative to its estimate: a rule designed for damping, scheduled over the flight.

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

Which of these is right changes along the flight (the gains, the tanks' fill and
the rigid loop's crossover all move), so the rule is designed as the gains are:
offline, from the linear model, at frozen-time points up to 5 s before burnout
(:data:`slosh.gnc.prior.BURNOUT_MARGIN_S`).
At each point every candidate shape, the applied notch at ``offset * f_est``
with width ``rho`` (``offset = 0``: no filter), is scored by the damping of the
lightest closed-loop pole below twice the band's top (slosh modes, the notch's
own poles and the rigid loop alike), the estimate taken as the prior
(:mod:`slosh.gnc.prior`) and also 10 % off it on either side, so that a shape
whose own poles go unstable when the estimate errs is not chosen, and over the
span the point's shape is flown (from halfway to the previous point to halfway
to the next: near burnout the best shape changes within seconds). Each point
keeps the best candidate, or the previous point's if that is within
:data:`HYSTERESIS` of it, so the schedule does not hop between far-apart shapes
that score alike. The rule is indexed by time (the flight condition, like the
gains) and placed relative to the estimate, so the notch follows the true mode
when dispersions move it. Every candidate keeps ``|K0| < 1`` (the estimate is
clamped to the band), so the digital filter is stable for every value the
estimator can produce. All candidates and points are one batch of the sampled
loop (:mod:`slosh.gnc.sampled_loop`).
"""

import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import control
import numpy as np

from slosh.gnc import sampled_loop
from slosh.gnc.linear import linearize
from slosh.gnc.prior import BURNOUT_MARGIN_S
from slosh.gnc.stability import tf_arrays

__all__ = ["Placement", "design_placement", "placement_table", "lightest_damping", "lightest_as_flown", "OFFSETS",
           "WIDTHS", "POINTS", "ESTIMATE_ERRORS", "HYSTERESIS"]

OFFSETS = (0.0, 0.5, 0.6, 0.7, 0.75, 0.8, 0.85, 0.9, 0.95, 1.0, 1.1, 1.2, 1.35, 1.5)
"""Candidate offsets of the applied notch over the estimate; 0 is no filter. Above 1 the notch adds phase
lag at the mode (where the mode has fallen below the one the loop phase-stabilizes, as a fixed notch does)."""

WIDTHS = (0.95, 0.97, 0.98)
"""Candidate width parameters ``rho`` of the applied notch (-3 dB width 0.82, 0.49, 0.32 Hz)."""

POINTS = 41
"""Frozen-time design points along the flight (about every 3.5 s on the default vehicle)."""

ESTIMATE_ERRORS = (0.9, 1.0, 1.1)
"""Estimates a shape is scored at, relative to the prior: a candidate's score is its worst."""

HYSTERESIS = 5e-4
"""A point keeps the previous point's shape if that is this close to the best damping."""

_WORKERS = os.cpu_count() or 1


@dataclass(frozen=True)
class Placement:
    """The designed rule and the analysis behind it.

    Attributes
    ----------
    t : ndarray, shape ``(P,)``
        Design points, s.
    mode : ndarray of int, shape ``(P,)``
        Which slosh pole the applied notch is placed on at each point: 0 the
        lowest (the one the estimate follows), ``j`` the ``j``-th above it.
    offset, rho : ndarray, shape ``(P,)``
        The scheduled shape at each point: applied notch frequency over that
        pole (0: no filter) and its width parameter.
    constant : (int, float, float)
        The best single ``(mode, offset, rho)`` for the whole flight, for comparison.
    candidates : tuple of (int, float, float), length ``K``
        The ``(mode, offset, rho)`` triples tried.
    damping : ndarray, shape ``(K, P)``
        Score of each candidate at each point: the damping of the lightest
        closed-loop pole below ``f_top``, the worst over :data:`ESTIMATE_ERRORS`
        and over the point and the two halfway points beside it.
    f_top : float
        Hz.
    ratio_t : ndarray, shape ``(G,)``
        Times of the prior's grid, s.
    ratio : ndarray, shape ``(modes, G)``
        Each scheduled slosh pole (sorted, lowest first) over the lowest one.
    lines : slosh.gnc.stability.LineRatio or None
        Where the closed loop puts each slosh line with this notch, which the
        adaptive case's estimator expects: designed with it, once per scenario
        (:func:`slosh.sim.loop.scenario_placement`); None from :func:`design_placement`.
    """

    t: np.ndarray
    mode: np.ndarray
    offset: np.ndarray
    rho: np.ndarray
    constant: tuple
    candidates: tuple
    damping: np.ndarray
    f_top: float
    ratio_t: np.ndarray
    ratio: np.ndarray
    lines: object = None

    @property
    def scheduled_damping(self):
        """Score of the scheduled shape at each point, shape ``(P,)``."""
        index = [self.candidates.index((int(m), o, r)) for m, o, r in zip(self.mode, self.offset, self.rho)]
        return self.damping[index, np.arange(self.t.size)]

    def at(self, t):
        """The applied notch's frequency over the estimate, and its width, at times ``t``.

        Each point's shape is held from halfway to the previous point to halfway
        to the next: a step rather than a blend (halfway between no filter and a
        notch at 0.8 of the estimate, a blend would be a notch at 0.4, far below
        any candidate). A notch on a higher pole ``j`` sits at ``offset`` times
        the estimate times that pole's scheduled ratio to the lowest, so it
        follows the dispersion the estimate measures.

        Parameters
        ----------
        t : array_like, shape ``(N,)``

        Returns
        -------
        offset, rho : ndarray, shape ``(N,)``
        """
        t = np.asarray(t, float)
        k = self._point(t)
        ratio = np.array([np.interp(t, self.ratio_t, r) for r in self.ratio]).reshape(len(self.ratio), t.size)
        return self.offset[k] * ratio[self.mode[k], np.arange(t.size)], self.rho[k]

    def pole(self, t):
        """Which slosh pole the notch is placed on at times ``t`` (0: the lowest), held as :meth:`at`.

        Parameters
        ----------
        t : array_like, shape ``(N,)``

        Returns
        -------
        ndarray of int, shape ``(N,)``
        """
        return self.mode[self._point(np.asarray(t, float))]

    def _point(self, t):
        return np.searchsorted(0.5 * (self.t[1:] + self.t[:-1]), t)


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


def _lightest(loop, dt, f_top):
    """:func:`lightest_damping` of a batch of loop matrices, shape ``(T,)``; the eigenvalues on every CPU."""
    a = sampled_loop.closed_loop_matrix(loop)
    with ThreadPoolExecutor(_WORKERS) as pool:  # LAPACK releases the GIL
        z = np.concatenate(list(pool.map(np.linalg.eigvals, np.array_split(a, _WORKERS)))).astype(complex)
    with np.errstate(divide="ignore"):  # the delay's poles sit at z = 0
        s = np.log(z) / dt
    keep = (s.imag > 1e-9) & (np.abs(s) < 2 * np.pi * f_top)
    return np.where(keep, -s.real / np.where(keep, np.abs(s), 1.0), np.inf).min(axis=1)


def placement_table(schedule, gains, config, t, notch_hz, candidates, f_top):
    """Lightest closed-loop damping of each candidate shape at each point, one batch per width.

    Parameters
    ----------
    schedule : slosh.vehicle.schedule.Schedule
    gains : slosh.gnc.design.GainSchedule
    config : slosh.gnc.autopilot.LoopConfig
    t : ndarray, shape ``(P,)``
        Points, s.
    notch_hz : ndarray, shape ``(P,)`` or ``(R, P)``
        The frequency the offsets apply to at each point (the estimate), Hz; or
        ``R`` of them, scored in one batch on one linearization.
    candidates : sequence of (float, float), length ``K``
        ``(offset, rho)``; offset 0 is no filter.
    f_top : float
        Hz.

    Returns
    -------
    ndarray, shape ``(K, P)`` or ``(R, K, P)``
        As :func:`lightest_damping` of :func:`slosh.gnc.stability.open_loop`.
    """
    rows = np.atleast_2d(notch_hz)
    lin = linearize(schedule, t)
    out = np.empty((rows.shape[0], len(candidates), t.size))
    g = gains.at(t)
    actuator = schedule.vehicle.actuator
    for ks, num, den in tf_arrays(lin.pitch_tf):
        plant = sampled_loop.plant_matrices(num, den, actuator, config.dt)  # the same for every candidate
        for rho in sorted({r for _, r in candidates}):
            index = [c for c, (o, r) in enumerate(candidates) if r == rho and o > 0]
            if not index:
                continue
            n = len(index) * rows.shape[0]
            hz = np.concatenate([candidates[c][0] * row[ks] for row in rows for c in index])[:, None]
            loop = sampled_loop.loop_matrices(np.tile(num, (n, 1)), np.tile(den, (n, 1)), actuator,
                                              tuple(np.tile(x[ks], n) for x in g), config, hz, rho,
                                              plant=tuple(np.tile(m, (n, 1, 1)) for m in plant))
            out[np.ix_(range(rows.shape[0]), index, ks)] = _lightest(loop, config.dt, f_top).reshape(
                rows.shape[0], len(index), ks.size)
        none = [c for c, (o, _) in enumerate(candidates) if o == 0]
        if none:
            loop = sampled_loop.loop_matrices(num, den, actuator, tuple(x[ks] for x in g), config, plant=plant)
            out[np.ix_(range(rows.shape[0]), none, ks)] = _lightest(loop, config.dt, f_top)
    return out.reshape(out.shape[1:]) if np.ndim(notch_hz) == 1 else out


def lightest_as_flown(schedule, gains, config, t, notch_hz, rho, f_top):
    """Lightest closed-loop pole below ``f_top`` with one notch as flown at each point, of any kind.

    The slosh-mode damping (:func:`slosh.gnc.stability.slosh_damping`) follows
    each mode's root-locus branch; this takes every pole (the notch's own, the
    rigid loop's), so that an unstable pole away from the slosh modes shows.

    Parameters
    ----------
    schedule : slosh.vehicle.schedule.Schedule
    gains : slosh.gnc.design.GainSchedule
    config : slosh.gnc.autopilot.LoopConfig
    t : ndarray, shape ``(P,)``
        Points, s.
    notch_hz : ndarray, shape ``(P,)``
        The applied notch's frequency at each point, Hz (0: none; NaN: not flown).
    rho : float or ndarray, shape ``(P,)``
        Its width parameter.
    f_top : float
        Hz.

    Returns
    -------
    ndarray, shape ``(P,)``
        As :func:`lightest_damping`; NaN where not flown.
    """
    t, f = np.asarray(t, float), np.asarray(notch_hz, float)
    widths = np.broadcast_to(np.asarray(rho, float), t.shape)
    out = np.full(t.size, np.nan)
    flown = np.isfinite(f)
    for on, r in sorted({(bool(v > 0), float(w)) for v, w in zip(f[flown], widths[flown])}):
        k = np.flatnonzero(flown & ((f > 0) == on) & (widths == r))
        out[k] = placement_table(schedule, gains, config, t[k], np.where(on, f[k], 1.0), [(float(on), r)],
                                 f_top)[0]
    return out


def design_placement(schedule, gains, config, prior, offsets=OFFSETS, widths=WIDTHS, points=POINTS):
    """Schedule the pole, offset and width that maximise the lightest closed-loop damping at each point.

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
        Ties go to the earlier candidate (no filter first, the lowest pole before
        higher ones, narrower width last); a higher pole is chosen only where it
        is more than :data:`HYSTERESIS` better than any shape on the lowest.
    """
    t = np.linspace(schedule.t_start, schedule.t_end - BURNOUT_MARGIN_S, points)
    f_top = 2 * prior.f_max
    pairs = [(r, w) for r in offsets if r > 0 for w in widths]
    candidates = tuple([(0, 0.0, widths[-1])] * (0.0 in offsets)
                       + [(j, r, w) for j in range(schedule.modes) for r, w in pairs])
    # each point's shape is flown from halfway to the previous point to halfway to the next: score it there too
    fine = np.linspace(t[0], t[-1], 2 * points - 1)
    poles = prior.poles(fine)
    poles[0] = prior.at(fine)  # the estimate is clamped to the band
    none = [(0.0, widths[-1])] * (0.0 in offsets)
    # every estimate error on every pole in one batch: rows (pole j, error e)
    rows = np.array([e * poles[j] for j in range(schedule.modes) for e in ESTIMATE_ERRORS])
    raw = placement_table(schedule, gains, config, fine, rows, none + pairs, f_top).reshape(
        schedule.modes, len(ESTIMATE_ERRORS), len(none) + len(pairs), fine.size)
    score = np.vstack([raw[0, :, :len(none)].min(axis=0)] + [raw[j, :, len(none):].min(axis=0)
                                                             for j in range(schedule.modes)])

    def spanned(score):  # a point's score is its worst over the span its shape is flown
        return np.minimum(score[:, ::2], np.minimum(score[:, np.r_[0, 1:fine.size:2]],
                                                    score[:, np.r_[1:fine.size:2, -1]]))

    table = spanned(score)
    lowest = np.array([m == 0 for m, _, _ in candidates])
    chosen = []
    for k in range(t.size):
        best = int(np.argmax(table[:, k]))
        on_lowest = int(np.argmax(np.where(lowest, table[:, k], -np.inf)))
        if table[on_lowest, k] >= table[best, k] - HYSTERESIS:
            best = on_lowest
        if chosen and table[chosen[-1], k] >= table[best, k] - HYSTERESIS:
            best = chosen[-1]
        chosen.append(best)
    constant = candidates[int(np.argmax(table.min(axis=1)))]
    grid = prior.poles(prior.t)
    return Placement(t=t, mode=np.array([candidates[c][0] for c in chosen], int),
                     offset=np.array([candidates[c][1] for c in chosen]),
                     rho=np.array([candidates[c][2] for c in chosen]), constant=constant, candidates=candidates,
                     damping=table, f_top=f_top, ratio_t=prior.t, ratio=grid / grid[0])
