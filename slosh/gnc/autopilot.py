"""Rigid-body pitch autopilot: rate filters, PID and its gain schedule.

The loop (pitch; yaw is the same with ``delta_y``, ``r``, ``psi``) runs at
``dt`` and is, in signal order (``docs/autopilot.md``):

1. rate gyro: second-order low-pass ``(gyro_omega, gyro_zeta)`` on the sampled
   body rate (the simulation adds the gyro noise and bias to its input);
2. structural-bending low-pass ``(bending_omega, bending_zeta)`` on the gyro
   output;
3. the notch (adaptive, fixed or none; :mod:`slosh.gnc.notch`,
   :mod:`slosh.gnc.sections`), inserted by the simulation, on the
   bending-filtered rate;
4. PID: ``delta_cmd = Kp e + Ki dt sum(e) - Kd r_f`` with ``e = theta_cmd -
   theta_nav``; the integral term is kept in gimbal units and clamped to the
   gimbal limit (anti-windup), and so is ``delta_cmd``;
5. ``delay_steps`` samples of computation delay before the actuator.

Both low-passes are discretized by Tustin's rule prewarped at their natural
frequency, so the discrete filter has exactly the continuous gain and phase at
``omega`` and at 0; :func:`second_order_lowpass` is the one source of the
coefficients, used by :func:`rate_filter_update` and by the linear models of
:mod:`slosh.gnc.stability`.

The pure one-sample updates follow :mod:`slosh.gnc.sections`: they take an ``ops``
namespace (:data:`slosh.gnc.sections.NUMPY_OPS` or :data:`slosh.gnc.sections.CASADI_OPS`) so
the same code runs on numpy floats or arrays and on ``casadi.SX``.

:func:`design` places the poles of the rigid attitude loop (rigid pitch model
``linearize(...).pitch_tf_rigid`` with ``theta = q / s``, continuous PID, no
lags) at ``s^2 + 2 zeta_c omega_c s + omega_c^2`` and ``s + integral_fraction
omega_c``, then checks the margins of the sampled loop with every lag in it.
"""

import math
import numbers
from dataclasses import dataclass, fields
from functools import lru_cache

import numpy as np

from slosh.errors import InputError
from slosh.gnc.sections import NUMPY_OPS, biquads

__all__ = [
    "LoopConfig",
    "second_order_lowpass",
    "rate_filter_state_names",
    "initial_rate_filter_state",
    "rate_filter_update",
    "initial_pid_state",
    "pid_update",
]

_INT_KEYS = ("delay_steps",)


def _finite(value):
    try:
        return math.isfinite(value)
    except OverflowError:  # an integer too large for a float
        return False


def _violation(values):
    """First ``(key, rule)`` that ``values`` (a full field mapping) breaks, or None."""
    dt = values["dt"]
    if not (isinstance(dt, numbers.Real) and not isinstance(dt, bool) and 0 < dt <= 1):
        return "dt", "must be a number in (0, 1] s"
    for key, value in values.items():
        if key in _INT_KEYS:
            if not (isinstance(value, numbers.Integral) and not isinstance(value, bool) and 0 <= value <= 10):
                return key, "must be an integer in 0 .. 10"
        elif isinstance(value, bool) or not isinstance(value, numbers.Real) or not _finite(value):
            return key, "must be a finite number"
    nyquist = math.pi / dt
    for key in ("gyro_omega", "bending_omega"):
        if not 0 < values[key] < 0.9 * nyquist:
            return key, f"must be in (0, {0.9 * nyquist:.4g}) rad/s (0.9 of the Nyquist frequency pi/dt)"
    for key in ("gyro_zeta", "bending_zeta"):
        if not 0 < values[key] <= 2:
            return key, "must be in (0, 2]"
    if not 0 < values["omega_c"] < values["bending_omega"]:
        return "omega_c", f"must be in (0, bending_omega = {values['bending_omega']:g}) rad/s"
    if not 0.3 <= values["zeta_c"] <= 1.5:
        return "zeta_c", "must be in [0.3, 1.5]"
    if not 0 <= values["integral_fraction"] < 1:
        return "integral_fraction", "must be in [0, 1)"
    if not 0 < values["gm_min_db"] <= 20:
        return "gm_min_db", "must be in (0, 20] dB"
    if not 0 < values["pm_min_deg"] < 90:
        return "pm_min_deg", "must be in (0, 90) deg"
    return None


