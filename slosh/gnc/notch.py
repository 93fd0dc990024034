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
* **Input saturation.** ``u`` and ``y_m`` are clipped to ``+-INPUT_LIMIT`` before
  anything else, so no finite sample can overflow the sums: one outlier weighs
  at most as much as a sample at the limit, and is forgotten with ``lam``.
* **Non-finite input.** A sample whose input or resulting state is not finite is
  rejected: the state is held, the last good output is repeated and a counter
  counts it.
* **Decimated estimator** (``decimate = M > 1``; default 2). At 100 Hz a
  sub-hertz slosh puts ``K0`` within 1e-3 of -1, where ``dw/dK0 = 1/(T_s sin w T_s)``
  is large. The estimator then runs every ``M``-th sample on ``u`` and ``y_m``
  passed through the same Butterworth band-pass ``[f_min, f_max]`` of order
  :data:`PREFILTER_ORDER` (also the anti-alias filter), with its own
  ``(rho_est, lam_est)`` chosen to keep the notch width in hertz and the memory
  in seconds. The notch still filters every sample, on the estimate, with
  ``K0 = -cos(w T_s)`` recomputed from the estimated frequency ``w``.
  ``decimate = 1`` is the paper's plain form, the estimator sharing the
  notch's own ``x``; the closed loop's ``paper`` case flies it. The decimated
  form is the stand-alone default because its band-pass keeps the estimate
  within 3 % where a reference-model error biases the plain one
  (``benchmarks/notch_estimator.py``, ``docs/notch.md``).

The one-sample update :func:`notch_update` is a pure function of (state, u, y_m,
settings) written with the small operation namespace of :mod:`slosh.gnc.sections`, so
the same code runs on numpy values (:data:`~slosh.gnc.sections.NUMPY_OPS`, also
element-wise on arrays) and on ``casadi.SX`` (:data:`~slosh.gnc.sections.CASADI_OPS`);
:func:`notch_function` wraps it into a ``casadi.Function``. The notch (11) itself
(:func:`~slosh.gnc.sections.tracking_notch`), the estimator's prefilter
(:func:`~slosh.gnc.sections.biquads`) and the fixed notch
(:class:`~slosh.gnc.sections.FixedNotch`) are second-order sections of
:mod:`slosh.gnc.sections`.
"""

import math
import numbers
from dataclasses import dataclass

import casadi as ca
import numpy as np
from scipy import signal

from slosh.errors import InputError, checked_number
from slosh.gnc.sections import CASADI_OPS, NUMPY_OPS, RHO, biquads, notch_k0, tracking_notch

__all__ = [
    "LAM",
    "PREFILTER_ORDER",
    "INPUT_LIMIT",
    "NotchSettings",
    "notch_settings",
    "state_names",
    "initial_state",
    "gate_open",
    "notch_update",
    "notch_frequencies",
    "notch_function",
    "AdaptiveNotch",
    "NotchBank",
]

LAM = 0.995
"""Default forgetting factor of the estimator at 100 Hz: about ``dt / (1 - lam)`` = 2 s of memory."""

PREFILTER_ORDER = 2
"""Butterworth order of the decimated estimator's band-pass (which has twice that order)."""

INPUT_LIMIT = 10.0
"""``u`` and ``y_m`` are clipped to this magnitude, rad/s: far above any pitch rate the loop flies."""

_TINY = 1e-300  # guards -N/D when D == 0; the update discards that value anyway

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
    sos: tuple



def _integer(source, field, value, low):
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < low:
        raise InputError(source, field, value, f"must be an integer >= {low}")
    return int(value)


