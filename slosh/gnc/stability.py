"""Frozen-time stability of the sampled autopilot loop: rigid margins, slosh damping and bending margins.

The linear loop is the one :mod:`slosh.gnc.autopilot` implements (``docs/autopilot.md``):

* continuous TVC actuator ``omega_a^2 / (s^2 + 2 zeta_a omega_a s + omega_a^2)``
  (vehicle file), pitch plant ``q/delta_p`` (:func:`slosh.gnc.linear.linearize`:
  ``pitch_tf`` with slosh or ``pitch_tf_rigid``) and ``theta = q/s``, sampled
  together by zero-order hold (``control.sample_system(..., method='zoh')``);
* on ``q``: the discrete gyro and bending low-passes
  (:func:`slosh.gnc.autopilot.second_order_lowpass`), then zero or more notches (11)
  (:meth:`slosh.gnc.sections.FixedNotch.coefficients`), then ``Kd``;
* on ``theta``: ``Kp + Ki dt z / (z - 1)`` (the integral includes the current sample);
* ``delay_steps`` samples of computation delay.

``L(z) = z^-d [Kd F(z) P_q(z) + (Kp + Ki dt z/(z-1)) P_theta(z)]`` is the loop
broken at the actuator input; the closed loop is ``L / (1 + L)``.
"""

import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import control
import numpy as np

from slosh.errors import InputError, bounded_integer
from slosh.gnc import root_locus, sampled_loop
from slosh.gnc.autopilot import LoopConfig, second_order_lowpass
from slosh.gnc.linear import linearize
from slosh.gnc.sections import RHO, FixedNotch

__all__ = ["plant_zoh", "open_loop", "tf_arrays", "notch_groups", "Margins", "rigid_margins", "SloshDamping",
           "slosh_damping", "slosh_dampings", "LINE_SCALES", "LineRatio", "line_ratio", "BENDING_BAND",
           "BendingMargins", "bending_margins", "flexible_margins", "bending_band_margins"]


def plant_zoh(pitch_tf, actuator, dt):
    """Actuator, pitch plant and ``theta = q/s`` sampled by zero-order hold.

    Parameters
    ----------
    pitch_tf : control.TransferFunction
        Continuous ``q/delta_p``.
    actuator : slosh.vehicle.definition.Actuator
    dt : float

    Returns
    -------
    control.StateSpace
        Discrete; input applied gimbal command, outputs ``[q, theta]``.
    """
    wa, za = actuator.natural_frequency, actuator.damping
    num, den = control.tfdata(pitch_tf)
    g = (control.ss(control.tf(np.trim_zeros(np.ravel(num[0][0]), "f"), np.ravel(den[0][0])))
         * control.ss(control.tf([wa**2], [1, 2 * za * wa, wa**2])))
    n = g.nstates
    A = np.block([[g.A, np.zeros((n, 1))], [g.C, np.zeros((1, 1))]])
    B = np.vstack([g.B, g.D])
    C = np.block([[g.C, np.zeros((1, 1))], [np.zeros((1, n)), np.ones((1, 1))]])
    D = np.vstack([g.D, np.zeros((1, 1))])
    return control.sample_system(control.ss(A, B, C, D), dt, method="zoh")


def _notch_frequencies(notch, slosh_hz, k):
    """Notch frequencies (Hz) at point ``k``: None, a frequency, a sequence, "tracking" or a per-point list."""
    if notch is None:
        return ()
    if isinstance(notch, str):
        if notch != "tracking":
            raise ValueError(f"notch = {notch!r}: must be None, a frequency in Hz, a sequence of them, "
                             "'tracking' or a list of one tuple per time point")
        return tuple(slosh_hz)
    if isinstance(notch, list) and notch and isinstance(notch[0], tuple):
        return tuple(float(f) for f in notch[k] if f > 0)
    return tuple(np.atleast_1d(np.asarray(notch, float)))


