"""The bending filter: a notch on the first bending mode, scheduled with its frequency along the flight.

The gyro of a flexible vehicle reads ``q + sigma_gyro eta'``, and the inertial
attitude at the same station turns with the local slope as well, so the first
bending mode reaches the PID through both the rate and the attitude path. On
the ``default`` vehicle its loop gain is +17 dB at lift-off behind the fixed
10 rad/s rate low-pass, and with the slosh notch in place the loop is unstable
at every design point up to 94 s (``docs/bending.md``): the low-pass is too
close to the slosh and crossover frequencies to attenuate the mode, and the
attitude path bypasses it.

The filter here acts on both sensed signals (in a loop of one input, the same
as on the gimbal command) and is a notch of unit gain at 0 and at Nyquist,

    H(z) = (1 + rho)/2 (1 + 2 K0 z^-1 + z^-2) / (1 + K0 (1 + rho) z^-1 + rho z^-2),
    K0 = -cos(2 pi f dt),

the notch (11) of :mod:`slosh.gnc.notch` scaled to unit gain away from ``f``;
``f`` follows the flexible pitch model's first bending pole
(``linearize(..., bending=k).bending_frequency``) at every design point. Its
zero cancels the mode, and the notch's own poles (damping set by ``rho``) take
the mode's place in the loop, so the peak loop gain falls by about the ratio of
the structural to the notch damping.

:func:`design_bending_filter` chooses, jointly with the slosh placement, whether
the rate path keeps the 10 rad/s low-pass (one choice for the flight, so the
loop's structure does not switch in flight) and the notch width at each point:
each candidate is scored on the flexible loop with the placed slosh notch, for
the bending targets (gain margin, phase margin where above 0 dB, closed-loop
damping), the rigid margins of :func:`slosh.gnc.stability.rigid_margins` with
the design targets of :mod:`slosh.gnc.design`, and the lightest closed-loop
slosh-band damping (:mod:`slosh.gnc.placement`'s score).

**Tracking** (``[simulation] bending_filter = "tracking"``). The schedule is the
model's; a structure whose mode sits 10 % off it is back above 0 dB at the mode
(``docs/bending.md``). A tracking filter keeps the designed widths and moves the
notch to ``s`` times the designed frequency, ``s`` learnt in flight by the slosh
estimator's machinery (:class:`slosh.gnc.estimator.ScaleEstimator`) on the
designed schedule: the mode is a line (structural damping 0.005) in the sensed
rate, which the loop passes to the estimator before the bending notch, so a
notched mode stays visible. A mode of 2-8 Hz needs shorter blocks and window
than the slosh (:data:`TRACK_BLOCK_S`, :data:`TRACK_WINDOW_S`), and the loop
moves a gain-stabilized mode little, so the deadband is narrower
(:data:`TRACK_DEADBAND`). With no line in view the scale holds.

A notch off the mode pulls the mode's closed-loop line off its pole (2 % below
it with the notch 10 % above, on the default vehicle), and once the notch sits
on the line the mode no longer shows to correct it. So where the tracking moves
the notch it moves it to the pole that rings at the line it saw:
:func:`bending_lines` tracks the closed-loop line of the model with its bending
frequency scaled, with the notch where it was, and :meth:`BendingLines.pole`
inverts it.
"""

import dataclasses
import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from slosh.errors import InputError
from slosh.gnc import sampled_loop
from slosh.gnc.estimator import ScaleEstimator
from slosh.gnc.linear import linearize
from slosh.gnc.stability import BENDING_BAND, flexible_margins, notch_groups, rigid_margins, tf_arrays

__all__ = ["WIDTHS", "TARGET_GM_DB", "TARGET_PM_DEG", "TARGET_DAMPING", "TRACK_BLOCK_S", "TRACK_WINDOW_S",
           "TRACK_DEADBAND", "TRACK_ACQUIRE_RATIO", "TRACK_SPAN", "LINE_SCALES", "notch_sections", "BendingLines",
           "bending_lines", "BendingFilter", "design_bending_filter"]

WIDTHS = (0.7, 0.75, 0.8, 0.85, 0.9)
"""Candidate width parameters ``rho`` of the bending notch. The notch's own poles have the radius
``sqrt(rho)``, a damping ratio of about ``-ln(rho) / (2 omega dt)``: at 100 Hz, 0.94 (0.7) to 0.28 (0.9) at
3 Hz and half that at 6 Hz."""