def notch_settings(dt, rho=RHO, lam=LAM, f_min=0.1, f_max=3.0, decimate=2, source="notch_settings"):
    """Validate the options and derive the constant settings.

    Parameters
    ----------
    dt : float
        Sample time, s.
    rho : float
        Notch width parameter in (0, 1) (:data:`~slosh.gnc.sections.RHO`).
    lam : float
        Forgetting factor in (0, 1] at the full rate (:data:`LAM`).
    f_min, f_max : float
        Band of the estimate, Hz; the defaults span first-mode slosh of launch
        vehicles. With decimation, ``f_max`` must stay below 0.4 times the
        estimator's sampling rate so that the anti-alias band-pass has room.
    decimate : int
        Estimator decimation factor; 1 is the paper's plain estimator.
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
    num = lambda field, value, rule, ok: checked_number(source, f"notch.{field}", value, rule, ok)  # noqa: E731
    dt = num("dt", dt, "must be > 0 s", lambda v: v > 0)
    rho = num("rho", rho, "must be in (0, 1)", lambda v: 0 < v < 1)
    lam = num("lam", lam, "must be in (0, 1]", lambda v: 0 < v <= 1)
    decimate = _integer(source, "notch.decimate", decimate, 1)
    t_est = decimate * dt
    f_top = (0.5 if decimate == 1 else 0.4) / t_est
    f_min = num("f_min", f_min, f"must be in (0, {f_top:g}) Hz", lambda v: 0 < v < f_top)
    f_max = num("f_max", f_max, f"must be in (f_min = {f_min:g}, {f_top:g}) Hz"
                + (" (0.4 of the estimator's rate)" if decimate > 1 else " (Nyquist)"),
                lambda v: f_min < v < f_top)
    # Same -3 dB width in hertz at the estimator rate: tan(B/2) = (1-rho)/(1+rho).
    half_width = math.atan((1 - rho) / (1 + rho)) * decimate
    if half_width >= math.pi / 4:
        raise InputError(source, "notch.rho", rho, f"too wide for decimate = {decimate}; raise rho")
    t = math.tan(half_width)
    rho_est = (1 - t) / (1 + t)
    sos = ()
    if decimate > 1:
        sections = signal.butter(PREFILTER_ORDER, [f_min, f_max], btype="bandpass", fs=1 / dt, output="sos")
        sos = tuple(tuple(float(c) for c in (s[0], s[1], s[2], s[4], s[5])) for s in sections)
    return NotchSettings(
        dt=dt, rho=rho, lam=lam, f_min=f_min, f_max=f_max, decimate=decimate, rho_est=rho_est,
        lam_est=lam ** decimate,
        k_min=-math.cos(2 * math.pi * f_min * t_est),
        k_max=-math.cos(2 * math.pi * f_max * t_est),
        sos=sos)


def state_names(settings):
    """Names of the state vector's entries, in order.

    ``x1, x2`` are the notch's ``x(n-1), x(n-2)``; ``k0`` its coefficient; ``y``
    the last good output; ``n, d`` the estimator's sums; ``rejected`` the count
    of rejected samples and ``last_rejected`` 1 if the latest one was. With
    decimation also ``kd`` (estimator's ``K0`` at its rate), ``xd1, xd2`` (its
    ``x``), ``phase`` (samples since its last update) and the prefilter states
    ``pu<i>a, pu<i>b`` (of ``u``) and ``pm<i>a, pm<i>b`` (of ``y_m``) per section.

    Parameters
    ----------
    settings : NotchSettings

    Returns
    -------
    tuple of str
    """
    names = ["x1", "x2", "k0", "y", "n", "d", "rejected", "last_rejected"]
    if settings.decimate > 1:
        names += ["kd", "xd1", "xd2", "phase"]
        for sig in ("pu", "pm"):
            for i in range(len(settings.sos)):
                names += [f"{sig}{i}a", f"{sig}{i}b"]
    return tuple(names)


_BASE = 8  # entries of the state common to both forms



def initial_state(settings, f_init):
    """State vector at rest with the estimate at ``f_init`` Hz.

    Parameters
    ----------
    settings : NotchSettings
    f_init : float
        Initial estimate, Hz, inside ``[f_min, f_max]``.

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
    state["k0"] = notch_k0(f_init, s.dt)
    if s.decimate > 1:
        state["kd"] = notch_k0(f_init, s.dt * s.decimate)
    return np.array(list(state.values()))


def _estimate(k, x, x1, x2, y_m, n, d, lam, settings, ops):
    """One step of (13)-(16) on ``x = u / D(z)`` with the band clamp; returns the new ``(k, n, d)``."""
    s = settings
    a = 2 * x1
    b = x + x2 - y_m
    n = lam * n + a * b
    d = lam * d + a * a
    k_new = ops.fmin(ops.fmax(-n / ops.fmax(d, _TINY), s.k_min), s.k_max)
    # d == 0 (zero input so far) fails the strict test: the estimate holds
    return ops.where(d > 0, k_new, k), n, d


