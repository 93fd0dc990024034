"""Bending margins of the sampled loop and the designed bending notch, against python-control's own loop."""

from functools import cache
from types import SimpleNamespace

import control
import numpy as np
import pytest
from conftest import shared_schedule

from slosh.errors import InputError
from slosh.gnc.autopilot import LoopConfig, second_order_lowpass
from slosh.gnc.bending_filter import TARGET_DAMPING, TARGET_GM_DB, BendingFilter, design_bending_filter, notch_sections
from slosh.gnc.design import design
from slosh.gnc.linear import linearize, pitch_coefficients
from slosh.gnc.placement import design_placement
from slosh.gnc.prior import slosh_prior
from slosh.gnc.stability import BENDING_BAND, bending_margins, flexible_margins, open_loop, rigid_margins, slosh_dampings
from slosh.plant import Plant
from slosh.sim.loop import scenario_bending_filter
from slosh.sim.scenario import loads_scenario

CONFIG = LoopConfig()
TIMES = np.linspace(0.0, 140.0, 6)  # a coarse schedule keeps the design cheap; every point is checked


@cache
def placed():
    """Gains and slosh placement of the default vehicle on :data:`TIMES`."""
    schedule = shared_schedule("default")
    gains = design(schedule, CONFIG, TIMES)
    return gains, design_placement(schedule, gains, CONFIG, slosh_prior(schedule), points=len(TIMES))


@cache
def designed():
    """Gains, slosh placement and bending filter of the default vehicle on :data:`TIMES`."""
    schedule = shared_schedule("default")
    gains, placement = placed()
    prior = slosh_prior(schedule)
    offset, rho = placement.at(gains.t)
    notch = [(o * f,) if o > 0 else () for o, f in zip(offset, prior.at(gains.t))]
    return schedule, gains, notch, rho, design_bending_filter(schedule, gains, CONFIG, placement, prior)


def _loop(tf, gains, t, notch=(), rho=0.98, imu=None):
    """python-control's loop (:func:`open_loop`, a state space) with the sections of ``imu`` ``(k, 5)`` in series."""
    loop = open_loop(tf, shared_schedule("default").vehicle.actuator, tuple(float(g) for g in gains.at(t)), CONFIG,
                     notch, rho)
    for b0, b1, b2, a1, a2 in () if imu is None else imu:
        loop = control.ss(control.tf([b0, b1, b2], [1.0, a1, a2], CONFIG.dt)) * loop
    return loop


def _response(loop, w):
    """``C (zI - A)^-1 B + D`` of python-control's matrices at ``z = exp(j w dt)`` (by hand, batched)."""
    z = np.exp(1j * np.asarray(w, float) * CONFIG.dt)
    A, B, C, D = (np.asarray(m) for m in (loop.A, loop.B, loop.C, loop.D))
    x = np.linalg.solve(z[:, None, None] * np.eye(A.shape[0]) - A, np.broadcast_to(B, (z.size,) + B.shape))
    return (C @ x)[:, 0, 0] + D[0, 0]


def test_bending_gain_is_the_loop_peak_of_python_control():
    schedule, gains, _, _, _ = designed()
    t = np.array([0.0, 84.0])
    notch = notch_sections([3.2, 3.9], 0.85, CONFIG.dt)[:, None, :]  # on the band's flank: a peak of its own
    for imu in (None, notch):
        m = bending_margins(schedule, gains, 1, CONFIG, t, imu=imu)
        lin = linearize(schedule, t, bending=1)
        for k in range(t.size):
            loop = _loop(lin.pitch_tf[k], gains, t[k], imu=None if imu is None else imu[k])
            f = m.frequency[k, 0]
            assert abs(f - lin.bending_frequency[k, 0]) == 0
            at_peak = _response(loop, [m.w_peak[k, 0]])[0]
            peak = abs(at_peak)
            assert 20 * np.log10(peak) == pytest.approx(m.gain_db[k, 0], abs=1e-8)
            assert np.angle(at_peak, deg=True) == pytest.approx(m.phase_deg[k, 0], abs=1e-6)
            # nothing in the band is higher: a dense independent grid
            grid = 2 * np.pi * f * np.geomspace(1 / BENDING_BAND, BENDING_BAND, 4001)
            assert np.abs(_response(loop, grid)).max() <= peak * (1 + 1e-6)
            # closed loop by python-control
            assert m.stable[k] == bool(np.all(np.abs(control.feedback(loop, 1).poles()) < 1))


def test_phase_margin_above_0_db_against_python_control():
    schedule, gains, _, _, _ = designed()
    t = np.array([0.0])
    m = bending_margins(schedule, gains, 1, CONFIG, t)  # the 10 rad/s low-pass alone: +17 dB at lift-off
    assert m.gain_db[0, 0] > 10
    loop = _loop(linearize(schedule, t, bending=1).pitch_tf[0], gains, 0.0)
    f = m.frequency[0, 0]
    grid = 2 * np.pi * f * np.geomspace(1 / BENDING_BAND, BENDING_BAND, 4001)
    L = _response(loop, grid)
    cross = np.flatnonzero(np.diff(np.sign(np.abs(L) - 1)))
    pm = min(180 - abs(np.degrees(np.angle(L[i]))) for i in cross)
    assert m.pm_deg[0, 0] == pytest.approx(pm, abs=0.05)


