"""Adaptive notch filter for slosh modes: the paper's (11)-(16).

The notch (11) with ``a = 1`` is

    H(z) = (1 + 2 K0 z^-1 + z^-2) / (1 + K0 (1 + rho) z^-1 + rho z^-2),

with zeros on the unit circle at ``omega_n T_s`` for ``K0 = -cos(omega_n T_s)``.
Its denominator is that of the second-order lattice all-pass ``A(z)`` with lattice
coefficients ``(K0, rho)``, and ``H = (1 + A) / (1 + rho)``: the filter is stable
exactly while ``|K0| < 1`` and ``0 < rho < 1``, its -3 dB width ``B`` (rad/sample)
obeys ``tan(B / 2) = (1 - rho) / (1 + rho)``, and its gain away from the notch is
``2 / (1 + rho)`` (1.01 for the default ``rho``), as the paper's form implies.

The estimator (12)-(16) minimises the forgetting-weighted equation error
``sum lam^(n-k) (A(k) K0 + B(k))^2`` with ``x = u / D(z)``, ``A = 2 x(n-1)``,
``B = x(n) + x(n-2) - y_m(n)``, recursively: ``N = lam N + A B``,
``D = lam D + A^2``, ``K0 = -N / D``.

Additions to the paper, all documented in ``docs/notch.md``:

* **Band clamp.** ``K0`` is clamped to the band ``[f_min, f_max]`` so the notch
  stays stable whatever the data.
* **Non-finite input.** A sample whose input or resulting state is not finite is
  rejected: the state is held, the last good output is repeated and a counter
  counts it.
* **Freeze rule.** The estimate is updated only while ``D(n) > freeze_ratio *
  D_peak(n)``, where ``D_peak`` is a running peak of ``D`` that forgets with time
  constant ``peak_time``. When the slosh has been notched away (or the input is
  zero) ``D`` decays by ``lam`` per step, falls below the threshold and the
  estimate holds instead of following noise or round-off.
* **Decimated estimator** (``decimate = M > 1``; default 2). At 100 Hz a
  sub-hertz slosh puts ``K0`` within 1e-3 of -1, where ``dw/dK0 = 1/(T_s sin w T_s)``
  is large. The estimator then runs every ``M``-th sample on ``u`` and ``y_m``
  passed through the same 4th-order Butterworth band-pass ``[f_min, f_max]``
  (also the anti-alias filter), with its own ``(rho_est, lam_est)`` chosen to
  keep the notch width in hertz and the memory in seconds. The notch still
  filters every sample, with ``K0 = -cos(w T_s)`` recomputed from the estimated
  frequency. ``decimate = 1`` is the paper's plain form, the estimator sharing
  the notch's own ``x``. ``benchmarks/notch_estimator.py`` measures both: they
  tie on tones in white noise, but the band-pass keeps the estimate unbiased
  when the reference model is wrong (-0.2 % against -3.8 % for a 10 % gain
  error) or a bending mode is present, and ``M = 2`` measured best.

The one-sample update :func:`notch_update` is a pure function of (state, u, y_m,
settings) written with a small operation namespace, so the same code runs on numpy
values (:data:`NUMPY_OPS`, also element-wise on arrays) and on ``casadi.SX``
(:data:`CASADI_OPS`); :func:`notch_function` wraps it into a ``casadi.Function``.
"""

import math
from dataclasses import dataclass
from types import SimpleNamespace

import casadi as ca
import numpy as np
from scipy import signal

__all__ = [
    "NotchSettings",
    "notch_settings",
    "state_names",
    "initial_state",
    "notch_update",
    "notch_function",
    "NUMPY_OPS",
    "CASADI_OPS",
    "AdaptiveNotch",
    "NotchBank",
    "FixedNotch",
]

NUMPY_OPS = SimpleNamespace(
    where=np.where,
    fmin=np.fmin,
    fmax=np.fmax,
    cos=np.cos,
    acos=np.arccos,
    # |x| < inf is False for nan and +-inf; the same test works on SX below.
    isfinite=lambda x: np.abs(x) < np.inf,
    stack=lambda items: np.array(items, dtype=float),
)
"""Operations for numpy floats or arrays (element-wise over a batch of filters)."""