def notch_update(state, u, y_m, settings, ops=NUMPY_OPS):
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
        :data:`~slosh.gnc.sections.NUMPY_OPS` or :data:`~slosh.gnc.sections.CASADI_OPS`.

    Returns
    -------
    new_state : same kind and shape as ``state``
    y : same kind as ``u``
        Notch output, rad/s; the last good output if the sample was rejected.
    """
    s = settings
    old = [state[i] for i in range(len(state_names(s)))]
    x1, x2, k0, y_old, n, d, rejected, _ = old[:_BASE]
    finite_in = ops.isfinite(u + y_m)
    u = ops.fmin(ops.fmax(u, -INPUT_LIMIT), INPUT_LIMIT)
    y_m = ops.fmin(ops.fmax(y_m, -INPUT_LIMIT), INPUT_LIMIT)
    (x, _), y = tracking_notch((x1, x2), u, k0, s.rho)
    if s.decimate == 1:
        k0_new, n, d = _estimate(k0, x, x1, x2, y_m, n, d, s.lam, s, ops)
        est = []
    else:
        kd, xd1, xd2, phase = old[_BASE:_BASE + 4]
        m = 2 * len(s.sos)
        pu, zu = biquads(s.sos, u, old[_BASE + 4:_BASE + 4 + m])
        pm, zm = biquads(s.sos, y_m, old[_BASE + 4 + m:_BASE + 4 + 2 * m])
        xd = pu - kd * (1 + s.rho_est) * xd1 - s.rho_est * xd2
        kd_c, n_c, d_c = _estimate(kd, xd, xd1, xd2, pm, n, d, s.lam_est, s, ops)
        run = phase >= s.decimate - 1
        # Applied notch at the full rate, on the estimate: w T_s = acos(-kd) / M.
        k0_c = -ops.cos(ops.acos(-kd_c) / s.decimate)
        # One where() over stacked values: cheap on numpy scalars and on SX alike.
        picked = ops.where(run, ops.stack([k0_c, n_c, d_c, kd_c, xd, xd1, 0 * phase]),
                           ops.stack([k0, n, d, kd, xd1, xd2, phase + 1]))
        k0_new, n, d, kd, xd1, xd2, phase = (picked[i] for i in range(7))
        est = [kd, xd1, xd2, phase] + zu + zm
    cand = [x, x1, k0_new, y, n, d] + est
    # A sum is finite iff every term is (or it overflows, which deserves rejection too).
    ok = finite_in * ops.isfinite(sum(cand))
    # Accepted: the candidate; rejected: the old state with the counter advanced.
    new = ops.where(ok, ops.stack(cand[:6] + [rejected, 0 * rejected] + cand[6:]),
                    ops.stack(old[:6] + [rejected + 1, 0 * rejected + 1] + old[_BASE:]))
    return new, new[3]


def gate_open(state, settings):
    """Whether the estimator adapts with a state's sums (the test of its update): ``d > 0``.

    ``d`` stays 0 until the notch's internal signal has moved, so the estimate
    holds its initial value until then.

    Parameters
    ----------
    state : ndarray, shape ``(len(state_names(settings)),)`` or ``(len(state_names(settings)), N)``
    settings : NotchSettings

    Returns
    -------
    bool or ndarray of bool, shape ``(N,)``
    """
    return np.asarray(state[state_names(settings).index("d")]) > 0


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
        Frequency of the applied notch's zeros, Hz: the estimate (at the full
        rate's resolution with decimation).
    """
    s = settings
    acos = lambda k: ops.acos(ops.fmin(ops.fmax(-k, -1.0), 1.0))  # noqa: E731
    f_notch = acos(state[2]) / (2 * math.pi * s.dt)
    if s.decimate == 1:
        return f_notch, f_notch
    return acos(state[_BASE]) / (2 * math.pi * s.dt * s.decimate), f_notch


def notch_function(settings, name="adaptive_notch"):
    """The one-sample update as ``casadi.Function(name, [state, u, y_m], [state, y])``.

    Parameters
    ----------
    settings : NotchSettings
    name : str

    Returns
    -------
    casadi.Function
        Inputs ``state`` (column, ``len(state_names(settings))``), ``u``, ``y_m``
        (scalars); outputs ``state_next`` and ``y``.
    """
    state = ca.SX.sym("state", len(state_names(settings)))
    u, y_m = ca.SX.sym("u"), ca.SX.sym("y_m")
    new, y = notch_update(state, u, y_m, settings, CASADI_OPS)
    return ca.Function(name, [state, u, y_m], [new, y], ["state", "u", "y_m"], ["state_next", "y"])


class AdaptiveNotch:
    """The paper's adaptive notch: filter (11) tuned by the estimator (12)-(16).

    Parameters
    ----------
    dt : float
        Sample time, s.
    f_init : float
        Initial frequency estimate, Hz, inside the band.
    **options
        ``rho``, ``lam``, ``f_min``, ``f_max``, ``decimate``; see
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
        return float(notch_frequencies(self.state, self.settings)[0])

    @property
    def rejected(self):
        """Number of samples rejected as non-finite so far."""
        return int(self._get("rejected"))

    @property
    def last_rejected(self):
        """Whether the latest sample was rejected."""
        return bool(self._get("last_rejected"))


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
