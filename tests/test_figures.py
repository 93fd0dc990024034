"""The data behind the figures of ``make sim`` against python-control, and the decimation of long histories."""

import control
import numpy as np
import pytest
from conftest import shared_schedule

from slosh.gnc.autopilot import LoopConfig
from slosh.gnc.design import design
from slosh.gnc.linear import linearize
from slosh.gnc.stability import open_loop, plant_zoh
from slosh.sim.figures import ENVELOPE_BINS, _attitude_steps, _envelope, _loop_response

CONFIG = LoopConfig()
TIMES = np.array([22.0, 75.0, 120.0])


@pytest.fixture(scope="module")
def linear():
    schedule = shared_schedule("default")
    return schedule, design(schedule, CONFIG, TIMES), linearize(schedule, TIMES)


@pytest.mark.parametrize("rigid", [True, False], ids=["rigid", "slosh"])
def test_attitude_step_equals_python_control(linear, rigid):
    """fig5: q after a unit attitude step, against step_response of G_q z^-d A feedback(1, L) (1e-8 of its peak)."""
    schedule, gains, lin = linear
    tfs = lin.pitch_tf_rigid if rigid else lin.pitch_tf
    dt = CONFIG.dt
    T = np.arange(2000) * dt
    q = _attitude_steps(schedule, gains, CONFIG, tfs, TIMES, T.size)
    for k, t in enumerate(TIMES):
        kp, ki, kd = gains.at(t)
        attitude = control.tf([kp + ki * dt, -kp], [1, -1], dt)
        delay = control.tf([1], [1] + [0] * CONFIG.delay_steps, dt)
        loop = open_loop(tfs[k], schedule.vehicle.actuator, (kp, ki, kd), CONFIG)
        to_q = plant_zoh(tfs[k], schedule.vehicle.actuator, dt)[0, :]
        closed = control.ss(to_q) * control.ss(delay) * control.ss(attitude) * control.feedback(1, loop)
        expected = np.squeeze(control.step_response(closed, T=T).outputs)
        np.testing.assert_allclose(q[k], expected, rtol=0, atol=1e-8 * np.abs(expected).max())


def test_loop_response_equals_python_control(linear):
    """bode.png: L(e^{j w dt}) with slosh, against frequency_response of open_loop (1e-9 relative)."""
    schedule, gains, lin = linear
    omega = np.logspace(-1.5, np.log10(np.pi / CONFIG.dt) - 0.01, 300)
    response = _loop_response(schedule, gains, CONFIG, lin.pitch_tf, TIMES, omega)
    for k, t in enumerate(TIMES):
        loop = open_loop(lin.pitch_tf[k], schedule.vehicle.actuator, gains.at(t), CONFIG)
        expected = control.frequency_response(loop, omega).complex.ravel()
        np.testing.assert_allclose(response[k], expected, rtol=1e-9)


def test_envelope_keeps_every_bin_extreme_and_the_ends():
    """Each bin's minimum and maximum (a lone spike too) survive, in time order, with the first and last samples."""
    rng = np.random.default_rng(3)
    t = np.arange(15_007) * 0.01
    y = np.cumsum(rng.normal(size=t.size))
    y[4321] = 1e3  # a one-sample peak
    tk, yk = _envelope(t, y)
    assert yk.size < y.size / 3 and np.all(np.diff(tk) > 0)
    assert (tk[0], tk[-1]) == (t[0], t[-1]) and yk.max() == 1e3 and yk.min() == y.min()
    per = y.size // ENVELOPE_BINS
    kept = set(tk)
    for lo in range(0, per * (y.size // per), per):
        rows = slice(lo, lo + per)
        assert t[rows][np.argmin(y[rows])] in kept and t[rows][np.argmax(y[rows])] in kept
    np.testing.assert_array_equal(yk, np.interp(tk, t, y))  # the kept points are samples
    short = np.arange(3 * ENVELOPE_BINS - 1.0)
    assert _envelope(short, short)[0] is short  # too few samples per bin: drawn whole
    gap = y.copy()
    gap[10] = np.nan
    assert _envelope(t, gap)[1] is gap  # a gap is drawn as it is
