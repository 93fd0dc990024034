"""Schedule and nominal trajectory against closed forms and independent integrations."""

import numpy as np
import pytest
from ambiance import Atmosphere
from scipy.integrate import solve_ivp

from slosh.plant import Plant
from slosh.vehicle.environment import G0, R_E
from slosh.vehicle.trajectory import pitch_command, pitch_knots


@pytest.fixture(scope="module")
def default(default_schedule):
    return default_schedule


@pytest.fixture(scope="module")
def textbook(textbook_schedule):
    return textbook_schedule


def named(schedule, t):
    return dict(zip(schedule.param_names, schedule.params(t)))


def test_param_names_and_shapes(default, textbook):
    assert default.modes == 2 and default.mode_labels == ("LOX mode 1", "RP-1 mode 1")
    assert textbook.modes == 1
    for s in (default, textbook):
        assert s.param_names == Plant(s.modes).param_names
        n_p = len(s.param_names)
        assert s.params(1.0).shape == (n_p,)
        assert s.params(np.linspace(0, 10, 7)).shape == (n_p, 7)
        np.testing.assert_allclose(s.params(np.array([1.0, 2.0]))[:, 0], s.params(1.0))


def test_params_feed_the_plant(default):
    plant = Plant(default.modes)
    t = np.linspace(0, 140, 8)
    x = np.zeros((len(plant.state_names), len(t)))
    x[3], x[5], x[7] = np.cos(np.pi / 4), np.sin(np.pi / 4), default.speed(t) + 1.0
    xdot = plant.rhs(x, np.zeros((2, len(t))), default.params(t))
    assert xdot.shape == x.shape and np.all(np.isfinite(xdot))


def test_textbook_is_the_constant_lumped_case(textbook):
    p = named(textbook, 42.0)
    expected = dict(m=15000, I_xx=1e4, I_yy=9e5, I_zz=9e5, T=9e5, x_g=-6, m_s1=1000, x_s1=3,
                    omega_y1=2, omega_z1=2, zeta_y1=0.005, zeta_z1=0.005, S_ref=0, g0=G0, R_e=R_E)
    assert {k: p[k] for k in expected} == pytest.approx(expected)


def test_vertical_rise_matches_an_independent_integration(textbook):
    # No aerodynamics, constant mass and thrust: h'' = T / M - g0 (R_e / (R_e + h))^2.
    total = 15000.0 + 1000.0
    sol = solve_ivp(lambda t, y: [y[1], 9e5 / total - G0 * (R_E / (R_E + y[0])) ** 2], (0, 100), [0, 0],
                    rtol=1e-11, atol=1e-9, dense_output=True)
    t = np.array([5.0, 20.0, 60.0, 100.0])
    h, v = sol.sol(t)
    np.testing.assert_allclose(textbook.altitude(t), h, rtol=1e-8)
    np.testing.assert_allclose(textbook.speed(t), v, rtol=1e-8)
    np.testing.assert_allclose(textbook.accel(t), 9e5 / total)
    np.testing.assert_allclose(textbook.theta(t), np.pi / 2)


def test_pitch_program_points_and_rates(default):
    program = default.vehicle.pitch_program
    knots = pitch_knots(program)
    theta, rate = pitch_command(knots, np.array([4.0, 10.0, 30.0, 60.0, 200.0]))
    np.testing.assert_allclose(np.degrees(theta), [90, 88.5, 75, 55.5, 28.5])
    np.testing.assert_allclose(np.degrees(rate), [0, -3 / 4, (55.5 - 75) / 30, (42.5 - 55.5) / 30, 0])
    np.testing.assert_allclose(np.degrees(default.theta([30.0, 90.0])), [75, 42.5])


