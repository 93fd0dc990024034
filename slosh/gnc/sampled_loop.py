"""The sampled autopilot loop of :mod:`slosh.gnc.stability` as arrays, batched over flight times.

The same loop as :func:`slosh.gnc.stability.open_loop` (actuator, pitch plant and
``theta = q/s`` sampled by zero-order hold; gyro and bending low-passes, fixed
notches and ``Kd`` on ``q``; ``Kp + Ki dt z/(z - 1)`` on ``theta``; the computation
delay), built as state-space matrices with a leading axis over the design times
instead of one python-control object per time: the margins and the slosh damping
of a whole flight are then a few batched LAPACK calls (``expm``, ``solve``,
``eigvals``).

:func:`loop_matrices` builds ``L(z)`` broken at the actuator input,
:func:`frequency_response` evaluates it on the unit circle, and :func:`margins`
finds every gain and phase crossing on a dense grid, refined to machine
precision by root finding on the exact response (python-control's
``stability_margins`` on an ``frd`` finds the same crossings by splines).
"""

import numpy as np
from scipy.linalg import expm
from scipy.optimize import brentq
from threadpoolctl import ThreadpoolController

from slosh.gnc.autopilot import second_order_lowpass
from slosh.gnc.sections import RHO

__all__ = ["plant_matrices", "loop_matrices", "closed_loop_matrix", "frequency_response", "margins", "OMEGA_POINTS"]

_BLAS = ThreadpoolController()  # inspected once: each threadpool_limits() scans the loaded libraries again

#: Points of the frequency grid of :func:`margins`, geometric from 1e-3 rad/s to 0.999 Nyquist.
OMEGA_POINTS = 800


def _series(first, second):
    """``second`` after ``first``; each ``(A, B, C, D)`` with a leading batch axis."""
    A1, B1, C1, D1 = first
    A2, B2, C2, D2 = second
    n1, n2 = A1.shape[-1], A2.shape[-1]
    A = np.zeros(A1.shape[:1] + (n1 + n2, n1 + n2))
    A[:, :n1, :n1] = A1
    A[:, n1:, :n1] = B2 @ C1
    A[:, n1:, n1:] = A2
    return A, np.concatenate([B1, B2 @ D1], axis=1), np.concatenate([D2 @ C1, C2], axis=2), D2 @ D1


def _biquad(b, a):
    """``(b0 + b1 z^-1 + b2 z^-2) / (1 + a1 z^-1 + a2 z^-2)``, coefficient arrays ``(T, 3)``."""
    T = b.shape[0]
    A = np.zeros((T, 2, 2))
    A[:, 0, 0], A[:, 0, 1], A[:, 1, 0] = -a[:, 1], -a[:, 2], 1.0
    B = np.zeros((T, 2, 1))
    B[:, 0, 0] = 1.0
    C = np.stack([b[:, 1] - b[:, 0] * a[:, 1], b[:, 2] - b[:, 0] * a[:, 2]], axis=-1)[:, None, :]
    return A, B, C, b[:, 0].reshape(T, 1, 1)


def _sections(sections):
    """State spaces of ``(T, k, 5)`` sections ``(b0, b1, b2, a1, a2)``, one per ``k``; none for None."""
    if sections is None:
        return []
    sections = np.asarray(sections, float)
    one = np.ones(sections.shape[:1] + (1,))
    return [_biquad(s[:, :3], np.concatenate([one, s[:, 3:]], axis=1)) for s in np.moveaxis(sections, 1, 0)]


def _canonical(num, den):
    """Controllable canonical form of strictly proper ``num/den``, monic ``den``, highest power first, ``(T, k)``."""
    T, n = den.shape[0], den.shape[1] - 1
    A = np.zeros((T, n, n))
    A[:, 0, :] = -den[:, 1:]
    A[:, np.arange(1, n), np.arange(n - 1)] = 1.0
    B = np.zeros((T, n, 1))
    B[:, 0, 0] = 1.0
    C = np.zeros((T, 1, n))
    C[:, 0, n - num.shape[1]:] = num
    return A, B, C