def open_loop(pitch_tf, actuator, gains, config=LoopConfig(), notch_hz=(), rho=RHO):
    """The sampled loop broken at the actuator input, ``L(z)``, as a state space.

    Parameters
    ----------
    pitch_tf : control.TransferFunction
        Continuous ``q/delta_p`` (rigid or with slosh).
    actuator : slosh.vehicle.definition.Actuator
    gains : tuple of float
        ``(kp, ki, kd)`` (``ki`` per second).
    config : slosh.gnc.autopilot.LoopConfig
    notch_hz : sequence of float
        Frequencies of fixed notches (11) in series in the rate path, Hz.
    rho : float
        Notch width parameter.

    Returns
    -------
    control.StateSpace
        SISO, discrete at ``config.dt``; the closed loop is ``feedback(L, 1)``.
    """
    dt = config.dt
    kp, ki, kd = gains
    rate_path = control.tf([kd], [1], dt)
    sections = [second_order_lowpass(config.gyro_omega, config.gyro_zeta, dt),
                second_order_lowpass(config.bending_omega, config.bending_zeta, dt)]
    sections += [FixedNotch(dt, f, rho).coefficients() for f in notch_hz]
    for b, a in sections:
        rate_path = rate_path * control.tf(b, a, dt)  # b, a of equal length: z^-1 powers = z powers
    attitude_path = control.tf([kp + ki * dt, -kp], [1, -1], dt)
    add = control.ss(np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((1, 0)), [[1.0, 1.0]], dt)
    controller = add * control.append(control.ss(rate_path), control.ss(attitude_path))
    loop = controller * plant_zoh(pitch_tf, actuator, dt)
    if config.delay_steps:
        loop = control.ss(control.tf([1], [1] + [0] * config.delay_steps, dt)) * loop
    return loop


@dataclass(frozen=True)
class Margins:
    """Rigid-loop margins per time point.

    Attributes
    ----------
    t : ndarray
    gm_db : ndarray
        Smallest upper gain margin (gain increase to instability), dB; inf if none.
    pm_deg : ndarray
        Smallest phase margin over all gain crossovers, deg.
    gm_low_db : ndarray
        Gain-reduction margin (gain decrease to instability, from the
        aerodynamic divergence), dB, positive; inf if none.
    w_pm : ndarray
        Crossover frequency of the smallest phase margin, rad/s.
    stable : ndarray of bool
        Closed loop stable (all poles inside the unit circle).
    """

    t: np.ndarray
    gm_db: np.ndarray
    pm_deg: np.ndarray
    gm_low_db: np.ndarray
    w_pm: np.ndarray
    stable: np.ndarray


def _times(gains, times):
    return gains.t if times is None else np.atleast_1d(np.asarray(times, float))


def tf_arrays(tfs):
    """Transfer functions as arrays for the batched loop, grouped by order.

    Parameters
    ----------
    tfs : sequence of control.TransferFunction, length ``T``
        SISO, continuous.

    Returns
    -------
    list of (ndarray, ndarray, ndarray)
        Per order: the indices ``(G,)`` into ``tfs``, numerators ``(G, m)`` and
        monic denominators ``(G, n + 1)``, highest power first.
    """
    data = []
    for g in tfs:
        num, den = (np.asarray(c[0][0], float) for c in control.tfdata(g))
        data.append((np.trim_zeros(num, "f") / den[0], den / den[0]))  # monic denominators
    groups = {}
    for k, (_, den) in enumerate(data):
        groups.setdefault(den.size, []).append(k)
    out = []
    for ks in groups.values():
        m = max(data[k][0].size for k in ks)
        num = np.array([np.concatenate([np.zeros(m - data[k][0].size), data[k][0]]) for k in ks])
        out.append((np.array(ks), num, np.array([data[k][1] for k in ks])))
    return out


def rigid_margins(schedule, gains, config=LoopConfig(), times=None, rate=None, imu=None):
    """Margins of the sampled rigid loop (``pitch_tf_rigid``) with every lag.

    Parameters
    ----------
    schedule : slosh.vehicle.schedule.Schedule
    gains : slosh.gnc.design.GainSchedule
    config : slosh.gnc.autopilot.LoopConfig
    times : array_like, shape ``(N,)``, optional
        Default: the design times ``gains.t``.
    rate, imu : array_like, shape ``(N, k, 5)``, optional
        A rate-path filter in place of ``config``'s bending low-pass, and a
        filter on both sensed signals, as for :func:`bending_margins`.

    Returns
    -------
    Margins
        Targets: ``gm_db >= 6``, ``pm_deg >= 30``, ``gm_low_db >= 6`` where the
        vehicle is aerodynamically unstable. Batched over the times
        (:mod:`slosh.gnc.sampled_loop`).
    """
    times = _times(gains, times)
    rate = _sections_input("rigid_margins", "rate", rate, times.size)
    imu = _sections_input("rigid_margins", "imu", imu, times.size)
    lin = linearize(schedule, times)
    result = [np.empty(times.size) for _ in range(5)]
    for ks, num, den in tf_arrays(lin.pitch_tf_rigid):
        loop = sampled_loop.loop_matrices(num, den, schedule.vehicle.actuator,
                                          tuple(g[ks] for g in gains.at(times)), config,
                                          rate=None if rate is None else rate[ks], imu=None if imu is None else imu[ks])
        for out, value in zip(result, sampled_loop.margins(loop, config.dt)):
            out[ks] = value
    gm, pm, low, w, stable = result
    return Margins(t=times, gm_db=gm, pm_deg=pm, gm_low_db=low, w_pm=w, stable=stable.astype(bool))