CASADI_OPS = SimpleNamespace(
    where=ca.if_else,
    fmin=ca.fmin,
    fmax=ca.fmax,
    cos=ca.cos,
    acos=ca.acos,
    # SX simplifies x - x to 0 and x == x to 1, so test against inf instead.
    isfinite=lambda x: ca.fabs(x) < ca.inf,
    stack=lambda items: ca.vertcat(*items),
)
"""Operations for ``casadi.SX``/``MX``: ``if_else`` drops the unselected branch's NaN."""

_TINY = 1e-300  # guards -N/D when D == 0; the freeze rule discards that value anyway


@dataclass(frozen=True)
class NotchSettings:
    """Constant settings of one adaptive notch; build with :func:`notch_settings`.

    Attributes
    ----------
    dt : float
        Sample time of the notch, s.
    rho, lam : float
        Notch width parameter and forgetting factor at the full rate.
    f_min, f_max : float
        Frequency band the estimate is clamped to, Hz.
    decimate : int
        Estimator runs every ``decimate``-th sample (1: the paper's plain form).
    rho_est, lam_est : float
        Width and forgetting factor of the estimator at its own rate.
    k_min, k_max : float
        ``-cos(2 pi f T)`` at ``f_min`` and ``f_max`` with ``T = decimate * dt``.
    peak_decay : float
        Per-estimator-step decay of the running peak ``D_peak``.
    freeze_ratio : float
        The estimate adapts only while ``D > freeze_ratio * D_peak``.
    sos : tuple of tuple of float
        Band-pass prefilter sections ``(b0, b1, b2, a1, a2)`` (empty when plain).
    """

    dt: float
    rho: float
    lam: float
    f_min: float
    f_max: float
    decimate: int
    rho_est: float
    lam_est: float
    k_min: float
    k_max: float
    peak_decay: float
    freeze_ratio: float
    sos: tuple


def notch_settings(dt, rho=0.98, lam=0.995, f_min=0.1, f_max=3.0, decimate=2,
                   freeze_ratio=0.05, peak_time=30.0, prefilter_order=2):
    """Validate the options and derive the constant settings.

    Parameters
    ----------
    dt : float
        Sample time, s.
    rho : float
        Notch width parameter in (0, 1); 0.98 gives a -3 dB width of 0.32 Hz at
        100 Hz.
    lam : float
        Forgetting factor in (0, 1] at the full rate; 0.995 remembers about
        ``dt / (1 - lam)`` = 2 s at 100 Hz.
    f_min, f_max : float
        Band of the estimate, Hz; the defaults span first-mode slosh of launch
        vehicles. With decimation, ``f_max`` must stay below 0.4 times the
        estimator's sampling rate so that the anti-alias band-pass has room.
    decimate : int
        Estimator decimation factor; 1 is the paper's plain estimator.
    freeze_ratio : float
        Adaptation stops while ``D < freeze_ratio * D_peak``.
    peak_time : float
        Forgetting time constant of the running peak ``D_peak``, s.
    prefilter_order : int
        Butterworth order of the band-pass prefilter (the band-pass has twice
        that order). In closed loop the model-reference error holds the rigid
        loop's noise response and gust mismatch just below the slosh band; a
        steeper prefilter (4) keeps them from pulling the estimate to ``f_min``.

    Returns
    -------
    NotchSettings
    """
    decimate = int(decimate)
    if not (dt > 0 and 0 < rho < 1 and 0 < lam <= 1 and decimate >= 1):
        raise ValueError("need dt > 0, 0 < rho < 1, 0 < lam <= 1, decimate >= 1")
    t_est = decimate * dt
    f_top = (0.5 if decimate == 1 else 0.4) / t_est
    if not 0 < f_min < f_max < f_top:
        raise ValueError(f"need 0 < f_min < f_max < {f_top:g} Hz")
    if not (0 <= freeze_ratio < 1 and peak_time > 0):
        raise ValueError("need 0 <= freeze_ratio < 1 and peak_time > 0")
    # Same -3 dB width in hertz at the estimator rate: tan(B/2) = (1-rho)/(1+rho).
    half_width = math.atan((1 - rho) / (1 + rho)) * decimate
    if half_width >= math.pi / 4:
        raise ValueError("notch too wide for this decimation; raise rho")
    t = math.tan(half_width)
    rho_est = (1 - t) / (1 + t)
    sos = ()
    if decimate > 1:
        sections = signal.butter(int(prefilter_order), [f_min, f_max], btype="bandpass", fs=1 / dt,
                                 output="sos")
        sos = tuple(tuple(float(c) for c in (s[0], s[1], s[2], s[4], s[5]))
                    for s in sections)
    return NotchSettings(
        dt=float(dt), rho=float(rho), lam=float(lam), f_min=float(f_min),
        f_max=float(f_max), decimate=decimate, rho_est=rho_est,
        lam_est=float(lam) ** decimate,
        k_min=-math.cos(2 * math.pi * f_min * t_est),
        k_max=-math.cos(2 * math.pi * f_max * t_est),
        peak_decay=math.exp(-t_est / peak_time), freeze_ratio=float(freeze_ratio),
        sos=sos)