def test_a_mode_the_loop_cannot_see_changes_nothing():
    """Mode shape and slopes at the gimbal, gyro and tanks zero: the loop is the slosh loop, the mode stays put."""
    schedule, gains, notch, rho, _ = designed()
    t = gains.t
    lin0 = linearize(schedule, t)
    p = schedule.flexible_params(t, 1).copy()
    plant = Plant(schedule.modes, 1)
    for name in ("phi_g1", "sigma_g1", "sigma_gyro1", "phi_s1_b1", "phi_s2_b1"):
        p[plant.param_names.index(name)] = 0.0
    num, den = pitch_coefficients(p, schedule.axial_air_speed(t), schedule.modes, 1)
    tfs = [control.tf(np.trim_zeros(num[:, k], "f"), den[:, k]) for k in range(t.size)]
    omega, zeta = p[plant.param_names.index("omega_b1")], p[plant.param_names.index("zeta_b1")]
    lin = SimpleNamespace(t=t, pitch_tf=tfs, slosh_frequency=lin0.slosh_frequency, slosh_damping=lin0.slosh_damping,
                          bending_frequency=(omega / (2 * np.pi))[:, None], bending_damping=zeta[:, None])
    m = flexible_margins(lin, schedule.vehicle.actuator, gains, CONFIG, notch, rho)
    # the mode's pole does not move: the damping is the structure's own
    np.testing.assert_allclose(m.damping[:, 0], zeta, rtol=1e-6)
    sd = slosh_dampings(schedule, gains, {"placed": {"notch": notch, "rho": rho}}, CONFIG, t)["placed"]
    np.testing.assert_allclose(m.slosh_damping, sd.damping, atol=1e-7)
    for k in range(t.size):
        # the "bending" gain is the slosh loop's own in the band, from python-control without any mode
        loop = _loop(lin0.pitch_tf[k], gains, t[k], notch[k], rho[k])
        grid = 2 * np.pi * omega[k] / (2 * np.pi) * np.geomspace(1 / BENDING_BAND, BENDING_BAND, 2001)
        assert m.gain_db[k, 0] == pytest.approx(20 * np.log10(np.abs(_response(loop, grid)).max()), abs=1e-4)


def test_rate_sections_path_is_the_config_lowpass():
    """The low-pass given as sections reproduces the rigid margins of the config's own path."""
    schedule, gains, _, _, _ = designed()
    b, a = second_order_lowpass(CONFIG.bending_omega, CONFIG.bending_zeta, CONFIG.dt)
    sections = np.tile([*b, a[1], a[2]], (gains.t.size, 1, 1))
    ref, alt = rigid_margins(schedule, gains, CONFIG), rigid_margins(schedule, gains, CONFIG, rate=sections)
    for name in ("gm_db", "pm_deg", "gm_low_db", "w_pm"):
        np.testing.assert_allclose(getattr(alt, name), getattr(ref, name), rtol=1e-9)
    # and an identity filter on the sensed signals changes nothing
    one = np.tile([1.0, 0.0, 0.0, 0.0, 0.0], (gains.t.size, 1, 1))
    np.testing.assert_allclose(rigid_margins(schedule, gains, CONFIG, imu=one).pm_deg, ref.pm_deg, rtol=1e-9)


def test_designed_filter_meets_the_targets_by_closed_loop_eigenvalues():
    schedule, gains, notch, rho, flt = designed()
    t = gains.t
    lin = linearize(schedule, t, bending=schedule.vehicle.elastic_modes)
    imu = flt.sections(t)
    # the default vehicle's design keeps the rate low-pass (docs/bending.md), so open_loop's loop is the one flown
    assert flt.lowpass
    for k in range(t.size):
        loop = _loop(lin.pitch_tf[k], gains, t[k], notch[k], rho[k], imu[k])
        z = control.feedback(loop, 1).poles()
        assert np.all(np.abs(z) < 1), t[k]
        s = np.log(z.astype(complex)) / CONFIG.dt
        ol = 2 * np.pi * lin.bending_frequency[k, 0]
        near = s[(s.imag > 0) & (np.abs(np.abs(s) / ol - 1) < 0.25)]
        zeta = (-near.real / np.abs(near)).min()
        # gain-stabilized, the mode keeps the structure's damping: the target where the structure has it
        assert zeta >= min(TARGET_DAMPING, 0.995 * lin.bending_damping[k, 0]), t[k]
        grid = ol * np.geomspace(1 / BENDING_BAND, BENDING_BAND, 3001)
        assert -20 * np.log10(np.abs(_response(loop, grid)).max()) >= TARGET_GM_DB, t[k]
    m = flt.rigid
    assert np.all(m.stable & (m.gm_db >= CONFIG.gm_min_db) & (m.pm_deg >= CONFIG.pm_min_deg))