TARGET_GM_DB = 6.0
"""Bending gain margin the design requires of the first mode, dB."""

TARGET_PM_DEG = 30.0
"""Phase margin that counts instead where the mode's loop gain is above 0 dB, deg."""

TARGET_DAMPING = 0.005
"""Closed-loop damping ratio the design requires of the first mode."""


TRACK_BLOCK_S = 0.02
"""s: a tracking filter's estimator averages the sensed rate over blocks this long (50 Hz: the cells of a
6 Hz mode, scale 1.4, lie below its 25 Hz Nyquist)."""

TRACK_WINDOW_S = 10.0
"""s: a tracking filter's estimator window, 30-60 periods of the first mode; the mode then shows 10 s after
lift-off rather than 20."""

TRACK_DEADBAND = 0.01
"""A bending line within this scale of the estimate does not move the notch: 5 % off, the loop gain at the
mode is back near 0 dB (``docs/bending.md``)."""

TRACK_ACQUIRE_RATIO = 30.0
"""A bending line must stand this many times above the floor to move the notch. A mode the notch holds
does not show (below 5); one it misses grows or rings, 30-2000 times the floor within seconds; between
lie forced lines of the structure and harmonics, 9-21 times the floor in the dispersed flights that
locked onto them at the slosh estimator's 10 (``docs/bending.md``)."""

TRACK_SPAN = 0.25
"""A tracking filter searches for the mode within this fraction of the designed frequency: a first bending
frequency predicted by a beam model is rarely more than 10-20 % off its test value, and below 0.75 of it lie
the second and third harmonics of a large slosh motion (2 x 1.1 Hz beside a 3.1 Hz mode)."""

LINE_SCALES = tuple(round(0.75 + 0.05 * i, 2) for i in range(11))
"""Scales of the model's bending frequency at which :func:`bending_lines` tracks the closed-loop line: the
tracking's span, every 5 % (the line's offset from its pole is -2.0 % at 0.9 and +0.3 % at 1.1 on the
default vehicle, 0 at 1; every 10 % the interpolation left the 0.9 flight's notch 0.2 % further off and its
damping at 0.0049)."""

_GRID = 61  # points over the band in the design's score: the notched mode's peak is broad (notch damping)


def notch_sections(frequency, rho, dt):
    """Unit-gain notch sections ``(b0, b1, b2, a1, a2)`` at each frequency.

    Parameters
    ----------
    frequency : array_like, shape ``(N,)``
        Notch frequency, Hz, in ``(0, 0.5 / dt)``.
    rho : array_like, shape ``(N,)``
        Width parameter in ``(0, 1)``.
    dt : float
        Sample time, s.

    Returns
    -------
    ndarray, shape ``(N, 5)``
        ``(1 + rho)/2 * (1, 2 K0, 1)`` and ``(K0 (1 + rho), rho)`` with ``K0 = -cos(2 pi f dt)``.
    """
    f, r = np.broadcast_arrays(np.asarray(frequency, float), np.asarray(rho, float))
    k0 = -np.cos(2 * np.pi * f * dt)
    c = 0.5 * (1 + r)
    return np.stack([c, 2 * k0 * c, c, k0 * (1 + r), r], axis=-1)