def plant_matrices(num, den, actuator, dt):
    """Actuator, pitch plant and ``theta = q/s`` sampled by zero-order hold, for many times.

    Parameters
    ----------
    num, den : ndarray, shapes ``(T, m)`` and ``(T, n + 1)``
        Continuous ``q/delta_p``, highest power first.
    actuator : slosh.vehicle.definition.Actuator
    dt : float

    Returns
    -------
    A, B, C, D : ndarray, shapes ``(T, n + 3, n + 3)``, ``(T, n + 3, 1)``, ``(T, 2, n + 3)``, ``(T, 2, 1)``
        Input the applied gimbal command, outputs ``[q, theta]``.
    """
    wa, za = actuator.natural_frequency, actuator.damping
    act = np.array([1.0, 2 * za * wa, wa**2])
    num = num * wa**2
    den = sum(np.pad(den * a, ((0, 0), (j, 2 - j))) for j, a in enumerate(act))  # polymul(den, act), row-wise
    A, B, C = _canonical(num / den[:, :1], den / den[:, :1])
    T, n = A.shape[0], A.shape[1]
    M = np.zeros((T, n + 2, n + 2))  # [x, theta | delta]
    M[:, :n, :n] = A
    M[:, n, :n] = C[:, 0]
    M[:, :n, n + 1:] = B
    # one matrix at a time and one BLAS thread: on these small matrices scipy's batched expm is
    # tens of times slower, and a multithreaded BLAS only fights itself on a busy machine
    with _BLAS.limit(limits=1, user_api="blas"):
        Z = np.array([expm(m) for m in M * dt])
    Cd = np.zeros((T, 2, n + 1))
    Cd[:, 0, :n] = C[:, 0]
    Cd[:, 1, n] = 1.0
    return Z[:, :n + 1, :n + 1], Z[:, :n + 1, n + 1:], Cd, np.zeros((T, 2, 1))


def loop_matrices(num, den, actuator, gains, config, notch_hz=None, rho=RHO, plant=None, rate=None, imu=None):
    """``L(z)`` broken at the actuator input, for many flight times at once.

    Parameters
    ----------
    num, den : ndarray, shapes ``(T, m)`` and ``(T, n + 1)``
        Continuous ``q/delta_p`` of each time, highest power first, ``m <= n``.
    actuator : slosh.vehicle.definition.Actuator
    gains : tuple of ndarray
        ``(kp, ki, kd)``, each ``(T,)`` (``ki`` per second).
    config : slosh.gnc.autopilot.LoopConfig
    notch_hz : ndarray, shape ``(T, k)``, optional
        Frequencies of ``k`` fixed notches (11) in series in the rate path at each time, Hz.
    rho : float or ndarray, shape ``(T,)``
        Notch width parameter, or one per time.
    plant : tuple of ndarray, optional
        :func:`plant_matrices` of ``num, den`` when already computed (they do not
        depend on the gains or the notches).
    rate : ndarray, shape ``(T, k, 5)``, optional
        A rate-path filter in place of ``config``'s bending low-pass: ``k``
        second-order sections ``(b0, b1, b2, a1, a2)`` in series at each time
        (empty ``k = 0``: no bending filter on the rate).
    imu : ndarray, shape ``(T, k, 5)``, optional
        Sections on both sensed signals, rate and attitude, as a filter on the
        inertial unit's output (the bending filter of
        :class:`slosh.gnc.bending_filter.BendingFilter`). In a loop of one input
        that is the same as the sections in series with the command.

    Returns
    -------
    A, B, C, D : ndarray, shapes ``(T, s, s)``, ``(T, s, 1)``, ``(T, 1, s)``, ``(T, 1, 1)``
        The discrete loop at ``config.dt``; the closed loop is unit negative feedback.
    """
    dt = config.dt
    kp, ki, kd = (np.broadcast_to(np.asarray(g, float), (num.shape[0],)) for g in gains)
    T = num.shape[0]
    plant = plant_matrices(num, den, actuator, dt) if plant is None else plant
    sections = [second_order_lowpass(config.gyro_omega, config.gyro_zeta, dt)]
    if rate is None:
        sections.append(second_order_lowpass(config.bending_omega, config.bending_zeta, dt))
    path = None
    for b, a in sections:
        part = _biquad(np.tile(np.asarray(b, float), (T, 1)), np.tile(np.asarray(a, float), (T, 1)))
        path = part if path is None else _series(path, part)
    for part in _sections(rate):
        path = _series(path, part)
    if notch_hz is not None:
        for f in np.asarray(notch_hz, float).reshape(T, -1).T:
            k0 = -np.cos(2 * np.pi * f * dt)
            one = np.ones(T)
            part = _biquad(np.stack([one, 2 * k0, one], axis=1), np.stack([one, k0 * (1 + rho), rho * one], axis=1))
            path = _series(path, part)
    Ar, Br, Cr, Dr = path
    Cr, Dr = Cr * kd[:, None, None], Dr * kd[:, None, None]
    # Kp + Ki dt z / (z - 1) = (Kp + Ki dt) + Ki dt / (z - 1)
    na = Ar.shape[1]
    Ac = np.zeros((T, na + 1, na + 1))
    Ac[:, :na, :na] = Ar
    Ac[:, na, na] = 1.0
    Bc = np.zeros((T, na + 1, 2))
    Bc[:, :na, :1] = Br
    Bc[:, na, 1] = 1.0
    Cc = np.concatenate([Cr, (ki * dt)[:, None, None]], axis=2)
    Dc = np.concatenate([Dr, (kp + ki * dt)[:, None, None]], axis=2)
    loop = _series(plant, (Ac, Bc, Cc, Dc))
    d = config.delay_steps
    if d:
        Ad = np.zeros((T, d, d))
        Ad[:, np.arange(1, d), np.arange(d - 1)] = 1.0
        Bd = np.zeros((T, d, 1))
        Bd[:, 0, 0] = 1.0
        Cd = np.zeros((T, 1, d))
        Cd[:, 0, d - 1] = 1.0
        loop = _series(loop, (Ad, Bd, Cd, np.zeros((T, 1, 1))))
    for part in _sections(imu):
        loop = _series(loop, part)
    return loop


