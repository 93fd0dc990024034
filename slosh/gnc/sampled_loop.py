"""The sampled autopilot loop of :mod:`slosh.gnc.stability` as arrays, batched over flight times.

The same loop as :func:`slosh.gnc.stability.open_loop` (actuator, pitch plant and
``theta = q/s`` sampled by zero-order hold; gyro and bending low-passes, fixed
notches and ``Kd`` on ``q``; ``Kp + Ki dt z/(z - 1)`` on ``theta``; the computation
delay), built as state-space matrices with a leading axis over the design times
instead of one python-control object per time: the margins and the slosh damping
of a whole flight are then a few batched LAPACK calls (``expm``, ``schur``,
``eigvals``).

:func:`loop_matrices` builds ``L(z)`` broken at the actuator input,
:func:`frequency_response` evaluates it on the unit circle, and :func:`margins`
finds every gain and phase crossing on a dense grid, refined on the exact
response to 1e-12 of the frequency (python-control's ``stability_margins`` on an
``frd`` finds the same crossings by splines). The refinements zoom grids over all
brackets of all times at once, because one frequency of a factored loop is cheap
and one Python call per frequency is not.
"""

from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm, matrix_balance, schur
from threadpoolctl import ThreadpoolController

from slosh.gnc.autopilot import second_order_lowpass
from slosh.gnc.sections import RHO

__all__ = ["plant_matrices", "loop_matrices", "closed_loop_matrix", "Response", "frequency_response", "peak", "crossing",
           "margins", "OMEGA_POINTS"]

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


@dataclass(frozen=True)
class Response:
    """``L(exp(j omega dt))`` of each time, from the loop's balanced complex Schur form.

    Laub's method with the triangular Schur form in place of the Hessenberg one:
    each time is factored once, ``S^-1 A S = Z T Z^H``, and each frequency then
    costs back substitutions, ``O(s^2)`` instead of an ``O(s^3)`` solve, batched
    over times and frequencies.

    - Balanced first (``S``, SciPy's ``matrix_balance``): the canonical plant's
      entries span some 30 orders of magnitude, and the Schur form of the
      unbalanced matrix loses the small ones.
    - One step of iterative refinement, its residual from the balanced matrix
      itself: the integrators of ``theta`` and of the PID form a chain at
      ``z = 1``, whose Schur eigenvalues are only good to the square root of the
      rounding error, so near ``z = 1`` the plain triangular solve is good to
      about 1e-9. Refined, the response is as accurate as a pivoted LU solve of
      ``zI - A`` (within 8e-13 of 60-digit arithmetic on the default vehicle).

    Attributes
    ----------
    A : ndarray, shape ``(K, s, s)``
        ``S^-1 A S``.
    Z, T : ndarray, complex, shape ``(K, s, s)``
        Its Schur vectors and upper triangular form.
    b, c : ndarray, shape ``(K, s)``
        ``S^-1 B`` and ``C S``.
    d : ndarray, shape ``(K,)``
    dt : float
    """

    A: np.ndarray
    Z: np.ndarray
    T: np.ndarray
    b: np.ndarray
    c: np.ndarray
    d: np.ndarray
    dt: float

    @classmethod
    def of(cls, loop, dt):
        """Factor each time of a loop.

        Parameters
        ----------
        loop : tuple of ndarray
            ``(A, B, C, D)`` from :func:`loop_matrices`, ``K`` times.
        dt : float
            s.

        Returns
        -------
        Response
        """
        A, B, C, D = loop
        K, s = A.shape[0], A.shape[-1]
        balanced, b, c = np.empty((K, s, s)), np.empty((K, s)), np.empty((K, s))
        Z, T = np.empty((K, s, s), complex), np.empty((K, s, s), complex)
        for k in range(K):
            balanced[k], S = matrix_balance(A[k])
            T[k], Z[k] = schur(balanced[k], output="complex")
            b[k], c[k] = np.linalg.solve(S, B[k, :, 0]), C[k, 0] @ S
        return cls(balanced, Z, T, b, c, D[:, 0, 0].copy(), dt)

    def take(self, rows):
        """The response of some of the times.

        Parameters
        ----------
        rows : ndarray of int, shape ``(R,)``
            Indices of times, repeats allowed.

        Returns
        -------
        Response
            ``R`` times.
        """
        return Response(*(m[rows] for m in (self.A, self.Z, self.T, self.b, self.c, self.d)), self.dt)

    def _solve(self, z, rhs):
        """``(z I - A)^-1 rhs`` through the Schur form, rows ``(K, F, s)``."""
        y = rhs @ self.Z.conj()  # Z^H rhs, as rows
        x = np.empty(y.shape, complex)
        for i in range(y.shape[-1] - 1, -1, -1):  # (z I - T) x = y, from the last row up
            x[..., i] = (y[..., i] + (x[..., i + 1:] @ self.T[:, i, i + 1:, None])[..., 0]) / (z - self.T[:, i, i, None])
        return x @ np.swapaxes(self.Z, 1, 2)

    def __call__(self, omega):
        """The response at some frequencies.

        Parameters
        ----------
        omega : ndarray, shape ``(F,)`` or ``(K, F)``
            rad/s: the same for every time, or a row per time.

        Returns
        -------
        ndarray, complex, shape ``(K, F)``
        """
        K, s = self.b.shape
        z = np.broadcast_to(np.exp(1j * np.asarray(omega, float) * self.dt), (K, np.shape(omega)[-1]))
        b = np.broadcast_to(self.b[:, None, :], z.shape + (s,))
        x = self._solve(z, b)
        x += self._solve(z, b - z[..., None] * x + x @ np.swapaxes(self.A, 1, 2))
        return (x @ self.c[:, :, None])[..., 0] + self.d[:, None]