@dataclass(frozen=True)
class BendingFilter:
    """A designed bending filter: a notch scheduled in time, on the sensed rate and attitude.

    Attributes
    ----------
    t : ndarray, shape ``(P,)``
        Design points, s.
    frequency : ndarray, shape ``(P,)``
        Notch frequency at each point (the first bending pole of the flexible pitch model), Hz.
    rho : ndarray, shape ``(P,)``
        Notch width parameter at each point.
    lowpass : bool
        The rate path keeps ``LoopConfig``'s bending low-pass.
    dt : float
        Sample time the coefficients are for, s.
    rigid : slosh.gnc.stability.Margins
        The rigid loop's margins with this filter at ``t``, as the design checked them.
    tracking : bool
        The notch follows the flown mode: :meth:`tracker` learns a scale on
        :attr:`frequency` in flight. False: the schedule is flown as designed.
    lines : BendingLines or None
        With ``tracking``, where the loop puts the mode's line when the
        structure is off the model (:func:`bending_lines`).
    """

    t: np.ndarray
    frequency: np.ndarray
    rho: np.ndarray
    lowpass: bool
    dt: float
    rigid: object = None
    tracking: bool = False
    lines: object = None

    def at(self, t):
        """Notch frequency and width at times ``t``, linear between the points, held outside.

        Parameters
        ----------
        t : array_like, shape ``(N,)``

        Returns
        -------
        frequency, rho : ndarray, shape ``(N,)``
            Hz and the width parameter.
        """
        t = np.atleast_1d(np.asarray(t, float))
        return np.interp(t, self.t, self.frequency), np.interp(t, self.t, self.rho)

    def sections(self, t):
        """The filter's sections at times ``t`` (the ``imu`` of :func:`slosh.gnc.stability.bending_margins`).

        Parameters
        ----------
        t : array_like, shape ``(N,)``

        Returns
        -------
        ndarray, shape ``(N, 1, 5)``
        """
        return notch_sections(*self.at(t), self.dt)[:, None, :]

    def scaled_sections(self, t, scale):
        """The sections at times ``t`` with the notch at ``scale`` times the designed frequency.

        Parameters
        ----------
        t : array_like, shape ``(N,)``
        scale : array_like, shape ``(B,)``
            One scale per flight.

        Returns
        -------
        ndarray, shape ``(B, N, 5)``
        """
        f, rho = self.at(t)
        return notch_sections(np.asarray(scale, float)[:, None] * f[None], rho[None], self.dt)

    def tracker(self, t, width):
        """The estimator of the scale on :attr:`frequency` for ``width`` flights stepped at times ``t``.

        Parameters
        ----------
        t : ndarray, shape ``(N,)``
            Step times, s (spaced by :attr:`dt`).
        width : int

        Returns
        -------
        slosh.gnc.estimator.ScaleEstimator
            On the designed frequency, with :data:`TRACK_BLOCK_S`,
            :data:`TRACK_WINDOW_S`, :data:`TRACK_DEADBAND`, :data:`TRACK_SPAN` and
            :data:`TRACK_ACQUIRE_RATIO`; the most powerful
            line, since a harmonic of a large slosh motion can be more coherent
            than a mode that grows.
        """
        return ScaleEstimator(self.at(t)[0][None], self.dt, int(width), block_s=TRACK_BLOCK_S,
                              window_s=TRACK_WINDOW_S, deadband=TRACK_DEADBAND, by_power=True, span=TRACK_SPAN,
                              acquire_ratio=TRACK_ACQUIRE_RATIO)

    def held(self, t):
        """This filter with its design point nearest ``t`` held for the whole flight.

        The notch of that point (frequency and width) at every design point: a
        constant schedule, e.g. the max-q design flown without scheduling.

        Parameters
        ----------
        t : float
            Time of the design point to hold, s (the nearest of :attr:`t` is taken).

        Returns
        -------
        BendingFilter
            The same points, ``lowpass`` and ``dt``; ``rigid`` None (the held
            filter's rigid margins were not checked); not tracking.
        """
        k = int(np.argmin(np.abs(self.t - t)))
        return dataclasses.replace(self, frequency=np.full(self.t.shape, self.frequency[k]),
                                   rho=np.full(self.t.shape, self.rho[k]), rigid=None, tracking=False,
                                   lines=None)


@dataclass(frozen=True)
class BendingLines:
    """Where the loop puts the first mode's line, for the structure's frequency scaled.

    Attributes
    ----------
    t : ndarray, shape ``(G,)``
        Times, s.
    pole : ndarray, shape ``(S, G)``
        The flexible pitch model's first bending pole with the beam's frequency
        scaled by each of :data:`LINE_SCALES`, over the designed notch frequency.
    line : ndarray, shape ``(S, G)``
        Its closed-loop line (``BendingMargins.line``) with the notch on the
        designed frequency, over the same.
    """

    t: np.ndarray
    pole: np.ndarray
    line: np.ndarray

    def pole_of(self, t, line):
        """The pole, over the notch's frequency, whose line the loop puts at ``line`` times it at time ``t``.

        Parameters
        ----------
        t : float
            s (linear between the times, held outside).
        line : ndarray, shape ``(B,)``
            Where lines were seen, over the notch's frequency.

        Returns
        -------
        ndarray, shape ``(B,)``
            Held at the ends of the scales' range.
        """
        at = lambda a: np.array([np.interp(t, self.t, row) for row in a])  # noqa: E731
        return np.interp(np.asarray(line, float), at(self.line), at(self.pole))