@dataclass(frozen=True)
class SloshDamping:
    """Closed-loop slosh poles per time point and mode.

    Attributes
    ----------
    t : ndarray, shape ``(N,)``
    damping : ndarray, shape ``(N, modes)``
        Damping ratio of each mode's closed-loop pole (negative: unstable).
    frequency : ndarray, shape ``(N, modes)``
        Its natural frequency, Hz.
    open_loop_frequency, open_loop_damping : ndarray, shape ``(N, modes)``
        The plant's slosh poles (``linearize(...).slosh_frequency``, ``.slosh_damping``).
    notch_hz : tuple of tuple of float
        Notch frequencies used at each point.
    """

    t: np.ndarray
    damping: np.ndarray
    frequency: np.ndarray
    open_loop_frequency: np.ndarray
    open_loop_damping: np.ndarray
    notch_hz: tuple


def notch_groups(ks, notches):
    """The points of one transfer-function order (:func:`tf_arrays`) grouped by how many notches they fly.

    The points of a group share one loop-matrix shape, so they are assembled and solved as one batch.

    Parameters
    ----------
    ks : ndarray of int, shape ``(G,)``
        The points' indices (the first array of a :func:`tf_arrays` group).
    notches : sequence of tuple of float
        The notch frequencies of every point, Hz, indexed by ``ks``.

    Yields
    ------
    sel : ndarray of int
        Positions of the group's points within ``ks``.
    points : ndarray of int
        Their indices, ``ks[sel]``.
    hz : ndarray, shape ``(len(sel), count)``, or None
        Their notch frequencies; None when they fly none.
    """
    for count in sorted({len(notches[k]) for k in ks}):
        sel = np.array([j for j, k in enumerate(ks) if len(notches[k]) == count])
        points = ks[sel]
        yield sel, points, np.array([notches[k] for k in points], float).reshape(points.size, count) if count else None


def _used_notches(notch, band, f_all):
    """The notch frequencies of an analysis at each point, a tuple per point (see :func:`slosh_damping`)."""
    return [_notch_frequencies(notch, f_all[k] if band is None else np.clip(f_all[k], *band), k)
            for k in range(f_all.shape[0])]


def slosh_damping(schedule, gains, config=LoopConfig(), times=None, notch=None, rho=RHO, band=None):
    """Closed-loop damping and frequency of each slosh mode under the PID (and notch).

    Parameters
    ----------
    schedule : slosh.vehicle.schedule.Schedule
    gains : slosh.gnc.design.GainSchedule
    config : slosh.gnc.autopilot.LoopConfig
    times : array_like, optional
        Default: the design times ``gains.t``.
    notch : None or float or sequence of float or "tracking" or list of tuple
        None: PID alone. A frequency (or several, in series), Hz: fixed notches
        (e.g. the lift-off slosh frequency). ``"tracking"``: one notch per mode
        at that point's open-loop slosh frequency (an adaptive notch converged).
        A list of one tuple of frequencies per time point: the notches at each
        point, e.g. as flown (entries <= 0 or NaN: no notch).
    rho : float or array_like, shape ``(N,)``
        Notch width parameter, or one per time point (e.g. a scheduled placement).
    band : (float, float), optional
        ``"tracking"`` notches are clamped to this band, Hz, as the adaptive
        notch's estimate is (``f_min``, ``f_max``).

    Returns
    -------
    SloshDamping
        Poles ``z`` of the sampled closed loop with ``pitch_tf`` mapped by
        ``s = ln(z) / dt``; each mode's pole is the end of the root-locus
        branch from its open-loop slosh pole, or any less damped closed-loop
        pole within 25 % of the mode's frequency (a notch's own poles there).
    """
    return slosh_dampings(schedule, gains, {None: {"notch": notch, "rho": rho, "band": band}}, config, times)[None]


