"""Tests of the autopilot's filters, pure updates, config and pole placement against independent references."""

import math

import casadi as ca
import control
import numpy as np
import pytest
from scipy import signal

from slosh.gnc.autopilot import (
    LoopConfig,
    initial_pid_state,
    initial_rate_filter_state,
    pid_update,
    rate_filter_state_names,
    rate_filter_update,
    second_order_lowpass,
)
from slosh.gnc.design import GainSchedule, place_gains
from slosh.gnc.sections import CASADI_OPS

DT = 0.01
FILTERS = [pytest.param(2 * math.pi * 25, 0.7, id="gyro"), pytest.param(10.0, 0.6, id="bending")]


@pytest.mark.parametrize("omega, zeta", FILTERS)
def test_lowpass_matches_continuous_at_natural_frequency_and_zero(omega, zeta):
    """freqz of the coefficients equals freqs of w^2/(s^2+2 z w s+w^2) at 0 and w (1e-12).

    In between, H_d(e^(j v dt)) = H_c(j c tan(v dt / 2)) with c = w / tan(w dt / 2):
    the prewarped Tustin map, checked at the loop band's frequencies to 1e-12.
    """
    b, a = second_order_lowpass(omega, zeta, DT)
    v = np.array([0.0, omega, 0.5, 3.0, 10.0])
    warped = np.concatenate([[0.0, omega], omega / math.tan(omega * DT / 2) * np.tan(v[2:] * DT / 2)])
    _, h_d = signal.freqz(b, a, worN=v * DT)
    _, h_c = signal.freqs([omega**2], [1, 2 * zeta * omega, omega**2], worN=warped)
    np.testing.assert_allclose(h_d, h_c, rtol=1e-12)
    _, exact = signal.freqs([omega**2], [1, 2 * zeta * omega, omega**2], worN=v[:2])
    np.testing.assert_allclose(h_d[:2], exact, rtol=1e-12)


@pytest.mark.parametrize("omega, zeta", FILTERS)
def test_lowpass_equals_scipy_bilinear_with_prewarped_rate(omega, zeta):
    """Tustin prewarped at w is scipy's bilinear at the sampling rate w / (2 tan(w dt / 2))."""
    fs = omega / (2 * math.tan(omega * DT / 2))
    b_ref, a_ref = signal.bilinear([omega**2], [1, 2 * zeta * omega, omega**2], fs=fs)
    b, a = second_order_lowpass(omega, zeta, DT)
    np.testing.assert_allclose(b, b_ref / a_ref[0], rtol=0, atol=1e-14)
    np.testing.assert_allclose(a, a_ref / a_ref[0], rtol=0, atol=1e-14)


def test_rate_filter_update_equals_lfilter_cascade():
    """Sample by sample, the pure update equals scipy.signal.lfilter of gyro then bending filter."""
    cfg = LoopConfig()
    u = np.random.default_rng(1).normal(size=2000)
    ref = u
    for omega, zeta in ((cfg.gyro_omega, cfg.gyro_zeta), (cfg.bending_omega, cfg.bending_zeta)):
        ref = signal.lfilter(*second_order_lowpass(omega, zeta, cfg.dt), ref)
    state, out = initial_rate_filter_state(cfg), np.empty_like(u)
    for k, x in enumerate(u):
        state, out[k] = rate_filter_update(state, x, cfg)
    np.testing.assert_allclose(out, ref, rtol=0, atol=1e-12)
    assert len(state) == len(rate_filter_state_names())


def test_rate_filter_initial_state_is_steady():
    """From the steady state at 0.1 rad/s a constant 0.1 rad/s input gives 0.1 rad/s out."""
    cfg = LoopConfig()
    state = initial_rate_filter_state(cfg, 0.1)
    for _ in range(50):
        state, y = rate_filter_update(state, 0.1, cfg)
        assert y == pytest.approx(0.1, abs=1e-14)


def test_pid_update_equals_sum_formula_unclamped():
    """Kp e + Ki dt cumsum(e) - Kd r (integral includes the current sample) when no limit is hit."""
    rng = np.random.default_rng(2)
    e, r = 1e-3 * rng.normal(size=(2, 500))
    kp, ki, kd = 0.9, 0.2, 0.7
    ref = kp * e + ki * DT * np.cumsum(e) - kd * r
    state, out = initial_pid_state(), np.empty_like(e)
    for k in range(e.size):
        state, out[k] = pid_update(state, e[k], 0.0, r[k], (kp, ki * DT, kd), 0.1)
    np.testing.assert_allclose(out, ref, rtol=0, atol=1e-15)


