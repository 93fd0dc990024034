"""Gain design of the autopilot: pole placement on the rigid pitch model, checked
with the sampled loop's margins.

This module sits above :mod:`slosh.gnc.autopilot` (the loop's filters and PID)
and :mod:`slosh.gnc.stability` (the loop analysis), as design sits above
analysis in python-control.
"""

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from slosh.gnc.autopilot import LoopConfig
from slosh.gnc.linear import linearize
from slosh.gnc.stability import rigid_margins

__all__ = ["GainSchedule", "place_gains", "design", "DesignError"]


class DesignError(ValueError):
    """The designed gains miss the margin targets with the lags at some schedule point."""


@dataclass(frozen=True)
class GainSchedule:
    """PID gains at schedule points, interpolated linearly in time.

    Attributes
    ----------
    t : ndarray
        Design times, s (degenerate points skipped).
    kp, ki, kd : ndarray
        Gains: rad/rad, rad/(rad s), rad/(rad/s).
    mu_c, mu_alpha : ndarray
        Control power and aerodynamic instability of the rigid model
        (``q/delta = (mu_c s + ...) / (s^2 + ... - mu_alpha)``), 1/s^2.
    dt : float
        Loop sample time the schedule is for, s.
    skipped : tuple of float
        Requested times with a degenerate rigid model.
    margins : slosh.gnc.stability.Margins or None
        The sampled rigid loop's margins at ``t``, as checked by :func:`design`.
    """

    t: np.ndarray
    kp: np.ndarray
    ki: np.ndarray
    kd: np.ndarray
    mu_c: np.ndarray
    mu_alpha: np.ndarray
    dt: float
    skipped: tuple = ()
    margins: object = None

    def at(self, t):
        """``(kp, ki, kd)`` at time(s) ``t`` (held outside the design span).

        Parameters
        ----------
        t : float or array_like
            Flight time, s.

        Returns
        -------
        kp, ki, kd : float or numpy.ndarray, shape of ``t``
            rad/rad, rad/(rad s), rad/(rad/s).
        """
        return tuple(np.interp(t, self.t, g) for g in (self.kp, self.ki, self.kd))

    def pid_gains(self, t):
        """``(kp, ki * dt, kd)`` at time ``t``, the ``gains`` of :func:`slosh.gnc.autopilot.pid_update`.

        Parameters
        ----------
        t : float or array_like
            Flight time, s.

        Returns
        -------
        kp, ki_dt, kd : float or numpy.ndarray, shape of ``t``
            rad/rad, rad/rad per sample, rad/(rad/s).
        """
        kp, ki, kd = self.at(t)
        return kp, ki * self.dt, kd


def place_gains(num, den, omega_c, zeta_c, integral_fraction):
    """PID gains placing three poles of the rigid attitude loop, continuous, no lags.

    With ``q/delta = N(s)/D(s)``, ``theta = q/s`` and ``delta = -(Kp + Ki/s)
    theta - Kd q``, the closed loop is ``s^2 D + (Kd s^2 + Kp s + Ki) N``.  Set
    it equal to ``(s^2 + 2 zeta_c omega_c s + omega_c^2)(s + f omega_c) R(s)``
    with ``R`` monic of degree ``deg D - 1``: the equations are linear in the
    gains and the coefficients of ``R``. For the two-state rigid model ``R``
    is one real pole, which lands on the numerator's zero (the normal-force
    lag) and nearly cancels it.

    Parameters
    ----------
    num, den : array_like
        ``N`` and ``D``, highest power first, ``deg N < deg D``.
    omega_c, zeta_c, integral_fraction : float
        Target pair (rad/s, damping ratio) and integral pole ``-f omega_c``,
        as in :class:`~slosh.gnc.autopilot.LoopConfig`.

    Returns
    -------
    kp, ki, kd : float
        rad/rad, rad/(rad s), rad/(rad/s).
    extra_poles : ndarray, shape (deg D - 1,)
        Roots of ``R``, 1/s.

    Raises
    ------
    numpy.linalg.LinAlgError
        If the placement equations are singular.
    """
    num = np.atleast_1d(np.trim_zeros(np.asarray(num, float), "f"))
    den = np.asarray(den, float)
    num, den = num / den[0], den / den[0]
    n = den.size - 1
    target = np.polymul([1, 2 * zeta_c * omega_c, omega_c**2], [1, integral_fraction * omega_c])

    def padded(p):
        return np.concatenate([np.zeros(n + 3 - len(p)), p])

    columns = [padded(np.polymul(num, [1, 0, 0])), padded(np.polymul(num, [1, 0])), padded(num)]
    columns += [-padded(np.polymul(target, np.eye(n)[j])) for j in range(1, n)]
    rhs = padded(np.polymul(target, np.eye(n)[0])) - padded(np.polymul(den, [1, 0, 0]))
    x = np.linalg.solve(np.array(columns).T[1:], rhs[1:])  # leading coefficients cancel
    kd, kp, ki = x[:3]
    return float(kp), float(ki), float(kd), np.roots(np.concatenate([[1.0], x[3:]]))