def slosh_dampings(schedule, gains, analyses, config=LoopConfig(), times=None):
    """Several :func:`slosh_damping` analyses of one flight on one linearization.

    The loops of every analysis are assembled on the same plant matrices, those
    of equal shape are tracked together (one batched ``eigvals`` per gain step),
    and a loop repeated at a point (by another analysis, or one with no notch
    there) is tracked once.

    Parameters
    ----------
    schedule : slosh.vehicle.schedule.Schedule
    gains : slosh.gnc.design.GainSchedule
    analyses : dict
        Per name, a dict of the keyword arguments ``notch``, ``rho`` and
        ``band`` of :func:`slosh_damping` (each optional).
    config : slosh.gnc.autopilot.LoopConfig
    times : array_like, shape ``(N,)``, optional
        Default: the design times ``gains.t``.

    Returns
    -------
    dict
        Per name, its :class:`SloshDamping`, equal to ``slosh_damping(schedule,
        gains, config, times, **analyses[name])``.
    """
    times = _times(gains, times)
    lin = linearize(schedule, np.atleast_1d(times))
    actuator, dt = schedule.vehicle.actuator, config.dt
    f_all, z_all = np.asarray(lin.slosh_frequency), np.asarray(lin.slosh_damping)
    lam = 2 * np.pi * f_all * (-z_all + 1j * np.sqrt(1 - z_all**2))
    used = {name: _used_notches(a.get("notch"), a.get("band"), f_all) for name, a in analyses.items()}
    widths = {name: np.broadcast_to(np.asarray(a.get("rho", RHO), float), times.shape)
              for name, a in analyses.items()}
    # each analysis's loop at each point: (point, notches, width); without a notch the width does not matter,
    # so an analysis with no notch at a point (PID alone, a notch not yet switched on) shares PID alone's poles
    loops = {name: [(k, used[name][k], float(widths[name][k]) if used[name][k] else None) for k in range(times.size)]
             for name in analyses}
    distinct = list(dict.fromkeys(key for keys in loops.values() for key in keys))
    # the distinct loops by model order and number of notches (the loop matrices' shape), then all of one shape
    # tracked together
    shapes = {}
    for ks_tf, num_tf, den_tf in tf_arrays(lin.pitch_tf):
        plant = sampled_loop.plant_matrices(num_tf, den_tf, actuator, dt)  # the same for every notch
        row = {k: j for j, k in enumerate(ks_tf)}
        counts = {}
        for key in distinct:
            if key[0] in row:
                counts.setdefault(len(key[1]), []).append(key)
        for count, keys in counts.items():
            sel = np.array([row[key[0]] for key in keys])
            ks = ks_tf[sel]
            notch_hz = np.array([key[1] for key in keys], float).reshape(ks.size, count) if count else None
            rho = np.array([key[2] for key in keys]) if count else RHO
            loop = sampled_loop.loop_matrices(num_tf[sel], den_tf[sel], actuator, gains.at(times[ks]), config,
                                              notch_hz, rho, plant=tuple(m[sel] for m in plant))
            shapes.setdefault(loop[0].shape[1:], []).append((keys, ks, loop))
    poles = {}
    for parts in shapes.values():
        keys = [key for part in parts for key in part[0]]
        stacked = tuple(np.concatenate([part[2][i] for part in parts]) for i in range(4))
        tracked, closed = root_locus.track(stacked, np.exp(lam[np.concatenate([part[1] for part in parts])] * dt))
        for key, s, z in zip(keys, np.log(tracked) / dt, closed):
            poles[key] = _worst_near(s, z, f_all[key[0]], dt)
    out = {}
    for name in analyses:
        damping, frequency = (np.array([poles[key][i] for key in loops[name]]).reshape(f_all.shape) for i in (0, 1))
        out[name] = SloshDamping(t=times, damping=damping, frequency=frequency, open_loop_frequency=f_all,
                                 open_loop_damping=z_all, notch_hz=tuple(used[name]))
    return out


def _worst_near(s, poles, f_ol, dt):
    """Damping ratios and frequencies (Hz) of the tracked poles ``s`` (``(modes,)``, 1/s), each replaced by
    any less damped closed-loop pole (``poles``, z) within 25 % of its mode's open-loop frequency ``f_ol``."""
    zeta = -s.real / np.abs(s)
    # a notch near the mode brings lightly damped poles of its own into the same band,
    # and one of them can be the unstable one: report the worst pole within +-25 %
    with np.errstate(divide="ignore", invalid="ignore"):  # the delay's poles sit at z = 0
        closed = np.log(poles.astype(complex)) / dt
    closed = closed[closed.imag > 0]
    tracked = s.copy()
    for i, f in enumerate(f_ol):
        others = np.delete(tracked, i)
        near = closed[(np.abs(np.abs(closed) / (2 * np.pi * f) - 1) <= 0.25)
                      & (np.min(np.abs(closed[:, None] - others[None, :]), axis=1, initial=np.inf) > 1e-9)]
        if near.size:
            worst = near[np.argmax(near.real / np.abs(near))]
            if -worst.real / np.abs(worst) < zeta[i]:
                s[i], zeta[i] = worst, -worst.real / np.abs(worst)
    return zeta, np.abs(s) / (2 * np.pi)


