"""Adaptive notch filter for slosh modes: the paper's (11)-(16), and the biquad sections.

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
* **Input saturation.** ``u`` and ``y_m`` are clipped to ``+-input_limit`` before
  anything else, so no finite sample can overflow the sums: one outlier weighs
  at most as much as a sample at the limit, and is forgotten with ``lam``.
* **Non-finite input.** A sample whose input or resulting state is not finite is
  rejected: the state is held, the last good output is repeated and a counter
  counts it.
* **Signal-to-noise gate** (``snr_min > 0``). ``P_u`` and ``P_y``, the
  forgetting-weighted powers of the reference error ``u - y_m`` in the band
  before and after the estimator's own notch, measure how much of what the
  reference does not explain the notch holds: ``snr = (P_u - P_y) / P_y``. ``K0`` adapts only while ``snr > snr_min``: a
  slosh tone above the band's noise floor. Scale-free, so no vehicle number.
* **Relaxation to a prior** (``relax_time``). While the gate is closed the
  estimate relaxes toward a prior frequency (the schedule's slosh frequency in
  closed loop, :mod:`slosh.gnc.prior`) with that time constant, instead of
  freezing or drifting, and moves with the prior as it moves (the prior's
  change since the estimator's last update is added, a prediction from the
  schedule): a held estimate on the prior stays on it however fast the
  tanks drain, instead of lagging it by the prior's rate times ``relax_time``.
* **Decimated estimator** (``decimate = M > 1``; default 2). At 100 Hz a
  sub-hertz slosh puts ``K0`` within 1e-3 of -1, where ``dw/dK0 = 1/(T_s sin w T_s)``
  is large. The estimator then runs every ``M``-th sample on ``u`` and ``y_m``
  passed through the same Butterworth band-pass ``[f_min, f_max]``
  (also the anti-alias filter), with its own ``(rho_est, lam_est)`` chosen to
  keep the notch width in hertz and the memory in seconds. The notch still
  filters every sample, with ``K0 = -cos(offset w T_s)`` recomputed from the
  estimated frequency ``w`` and its own width ``notch_rho``: ``offset`` (1 by
  default) places the applied notch relative to the estimate
  (:mod:`slosh.gnc.placement` designs both), and 0 applies no filter.
  ``decimate = 1`` is the paper's plain form, the estimator sharing
  the notch's own ``x``.

The one-sample update :func:`notch_update` is a pure function of (state, u, y_m,
settings) written with a small operation namespace, so the same code runs on numpy
values (:data:`NUMPY_OPS`, also element-wise on arrays) and on ``casadi.SX``
(:data:`CASADI_OPS`); :func:`notch_function` wraps it into a ``casadi.Function``.
:func:`biquads` is the one second-order-section cascade of the project: the rate
filters of :mod:`slosh.gnc.autopilot`, the estimator's prefilter and the fixed
notch (:func:`notch_section`) all run through it.
"""

import math
import numbers
from dataclasses import dataclass
from types import SimpleNamespace

import casadi as ca
import numpy as np
from scipy import signal

from slosh.errors import InputError

