"""The factored frequency response of the sampled loop and its refinements, against closed forms and python-control."""

import control
import mpmath
import numpy as np
from conftest import shared_schedule

from slosh.gnc import sampled_loop
from slosh.gnc.autopilot import LoopConfig
from slosh.gnc.design import design
from slosh.gnc.linear import linearize
from slosh.gnc.stability import tf_arrays

DT = 0.01


def _loop(*matrices):
    """One time's ``(A, B, C, D)`` with the leading batch axis."""
    return tuple(np.atleast_2d(np.asarray(m, float))[None] for m in matrices)


def test_response_is_python_controls_on_the_flexible_loop():
    """The balanced Schur evaluation against python-control's solve per frequency, on the default vehicle's loop
    with the bending mode and a slosh notch: a canonical plant whose entries span 30 orders of magnitude."""
    schedule = shared_schedule("default")
    config = LoopConfig()
    t = np.array([5.0, 60.0, 140.0])
    gains = design(schedule, config, t)
    lin = linearize(schedule, t, bending=1)
    omega = np.geomspace(0.05, 0.999 * np.pi / config.dt, 700)
    for ks, num, den in tf_arrays(lin.pitch_tf):
        loop = sampled_loop.loop_matrices(num, den, schedule.vehicle.actuator, gains.at(t[ks]), config,
                                          np.asarray(lin.slosh_frequency)[ks, :1], 0.98)
        A = loop[0]
        assert np.abs(A).max() / np.abs(A[A != 0]).min() > 1e20
        got = sampled_loop.Response.of(loop, config.dt)(omega)
        for k in range(ks.size):
            sys_ = control.ss(*(m[k] for m in loop), config.dt)
            want = sys_(np.exp(1j * omega * config.dt))
            np.testing.assert_allclose(got[k], want, rtol=1e-6)
            np.testing.assert_allclose(sampled_loop.frequency_response(loop, omega, config.dt, index=k), want,
                                       rtol=1e-6)


def _exact(A, B, C, D, w, dt):
    """``C (zI - A)^-1 B + D`` in 40-digit arithmetic."""
    with mpmath.workdps(40):
        z = mpmath.exp(1j * mpmath.mpf(float(w)) * mpmath.mpf(dt))
        M = mpmath.matrix([[(z if i == j else 0) - mpmath.mpf(float(A[i, j])) for j in range(A.shape[1])]
                           for i in range(A.shape[0])])
        x = mpmath.lu_solve(M, mpmath.matrix([mpmath.mpf(float(b)) for b in B[:, 0]]))
        return complex(sum(mpmath.mpf(float(C[0, j])) * x[j] for j in range(A.shape[1])) + mpmath.mpf(float(D[0, 0])))


def test_response_is_exact_near_the_integrators():
    """Against 40-digit arithmetic, 1e-11: near ``z = 1`` the integrators of attitude and PID form a chain whose
    Schur eigenvalues are good only to the square root of the rounding (about 1e-8 relative error without the
    refinement step), and up to Nyquist."""
    schedule = shared_schedule("default")
    config = LoopConfig()
    t = np.array([22.0, 120.0])
    gains = design(schedule, config, t)
    (ks, num, den), = tf_arrays(linearize(schedule, t).pitch_tf)
    loop = sampled_loop.loop_matrices(num, den, schedule.vehicle.actuator, gains.at(t), config)
    omega = np.array([0.03, 0.05, 1.0, 7.0, 60.0, 300.0])
    got = sampled_loop.Response.of(loop, config.dt)(omega)
    for k in range(t.size):
        want = np.array([_exact(*(m[k] for m in loop), w, config.dt) for w in omega])
        np.testing.assert_allclose(got[k], want, rtol=1e-11)