LINE_SCALES = (0.6, 0.8, 1.0, 1.2, 1.4)
"""Scales of the model's slosh frequencies at which :func:`line_ratio` tracks the closed-loop lines."""


@dataclass(frozen=True)
class LineRatio:
    """Where each slosh line of the closed loop sits, over its open-loop pole, for the model's frequencies scaled.

    In closed loop a slosh pole moves off its open-loop value: the PID loop
    stiffens or softens the tank's coupling with the rigid body, by up to about
    5 % on the shipped vehicles, and by an amount that changes with the
    frequency error of the model. An estimator that reads the line must
    expect it there, or it reads the loop's doing as a model error.

    Attributes
    ----------
    t : ndarray, shape ``(G,)``
        Times, s.
    scales : ndarray, shape ``(S,)``
        Scales of the model's slosh frequencies (:data:`LINE_SCALES`).
    ratio : ndarray, shape ``(modes, S, G)``
        Closed-loop line frequency (the pole's damped frequency) over the open-loop pole's natural frequency, poles sorted
        lowest first at each time (as :meth:`slosh.gnc.prior.SloshPrior.poles`).
    """

    t: np.ndarray
    scales: np.ndarray
    ratio: np.ndarray

    def at(self, t, scales):
        """The ratio at times ``t`` and scales ``scales``, linear in both, held outside.

        Parameters
        ----------
        t : array_like, shape ``(N,)``
        scales : array_like, shape ``(K,)``

        Returns
        -------
        ndarray, shape ``(modes, K, N)``
        """
        # interpolation is linear in the data: one weight matrix per axis, from interpolating the unit vectors
        w_scale = np.array([np.interp(scales, self.scales, e) for e in np.eye(self.scales.size)]).T  # (K, S)
        w_t = np.array([np.interp(t, self.t, e) for e in np.eye(self.t.size)])  # (G, N)
        return np.einsum("ks,jsg,gn->jkn", w_scale, self.ratio, w_t, optimize=True)


def line_ratio(schedule, gains, config, prior, notch, times, scales=LINE_SCALES):
    """Track the closed-loop slosh lines of the model with its frequencies scaled.

    At each scale ``s`` the plant is the model with ``slosh_frequency = s``
    (:meth:`slosh.vehicle.schedule.Schedule.perturbed`) and the notch is placed
    as it flies once the estimate has found ``s``: at ``offset * s`` times the
    prior.

    Parameters
    ----------
    schedule : slosh.vehicle.schedule.Schedule
        The design model.
    gains : slosh.gnc.design.GainSchedule
    config : slosh.gnc.autopilot.LoopConfig
    prior : slosh.gnc.prior.SloshPrior
    notch : (ndarray, ndarray), each shape ``(N,)``
        The notch's offset over the estimate and its width at ``times``
        (:meth:`slosh.gnc.placement.Placement.at`).
    times : ndarray, shape ``(N,)``
        Frozen-time points, s.
    scales : sequence of float
        Increasing.

    Returns
    -------
    LineRatio
        Where a pole's closed-loop line is not tracked the ratio is 1.
    """
    times = np.asarray(times, float)
    offset, width = notch
    f_prior = prior.at(times)

    def at_scale(s):
        d = slosh_dampings(schedule.perturbed({"slosh_frequency": s}), gains,
                           {"line": {"notch": [(o * s * f,) for o, f in zip(offset, f_prior)], "rho": width}},
                           config, times)["line"]
        order = np.argsort(d.open_loop_frequency, axis=1)  # (N, modes), as the prior sorts its poles
        # a line rings at its pole's damped frequency
        line = d.frequency * np.sqrt(1 - np.clip(d.damping, -1, 1) ** 2)
        r = np.take_along_axis(line / d.open_loop_frequency, order, axis=1)
        return np.where(np.isfinite(r), r, 1.0).T

    # the scales are independent, and the eigenvalue calls release the GIL
    with ThreadPoolExecutor(max_workers=min(len(scales), os.cpu_count() or 1)) as pool:
        ratio = list(pool.map(at_scale, scales))
    return LineRatio(t=times, scales=np.asarray(scales, float), ratio=np.stack(ratio, axis=1))