__all__ = [
    "NotchSettings",
    "notch_settings",
    "state_names",
    "initial_state",
    "gate_open",
    "notch_update",
    "notch_frequencies",
    "notch_function",
    "notch_section",
    "tracking_notch",
    "notch_width",
    "biquads",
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

_TINY = 1e-300  # guards -N/D when D == 0; the gate discards that value anyway


def biquads(sections, v, z):
    """Run ``v`` through second-order sections in transposed direct form II.

    Parameters
    ----------
    sections : sequence of (b0, b1, b2, a1, a2)
        Coefficients of each section, ``a0 = 1``, in series.
    v : float or array or casadi.SX
        Input sample (arrays: element-wise over a batch).
    z : sequence, length ``2 * len(sections)``
        Section states ``(z1, z2)`` in order.

    Returns
    -------
    out : same kind as ``v``
        Output sample.
    new : list, length ``2 * len(sections)``
        New section states.
    """
    new = []
    for i, (b0, b1, b2, a1, a2) in enumerate(sections):
        za, zb = z[2 * i], z[2 * i + 1]
        out = b0 * v + za
        new += [b1 * v - a1 * out + zb, b2 * v - a2 * out]
        v = out
    return v, new


def notch_width(rho, dt):
    """-3 dB width of the notch (11), Hz: ``tan(pi B dt) = (1 - rho) / (1 + rho)``.

    Parameters
    ----------
    rho : float
        Width parameter in (0, 1).
    dt : float
        Sample time, s.

    Returns
    -------
    float
    """
    return math.atan((1 - rho) / (1 + rho)) / (math.pi * dt)


def tracking_notch(state, u, k0, rho):
    """One sample of the notch (11) in the paper's form (12)-(13), with this sample's coefficients.

    The state is the internal signal ``x = u / D(z)`` of the last two samples,
    so coefficients that change from sample to sample (a notch that follows an
    estimate) act on a settled state.

    Parameters
    ----------
    state : sequence, length 2
        ``(x(n-1), x(n-2))``.
    u : float or array or casadi.SX
        Input sample.
    k0, rho : same kind as ``u``, or float
        ``-cos(omega_n T_s)`` and the width parameter in (0, 1).

    Returns
    -------
    new_state : list, length 2
    y : same kind as ``u``
    """
    x1, x2 = state[0], state[1]
    x = u - k0 * (1 + rho) * x1 - rho * x2  # (12)
    return [x, x1], x + 2 * k0 * x1 + x2  # (13)


def notch_section(k0, rho):
    """The notch (11) as one section ``(b0, b1, b2, a1, a2)`` for :func:`biquads`.

    Parameters
    ----------
    k0 : float
        ``-cos(omega_n T_s)``.
    rho : float
        Width parameter in (0, 1).

    Returns
    -------
    tuple of float, length 5
    """
    return (1.0, 2 * k0, 1.0, k0 * (1 + rho), rho)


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
    snr_min : float
        The estimate adapts only while ``(P_u - P_y) / P_y > snr_min`` (0: always).
    relax : float
        Per-estimator-step pull toward the prior while the gate is closed (0: hold).
    prior_range : float
        The estimate is kept within this relative distance of the prior (0: the
        band alone).
    offset : float
        Applied notch frequency over the estimate (0: no filter applied).
    notch_rho : float
        Width parameter of the applied notch (``rho`` with the plain estimator).
    input_limit : float
        ``u`` and ``y_m`` are clipped to this magnitude, rad/s.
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
    snr_min: float
    relax: float
    prior_range: float
    offset: float
    notch_rho: float
    input_limit: float
    sos: tuple


def _number(source, field, value, rule, ok):
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value) or not ok(value):
        raise InputError(source, field, value, rule)
    return float(value)


def _integer(source, field, value, low):
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < low:
        raise InputError(source, field, value, f"must be an integer >= {low}")
    return int(value)


