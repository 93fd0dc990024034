"""The data behind the figures of ``make sim`` against python-control, and the decimation of long histories."""

import dataclasses

import control
import numpy as np
import pytest
from conftest import shared_schedule

from slosh.gnc.autopilot import LoopConfig
from slosh.gnc.bending_filter import BendingFilter
from slosh.gnc.design import design
from slosh.gnc.linear import linearize
from slosh.gnc.stability import bending_margins, open_loop, plant_zoh
from slosh.sim.closed_loop import run_cases
from slosh.sim.figures import (
    ENVELOPE_BINS,
    _attitude_steps,
    _bending_gain_margins,
    _envelope,
    _gyro_spectrogram,
    _loop_response,
    _max_q_loop,
)
from slosh.sim.scenario import load_scenario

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


def test_gyro_spectrogram_peaks_at_the_bending_mode():
    """bending_spectrogram.png: a 20 s flight under the rate low-pass alone, where the first mode grows from lift-off
    (docs/bending.md); the gyro's power, averaged over the segments, peaks within a bin (0.25 Hz) of the flexible
    pitch model's bending pole, 30 times above the power at 1/1.3 and 1.3 times that frequency (achieved: 159, 153)."""
    schedule = shared_schedule("default")
    scenario = dataclasses.replace(load_scenario("default"), bending=1, bending_filter="lowpass")
    config = LoopConfig.from_mapping(scenario.autopilot | {"dt": scenario.dt}, scenario.source)
    gains = design(schedule, config, [0.0, 10.0, 20.0])
    flight = run_cases(schedule, scenario, ("pid",), gains, config, t_end=20.0)["pid"]
    t, f, power = _gyro_spectrogram(schedule, flight)
    assert t.size >= 8 and np.all((t > 0) & (t < 20))
    mean = power.mean(axis=1)
    f_b = float(linearize(schedule, [10.0], bending=1).bending_frequency.ravel()[0])
    band = (f > 1.5) & (f < 8.0)
    assert abs(f[band][np.argmax(mean[band])] - f_b) <= f[1] - f[0]
    at = lambda x: mean[np.argmin(np.abs(f - x))]  # noqa: E731
    assert at(f_b) > 30 * at(f_b / 1.3) and at(f_b) > 30 * at(1.3 * f_b)


def test_max_q_bode_is_python_controls_loop_with_the_notch_and_its_gain_margin(linear):
    """bending_bode.png: the loop with a bending notch, against open_loop in series with the notch's transfer
    function (1e-6: the flexible plant's higher-order polynomials lose digits in either conversion to a state
    space, 1.2e-8 to 2.7e-7 on the machines tried, with BLAS builds; a wrong term is off by order one), and its
    marked gain margin against bending_margins' refined peak (0.05 dB)."""
    schedule, gains, _ = linear
    tr = schedule.trajectory
    t_q = float(tr.t[np.argmax(tr.qbar)])
    f_q = 3.45  # a notch near the first mode at max q: a peak of its own on the band's flank
    flt = BendingFilter(t=np.array([0.0, 150.0]), frequency=np.array([f_q, f_q]), rho=np.array([0.9, 0.9]),
                        lowpass=True, dt=CONFIG.dt)
    t, loop, f_b = _max_q_loop(schedule, schedule, gains, CONFIG, 1, flt)
    assert t == t_q and f_b.shape == (1,)
    lin = linearize(schedule, [t_q], bending=1)
    b0, b1, b2, a1, a2 = flt.sections(t_q)[0, 0]
    expected = (control.ss(control.tf([b0, b1, b2], [1.0, a1, a2], CONFIG.dt))
                * open_loop(lin.pitch_tf[0], schedule.vehicle.actuator, gains.at(t_q), CONFIG))
    omega = 2 * np.pi * np.geomspace(0.05, 40.0, 200)
    np.testing.assert_allclose(control.frequency_response(loop, omega).complex.ravel(),
                               control.frequency_response(expected, omega).complex.ravel(), rtol=1e-6)
    margin, peak = _bending_gain_margins(loop, f_b)
    m = bending_margins(schedule, gains, 1, CONFIG, [t_q], imu=flt.sections([t_q]))
    assert f_b[0] == pytest.approx(m.frequency[0, 0], rel=1e-12)
    assert margin[0] == pytest.approx(m.margin_db[0, 0], abs=0.05)
    assert abs(peak[0] - m.w_peak[0, 0] / (2 * np.pi)) < 0.01 * f_b[0]