def frequency_response(loop, omega, dt, index=None):
    """``L(exp(j omega dt))`` of each time (:class:`Response`).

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
    if index is not None:
        return Response.of(tuple(m[index:index + 1] for m in loop), dt)(omega)[0]
    return Response.of(loop, dt)(omega)


# each round of the refinements below evaluates this many points across its bracket
_ZOOM = 33


def peak(response, lo, hi, rtol=1e-10):
    """The largest ``|L|`` of each row in its bracket, by zooming grids.

    Each round evaluates :data:`_ZOOM` points across the bracket and keeps the
    two intervals around the largest, until the bracket is ``rtol`` of its upper
    end: a bracket around a single resonance peak.

    Parameters
    ----------
    response : Response
        ``R`` rows, one per bracket.
    lo, hi : ndarray, shape ``(R,)``
        Brackets, rad/s.
    rtol : float
        The bracket's final width over its upper end.

    Returns
    -------
    w : ndarray, shape ``(R,)``
        Where the largest value evaluated is, rad/s.
    value : ndarray, complex, shape ``(R,)``
        ``L`` there.
    """
    rows = np.arange(lo.size)
    w, value = lo.copy(), np.zeros(lo.size, complex)
    while np.any(hi - lo > rtol * hi):
        grid = np.linspace(lo, hi, _ZOOM, axis=1)
        L = response(grid)
        i = np.abs(L).argmax(axis=1)
        better = np.abs(L[rows, i]) > np.abs(value)
        w, value = np.where(better, grid[rows, i], w), np.where(better, L[rows, i], value)
        lo, hi = grid[rows, np.maximum(i - 1, 0)], grid[rows, np.minimum(i + 1, _ZOOM - 1)]
    return w, value


def crossing(response, lo, hi, g, jump=np.inf, rtol=1e-12):
    """A root of ``g(L)`` in each row's bracket, where ``g`` changes sign, by zooming grids.

    Each round evaluates :data:`_ZOOM` points across the bracket and keeps the
    first interval where ``g`` changes sign by less than ``jump`` (a phase that
    wraps by 2 pi is not a root), until the bracket is ``rtol`` of its upper end.

    Parameters
    ----------
    response : Response
        ``R`` rows, one per bracket.
    lo, hi : ndarray, shape ``(R,)``
        Brackets, rad/s.
    g : callable
        ``(R, F)`` complex to real.
    jump : float
        The largest change of ``g`` between two points that counts as a root.
    rtol : float
        The bracket's final width over its upper end.

    Returns
    -------
    ndarray, shape ``(R,)``
        rad/s.
    """
    rows = np.arange(lo.size)
    while np.any(hi - lo > rtol * hi):
        grid = np.linspace(lo, hi, _ZOOM, axis=1)
        v = g(response(grid))
        change = (np.sign(v[:, 1:]) != np.sign(v[:, :-1])) & (np.abs(np.diff(v, axis=1)) < jump)
        i = np.where(change.any(axis=1), change.argmax(axis=1), 0)
        lo, hi = grid[rows, i], grid[rows, i + 1]
    return (lo + hi) / 2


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
    response = Response.of(loop, dt)
    L = response(omega)
    T = L.shape[0]
    arg = np.angle(-L)
    kp, ip = np.nonzero((np.diff(np.sign(arg), axis=1) != 0) & (np.abs(np.diff(arg, axis=1)) < np.pi)
                        & (L.real[:, :-1] <= 0))
    at = response.take(kp)
    w_gm = crossing(at, omega[ip], omega[ip + 1], lambda x: np.angle(-x), jump=np.pi)
    gm = 1 / np.abs(at(w_gm[:, None])[:, 0])
    kg, ig = np.nonzero(np.diff(np.sign(np.abs(L) - 1), axis=1))
    at = response.take(kg)
    wc = crossing(at, omega[ig], omega[ig + 1], lambda x: np.abs(x) - 1)
    pm = np.remainder(np.angle(at(wc[:, None])[:, 0], deg=True), 360.0) - 180.0
    gm_db, pm_deg, gm_low_db, w_pm = np.full(T, np.inf), np.full(T, np.inf), np.full(T, np.inf), np.full(T, np.nan)
    up, low = gm > 1, gm < 1
    np.minimum.at(gm_db, kp[up], 20 * np.log10(gm[up]))
    np.minimum.at(gm_low_db, kp[low], -20 * np.log10(gm[low]))
    if kg.size:
        order = np.lexsort((pm, kg))
        first = order[np.r_[True, np.diff(kg[order]) != 0]]  # each time's smallest phase margin
        pm_deg[kg[first]], w_pm[kg[first]] = pm[first], wc[first]
    stable = np.all(np.abs(np.linalg.eigvals(closed_loop_matrix(loop))) < 1, axis=1)
    return gm_db, pm_deg, gm_low_db, w_pm, stable