def state_names(settings):
    """Names of the state vector's entries, in order.

    ``x1, x2`` are the notch's ``x(n-1), x(n-2)``; ``k0`` its coefficient; ``y``
    the last good output; ``n, d, d_peak`` the estimator's sums; ``rejected`` the
    count of rejected samples and ``last_rejected`` 1 if the latest one was. With
    decimation also ``kd`` (estimator's ``K0`` at its rate), ``xd1, xd2`` (its
    ``x``), ``phase`` (samples since its last update) and the prefilter states
    ``pu<i>a, pu<i>b`` (of ``u``) and ``pm<i>a, pm<i>b`` (of ``y_m``) per section.
    """
    names = ["x1", "x2", "k0", "y", "n", "d", "d_peak", "rejected", "last_rejected"]
    if settings.decimate > 1:
        names += ["kd", "xd1", "xd2", "phase"]
        for sig in ("pu", "pm"):
            for i in range(len(settings.sos)):
                names += [f"{sig}{i}a", f"{sig}{i}b"]
    return tuple(names)


def initial_state(settings, f_init):
    """State vector at rest with the estimate at ``f_init`` Hz (inside the band)."""
    if not settings.f_min <= f_init <= settings.f_max:
        raise ValueError(f"f_init={f_init} outside [{settings.f_min}, {settings.f_max}]")
    s = dict.fromkeys(state_names(settings), 0.0)
    s["k0"] = -math.cos(2 * math.pi * f_init * settings.dt)
    if settings.decimate > 1:
        s["kd"] = -math.cos(2 * math.pi * f_init * settings.dt * settings.decimate)
    return np.array(list(s.values()))


def _biquads(sos, v, z, ops):
    """Transposed direct form II cascade; returns output and new section states."""
    new = []
    for i, (b0, b1, b2, a1, a2) in enumerate(sos):
        za, zb = z[2 * i], z[2 * i + 1]
        out = b0 * v + za
        new += [b1 * v - a1 * out + zb, b2 * v - a2 * out]
        v = out
    return v, new


def _estimate(k, x, x1, x2, y_m, n, d, d_peak, lam, settings, ops):
    """One step of (13)-(16) on ``x = u / D(z)``, with the band clamp and freeze rule.

    Returns the new ``(k, n, d, d_peak)``.
    """
    a = 2 * x1
    b = x + x2 - y_m
    n = lam * n + a * b
    d = lam * d + a * a
    d_peak = ops.fmax(settings.peak_decay * d_peak, d)
    k_new = ops.fmin(ops.fmax(-n / ops.fmax(d, _TINY), settings.k_min), settings.k_max)
    # d == d_peak == 0 fails the strict test, so zero input never adapts.
    k = ops.where(d > settings.freeze_ratio * d_peak, k_new, k)
    return k, n, d, d_peak