def test_response_takes_a_row_of_frequencies_per_time():
    """``(K, F)`` frequencies: each row at its own; ``take`` repeats and reorders times."""
    a = np.array([0.5, -0.3])
    loop = (a.reshape(2, 1, 1), np.ones((2, 1, 1)), np.ones((2, 1, 1)), np.zeros((2, 1, 1)))
    response = sampled_loop.Response.of(loop, DT)
    w = np.array([[1.0, 2.0], [30.0, 40.0]])
    np.testing.assert_allclose(response(w), 1 / (np.exp(1j * w * DT) - a[:, None]), rtol=1e-14)
    np.testing.assert_allclose(response.take(np.array([1, 1, 0]))(w[0]),
                               1 / (np.exp(1j * w[0] * DT) - a[[1, 1, 0], None]), rtol=1e-14)


def test_peak_of_a_pole_pair_is_the_closed_form():
    """``1 / ((z - p)(z - conj p))``, ``p = r exp(j theta)``: ``|L|`` is largest where
    ``cos(w dt) = (1 + r^2) cos(theta) / (2 r)``."""
    r, theta = 0.999, 2 * np.pi * 3.0 * DT  # a 3 Hz resonance, damping about 0.005
    A = [[2 * r * np.cos(theta), -r**2], [1.0, 0.0]]
    response = sampled_loop.Response.of(_loop(A, [[1.0], [0.0]], [[0.0, 1.0]], [[0.0]]), DT)
    w_star = np.arccos((1 + r**2) * np.cos(theta) / (2 * r)) / DT
    grid = np.geomspace(w_star / 1.2, w_star * 1.2, 41)
    i = int(np.abs(response(grid)).argmax())
    w, value = sampled_loop.peak(response, grid[i - 1:i], grid[i + 1:i + 2])
    assert abs(w[0] / w_star - 1) < 1e-9
    z = np.exp(1j * w_star * DT)
    np.testing.assert_allclose(np.abs(value), 1 / abs((z - r * np.exp(1j * theta)) * (z - r * np.exp(-1j * theta))),
                               rtol=1e-12)


def _delay(n, k):
    """``k z^-n`` as a shift register."""
    A = np.eye(n, k=-1)
    B, C = np.eye(n, 1), k * np.eye(1, n, n - 1)
    return _loop(A, B, C, [[0.0]])


def test_crossings_are_the_closed_forms():
    """``k / (z - a)`` crosses ``|L| = 1`` where ``cos(w dt) = (1 + a^2 - k^2) / (2 a)``. ``-L`` of ``k z^-4`` has
    the phase ``pi - 4 w dt``: it wraps by 2 pi at ``w dt = pi / 2`` and is zero at ``3 pi / 4``, the root found
    past the wrap."""
    k, a = 0.2, 0.9
    response = sampled_loop.Response.of(_loop([[a]], [[1.0]], [[k]], [[0.0]]), DT)
    w = sampled_loop.crossing(response, np.array([1.0]), np.array([300.0]), lambda x: np.abs(x) - 1)
    assert abs(w[0] * DT / np.arccos((1 + a**2 - k**2) / (2 * a)) - 1) < 1e-12
    delay = sampled_loop.Response.of(_delay(4, 0.5), DT)
    w = sampled_loop.crossing(delay, np.array([1.0 / DT]), np.array([2.6 / DT]), lambda x: np.angle(-x), jump=np.pi)
    assert abs(w[0] * DT / (3 * np.pi / 4) - 1) < 1e-12


def test_margins_of_a_delayed_gain_are_the_closed_form():
    """``k z^-2``: the gain margin ``-20 log10 k`` (its phase crossover at ``w dt = pi / 2``), no gain crossing."""
    k = 0.25
    gm_db, pm_deg, gm_low_db, w_pm, stable = sampled_loop.margins(_delay(2, k), DT)
    assert abs(gm_db[0] + 20 * np.log10(k)) < 1e-9
    assert np.isinf(pm_deg[0]) and np.isinf(gm_low_db[0]) and np.isnan(w_pm[0]) and stable[0]