BENDING_BAND = 1.2
"""A bending mode's loop gain is the peak of ``|L|`` from its frequency over this factor to its frequency times it."""

_BAND_POINTS = 241


@dataclass(frozen=True)
class BendingMargins:
    """The sampled loop with the flexible plant, per time point and bending mode.

    Attributes
    ----------
    t : ndarray, shape ``(N,)``
    frequency : ndarray, shape ``(N, k)``
        Open-loop bending poles (``linearize(..., bending=k).bending_frequency``), Hz.
    gain_db : ndarray, shape ``(N, k)``
        The mode's loop gain: peak of ``|L(exp(j w dt))|`` over the band
        ``frequency / BENDING_BAND .. frequency * BENDING_BAND``, dB. Below 0 dB
        the mode is gain-stabilized with the margin ``-gain_db``.
    w_peak : ndarray, shape ``(N, k)``
        Where that peak is, rad/s.
    phase_deg : ndarray, shape ``(N, k)``
        The loop's phase there, deg in (-180, 180]: near 0 the resonance circle
        points away from -1 (phase stabilization possible), near 180 at it.
    pm_deg : ndarray, shape ``(N, k)``
        Where the loop gain is above 0 dB (phase stabilization): the smallest
        distance of the phase from -180 deg at the gain crossings in the band;
        ``inf`` where there is none.
    damping : ndarray, shape ``(N, k)``
        Closed-loop damping ratio of each bending pole, followed along the root
        locus from its open-loop pole, or of any less damped closed-loop pole
        within 25 % of its frequency (as :func:`slosh_damping`).
    slosh_damping : ndarray, shape ``(N, modes)``
        The same for the slosh poles (``linearize(..., bending=k).slosh_frequency``).
    stable : ndarray of bool, shape ``(N,)``
        Every closed-loop pole inside the unit circle.
    line : ndarray, shape ``(N, k)``
        Natural frequency of the closed-loop pole whose damping ``damping``
        reports: where the mode's line rings in the loop, Hz.
    """

    t: np.ndarray
    frequency: np.ndarray
    gain_db: np.ndarray
    w_peak: np.ndarray
    phase_deg: np.ndarray
    pm_deg: np.ndarray
    damping: np.ndarray
    slosh_damping: np.ndarray
    stable: np.ndarray
    line: np.ndarray

    @property
    def margin_db(self):
        """Gain-stabilization margin ``-gain_db`` of each mode, dB (negative: above 0 dB), shape ``(N, k)``."""
        return -self.gain_db

    def met(self, gm_db=6.0, pm_deg=30.0, damping=0.005, mode=0):
        """Where one mode meets the bending targets, shape ``(N,)``.

        Stable closed loop, damping at least ``damping``, and either a
        gain-stabilization margin of ``gm_db`` or, above 0 dB, a phase margin of
        ``pm_deg``.

        Parameters
        ----------
        gm_db, pm_deg, damping : float
            Targets: dB, deg and the damping ratio.
        mode : int
            Bending mode, 0 the first.

        Returns
        -------
        ndarray of bool, shape ``(N,)``
        """
        j = mode
        stabilized = (self.margin_db[:, j] >= gm_db) | ((self.gain_db[:, j] > 0) & (self.pm_deg[:, j] >= pm_deg))
        return self.stable & stabilized & (self.damping[:, j] >= damping)


def _sections_input(source, name, value, n):
    """``(N, k, 5)`` stable biquad sections for ``n`` points, or None; one-line InputError otherwise."""
    if value is None:
        return None
    a = np.asarray(value, float) if np.ndim(value) else np.full(0, np.nan)
    if a.ndim != 3 or a.shape[0] != n or a.shape[2] != 5:
        raise InputError(source, name, np.shape(value),
                         f"must be an array of shape ({n}, k, 5): sections (b0, b1, b2, a1, a2) per time")
    if not np.all(np.isfinite(a)):
        raise InputError(source, name, "non-finite", "sections must be finite")
    a1, a2 = a[..., 3], a[..., 4]
    if not np.all((np.abs(a2) < 1) & (np.abs(a1) < 1 + a2)):  # the stability triangle of a second-order section
        raise InputError(source, name, "unstable section", "every |a2| < 1 and |a1| < 1 + a2")
    return a