def notch_update(state, u, y_m, settings, ops=NUMPY_OPS):
    """Advance one adaptive notch by one sample.

    Parameters
    ----------
    state : sequence
        State vector laid out as :func:`state_names` (numpy array, optionally with
        a trailing batch axis, or a ``casadi.SX`` column).
    u : float or array or casadi.SX
        Measured pitch rate, rad/s.
    y_m : float or array or casadi.SX
        Reference-model pitch rate, rad/s.
    settings : NotchSettings
        Constant settings.
    ops : SimpleNamespace
        :data:`NUMPY_OPS` or :data:`CASADI_OPS`.

    Returns
    -------
    new_state : same kind as ``state``
    y : notch output, rad/s; the last good output if the sample was rejected.
    """
    s = settings
    old = [state[i] for i in range(len(state_names(s)))]
    x1, x2, k0, y_old, n, d, d_peak, rejected, _ = old[:9]
    x = u - k0 * (1 + s.rho) * x1 - s.rho * x2  # (12)
    y = x + 2 * k0 * x1 + x2  # (13)
    if s.decimate == 1:
        k0_new, n, d, d_peak = _estimate(k0, x, x1, x2, y_m, n, d, d_peak, s.lam, s, ops)
        est = []
    else:
        kd, xd1, xd2, phase = old[9:13]
        m = 2 * len(s.sos)
        pu, zu = _biquads(s.sos, u, old[13:13 + m], ops)
        pm, zm = _biquads(s.sos, y_m, old[13 + m:13 + 2 * m], ops)
        xd = pu - kd * (1 + s.rho_est) * xd1 - s.rho_est * xd2
        kd_c, n_c, d_c, dp_c = _estimate(kd, xd, xd1, xd2, pm, n, d, d_peak,
                                         s.lam_est, s, ops)
        run = phase >= s.decimate - 1
        # Same frequency at the full rate: w T_s = acos(-kd) / M.
        k0_c = -ops.cos(ops.acos(-kd_c) / s.decimate)
        # One where() over stacked values: cheap on numpy scalars and on SX alike.
        picked = ops.where(run, ops.stack([k0_c, n_c, d_c, dp_c, kd_c, xd, xd1, 0 * phase]),
                           ops.stack([k0, n, d, d_peak, kd, xd1, xd2, phase + 1]))
        k0_new, n, d, d_peak, kd, xd1, xd2, phase = (picked[i] for i in range(8))
        est = [kd, xd1, xd2, phase] + zu + zm
    cand = [x, x1, k0_new, y, n, d, d_peak] + est
    # A sum is finite iff every term is (or it overflows, which deserves rejection too).
    ok = ops.isfinite(u + y_m + sum(cand))
    # Accepted: the candidate; rejected: the old state with the counter advanced.
    new = ops.where(ok, ops.stack(cand[:7] + [rejected, 0 * rejected] + cand[7:]),
                    ops.stack(old[:7] + [rejected + 1, 0 * rejected + 1] + old[9:]))
    return new, new[3]


def notch_function(settings, name="adaptive_notch"):
    """The one-sample update as ``casadi.Function(name, [state, u, y_m], [state, y])``."""
    state = ca.SX.sym("state", len(state_names(settings)))
    u = ca.SX.sym("u")
    y_m = ca.SX.sym("y_m")
    new, y = notch_update(state, u, y_m, settings, CASADI_OPS)
    return ca.Function(name, [state, u, y_m], [new, y], ["state", "u", "y_m"],
                       ["state_next", "y"])