@dataclass(frozen=True)
class LoopConfig:
    """Autopilot loop structure and design targets.

    Attributes
    ----------
    dt : float
        Sample time of the loop, s.
    gyro_omega, gyro_zeta : float
        Rate-gyro low-pass natural frequency (rad/s) and damping.
    bending_omega, bending_zeta : float
        Structural-bending low-pass natural frequency (rad/s) and damping.
        0.6 has less phase lag below ``bending_omega`` than 0.7 (51 against
        55 deg at 1 Hz) for a resonant peak of +0.35 dB.
    delay_steps : int
        Computation delay, samples.
    omega_c, zeta_c : float
        Target rigid closed-loop attitude pair, rad/s and damping. 1.5 rad/s is
        a third of the ``default`` vehicle's lowest slosh frequency (4.4 rad/s)
        and twice its largest aerodynamic divergence rate (0.75 rad/s); 1.8
        rad/s already misses the 6 dB upper gain margin behind the 10 rad/s
        bending filter.
    integral_fraction : float
        The integral pole sits at ``-integral_fraction * omega_c``.
    gm_min_db, pm_min_deg : float
        Margins :func:`design` requires of the sampled loop with every lag.

    Raises
    ------
    ValueError
        ``"LoopConfig: autopilot.<key> = <value>: <rule>"`` on a bad value.
    """

    dt: float = 0.01
    gyro_omega: float = 2 * math.pi * 25.0
    gyro_zeta: float = 0.7
    bending_omega: float = 10.0
    bending_zeta: float = 0.6
    delay_steps: int = 1
    omega_c: float = 1.5
    zeta_c: float = 0.7
    integral_fraction: float = 0.2
    gm_min_db: float = 6.0
    pm_min_deg: float = 30.0

    def __post_init__(self):
        _raise_on_violation(self.__dict__, "LoopConfig")

    @classmethod
    def from_mapping(cls, mapping, source):
        """Build from a mapping (e.g. a scenario's ``[autopilot]`` table); omitted keys keep defaults.

        Parameters
        ----------
        mapping : mapping of str to number
        source : str
            Named first in error messages (e.g. the scenario file).

        Returns
        -------
        LoopConfig

        Raises
        ------
        slosh.errors.InputError
            One line, ``"<source>: autopilot.<key> = <value>: <rule>"``, for the
            first unknown key or broken rule.
        """
        names = [f.name for f in fields(cls)]
        for key, value in mapping.items():
            if key not in names:
                raise InputError(source, f"autopilot.{key}", value, f"unknown key; known: {', '.join(names)}")
        values = {name: getattr(cls, name) for name in names} | dict(mapping)
        _raise_on_violation(values, source)
        return cls(**values)


def _raise_on_violation(values, source):
    found = _violation(values)
    if found is not None:
        key, rule = found
        raise InputError(source, f"autopilot.{key}", values[key], rule)


@lru_cache(maxsize=64)
def second_order_lowpass(omega, zeta, dt):
    """Discrete ``omega^2 / (s^2 + 2 zeta omega s + omega^2)`` by Tustin prewarped at ``omega``.

    ``s = c (1 - z^-1) / (1 + z^-1)`` with ``c = omega / tan(omega dt / 2)``,
    so the response at ``omega`` and at 0 is the continuous one exactly.

    Parameters
    ----------
    omega : float
        Natural frequency, rad/s, below ``pi / dt``.
    zeta : float
        Damping ratio.
    dt : float
        Sample time, s.

    Returns
    -------
    b, a : tuple of float
        Numerator and denominator in powers of ``z^-1``, ``a[0] = 1``.
    """
    c = omega / math.tan(omega * dt / 2)
    w2 = omega * omega
    a0 = c * c + 2 * zeta * omega * c + w2
    b = (w2 / a0, 2 * w2 / a0, w2 / a0)
    a = (1.0, (2 * w2 - 2 * c * c) / a0, (c * c - 2 * zeta * omega * c + w2) / a0)
    return b, a


def rate_filter_state_names():
    """Names of the rate-filter state: transposed direct form II states of the two sections.

    Returns
    -------
    tuple of str
        ``("gyro_1", "gyro_2", "bending_1", "bending_2")``.
    """
    return ("gyro_1", "gyro_2", "bending_1", "bending_2")