def test_pid_integral_and_command_clamped_at_gimbal_limit():
    """A persistent error winds the integral term up to the limit and no further; it unwinds at once."""
    limit, state = 0.1, initial_pid_state()
    for _ in range(1000):
        state, delta = pid_update(state, 1.0, 0.0, 0.0, (0.5, 0.01, 0.3), limit)
    assert state[0] == limit and delta == limit
    state, delta = pid_update(state, -0.05, 0.0, 0.0, (0.5, 0.01, 0.3), limit)
    assert state[0] == pytest.approx(limit - 0.0005) and delta == pytest.approx(limit - 0.0005 - 0.025)


def test_casadi_updates_equal_numpy():
    """The same update code on casadi.SX evaluates to the numpy result within 1e-12."""
    cfg = LoopConfig()
    rng = np.random.default_rng(3)
    xs, ps = ca.SX.sym("x", 4), ca.SX.sym("p", 1)
    u, th_c, th, r, kp, ki, kd = (ca.SX.sym(n) for n in ("u", "thc", "th", "r", "kp", "ki", "kd"))
    new_x, y = rate_filter_update(xs, u, cfg, CASADI_OPS)
    new_p, d = pid_update(ps, th_c, th, r, (kp, ki, kd), 0.1, CASADI_OPS)
    f = ca.Function("f", [xs, u, ps, th_c, th, r, kp, ki, kd], [new_x, y, new_p, d])
    for _ in range(20):
        x0, u0 = rng.normal(size=4), rng.normal()
        p0, args = rng.normal(scale=0.08, size=1), rng.normal(scale=0.1, size=6)
        out = [np.asarray(v).ravel() for v in f(x0, u0, p0, *args)]
        ref_x, ref_y = rate_filter_update(x0, u0, cfg)
        ref_p, ref_d = pid_update(p0, *args[:3], tuple(args[3:]), 0.1)
        np.testing.assert_allclose(np.concatenate(out), np.concatenate([ref_x, [ref_y], ref_p, [ref_d]]),
                                   rtol=0, atol=1e-12)


def test_place_gains_puts_continuous_rigid_poles_on_target():
    """control.feedback of the continuous rigid attitude loop has the three target poles (1e-9)."""
    num, den = [3.3, 0.025], [1.0, 5.2e-3, -0.0256]  # q/delta of an aero-unstable rigid vehicle
    wc, zc, f = 1.5, 0.7, 0.2
    kp, ki, kd, extra = place_gains(num, den, wc, zc, f)
    g = control.tf(num, den)
    s = control.tf("s")
    loop = (kp + ki / s) * g / s + kd * g
    poles = control.feedback(loop, 1).poles()
    target = np.concatenate([np.roots([1, 2 * zc * wc, wc**2]), [-f * wc], extra])
    for p in target:
        assert np.min(np.abs(poles - p)) < 1e-9 * wc
    assert extra.real < 0 and abs(extra[0] + num[1] / num[0]) < 0.2 * num[1] / num[0]  # near the zero


def test_gain_schedule_interpolates_linearly():
    g = GainSchedule(t=np.array([0.0, 10.0]), kp=np.array([1.0, 2.0]), ki=np.array([0.1, 0.3]),
                     kd=np.array([0.5, 0.1]), mu_c=np.ones(2), mu_alpha=np.zeros(2), dt=DT)
    np.testing.assert_allclose(g.at(2.5), (1.25, 0.15, 0.4))
    np.testing.assert_allclose(np.array(g.at([0.0, 5.0, 20.0])), [[1, 1.5, 2], [0.1, 0.2, 0.3], [0.5, 0.3, 0.1]])
    np.testing.assert_allclose(g.pid_gains(5.0), (1.5, 0.2 * DT, 0.3))


def test_from_mapping_accepts_and_keeps_defaults():
    cfg = LoopConfig.from_mapping({"bending_omega": 12, "delay_steps": 2}, "s.toml")
    assert cfg.bending_omega == 12 and cfg.delay_steps == 2 and cfg.dt == LoopConfig().dt


@pytest.mark.parametrize("key, value, rule", [
    ("gain", 1.0, "unknown key"),
    ("dt", 0.0, "(0, 1]"),
    ("gyro_omega", 400.0, "Nyquist"),
    ("bending_zeta", -0.1, "(0, 2]"),
    ("bending_omega", "10", "finite number"),
    ("omega_c", 20.0, "bending_omega"),
    ("zeta_c", True, "finite number"),
    ("delay_steps", 1.5, "integer"),
    ("integral_fraction", 1.0, "[0, 1)"),
    ("pm_min_deg", math.nan, "finite number"),
])
def test_bad_config_is_one_line_naming_key(key, value, rule):
    with pytest.raises(ValueError) as info:
        LoopConfig.from_mapping({key: value}, "scenario.toml")
    message = str(info.value)
    assert "\n" not in message and message.startswith(f"scenario.toml: autopilot.{key} = {value!r}: ")
    assert rule in message


def test_direct_construction_is_validated():
    with pytest.raises(ValueError, match=r"^LoopConfig: autopilot.gyro_zeta = 0: "):
        LoopConfig(gyro_zeta=0)