def test_pitch_plane_flight_matches_an_inertial_point_mass(default):
    """The plant-based flight against an inertial-frame point mass under the same loads."""
    v = default.vehicle
    wind = v.wind

    def rhs(t, y):
        x, h, vx, vh = y
        total = 120000.0 - 600.0 * t
        theta = pitch_command(pitch_knots(v.pitch_program), t)[0]
        axis, normal = np.array([np.cos(theta), np.sin(theta)]), np.array([np.sin(theta), -np.cos(theta)])
        air = np.array([vx - np.interp(h, wind.altitude, wind.wind_x), vh])
        atmosphere = Atmosphere(np.clip(h, -5000, 81000))
        rho, sound = atmosphere.density[0], atmosphere.speed_of_sound[0]
        mach = np.hypot(*air) / sound
        c_a, c_n = np.interp(mach, v.aero.mach, v.aero.C_A), np.interp(mach, v.aero.mach, v.aero.C_N_alpha)
        k = 0.5 * rho * v.aero.S_ref * np.hypot(*air)
        force = v.engine.thrust * axis - k * (c_a * (air @ axis) * axis + c_n * (air @ normal) * normal)
        g = G0 * (R_E / (R_E + h)) ** 2
        return [vx, vh, force[0] / total, force[1] / total - g]

    sol = solve_ivp(rhs, (0, 150), [0, 0, 0, 0], max_step=1.0, rtol=1e-7, dense_output=True)
    t = np.array([30.0, 60.0, 100.0, 150.0])
    x, h, vx, vh = sol.sol(t)
    # Measured 1e-3: parameters held over 0.1 s steps (first order; 2.5e-4 at 0.025 s).
    np.testing.assert_allclose(default.altitude(t), h, rtol=3e-3)
    np.testing.assert_allclose(default.speed(t), np.hypot(vx, vh), rtol=3e-3)
    np.testing.assert_allclose(default.trajectory.downrange[np.searchsorted(default.trajectory.t, t)], x, rtol=1e-2)


def test_lift_off_slosh_frequency_from_thrust_over_mass(default):
    p = named(default, 0.0)
    a = 1.8e6 / 120000.0  # at rest: no drag
    assert default.accel(0.0) == pytest.approx(a)
    h = 63000 / (1141 * np.pi * 1.5**2)
    xi = 1.8412
    omega = np.sqrt(xi * a / 1.5 * np.tanh(xi * h / 1.5))
    assert p["omega_y1"] == p["omega_z1"] == pytest.approx(omega, rel=1e-4)
    assert p["omega_y1"] / (2 * np.pi) == pytest.approx(0.683, abs=1e-3)
    assert p["zeta_y1"] == p["zeta_z1"] == 0.005


def test_stations_are_relative_to_o(default):
    # x_s - x_g does not depend on O: slosh-mass station minus gimbal station.
    p = named(default, 0.0)
    h, R, xi = 63000 / (1141 * np.pi * 1.5**2), 1.5, 1.8412
    station = 15.0 + h - 2 * R / xi * np.tanh(xi * h / (2 * R))
    assert p["x_s1"] - p["x_g"] == pytest.approx(station - 0.5, rel=1e-5)
    assert p["x_g"] < 0
    assert p["x_cp"] - p["x_g"] == pytest.approx(26.5 - 0.5)  # Mach 0 table entry


def test_flight_condition_at_the_nominal_altitude(default):
    t = np.array([20.0, 50.0, 80.0])
    p = named(default, t)
    h = default.altitude(t)
    np.testing.assert_allclose(p["rho"], Atmosphere(h).density, rtol=1e-6)
    wind = default.vehicle.wind
    np.testing.assert_allclose(p["wind_x"], np.interp(h, wind.altitude, wind.wind_x))
    np.testing.assert_allclose(p["C_A"], np.interp(default.mach(t), default.vehicle.aero.mach, default.vehicle.aero.C_A))


def test_schedule_is_continuous(default):
    """Jumps between samples shrink with the sample spacing: no discontinuity."""
    def largest_jump(step):
        t = np.arange(0.0, default.t_end - 2.0, step)
        p = default.params(t)
        span = np.ptp(p, axis=1)
        keep = span > 0
        return np.max(np.abs(np.diff(p[keep], axis=1)), axis=1) / span[keep]

    coarse, fine = largest_jump(0.04), largest_jump(0.02)
    assert np.all(fine <= 0.6 * coarse + 1e-12)
    assert np.all(coarse < 0.01)