def initial_rate_filter_state(config, rate=0.0):
    """Rate-filter state of ``config`` in steady state at a constant body rate ``rate`` (rad/s).

    Parameters
    ----------
    config : LoopConfig
    rate : float or numpy.ndarray, shape (N,)
        Constant gyro input, rad/s.

    Returns
    -------
    numpy.ndarray, shape (4,) or (4, N)
        In the order of :func:`rate_filter_state_names`, rad/s.
    """
    state = []
    for b, a in _sections(config):
        # steady state of transposed DF II with unit DC gain: output = input = rate
        z2 = (b[2] - a[2]) * rate
        state += [(b[1] - a[1]) * rate + z2, z2]
    return np.array(state, dtype=float)


def _sections(config):
    return (second_order_lowpass(config.gyro_omega, config.gyro_zeta, config.dt),
            second_order_lowpass(config.bending_omega, config.bending_zeta, config.dt))


def rate_filter_update(state, rate, config, ops=NUMPY_OPS):
    """Advance the gyro and bending low-passes by one sample.

    Parameters
    ----------
    state : sequence
        Laid out as :func:`rate_filter_state_names` (numpy array, optionally
        with a trailing batch axis, or a ``casadi.SX`` column).
    rate : float or array or casadi.SX
        Gyro input: sampled body rate plus noise and bias, rad/s.
    config : LoopConfig
    ops : SimpleNamespace
        :data:`slosh.gnc.sections.NUMPY_OPS` or :data:`slosh.gnc.sections.CASADI_OPS`.

    Returns
    -------
    new_state : numpy.ndarray, shape (4,) or (4, N), or casadi.SX, shape (4, 1)
        As ``state``.
    filtered : float or numpy.ndarray, shape (N,), or casadi.SX
        Bending-filtered rate, rad/s (the notch's input).
    """
    sections = tuple((b[0], b[1], b[2], a[1], a[2]) for b, a in _sections(config))
    v, new = biquads(sections, rate, [state[i] for i in range(4)])
    return ops.stack(new), v


def initial_pid_state(integral=0.0):
    """PID state: the integral term in gimbal units, rad (e.g. a trim gimbal angle).

    Parameters
    ----------
    integral : float
        Initial integral term, rad.

    Returns
    -------
    numpy.ndarray, shape (1,)
        ``[i]``, rad.
    """
    return np.array([integral], dtype=float)


def pid_update(state, theta_cmd, theta_nav, rate_filtered, gains, limit, ops=NUMPY_OPS):
    """One sample of ``delta_cmd = Kp e + Ki dt sum(e) - Kd r_f``, ``e = theta_cmd - theta_nav``.

    The integral term ``i`` includes the current sample, ``i(k) = clamp(i(k-1)
    + Ki dt e(k))``; it and ``delta_cmd`` are clamped to ``+-limit``. Keeping
    ``i`` in gimbal units (not ``sum(e)``) makes a change of scheduled ``Ki``
    bumpless.

    Parameters
    ----------
    state : sequence
        ``[i]`` as from :func:`initial_pid_state`.
    theta_cmd, theta_nav : float or array or casadi.SX
        Commanded and navigation attitude, rad.
    rate_filtered : float or array or casadi.SX
        Notch output, rad/s.
    gains : tuple
        ``(kp, ki_dt, kd)``: ``Kp`` (rad/rad), ``Ki dt`` (rad/rad per sample)
        and ``Kd`` (rad per rad/s), e.g. from :meth:`GainSchedule.pid_gains`.
    limit : float
        Gimbal limit, rad.
    ops : SimpleNamespace

    Returns
    -------
    new_state : numpy.ndarray, shape (1,) or (1, N), or casadi.SX, shape (1, 1)
        ``[i]``, rad.
    delta_cmd : float or numpy.ndarray, shape (N,), or casadi.SX
        Gimbal command, rad, within ``+-limit``.
    """
    kp, ki_dt, kd = gains
    e = theta_cmd - theta_nav
    integral = ops.fmin(ops.fmax(state[0] + ki_dt * e, -limit), limit)
    delta = ops.fmin(ops.fmax(kp * e + integral - kd * rate_filtered, -limit), limit)
    return ops.stack([integral]), delta