def _band_margins(response, f_modes):
    """Peak gain (dB), its frequency, the phase margin and the phase at the peak of each mode's band.

    ``response`` has a row per time ``K`` and ``f_modes`` is ``(K, M)``; each
    result is ``(K, M)``.
    """
    K, M = f_modes.shape
    w = np.geomspace(2 * np.pi * f_modes / BENDING_BAND,
                     np.minimum(2 * np.pi * f_modes * BENDING_BAND, 0.999 * np.pi / response.dt), _BAND_POINTS, axis=-1)
    L = response(w.reshape(K, -1)).reshape(w.shape)
    mag = np.abs(L)
    i = mag.argmax(axis=-1)[..., None]
    near = np.take_along_axis(w, np.concatenate([np.maximum(i - 1, 0), np.minimum(i + 1, _BAND_POINTS - 1)], -1), -1)
    rows = np.repeat(np.arange(K), M)
    w_peak, at_peak = sampled_loop.peak(response.take(rows), near[..., 0].ravel(), near[..., 1].ravel())
    k, m, c = np.nonzero(np.diff(np.sign(mag - 1), axis=-1))
    at = response.take(k)
    wc = sampled_loop.crossing(at, w[k, m, c], w[k, m, c + 1], lambda x: np.abs(x) - 1)
    pm = np.full((K, M), np.inf)
    np.minimum.at(pm, (k, m), 180 - np.abs(np.angle(at(wc[:, None])[:, 0], deg=True)))
    # the zoom starts between the grid's neighbours of its largest point: never report less than that point
    gain = np.maximum(np.abs(at_peak).reshape(K, M), mag.max(axis=-1))
    return 20 * np.log10(gain), w_peak.reshape(K, M), pm, np.angle(at_peak, deg=True).reshape(K, M)


def bending_margins(schedule, gains, bending=1, config=LoopConfig(), times=None, notch=None, rho=RHO, rate=None,
                    imu=None):
    """Bending loop gain, phase margin and closed-loop damping of the sampled loop with the flexible plant.

    The loop is :func:`open_loop`'s with ``linearize(schedule, t, bending=bending).pitch_tf``
    (the gyro's ``(q + sum sigma_j deta_j) / delta_p``; ``theta`` is its integral,
    the attitude of an inertial unit at the gyro, so it sees the modes too).

    Parameters
    ----------
    schedule : slosh.vehicle.schedule.Schedule
        A vehicle with bending data.
    gains : slosh.gnc.design.GainSchedule
    bending : int
        Bending modes of the plant, ``1 .. vehicle.elastic_modes``.
    config : slosh.gnc.autopilot.LoopConfig
    times : array_like, shape ``(N,)``, optional
        Default: the design times ``gains.t``.
    notch : None or float or sequence of float or "tracking" or list of tuple
        The slosh notches, as for :func:`slosh_damping` (``"tracking"``: at the
        slosh poles of the flexible plant).
    rho : float or array_like, shape ``(N,)``
        Their width parameter.
    rate : array_like, shape ``(N, k, 5)``, optional
        Rate-path sections ``(b0, b1, b2, a1, a2)`` in place of ``config``'s
        bending low-pass (``k = 0``: none).
    imu : array_like, shape ``(N, k, 5)``, optional
        Sections on both sensed signals (:meth:`slosh.gnc.bending_filter.BendingFilter.sections`).

    Returns
    -------
    BendingMargins

    Raises
    ------
    slosh.errors.InputError
        One line for a ``bending`` outside ``1 .. vehicle.elastic_modes`` (none on a
        rigid vehicle), or sections of the wrong shape, not finite or unstable.
    """
    times = _times(gains, times)
    if not schedule.vehicle.elastic_modes:
        raise InputError(schedule.vehicle.source, "bending", bending, "the vehicle has no bending data: it flies rigid")
    bending = bounded_integer("bending_margins", "bending", bending, 1, schedule.vehicle.elastic_modes)
    rate = _sections_input("bending_margins", "rate", rate, times.size)
    imu = _sections_input("bending_margins", "imu", imu, times.size)
    lin = linearize(schedule, times, bending=bending)
    return flexible_margins(lin, schedule.vehicle.actuator, gains, config, notch, rho, rate, imu)


