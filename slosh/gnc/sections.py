"""Second-order sections: the one cascade every filter of the project runs through, and the notch (11) as one.

The module is named after what every filter of the project is built of, the
second-order section (biquad); ``sections`` is the word the code already uses
for them (``NotchSettings.sos``, :func:`slosh.gnc.bending_filter.notch_sections`).
The notch (11) is one section among them, and the adaptive notch
(:mod:`slosh.gnc.notch`) one filter that runs through them.

:func:`biquads` is the one second-order-section cascade of the project: the rate
filters of :mod:`slosh.gnc.autopilot`, the estimator's prefilter and the fixed
notch (:func:`notch_section`) all run through it. :func:`tracking_notch` is the
notch (11) in the paper's form (12)-(13), whose state suits coefficients that
change from sample to sample; :class:`FixedNotch` is (11) at a fixed frequency.

The pure one-sample updates are written with a small operation namespace, so the
same code runs on numpy values (:data:`NUMPY_OPS`, also element-wise on arrays)
and on ``casadi.SX`` (:data:`CASADI_OPS`).
"""

import math
from types import SimpleNamespace

import casadi as ca
import numpy as np

from slosh.errors import checked_number

__all__ = [
    "RHO",
    "notch_section",
    "notch_k0",
    "tracking_notch",
    "biquads",
    "NUMPY_OPS",
    "CASADI_OPS",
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

RHO = 0.98
"""Default width parameter of every notch (11): a -3 dB width of 0.32 Hz at 100 Hz."""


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


def notch_k0(f, dt):
    """The coefficient ``K0 = -cos(2 pi f dt)`` of the notch (11) whose zeros sit at ``f``.

    Parameters
    ----------
    f : float
        Notch frequency, Hz.
    dt : float
        Sample time, s.

    Returns
    -------
    float
    """
    return -math.cos(2 * math.pi * f * dt)


class FixedNotch:
    """Notch (11) at a fixed frequency, e.g. the lift-off slosh frequency.

    Parameters
    ----------
    dt : float
        Sample time, s.
    f : float
        Notch frequency, Hz, in (0, 1 / (2 dt)).
    rho : float
        Width parameter in (0, 1), as for :class:`slosh.gnc.notch.AdaptiveNotch`.

    Raises
    ------
    slosh.errors.InputError
        On a frequency at or above Nyquist or a bad width.
    """

    def __init__(self, dt, f, rho=RHO):
        dt = checked_number("FixedNotch", "dt", dt, "must be > 0 s", lambda v: v > 0)
        self.frequency = checked_number("FixedNotch", "notch.fixed", f, f"must be in (0, {0.5 / dt:g}) Hz (Nyquist)",
                                 lambda v: 0 < v < 0.5 / dt)
        self.rho = checked_number("FixedNotch", "notch.rho", rho, "must be in (0, 1)", lambda v: 0 < v < 1)
        self.dt = dt
        self.k0 = notch_k0(self.frequency, dt)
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