def bending_lines(schedule, gains, config, flt, placement, prior, times, scales=LINE_SCALES):
    """Track the closed-loop line of the first bending mode with the structure's frequency scaled.

    At each scale the plant is the model with ``bending_frequency`` scaled
    (:meth:`slosh.vehicle.schedule.Schedule.perturbed`), the bending notch is
    ``flt`` on its designed frequency and the slosh notch as the placement
    flies it on the prior.

    Parameters
    ----------
    schedule : slosh.vehicle.schedule.Schedule
        The design model, with bending data.
    gains : slosh.gnc.design.GainSchedule
    config : slosh.gnc.autopilot.LoopConfig
    flt : BendingFilter
    placement : slosh.gnc.placement.Placement
    prior : slosh.gnc.prior.SloshPrior
    times : ndarray, shape ``(G,)``
    scales : sequence of float
        Increasing.

    Returns
    -------
    BendingLines
    """
    times = np.asarray(times, float)
    notches, rho = _placed_notches(placement, prior, times)
    designed = flt.at(times)[0]

    def at_scale(s):
        lin = linearize(schedule.perturbed({"bending_frequency": float(s)}), times, bending=1)
        m = flexible_margins(lin, schedule.vehicle.actuator, gains, config, notches, rho,
                             rate=None if flt.lowpass else np.zeros((times.size, 0, 5)), imu=flt.sections(times))
        return m.frequency[:, 0] / designed, m.line[:, 0] / designed

    # the scales are independent, and the eigenvalue calls release the GIL
    with ThreadPoolExecutor(max_workers=min(len(scales), os.cpu_count() or 1)) as pool:
        pole, line = zip(*pool.map(at_scale, scales))
    return BendingLines(t=times, pole=np.array(pole), line=np.array(line))


def _placed_notches(placement, prior, t):
    """The slosh notch as the placement flies it on the prior, one tuple per point (empty: none)."""
    offset, rho = placement.at(t)
    return [(o * f,) if o > 0 else () for o, f in zip(offset, prior.at(t))], rho


def _score(lin, actuator, gains, config, notches, widths, lowpass, imu, f_top):
    """Bending gain margin (grid peak), lightest damping near the first mode and in the slosh band, and
    stability of the flexible loop, per candidate row of ``imu`` (``(R, P, 1, 5)``); each ``(R, P)``."""
    f_b = np.atleast_2d(lin.bending_frequency)[:, 0]
    R, P = imu.shape[:2]
    dt = config.dt
    g = gains.at(lin.t)
    gm, zeta_b, zeta_s, stable = (np.empty((R, P)) for _ in range(4))
    for ks_tf, num, den in tf_arrays(lin.pitch_tf):
        plant = sampled_loop.plant_matrices(num, den, actuator, dt)
        for sel, ks, hz in notch_groups(ks_tf, notches):
            loop = sampled_loop.loop_matrices(
                np.tile(num[sel], (R, 1)), np.tile(den[sel], (R, 1)), actuator, tuple(np.tile(x[ks], R) for x in g),
                config, None if hz is None else np.tile(hz, (R, 1)), np.tile(widths[ks], R),
                plant=tuple(np.tile(m[sel], (R, 1, 1)) for m in plant),
                rate=None if lowpass else np.zeros((R * ks.size, 0, 5)),
                imu=imu[:, ks].reshape(R * ks.size, 1, 5))
            with np.errstate(divide="ignore"):  # the delay's poles sit at z = 0
                s = np.log(np.linalg.eigvals(sampled_loop.closed_loop_matrix(loop)).astype(complex)) / dt
            w_b = np.tile(2 * np.pi * f_b[ks], R)[:, None]
            upper = s.imag > 1e-9
            zeta = np.where(upper, -s.real / np.where(upper, np.abs(s), 1.0), np.inf)
            near = np.abs(np.abs(s) / w_b - 1) <= 0.25
            low = np.abs(s) < np.minimum(2 * np.pi * f_top, w_b / 1.25)
            zeta_b[:, ks] = np.where(near, zeta, np.inf).min(axis=1).reshape(R, ks.size)
            zeta_s[:, ks] = np.where(low, zeta, np.inf).min(axis=1).reshape(R, ks.size)
            stable[:, ks] = (np.abs(np.exp(s * dt)) < 1).all(axis=1).reshape(R, ks.size)
            w = np.minimum(w_b * np.geomspace(1 / BENDING_BAND, BENDING_BAND, _GRID), 0.999 * np.pi / dt)
            peak = np.abs(sampled_loop.Response.of(loop, dt)(w)).max(axis=1)
            gm[:, ks] = -20 * np.log10(peak).reshape(R, ks.size)
    return gm, zeta_b, zeta_s, stable.astype(bool)