def notch_settings(dt, rho=0.98, lam=0.995, f_min=0.1, f_max=3.0, decimate=2, prefilter_order=2,
                   snr_min=0.0, relax_time=None, prior_range=0.0, offset=1.0, notch_rho=None, est_width=None,
                   input_limit=10.0, source="notch_settings"):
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
    prefilter_order : int
        Butterworth order (>= 1) of the band-pass prefilter (the band-pass has twice
        that order).
    snr_min : float
        Signal-to-noise gate of the adaptation, >= 0 (0: the paper's, always adapt).
    relax_time : float, optional
        Time constant of the relaxation toward the prior while the gate is
        closed, s; None holds the estimate.
    prior_range : float
        Keep the estimate within ``prior * (1 -+ prior_range)``, in [0, 1) (0:
        within the band alone); needs ``relax_time`` (the prior is fed then).
        The closed loop uses the estimate error its notch placement is
        verified for, so that no estimate leaves the verified range.
    offset : float
        Applied notch frequency over the estimate, in [0, 1.5]; 0 applies no
        filter. Must be 1 for the plain estimator, which shares the notch.
    notch_rho : float, optional
        Width parameter of the applied notch, in (0, 1); default ``rho``. With
        the plain estimator it must equal ``rho``. The estimator keeps the
        width of ``rho``.
    est_width : float, optional
        -3 dB width of the estimator's notch, Hz (decimated form only); default
        the width ``rho`` gives. A band narrower than the notch leaves the SNR
        gate nothing to compare: the closed loop uses a quarter of the band.
    input_limit : float
        Clip level of ``u`` and ``y_m``, rad/s (> 0).
    source : str
        Named first in error messages (the scenario file, or the caller).

    Returns
    -------
    NotchSettings

    Raises
    ------
    slosh.errors.InputError
        One line, ``source: notch.FIELD = VALUE: RULE``.
    """
    num = lambda field, value, rule, ok: _number(source, f"notch.{field}", value, rule, ok)  # noqa: E731
    dt = num("dt", dt, "must be > 0 s", lambda v: v > 0)
    rho = num("rho", rho, "must be in (0, 1)", lambda v: 0 < v < 1)
    lam = num("lam", lam, "must be in (0, 1]", lambda v: 0 < v <= 1)
    decimate = _integer(source, "notch.decimate", decimate, 1)
    order = _integer(source, "notch.prefilter_order", prefilter_order, 1)
    t_est = decimate * dt
    f_top = (0.5 if decimate == 1 else 0.4) / t_est
    f_min = num("f_min", f_min, f"must be in (0, {f_top:g}) Hz", lambda v: 0 < v < f_top)
    f_max = num("f_max", f_max, f"must be in (f_min = {f_min:g}, {f_top:g}) Hz"
                + (" (0.4 of the estimator's rate)" if decimate > 1 else " (Nyquist)"),
                lambda v: f_min < v < f_top)
    snr_min = num("snr_min", snr_min, "must be >= 0", lambda v: v >= 0)
    relax = 0.0
    if relax_time is not None:
        relax = 1 - math.exp(-t_est / num("relax_time", relax_time, "must be > 0 s", lambda v: v > 0))
    prior_range = num("prior_range", prior_range, "must be in [0, 1)", lambda v: 0 <= v < 1)
    if prior_range > 0 and relax_time is None:
        raise InputError(source, "notch.prior_range", prior_range, "needs relax_time (the prior is fed then)")
    offset = num("offset", offset, "must be in [0, 1.5]", lambda v: 0 <= v <= 1.5)
    if decimate == 1 and offset != 1:
        raise InputError(source, "notch.offset", offset, "must be 1 with decimate = 1 (the estimator is the notch)")
    if offset * f_max >= 0.5 / dt:
        raise InputError(source, "notch.offset", offset, f"offset * f_max must be below Nyquist ({0.5 / dt:g} Hz)")
    notch_rho = rho if notch_rho is None else num("notch_rho", notch_rho, "must be in (0, 1)", lambda v: 0 < v < 1)
    if decimate == 1 and notch_rho != rho:
        raise InputError(source, "notch.notch_rho", notch_rho,
                         "must equal rho with decimate = 1 (the estimator is the notch)")
    input_limit = num("input_limit", input_limit, "must be > 0 rad/s", lambda v: v > 0)
    # Same -3 dB width in hertz at the estimator rate: tan(B/2) = (1-rho)/(1+rho).
    half_width = math.atan((1 - rho) / (1 + rho)) * decimate
    if est_width is not None:
        if decimate == 1:
            raise InputError(source, "notch.est_width", est_width, "needs decimate > 1 (the estimator is the notch)")
        est_width = num("est_width", est_width, "must be > 0 Hz", lambda v: v > 0)
        half_width = math.pi * est_width * t_est
    if half_width >= math.pi / 4:
        raise InputError(source, "notch.rho", rho, f"too wide for decimate = {decimate}; raise rho")
    t = math.tan(half_width)
    rho_est = (1 - t) / (1 + t)
    sos = ()
    if decimate > 1:
        sections = signal.butter(order, [f_min, f_max], btype="bandpass", fs=1 / dt, output="sos")
        sos = tuple(tuple(float(c) for c in (s[0], s[1], s[2], s[4], s[5])) for s in sections)
    return NotchSettings(
        dt=dt, rho=rho, lam=lam, f_min=f_min, f_max=f_max, decimate=decimate, rho_est=rho_est,
        lam_est=lam ** decimate,
        k_min=-math.cos(2 * math.pi * f_min * t_est),
        k_max=-math.cos(2 * math.pi * f_max * t_est),
        snr_min=snr_min, relax=relax, prior_range=prior_range, offset=offset, notch_rho=notch_rho,
        input_limit=input_limit, sos=sos)


def state_names(settings):
    """Names of the state vector's entries, in order.

    ``x1, x2`` are the notch's ``x(n-1), x(n-2)``; ``k0`` its coefficient; ``y``
    the last good output; ``n, d`` the estimator's sums and ``p_u, p_y`` the
    powers of the gate; ``rejected`` the count of rejected samples and
    ``last_rejected`` 1 if the latest one was. With decimation also ``kd``
    (estimator's ``K0`` at its rate), ``xd1, xd2`` (its ``x``), ``phase``
    (samples since its last update) and the prefilter states ``pu<i>a, pu<i>b``
    (of ``u``) and ``pm<i>a, pm<i>b`` (of ``y_m``) per section. With relaxation
    also ``k_prior``, the prior's coefficient at the estimator's last update.

    Parameters
    ----------
    settings : NotchSettings

    Returns
    -------
    tuple of str
    """
    names = ["x1", "x2", "k0", "y", "n", "d", "p_u", "p_y", "rejected", "last_rejected"]
    if settings.decimate > 1:
        names += ["kd", "xd1", "xd2", "phase"]
        for sig in ("pu", "pm"):
            for i in range(len(settings.sos)):
                names += [f"{sig}{i}a", f"{sig}{i}b"]
    if settings.relax > 0:
        names += ["k_prior"]
    return tuple(names)


_BASE = 10  # entries of the state common to both forms


def _k_of(f, t):
    return -math.cos(2 * math.pi * f * t)


def initial_state(settings, f_init, f_prior=None):
    """State vector at rest with the estimate at ``f_init`` Hz.

    Parameters
    ----------
    settings : NotchSettings
    f_init : float
        Initial estimate, Hz, inside ``[f_min, f_max]``.
    f_prior : float, optional
        The prior at the first sample, Hz (default ``f_init``): the estimate
        moves with the prior's change from there.

    Returns
    -------
    numpy.ndarray, shape ``(len(state_names(settings)),)``

    Raises
    ------
    slosh.errors.InputError
        If ``f_init`` is outside the band.
    """
    s = settings
    if isinstance(f_init, bool) or not isinstance(f_init, numbers.Real) or not s.f_min <= f_init <= s.f_max:
        raise InputError("initial_state", "notch.f_init", f_init,
                         f"must be inside the band [{s.f_min:g}, {s.f_max:g}] Hz")
    state = dict.fromkeys(state_names(s), 0.0)
    if s.decimate == 1:
        state["k0"] = _k_of(f_init, s.dt)
    else:
        state["kd"] = _k_of(f_init, s.dt * s.decimate)
        state["k0"] = _k_of(s.offset * f_init, s.dt)
    if s.relax > 0:
        state["k_prior"] = _k_of(f_init if f_prior is None else f_prior, s.dt * s.decimate)
    return np.array(list(state.values()))


def _adapts(d, p_u, p_y, settings):
    """The update's test: ``d > 0`` and, with a gate, ``P_u - P_y > snr_min * P_y`` (numbers, arrays or SX)."""
    # d == 0 (zero input) fails the strict test, so it never adapts.
    adapt = d > 0
    if settings.snr_min > 0:
        adapt = adapt * (p_u - p_y > settings.snr_min * p_y)
    return adapt


def _k_range(f_prior, t, settings, ops):
    """``K`` at the prior times ``1 -+ prior_range`` (sample time ``t``), or None without a range."""
    r = settings.prior_range
    if r == 0:
        return None
    return tuple(-ops.cos(2 * math.pi * t * f_prior * (1 + side * r)) for side in (-1, 1))


def _estimate(k, x, x1, x2, y_m, n, d, p_u, p_y, u_in, lam, rho, k_prior, k_prior_last, k_range, settings, ops):
    """One step of (13)-(16) on ``x = u / D(z)``, with the band clamp, gate and relaxation.

    Held (the gate closed), ``k`` moves with the prior (``k_prior - k_prior_last``)
    and relaxes toward it; ``k_range`` is ``(low, high)`` around the prior, or None.

    Returns the new ``(k, n, d, p_u, p_y)``.
    """
    s = settings
    a = 2 * x1
    b = x + x2 - y_m
    n = lam * n + a * b
    d = lam * d + a * a
    # what the reference does not explain, before and after the estimator's own notch
    r_in = u_in - y_m
    r_out = x + 2 * k * x1 + x2 - y_m
    p_u = lam * p_u + r_in * r_in
    p_y = lam * p_y + r_out * r_out
    k_new = ops.fmin(ops.fmax(-n / ops.fmax(d, _TINY), s.k_min), s.k_max)
    adapt = _adapts(d, p_u, p_y, s)
    if s.relax == 0:
        hold = k
    else:
        hold = ops.fmin(ops.fmax(k + (k_prior - k_prior_last) + s.relax * (k_prior - k), s.k_min), s.k_max)
    k_next = ops.where(adapt, k_new, hold)
    if k_range is not None:
        k_next = ops.fmin(ops.fmax(k_next, k_range[0]), k_range[1])
    return k_next, n, d, p_u, p_y


def notch_update(state, u, y_m, settings, ops=NUMPY_OPS, f_prior=None, shape=None):
    """Advance one adaptive notch by one sample.

    Parameters
    ----------
    state : sequence, length ``len(state_names(settings))``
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
    f_prior : float or array or casadi.SX, optional
        Prior frequency the estimate relaxes toward while the gate is closed,
        Hz; needed when ``settings.relax > 0``.
    shape : (offset, notch_rho), optional
        This sample's applied notch shape (floats, arrays or ``casadi.SX``;
        offset 0: no filter), replacing ``settings.offset`` and
        ``settings.notch_rho`` (a scheduled placement); decimated settings only.

    Returns
    -------
    new_state : same kind and shape as ``state``
    y : same kind as ``u``
        Notch output, rad/s; the last good output if the sample was rejected.
    """
    s = settings
    if s.relax > 0 and f_prior is None:
        raise InputError("notch_update", "f_prior", None, "needed when the settings relax toward a prior")
    old = [state[i] for i in range(len(state_names(s)))]
    x1, x2, k0, y_old, n, d, p_u, p_y, rejected, _ = old[:_BASE]
    finite_in = ops.isfinite(u + y_m)
    lim = s.input_limit
    u = ops.fmin(ops.fmax(u, -lim), lim)
    y_m = ops.fmin(ops.fmax(y_m, -lim), lim)
    offset, notch_rho = (s.offset, s.notch_rho) if shape is None or s.decimate == 1 else shape
    (x, _), y = tracking_notch((x1, x2), u, k0, notch_rho)
    if shape is not None and s.decimate > 1:
        y = ops.where(offset > 0, y, u)
    elif s.offset == 0:
        y = u
    k_last = old[-1] if s.relax > 0 else 0
    if s.decimate == 1:
        k_prior = 0 if s.relax == 0 else -ops.cos(2 * math.pi * s.dt * f_prior)
        k0_new, n, d, p_u, p_y = _estimate(k0, x, x1, x2, y_m, n, d, p_u, p_y, u, s.lam, s.rho, k_prior, k_last,
                                           _k_range(f_prior, s.dt, s, ops), s, ops)
        est = [k_prior] if s.relax > 0 else []
    else:
        kd, xd1, xd2, phase = old[_BASE:_BASE + 4]
        m = 2 * len(s.sos)
        pu, zu = biquads(s.sos, u, old[_BASE + 4:_BASE + 4 + m])
        pm, zm = biquads(s.sos, y_m, old[_BASE + 4 + m:_BASE + 4 + 2 * m])
        xd = pu - kd * (1 + s.rho_est) * xd1 - s.rho_est * xd2
        t_est = s.dt * s.decimate
        k_prior = 0 if s.relax == 0 else -ops.cos(2 * math.pi * t_est * f_prior)
        kd_c, n_c, d_c, pu_c, py_c = _estimate(kd, xd, xd1, xd2, pm, n, d, p_u, p_y, pu, s.lam_est, s.rho_est,
                                               k_prior, k_last, _k_range(f_prior, t_est, s, ops), s, ops)
        run = phase >= s.decimate - 1
        # Applied notch at the full rate: w T_s = offset acos(-kd) / M.
        # with no filter applied the notch still runs on the estimate, so that it starts from a settled
        # state when a scheduled shape switches it on (near 0 Hz its state would integrate u)
        k0_c = -ops.cos(ops.acos(-kd_c) * (ops.where(offset > 0, offset, 1.0) / s.decimate))
        # One where() over stacked values: cheap on numpy scalars and on SX alike.
        picked = ops.where(run, ops.stack([k0_c, n_c, d_c, pu_c, py_c, kd_c, xd, xd1, 0 * phase]),
                           ops.stack([k0, n, d, p_u, p_y, kd, xd1, xd2, phase + 1]))
        k0_new, n, d, p_u, p_y, kd, xd1, xd2, phase = (picked[i] for i in range(9))
        est = [kd, xd1, xd2, phase] + zu + zm
        if s.relax > 0:
            est.append(ops.where(run, k_prior, k_last))
    cand = [x, x1, k0_new, y, n, d, p_u, p_y] + est
    # A sum is finite iff every term is (or it overflows, which deserves rejection too).
    ok = finite_in * ops.isfinite(sum(cand))
    # Accepted: the candidate; rejected: the old state with the counter advanced.
    new = ops.where(ok, ops.stack(cand[:8] + [rejected, 0 * rejected] + cand[8:]),
                    ops.stack(old[:8] + [rejected + 1, 0 * rejected + 1] + old[_BASE:]))
    return new, new[3]


def gate_open(state, settings):
    """Whether the estimator adapts with a state's sums and powers (the test of its update).

    Parameters
    ----------
    state : ndarray, shape ``(len(state_names(settings)),)`` or ``(len(state_names(settings)), N)``
    settings : NotchSettings

    Returns
    -------
    bool or ndarray of bool, shape ``(N,)``
        ``d > 0`` and, with a gate, ``P_u - P_y > snr_min * P_y``.
    """
    names = state_names(settings)
    return np.asarray(_adapts(*(np.asarray(state[names.index(k)]) for k in ("d", "p_u", "p_y")), settings), bool)


def notch_frequencies(state, settings, ops=NUMPY_OPS):
    """The estimate and the applied notch frequency of a state, Hz.

    Parameters
    ----------
    state : sequence, length ``len(state_names(settings))``
    settings : NotchSettings
    ops : SimpleNamespace

    Returns
    -------
    f_est : same kind as the state's entries
        Frequency estimate, Hz.
    f_notch : same kind
        Frequency of the applied notch's zeros, Hz (0 when none is applied).
    """
    s = settings
    acos = lambda k: ops.acos(ops.fmin(ops.fmax(-k, -1.0), 1.0))  # noqa: E731
    f_notch = acos(state[2]) / (2 * math.pi * s.dt)
    if s.decimate == 1:
        return f_notch, f_notch
    f_est = acos(state[_BASE]) / (2 * math.pi * s.dt * s.decimate)
    return f_est, (f_notch if s.offset > 0 else 0 * f_notch)


def notch_function(settings, name="adaptive_notch"):
    """The one-sample update as ``casadi.Function(name, [state, u, y_m, f_prior], [state, y])``.

    Parameters
    ----------
    settings : NotchSettings
    name : str

    Returns
    -------
    casadi.Function
        Inputs ``state`` (column, ``len(state_names(settings))``), ``u``, ``y_m``,
        ``f_prior`` (scalars); outputs ``state_next`` and ``y``.
    """
    state = ca.SX.sym("state", len(state_names(settings)))
    u, y_m, f_prior = ca.SX.sym("u"), ca.SX.sym("y_m"), ca.SX.sym("f_prior")
    new, y = notch_update(state, u, y_m, settings, CASADI_OPS, f_prior)
    return ca.Function(name, [state, u, y_m, f_prior], [new, y], ["state", "u", "y_m", "f_prior"],
                       ["state_next", "y"])


class AdaptiveNotch:
    """The paper's adaptive notch: filter (11) tuned by the estimator (12)-(16).

    Parameters
    ----------
    dt : float
        Sample time, s.
    f_init : float
        Initial frequency estimate, Hz, inside the band; also the prior the
        estimate relaxes toward when ``relax_time`` is given.
    **options
        ``rho``, ``lam``, ``f_min``, ``f_max``, ``decimate``, ``prefilter_order``,
        ``snr_min``, ``relax_time``, ``offset``, ``notch_rho``, ``input_limit``; see
        :func:`notch_settings` for their meaning and defaults.

    Attributes
    ----------
    settings : NotchSettings
    state : numpy.ndarray, shape ``(len(state_names(settings)),)``
        State vector, laid out as :func:`state_names`.

    Examples
    --------
    >>> f = AdaptiveNotch(dt=0.01, f_init=0.5)
    >>> y = f.step(0.0, 0.0)
    >>> round(f.frequency, 12)
    0.5
    """

    def __init__(self, dt, f_init, **options):
        self.settings = notch_settings(dt, source="AdaptiveNotch", **options)
        self.state = initial_state(self.settings, f_init)
        self.prior = float(f_init)
        self._index = {k: i for i, k in enumerate(state_names(self.settings))}

    def step(self, u, y_m=0.0):
        """Filter one sample of ``u`` (measured rate) against ``y_m`` (reference rate).

        Parameters
        ----------
        u, y_m : float
            Rad/s.

        Returns
        -------
        float
            The notch output.
        """
        with np.errstate(invalid="ignore", over="ignore"):
            self.state, y = notch_update(self.state, u, y_m, self.settings, f_prior=self.prior)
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
        return float(notch_frequencies(self.state, self.settings)[0])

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

    Raises
    ------
    slosh.errors.InputError
        On a frequency at or above Nyquist or a bad width.
    """

    def __init__(self, dt, f, rho=0.98):
        dt = _number("FixedNotch", "dt", dt, "must be > 0 s", lambda v: v > 0)
        self.frequency = _number("FixedNotch", "notch.fixed", f, f"must be in (0, {0.5 / dt:g}) Hz (Nyquist)",
                                 lambda v: 0 < v < 0.5 / dt)
        self.rho = _number("FixedNotch", "notch.rho", rho, "must be in (0, 1)", lambda v: 0 < v < 1)
        self.dt = dt
        self.k0 = _k_of(self.frequency, dt)
        self._z = [0.0, 0.0]
        self._y = 0.0
        self.rejected = 0
        self.last_rejected = False

    def coefficients(self):
        """Numerator and denominator of (11) in powers of ``z^-1``.

        Returns
        -------
        b, a : list of float, length 3
        """
        b0, b1, b2, a1, a2 = notch_section(self.k0, self.rho)
        return [b0, b1, b2], [1.0, a1, a2]

    def step(self, u, y_m=None):
        """Filter one sample; ``y_m`` is accepted and ignored, for interchangeability.

        A non-finite sample is rejected: the state is held and the last good
        output returned.

        Parameters
        ----------
        u : float
        y_m : float, optional

        Returns
        -------
        float
        """
        y, z = biquads((notch_section(self.k0, self.rho),), u, self._z)
        self.last_rejected = not math.isfinite(y)
        if self.last_rejected:
            self.rejected += 1
        else:
            self._z, self._y = z, y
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
        """Filter one sample through every stage.

        Parameters
        ----------
        u, y_m : float

        Returns
        -------
        float
            The last stage's output.
        """
        for f in self.notches:
            u = f.step(u, y_m)
        return u

    @property
    def frequency(self):
        """Current frequency of each stage, Hz."""
        return tuple(f.frequency for f in self.notches)