def _default_times(schedule, spacing=5.0, end_margin=1.0):
    """Every ~``spacing`` s from lift-off to ``end_margin`` before burnout (empty tanks)."""
    t1 = schedule.t_end - end_margin
    return np.linspace(schedule.t_start, t1, int(math.ceil((t1 - schedule.t_start) / spacing)) + 1)


def design(schedule, config=LoopConfig(), times=None):
    """Gain schedule of the rigid PID by pole placement, checked with the lags.

    At each time, :func:`place_gains` on ``linearize(schedule, t).pitch_tf_rigid``
    with the targets of ``config``; then
    :func:`slosh.gnc.stability.rigid_margins` of the sampled loop with actuator,
    gyro, bending filter and delay must meet ``gm_min_db`` (upper gain margin),
    ``pm_min_deg`` and a gain-reduction margin of ``gm_min_db`` where the
    vehicle is aerodynamically unstable.

    Parameters
    ----------
    schedule : slosh.vehicle.schedule.Schedule
    config : LoopConfig
    times : array_like, optional
        Design times, s; default every ~5 s from ``t_start`` to ``t_end - 1``.

    Returns
    -------
    GainSchedule

    Raises
    ------
    DesignError
        Naming the first time where a margin target is missed.
    """
    times = _default_times(schedule) if times is None else np.atleast_1d(np.asarray(times, float))
    rigid = linearize(schedule, times).pitch_tf_rigid
    kept, rows, skipped = [], [], []
    for t, g in zip(times, rigid):
        num, den = (np.asarray(c, float).ravel() for c in (g.num[0][0], g.den[0][0]))
        try:
            kp, ki, kd, _ = place_gains(num, den, config.omega_c, config.zeta_c, config.integral_fraction)
        except np.linalg.LinAlgError:  # no control power or a pole-zero cancellation
            skipped.append(float(t))
            continue
        num_n, den_n = np.trim_zeros(num, "f") / den[0], den / den[0]
        mu_alpha = -den_n[-1] if den_n.size > 2 else 0.0
        kept.append(float(t))
        rows.append((kp, ki, kd, num_n[0], mu_alpha))
    if not rows:
        raise DesignError(f"design for vehicle {schedule.vehicle.name}: the rigid model is degenerate at every time")
    rows = np.array(rows)
    gains = GainSchedule(t=np.array(kept), kp=rows[:, 0], ki=rows[:, 1], kd=rows[:, 2], mu_c=rows[:, 3],
                         mu_alpha=rows[:, 4], dt=config.dt, skipped=tuple(skipped))
    m = rigid_margins(schedule, gains, config, gains.t)
    low_needed = gains.mu_alpha > 0
    bad = (~m.stable) | (m.gm_db < config.gm_min_db) | (m.pm_deg < config.pm_min_deg) | (
        low_needed & (m.gm_low_db < config.gm_min_db))
    gains = dataclasses.replace(gains, margins=m)
    if bad.any():
        k = int(np.argmax(bad))
        raise DesignError(f"design for vehicle {schedule.vehicle.name} at t = {gains.t[k]:g} s: GM {m.gm_db[k]:.2f} dB, "
                          f"PM {m.pm_deg[k]:.1f} deg, gain-reduction margin {m.gm_low_db[k]:.2f} dB, "
                          f"stable {bool(m.stable[k])}; targets {config.gm_min_db:g} dB, {config.pm_min_deg:g} deg "
                          f"(lower omega_c or raise the filter frequencies)")
    return gains