def _flexible_loops(lin, actuator, gains, config, notch, rho, rate, imu):
    """The sampled loops of :func:`flexible_margins`, one batch per transfer-function order and notch count.

    Yields ``(ks, loop)``: the points' indices into ``lin.t`` and their ``(A, B, C, D)``.
    """
    times = np.atleast_1d(np.asarray(lin.t, float))
    used = _used_notches(notch, None, np.atleast_2d(lin.slosh_frequency))
    widths = np.broadcast_to(np.asarray(rho, float), times.shape)
    g = gains.at(times)
    for ks_tf, num, den in tf_arrays(lin.pitch_tf):
        plant = sampled_loop.plant_matrices(num, den, actuator, config.dt)
        for sel, ks, hz in notch_groups(ks_tf, used):
            yield ks, sampled_loop.loop_matrices(num[sel], den[sel], actuator, tuple(x[ks] for x in g), config, hz,
                                                 widths[ks], plant=tuple(m[sel] for m in plant),
                                                 rate=None if rate is None else rate[ks],
                                                 imu=None if imu is None else imu[ks])


def bending_band_margins(lin, actuator, gains, config=LoopConfig(), notch=None, rho=RHO, rate=None, imu=None):
    """Each bending mode's gain-stabilization and phase margins: :func:`flexible_margins` without the root locus.

    Without the closed-loop poles (the root locus is most of the cost of
    :func:`flexible_margins`), for an analysis per dispersed run.

    Parameters
    ----------
    lin : slosh.gnc.linear.Linearization
        With bending, at times ``(N,)``.
    actuator : slosh.vehicle.definition.Actuator
    gains : slosh.gnc.design.GainSchedule
    config : slosh.gnc.autopilot.LoopConfig
    notch, rho, rate, imu
        As for :func:`flexible_margins`.

    Returns
    -------
    margin_db : ndarray, shape ``(N, k)``
        ``BendingMargins.margin_db``: negative where the mode's loop gain is above 0 dB.
    pm_deg : ndarray, shape ``(N, k)``
        ``BendingMargins.pm_deg``: ``inf`` where the loop gain stays below 0 dB in the band.
    """
    f_b = np.atleast_2d(lin.bending_frequency)
    margin, pm = np.empty(f_b.shape), np.empty(f_b.shape)
    for ks, loop in _flexible_loops(lin, actuator, gains, config, notch, rho, rate, imu):
        gdb, _, pm[ks], _ = _band_margins(sampled_loop.Response.of(loop, config.dt), f_b[ks])
        margin[ks] = -gdb
    return margin, pm


def flexible_margins(lin, actuator, gains, config=LoopConfig(), notch=None, rho=RHO, rate=None, imu=None):
    """:func:`bending_margins` on a linearization already made (``linearize(..., bending=k)`` at ``lin.t``).

    Parameters
    ----------
    lin : slosh.gnc.linear.Linearization
        With bending, at times ``(N,)``.
    actuator : slosh.vehicle.definition.Actuator
    gains : slosh.gnc.design.GainSchedule
    config : slosh.gnc.autopilot.LoopConfig
    notch, rho, rate, imu
        As for :func:`bending_margins` (``rate`` and ``imu`` arrays, unchecked).

    Returns
    -------
    BendingMargins
    """
    times = np.atleast_1d(np.asarray(lin.t, float))
    dt = config.dt
    f_s, z_s = np.atleast_2d(lin.slosh_frequency), np.atleast_2d(lin.slosh_damping)
    f_b, z_b = np.atleast_2d(lin.bending_frequency), np.atleast_2d(lin.bending_damping)
    f_ol, z_ol = np.concatenate([f_s, f_b], axis=1), np.concatenate([z_s, z_b], axis=1)
    lam = 2 * np.pi * f_ol * (-z_ol + 1j * np.sqrt(1 - z_ol**2))
    n = times.size
    gain, w_peak, pm, phase = (np.empty(f_b.shape) for _ in range(4))
    damping, line, stable = np.empty(f_ol.shape), np.empty(f_ol.shape), np.empty(n, bool)
    for ks, loop in _flexible_loops(lin, actuator, gains, config, notch, rho, rate, imu):
        tracked, closed = root_locus.track(loop, np.exp(lam[ks] * dt))
        stable[ks] = np.all(np.abs(closed) < 1, axis=1)
        for k, s, z in zip(ks, np.log(tracked) / dt, closed):
            damping[k], line[k] = _worst_near(s, z, f_ol[k], dt)
        gain[ks], w_peak[ks], pm[ks], phase[ks] = _band_margins(sampled_loop.Response.of(loop, dt), f_b[ks])
    modes = f_s.shape[1]
    return BendingMargins(t=times, frequency=f_b, gain_db=gain, w_peak=w_peak, phase_deg=phase, pm_deg=pm,
                          damping=damping[:, modes:], slosh_damping=damping[:, :modes], stable=stable,
                          line=line[:, modes:])