def test_filter_follows_the_mode_and_holds_outside():
    _, gains, _, _, flt = designed()
    f, r = flt.at([-10.0, gains.t[0], 0.5 * (gains.t[1] + gains.t[2]), 1e3])
    assert f[0] == f[1] == flt.frequency[0] and f[-1] == flt.frequency[-1]
    assert f[2] == pytest.approx(0.5 * (flt.frequency[1] + flt.frequency[2]))
    # unit gain at 0 and Nyquist, zero at the notch: the difference equation's coefficients
    b0, b1, b2, a1, a2 = flt.sections([30.0])[0, 0]
    for z, gain in ((1.0, 1.0), (-1.0, 1.0), (np.exp(2j * np.pi * flt.at([30.0])[0][0] * CONFIG.dt), 0.0)):
        assert abs((b0 + b1 / z + b2 / z**2) / (1 + a1 / z + a2 / z**2)) == pytest.approx(gain, abs=1e-12)
    assert isinstance(flt, BendingFilter)


def test_bad_input_is_one_line():
    schedule, gains, _, _, _ = designed()
    n = gains.t.size
    cases = [
        (lambda: bending_margins(schedule, gains, 1, CONFIG, rate=np.zeros((n, 5))), "rate"),
        (lambda: bending_margins(schedule, gains, 1, CONFIG, imu=np.full((n, 1, 5), np.nan)), "imu"),
        (lambda: bending_margins(schedule, gains, 1, CONFIG, imu=np.tile([1, 0, 0, 0, 1.5], (n, 1, 1))), "imu"),
        (lambda: rigid_margins(schedule, gains, CONFIG, rate=np.zeros((n + 1, 0, 5))), "rate"),
        (lambda: bending_margins(schedule, gains, 3, CONFIG), "bending"),
        (lambda: design_bending_filter(schedule, gains, CONFIG, None, None, widths=(0.9, 1.0)), "widths"),
        (lambda: design_bending_filter(shared_schedule("textbook"), gains, CONFIG, None, None), "bending"),
        (lambda: bending_margins(shared_schedule("textbook"), gains, 1, CONFIG), "bending"),
    ]
    for call, field in cases:
        with pytest.raises(InputError) as err:
            call()
        assert "\n" not in str(err.value) and err.value.field == field


def test_fixed_filter_is_the_design_held_at_max_q():
    """``bending_filter = "fixed"``: the notch of the design point nearest maximum dynamic pressure (found here on
    a fine grid of the schedule's dynamic pressure) at every time, the designed one's there."""
    schedule, gains, _, _, flt = designed()
    scenario = loads_scenario('vehicle = "default"\n[simulation]\nbending = 2\nbending_filter = "fixed"\n', "s.toml", "s")
    fixed = scenario_bending_filter(schedule, scenario, CONFIG, gains, placed()[1])
    grid = np.linspace(schedule.t_start, schedule.t_end, 3001)
    t_q = grid[np.argmax(schedule.qbar(grid))]
    k = np.argmin(np.abs(flt.t - t_q))
    f, rho = fixed.at(np.linspace(-5.0, 160.0, 34))
    assert np.all(f == flt.frequency[k]) and np.all(rho == flt.rho[k])
    assert flt.frequency.max() - flt.frequency.min() > 2.0  # the designed notch moves: there is something to hold
    assert fixed.lowpass == flt.lowpass and fixed.rigid is None


def test_fixed_notch_loses_the_mode_where_it_has_moved():
    """The held max-q notch keeps the designed margins at its own point, and loses them where the mode has moved
    by 14 %: at 84 s (mode 1 at about 3.9 Hz, the notch at 3.4 Hz) the closed loop is unstable, where the
    designed notch keeps at least 6 dB (docs/bending.md)."""
    schedule, gains, notch, rho, flt = designed()
    k = int(np.argmin(np.abs(gains.t - 56.0)))
    fixed = flt.held(gains.t[k])
    t = gains.t[[k, k + 1]]
    margins = {name: bending_margins(schedule, gains, 2, CONFIG, t, [notch[k], notch[k + 1]], rho[[k, k + 1]],
                                     imu=f.sections(t))
               for name, f in (("designed", flt), ("fixed", fixed))}
    d, x = margins["designed"], margins["fixed"]
    assert x.margin_db[0, 0] == pytest.approx(d.margin_db[0, 0], abs=1e-9) and x.stable[0]
    assert abs(fixed.at(t[1])[0][0] / x.frequency[1, 0] - 1) > 0.1
    assert d.stable[1] and d.margin_db[1, 0] >= TARGET_GM_DB
    assert not x.stable[1]