def closed_loop_matrix(loop, gain=1.0):
    """State matrix of the loop closed by negative feedback through ``gain``.

    Parameters
    ----------
    loop : tuple of ndarray
        ``(A, B, C, D)`` from :func:`loop_matrices`.
    gain : float

    Returns
    -------
    ndarray, shape ``(T, s, s)``
        ``A - B gain / (1 + gain D) C``.
    """
    A, B, C, D = loop
    return A - B @ (gain / (1 + gain * D)) @ C


def frequency_response(loop, omega, dt, index=None):
    """``L(exp(j omega dt))`` of each time.

    Parameters
    ----------
    loop : tuple of ndarray
        ``(A, B, C, D)`` from :func:`loop_matrices`.
    omega : ndarray, shape ``(F,)``
        Frequencies, rad/s.
    dt : float
    index : int, optional
        Only this time.

    Returns
    -------
    ndarray, complex, shape ``(T, F)`` (``(F,)`` with ``index``)
    """
    A, B, C, D = (m if index is None else m[index:index + 1] for m in loop)
    z = np.exp(1j * np.asarray(omega, float) * dt)
    n = A.shape[-1]
    out = np.empty((A.shape[0], z.size), complex)
    for k in range(A.shape[0]):
        x = np.linalg.solve(z[:, None, None] * np.eye(n) - A[k], np.broadcast_to(B[k], (z.size, n, 1)))
        out[k] = (C[k] @ x)[:, 0, 0] + D[k, 0, 0]
    return out[0] if index is not None else out


def margins(loop, dt):
    """Gain and phase margins of each time's loop, from all its crossings.

    Parameters
    ----------
    loop : tuple of ndarray
        ``(A, B, C, D)`` from :func:`loop_matrices`.
    dt : float

    Returns
    -------
    gm_db, pm_deg, gm_low_db, w_pm : ndarray, shape ``(T,)``
        Smallest upper gain margin (dB, inf if none), smallest phase margin
        (deg, inf if none), gain-reduction margin (dB, positive, inf if none)
        and the crossover of the smallest phase margin (rad/s, NaN if none).
    stable : ndarray of bool, shape ``(T,)``
        Every closed-loop pole inside the unit circle.
    """
    # the state-space response: the polynomial one in z loses accuracy with poles
    # clustered at z = 1 (0.01 s sampling)
    omega = np.geomspace(1e-3, 0.999 * np.pi / dt, OMEGA_POINTS)
    response = frequency_response(loop, omega, dt)
    T = response.shape[0]
    gm_db, pm_deg, gm_low_db, w_pm = np.full(T, np.inf), np.full(T, np.inf), np.full(T, np.inf), np.full(T, np.nan)
    for k in range(T):
        def at(w, k=k):
            return frequency_response(loop, np.atleast_1d(w), dt, index=k)[0]

        L = response[k]
        arg = np.angle(-L)
        cross = np.flatnonzero((np.diff(np.sign(arg)) != 0) & (np.abs(np.diff(arg)) < np.pi) & (L.real[:-1] <= 0))
        gm = np.array([1 / abs(at(brentq(lambda w: np.angle(-at(w)), omega[i], omega[i + 1]))) for i in cross])
        mag = np.abs(L) - 1
        wc = np.array([brentq(lambda w: abs(at(w)) - 1, omega[i], omega[i + 1])
                       for i in np.flatnonzero(np.diff(np.sign(mag)))])
        upper, lower = gm[gm > 1], gm[gm < 1]
        if upper.size:
            gm_db[k] = 20 * np.log10(upper.min())
        if lower.size:
            gm_low_db[k] = -20 * np.log10(lower.max())
        if wc.size:
            pm = np.array([np.remainder(np.angle(at(w), deg=True), 360.0) - 180.0 for w in wc])
            j = int(np.argmin(pm))
            pm_deg[k], w_pm[k] = pm[j], wc[j]
    stable = np.all(np.abs(np.linalg.eigvals(closed_loop_matrix(loop))) < 1, axis=1)
    return gm_db, pm_deg, gm_low_db, w_pm, stable