def design_bending_filter(schedule, gains, config, placement, prior, bending=None, widths=WIDTHS):
    """Design the bending notch along the flight, jointly with the slosh placement.

    At every design point of ``gains`` and for each candidate (the rate path with
    or without ``config``'s bending low-pass, the notch at the first bending
    pole with each width of ``widths``), the flexible loop with the placed slosh
    notch is scored. A candidate is *feasible* at a point where the closed loop
    is stable, the first mode's gain margin is at least :data:`TARGET_GM_DB`
    (on a grid over its band) and its closed-loop damping at least
    :data:`TARGET_DAMPING`. Each point takes, among the feasible widths, the one
    with the best lightest slosh-band damping (ties: the narrower notch); where
    none is feasible, the one with the largest gain margin. The low-pass choice
    is the one with more feasible points, then the better worst slosh damping;
    its rigid margins (:func:`slosh.gnc.stability.rigid_margins`) must then meet
    ``config``'s design targets, else the other is taken. Analyse the result with
    :func:`slosh.gnc.stability.bending_margins` (tracked poles, refined peak) and
    ``imu=filter.sections(t)``.

    Parameters
    ----------
    schedule : slosh.vehicle.schedule.Schedule
        A vehicle with bending data.
    gains : slosh.gnc.design.GainSchedule
    config : slosh.gnc.autopilot.LoopConfig
    placement : slosh.gnc.placement.Placement
        The slosh notch's scheduled shape (:func:`slosh.gnc.placement.design_placement`).
    prior : slosh.gnc.prior.SloshPrior
        The estimate the placement is applied to.
    bending : int, optional
        Bending modes of the plant the design is scored on; default every mode of the vehicle.
    widths : sequence of float
        Candidate width parameters, each in ``(0, 1)``.

    Returns
    -------
    BendingFilter

    Raises
    ------
    slosh.errors.InputError
        One line if the vehicle has no bending data or a width is not in ``(0, 1)``.
    """
    modes = schedule.vehicle.elastic_modes
    if not modes:
        raise InputError(schedule.vehicle.source, "bending", 0, "the vehicle has no bending data: nothing to filter")
    bending = modes if bending is None else bending
    widths = tuple(widths)
    bad = [w for w in widths if not (isinstance(w, (int, float)) and 0 < w < 1)]
    if not widths or bad:
        raise InputError("design_bending_filter", "widths", bad[0] if bad else widths,
                         "must be a non-empty sequence of numbers in (0, 1)")
    t = gains.t
    notches, rho_s = _placed_notches(placement, prior, t)
    lin = linearize(schedule, t, bending=bending)
    f_b = np.atleast_2d(lin.bending_frequency)[:, 0]
    imu = np.stack([notch_sections(f_b, w, config.dt)[:, None, :] for w in widths])
    choices = []
    for lowpass in (True, False):
        gm, zeta_b, zeta_s, stable = _score(lin, schedule.vehicle.actuator, gains, config, notches, rho_s, lowpass, imu,
                                            2 * prior.f_max)
        feasible = stable & (gm >= TARGET_GM_DB) & (zeta_b >= TARGET_DAMPING)
        # each point: the best slosh damping among the feasible widths, else the largest gain margin
        key = np.where(feasible, zeta_s, -np.inf)
        pick = np.where(feasible.any(axis=0), np.argmax(key, axis=0), np.argmax(gm, axis=0))
        cols = np.arange(t.size)
        choices.append((int(feasible[pick, cols].sum()), float(zeta_s[pick, cols].min()), lowpass, pick))
    choices.sort(key=lambda c: (c[0], c[1]), reverse=True)
    low_needed = gains.mu_alpha > 0
    for _, _, lowpass, pick in choices:
        flt = BendingFilter(t=t, frequency=f_b, rho=np.array([widths[i] for i in pick]), lowpass=lowpass,
                            dt=config.dt)
        rigid = rigid_margins(schedule, gains, config, t, rate=None if lowpass else np.zeros((t.size, 0, 5)),
                              imu=flt.sections(t))
        if np.all(rigid.stable & (rigid.gm_db >= config.gm_min_db) & (rigid.pm_deg >= config.pm_min_deg)
                  & (~low_needed | (rigid.gm_low_db >= config.gm_min_db))):
            break
    return dataclasses.replace(flt, rigid=rigid)