class AdaptiveNotch:
    """The paper's adaptive notch: filter (11) tuned by the estimator (12)-(16).

    Parameters
    ----------
    dt : float
        Sample time, s.
    f_init : float
        Initial frequency estimate, Hz (e.g. the lift-off slosh frequency).
    **options
        ``rho``, ``lam``, ``f_min``, ``f_max``, ``decimate``, ``freeze_ratio``,
        ``peak_time``; see :func:`notch_settings` for their meaning and defaults.

    Attributes
    ----------
    settings : NotchSettings
    state : numpy.ndarray
        State vector, laid out as :func:`state_names`.

    Examples
    --------
    >>> f = AdaptiveNotch(dt=0.01, f_init=0.5)
    >>> y = f.step(0.0, 0.0)
    >>> round(f.frequency, 12)
    0.5
    """

    def __init__(self, dt, f_init, **options):
        self.settings = notch_settings(dt, **options)
        self.state = initial_state(self.settings, f_init)
        self._index = {k: i for i, k in enumerate(state_names(self.settings))}

    def step(self, u, y_m=0.0):
        """Filter one sample of ``u`` (measured rate) against ``y_m`` (reference rate).

        Returns the notch output as a float.
        """
        with np.errstate(invalid="ignore", over="ignore"):
            self.state, y = notch_update(self.state, u, y_m, self.settings)
        return float(y)

    def _get(self, name):
        return float(self.state[self._index[name]])

    @property
    def k0(self):
        """Current full-rate notch coefficient ``K0``."""
        return self._get("k0")

    @property
    def frequency(self):
        """Current frequency estimate, Hz."""
        s = self.settings
        if s.decimate == 1:
            return math.acos(-self.k0) / (2 * math.pi * s.dt)
        return math.acos(-self._get("kd")) / (2 * math.pi * s.dt * s.decimate)

    @property
    def rejected(self):
        """Number of samples rejected as non-finite so far."""
        return int(self._get("rejected"))

    @property
    def last_rejected(self):
        """Whether the latest sample was rejected."""
        return bool(self._get("last_rejected"))


class FixedNotch:
    """Notch (11) at a fixed frequency, e.g. the lift-off slosh frequency.

    Parameters
    ----------
    dt : float
        Sample time, s.
    f : float
        Notch frequency, Hz, in (0, 1 / (2 dt)).
    rho : float
        Width parameter in (0, 1), as for :class:`AdaptiveNotch`.
    """

    def __init__(self, dt, f, rho=0.98):
        if not (0 < f < 0.5 / dt and 0 < rho < 1):
            raise ValueError("need 0 < f < 1 / (2 dt) and 0 < rho < 1")
        self.dt, self.rho, self.frequency = float(dt), float(rho), float(f)
        self.k0 = -math.cos(2 * math.pi * f * dt)
        self._x1 = self._x2 = self._y = 0.0
        self.rejected = 0
        self.last_rejected = False

    def coefficients(self):
        """Numerator and denominator of (11) in powers of ``z^-1``."""
        return ([1.0, 2 * self.k0, 1.0], [1.0, self.k0 * (1 + self.rho), self.rho])

    def step(self, u, y_m=None):
        """Filter one sample; ``y_m`` is accepted and ignored, for interchangeability.

        A non-finite sample is rejected: the state is held and the last good
        output returned.
        """
        x = u - self.k0 * (1 + self.rho) * self._x1 - self.rho * self._x2
        y = x + 2 * self.k0 * self._x1 + self._x2
        self.last_rejected = not math.isfinite(y)
        if self.last_rejected:
            self.rejected += 1
        else:
            self._x1, self._x2, self._y = x, self._x1, y
        return self._y


class NotchBank:
    """Notches in series, one per slosh mode (the paper's "one or more filters").

    Each stage filters the previous stage's output and every adaptive stage is
    tuned against the same reference ``y_m``. Give the stages disjoint bands
    (``f_min``, ``f_max``), or they all lock onto the strongest mode.

    Parameters
    ----------
    notches : sequence of AdaptiveNotch or FixedNotch
    """

    def __init__(self, notches):
        self.notches = tuple(notches)

    def step(self, u, y_m=0.0):
        """Filter one sample through every stage; returns the last stage's output."""
        for f in self.notches:
            u = f.step(u, y_m)
        return u

    @property
    def frequency(self):
        """Current frequency of each stage, Hz."""
        return tuple(f.frequency for f in self.notches)
