"""Pitch transfer function, full linearization and trim (slosh.gnc.linear)."""

import json
import subprocess
import sys

import casadi as ca
import control
import numpy as np
import pytest
from scipy.linalg import eigvals

from slosh.errors import InputError
from slosh.gnc.linear import TrimError, linearize, pitch_coefficients, pitch_tf, reference_state, trim
from slosh.plant import Plant
from slosh.vehicle.definition import VEHICLE_DIR
from slosh.vehicle.schedule import Schedule


@pytest.fixture(scope="module")
def default(default_schedule):
    return default_schedule


@pytest.fixture(scope="module")
def textbook(textbook_schedule):
    return textbook_schedule


def random_pitch_params(rng, modes):
    values = dict(m=rng.uniform(2e4, 1e5), I_yy=rng.uniform(1e6, 1e7), T=rng.uniform(5e5, 2e6),
                  x_g=rng.uniform(-20, -5), S_ref=rng.uniform(3, 10), C_A=rng.uniform(0.2, 0.5),
                  C_N_alpha=rng.uniform(1.5, 3.5), x_cp=rng.uniform(-3, 10), rho=rng.uniform(0.05, 1.2))
    for i in range(1, modes + 1):
        values.update({f"m_s{i}": rng.uniform(500, 8000), f"x_s{i}": rng.uniform(-10, 8),
                       f"omega_z{i}": rng.uniform(3, 8), f"zeta_z{i}": rng.uniform(0.001, 0.05)})
    return values, rng.uniform(50, 800)


def pitch_jacobian_eigenvalues(values, u0, modes):
    """Eigenvalues of CasADi's Jacobian of the nonlinear plant, pitch block, at the reference."""
    plant = Plant(modes)
    full = dict.fromkeys(plant.param_names, 0.0) | values | {"I_xx": 1e4, "I_zz": values["I_yy"], "R_e": 6.371e6}
    for i in range(1, modes + 1):
        full[f"omega_y{i}"], full[f"zeta_y{i}"] = values[f"omega_z{i}"], values[f"zeta_z{i}"]
    p = plant.params(**full)
    x = ca.SX.sym("x", len(plant.state_names))
    J = ca.Function("J", [x], [ca.jacobian(plant.casadi_rhs(x, ca.DM.zeros(2), p), x)])
    x0 = np.zeros(len(plant.state_names))
    x0[3], x0[7] = 1.0, u0
    names = plant.state_names
    idx = [names.index(n) for n in ["w", "q"] + [f"e_z{i}" for i in range(1, modes + 1)]
           + [f"de_z{i}" for i in range(1, modes + 1)]]
    return np.linalg.eigvals(np.asarray(J(x0))[np.ix_(idx, idx)]), J, x0, plant, p


def mismatch(a, b):
    """Largest distance from a root of either set to the nearest root of the other (conjugates sort unstably)."""
    d = np.abs(np.subtract.outer(np.asarray(a), np.asarray(b)))
    return max(d.min(axis=0).max(), d.min(axis=1).max())


@pytest.mark.parametrize("modes", [1, 2, 3])
def test_transfer_function_poles_equal_eigenvalues_of_the_casadi_jacobian(modes):
    rng = np.random.default_rng(11 + modes)
    for _ in range(20):
        values, u0 = random_pitch_params(rng, modes)
        eig = pitch_jacobian_eigenvalues(values, u0, modes)[0]
        poles = pitch_tf(values, u0, modes).poles()
        assert poles.size == eig.size
        assert mismatch(poles, eig) <= 1e-10 * np.max(np.abs(eig))  # measured: 3.5e-13


@pytest.mark.parametrize("modes", [1, 2, 3])
def test_transfer_function_zeros_equal_invariant_zeros_of_the_casadi_jacobian(modes):
    """Zeros of q/delta_p against the finite generalized eigenvalues of the Rosenbrock pencil of the Jacobian."""
    rng = np.random.default_rng(31 + modes)
    for _ in range(10):
        values, u0 = random_pitch_params(rng, modes)
        _, J, x0, plant, p = pitch_jacobian_eigenvalues(values, u0, modes)
        x, u = ca.SX.sym("x", len(x0)), ca.SX.sym("u", 2)
        Ju = ca.Function("Ju", [x, u], [ca.jacobian(plant.casadi_rhs(x, u, p), u)])
        idx = [plant.index(n) for n in ["w", "q"] + [f"e_z{i}" for i in range(1, modes + 1)]
               + [f"de_z{i}" for i in range(1, modes + 1)]]
        A = np.asarray(J(x0))[np.ix_(idx, idx)]
        B = np.asarray(Ju(x0, np.zeros(2)))[idx, :1]
        k = len(idx)
        system = np.block([[A, B], [np.eye(k)[1:2], np.zeros((1, 1))]])  # output q
        pencil = np.block([[np.eye(k), np.zeros((k, 1))], [np.zeros((1, k + 1))]])
        lam = eigvals(system, pencil)
        zeros = lam[np.isfinite(lam)]
        tf_zeros = pitch_tf(values, u0, modes).zeros()
        assert tf_zeros.size == zeros.size == 2 * modes + 1
        assert mismatch(tf_zeros, zeros) <= 1e-10 * np.max(np.abs(zeros))


def test_closed_form_coefficients_equal_the_numeric_route():
    """One mode: the generated a_n, a_d against SciPy's ss2tf of E^-1 A, E^-1 B, scaled by det(E)."""
    from scipy.signal import ss2tf

    rng = np.random.default_rng(2)
    plant = Plant(1)
    for _ in range(20):
        values, u0 = random_pitch_params(rng, 1)
        p = plant.params(**(dict.fromkeys(plant.param_names, 0.0) | values))
        num, den = pitch_coefficients(p, u0, 1)
        E, A, B = plant.pitch_state_space(p, u0)
        C = np.eye(1, E.shape[0], 1)  # q is the second pitch state
        num2, den2 = ss2tf(np.linalg.solve(E, A), np.linalg.solve(E, B)[:, None], C, 0.0)
        num2, den2 = num2[0, 1:] * np.linalg.det(E), den2 * np.linalg.det(E)
        # measured: 6e-15 and 3e-14 of the largest coefficient
        np.testing.assert_allclose(den2, den, rtol=0, atol=1e-12 * np.abs(den).max())
        np.testing.assert_allclose(num2, num, rtol=0, atol=1e-12 * np.abs(num).max())


def test_jacobian_agrees_with_finite_differences():
    rng = np.random.default_rng(3)
    values, u0 = random_pitch_params(rng, 2)
    _, J, x0, plant, p = pitch_jacobian_eigenvalues(values, u0, 2)
    x0 = x0 + rng.normal(scale=0.01, size=x0.size)
    x0[3:7] /= np.linalg.norm(x0[3:7])
    A = np.asarray(J(x0))
    h = 1e-6 * np.maximum(1.0, np.abs(x0))
    fd = np.column_stack([(plant.rhs(x0 + hk * e, [0, 0], p) - plant.rhs(x0 - hk * e, [0, 0], p)) / (2 * hk)
                          for hk, e in zip(h, np.eye(x0.size))])
    np.testing.assert_allclose(A, fd, rtol=1e-5, atol=1e-6 * np.abs(A).max())


def rigid_closed_form(v, u0):
    """q/delta of the rigid vehicle, written out by hand from m w' = Z_w w + m u0 q + T d, I q' = M_w w - T x_g d."""
    Z_w = -0.5 * v["rho"] * u0 * v["S_ref"] * v["C_N_alpha"]
    M_w = -Z_w * v["x_cp"]
    m, I_yy, T, x_g = v["m"], v["I_yy"], v["T"], v["x_g"]
    return control.tf([-T * x_g * m, T * (M_w + x_g * Z_w)], [I_yy * m, -I_yy * Z_w, -M_w * m * u0])


def test_vanishing_slosh_mass_recovers_the_rigid_transfer_function():
    rng = np.random.default_rng(4)
    w = np.logspace(-1, 1.5, 200)
    for _ in range(10):
        values, u0 = random_pitch_params(rng, 1)
        values["m_s1"] = 1e-9
        full = control.frequency_response(pitch_tf(values, u0, 1), w).complex
        rigid = control.frequency_response(rigid_closed_form(values, u0), w).complex
        np.testing.assert_allclose(full, rigid, rtol=1e-10)  # measured: 1.3e-12


def coupled_slosh_frequency(m, I_yy, m_s, x_s, omega, zeta, T):
    """Slosh pole of a rigid body without aerodynamics carrying one spring mass, reduced by hand.

    With the normal acceleration ``a = w' - u0 q`` of O and ``mu = m_s/(m + m_s)``,
    translation ``(m + m_s) a + m_s (e'' - x_s q') = 0``, rotation
    ``(I + m_s x_s^2) q' - m_s x_s (a + e'') + m_s a_x e = 0`` and slosh
    ``e'' + a - x_s q' + 2 zeta omega e' + omega^2 e = 0`` eliminate to
    ``((1 - mu) I / J) e'' + 2 zeta omega e' + (omega^2 + (1 - mu) m_s x_s a_x / J) e = 0``,
    ``J = I + (1 - mu) m_s x_s^2``, ``a_x = T / (m + m_s)``.
    """
    mu, a_x = m_s / (m + m_s), T / (m + m_s)
    J = I_yy + (1 - mu) * m_s * x_s**2
    mass, stiffness = (1 - mu) * I_yy / J, omega**2 + (1 - mu) * m_s * x_s * a_x / J
    frequency = np.sqrt(stiffness / mass)
    return frequency, 2 * zeta * omega / (2 * frequency * mass)


def test_textbook_slosh_pole_against_the_hand_reduced_closed_form(textbook):
    lin = linearize(textbook, 50.0)
    frequency, damping = coupled_slosh_frequency(15000.0, 9e5, 1000.0, 3.0, 2.0, 0.005, 9e5)
    poles = lin.poles[lin.poles.imag > 0.1]
    assert poles.size == 1
    assert abs(poles[0]) == pytest.approx(frequency, rel=1e-12)
    assert lin.slosh_frequency[0] == pytest.approx(frequency / (2 * np.pi), rel=1e-12)
    assert lin.slosh_damping[0] == pytest.approx(damping, rel=1e-10)
    zeros = lin.zeros[lin.zeros.imag > 0.1]
    assert abs(poles[0]) < abs(zeros[0]) < abs(poles[0]) * 1.1  # the zero just above it
    num, den = lin.pitch_tf.num[0][0], lin.pitch_tf.den[0][0]
    assert num[0] / den[0] == pytest.approx(9e5 * 6.0 / 9e5, rel=1e-12)  # T |x_g| / I_yy


def test_vectorized_linearize_equals_scalar_calls(default):
    times = np.array([10.0, 60.0, 120.0])
    many = linearize(default, times)
    for k, t in enumerate(times):
        one = linearize(default, t)
        np.testing.assert_allclose(many.poles[k], one.poles, rtol=1e-12)
        np.testing.assert_allclose(many.slosh_frequency[k], one.slosh_frequency, rtol=1e-12)
        assert many.coefficients["a_d1"][k] == one.coefficients["a_d1"]
    assert many.slosh_frequency.shape == (3, default.modes)


def spring_mass_poles(v, u0, modes):
    """Slosh poles of a rigid body carrying ``modes`` spring masses, with normal force and drag, written by hand.

    The equations of :func:`coupled_slosh_frequency` with one slosh row per tank
    and the rigid body's aerodynamic terms of :func:`rigid_closed_form`: with
    ``a = w' - u0 q``, ``M [a, q', e''] = [Z_w w, M_w w - sum m_s a_x e, -m_s (2 zeta omega e' + omega^2 e)]``,
    ``M`` the symmetric mass matrix of the translation, rotation and slosh
    coordinates, and ``a_x = (T - qbar S C_A) / (m + sum m_s)``.
    """
    m_s, x_s, omega, zeta = (np.array([v[f"{k}{i}"] for i in range(1, modes + 1)])
                             for k in ("m_s", "x_s", "omega_z", "zeta_z"))
    qbar_s = 0.5 * v["rho"] * u0**2 * v["S_ref"]
    Z_w = -0.5 * v["rho"] * u0 * v["S_ref"] * v["C_N_alpha"]
    a_x = (v["T"] - qbar_s * v["C_A"]) / (v["m"] + m_s.sum())
    n = modes
    M = np.zeros((n + 2, n + 2))
    M[0, 0], M[1, 1] = v["m"] + m_s.sum(), v["I_yy"] + (m_s * x_s**2).sum()
    M[0, 1] = M[1, 0] = -(m_s * x_s).sum()
    M[0, 2:] = M[2:, 0] = m_s
    M[1, 2:] = M[2:, 1] = -m_s * x_s
    M[2:, 2:] = np.diag(m_s)
    force = np.zeros((n + 2, 2 * n + 2))  # on the states [w, q, e, e']
    force[0, 0], force[1, 0] = Z_w, -Z_w * v["x_cp"]
    force[1, 2:n + 2] = -m_s * a_x
    force[2:, 2:n + 2], force[2:, n + 2:] = -np.diag(m_s * omega**2), -np.diag(2 * m_s * zeta * omega)
    acc = np.linalg.solve(M, force)
    A = np.zeros((2 * n + 2, 2 * n + 2))
    A[:2], A[2:n + 2, n + 2:], A[n + 2:] = acc[:2], np.eye(n), acc[2:]
    A[0, 1] += u0  # w' = a + u0 q
    lam = np.linalg.eigvals(A)
    return lam[lam.imag > 0.1]


def test_default_slosh_poles_equal_the_hand_written_spring_mass_model(default):
    """Along the default flight linearize's slosh poles are those of the two-tank spring-mass model written out by
    hand (spring_mass_poles); with the slosh masses vanishing (the case without the coupling) they are the bare
    tanks' own frequency and damping."""
    times = np.linspace(5, 140, 10)
    lin = linearize(default, times)
    for k, t in enumerate(times):
        values = dict(zip(default.param_names, default.params(t)))
        poles = lin.poles[k][lin.poles[k].imag > 0.1]
        assert mismatch(poles, spring_mass_poles(values, lin.u0[k], default.modes)) <= 1e-10 * np.abs(poles).max()  # 4e-15
        light = values | {f"m_s{i}": 1e-9 * values[f"m_s{i}"] for i in (1, 2)}
        omega, zeta = (np.array([values[f"{key}{i}"] for i in (1, 2)]) for key in ("omega_z", "zeta_z"))
        bare = omega * (-zeta + 1j * np.sqrt(1 - zeta**2))
        poles = pitch_tf(light, lin.u0[k], default.modes).poles()
        assert mismatch(poles[poles.imag > 0.1], bare) <= 1e-6 * omega.max()  # measured: 1.4e-10


def test_full_state_space_is_the_plant_jacobian_at_the_nominal_flight(default):
    lin = linearize(default, 60.0)
    assert lin.ss.nstates == len(default.plant.state_names)
    assert lin.ss.input_labels == ["delta_p", "delta_y"]
    # the slosh masses ride on springs, so a gimbal step accelerates the rigid part alone:
    # q_dot by T |x_g| / I_yy and w_dot by T / m
    p = dict(zip(default.param_names, default.params(60.0)))
    plant = default.plant
    assert lin.ss.B[plant.index("q"), 0] == pytest.approx(p["T"] * -p["x_g"] / p["I_yy"], rel=1e-12)
    assert lin.ss.B[plant.index("w"), 0] == pytest.approx(p["T"] / p["m"], rel=1e-12)


def test_pad_linearization_is_finite_and_the_plant_jacobian(default):
    """At rest on the pad (v_a = 0) the aerodynamic force is quadratic: its Jacobian vanishes there."""
    lin = linearize(default, 0.0)
    A = lin.ss.A
    assert np.all(np.isfinite(A)) and np.all(np.isfinite(lin.ss.B))
    plant = default.plant
    x0 = reference_state(default, 0.0, default.modes)[:, 0]
    p = default.params(0.0)
    h = 1e-5  # the central difference of |v| v is |h|: small against the tolerance
    fd = np.column_stack([(plant.rhs(x0 + h * e, [0, 0], p) - plant.rhs(x0 - h * e, [0, 0], p)) / (2 * h)
                          for e in np.eye(x0.size)])
    np.testing.assert_allclose(A, fd, rtol=1e-7, atol=1e-9 * np.abs(A).max())
    # no aerodynamic stiffness or damping at rest: the w column is the slosh coupling only
    v = plant.index("velocity")
    q_rows = [plant.index("q"), plant.index("w")]
    assert np.max(np.abs(A[np.ix_(q_rows, range(x0.size)[v])])) <= 1e-9


def test_pitch_model_uses_the_air_relative_speed_and_dynamic_pressure(default):
    t = 60.0
    lin = linearize(default, t)
    u_a, w_a = default.air_velocity(t)
    p = dict(zip(default.param_names, default.params(t)))
    # the wind triangle in the inertial frame, independently of the schedule's body components
    theta = default.theta(t)
    u, w = default.body_velocity(t)
    v_inertial = np.array([u * np.cos(theta) + w * np.sin(theta), -u * np.sin(theta) + w * np.cos(theta)])
    v_air = v_inertial - np.array([p["wind_x"], p["wind_z"]])
    assert np.hypot(u_a, w_a) == pytest.approx(np.hypot(*v_air), rel=1e-13)
    assert lin.u0 == pytest.approx(u_a, rel=1e-15)
    assert lin.u0 < default.speed(t) - 10  # a tail wind near max q: 471 against 485 m/s
    # dynamic pressure of the pitch model against the trajectory's air-relative one
    assert 0.5 * p["rho"] * (u_a**2 + w_a**2) == pytest.approx(default.qbar(t), rel=1e-9)


@pytest.mark.parametrize("t", [20.0, 60.0, 100.0])
def test_aerodynamic_pole_matches_the_full_jacobian_in_air_relative_coordinates(default, t):
    """The TF's divergence pole against the pitch block of the full Jacobian, with w_a = w - (C^T wind)_z.

    In a steady wind the air-relative motion is that of calm air, so the block is
    taken in the air-relative normal velocity; the inertial w block misses the
    ``q wind_x`` term of ``w_a'`` (1.5 % at 60 s). The pitch model is linearized
    about alpha = 0, the nominal flight flies at alpha_a (-3.3, -0.6 and 2.7 deg here):
    its normal-force slope carries ``1.5 alpha_a^2`` more, so the pole sits
    ``0.75 alpha_a^2`` lower: 8.5e-5 at 60 s (max q).
    """
    lin = linearize(default, t)
    plant = default.plant
    A = lin.ss.A
    x0 = reference_state(default, t, default.modes)[:, 0]
    p = default.params(t)
    wind = p[[plant.index(k) for k in ("wind_x", "wind_y", "wind_z")]]
    quat, i_w = plant.index("quaternion"), plant.index("w")
    grad = np.zeros(4)
    for k in range(4):
        d = np.zeros_like(x0)
        d[quat.start + k] = 1e-6
        grad[k] = ((plant.dcm(x0 + d).T @ wind)[2] - (plant.dcm(x0 - d).T @ wind)[2]) / 2e-6
    T = np.eye(x0.size)
    T[i_w, quat] = -grad  # dw_a = dw - d(C^T wind)_z/dq dq
    A_air = T @ A @ np.linalg.inv(T)
    idx = [plant.index(n) for n in ["w", "q", *plant.state_names[plant.index("e_z")],
                                    *plant.state_names[plant.index("de_z")]]]
    block = np.linalg.eigvals(A_air[np.ix_(idx, idx)]).real.max()
    pole = lin.pitch_tf.poles().real.max()
    u_a, w_a = default.air_velocity(t)
    alpha = np.arctan2(w_a, u_a)
    assert abs(pole / block - 1 + 0.75 * alpha**2) <= 1e-4
    if t == 60.0:
        assert abs(pole / block - 1) <= 2e-4
        inertial = np.linalg.eigvals(A[np.ix_(idx, idx)]).real.max()
        assert abs(pole / inertial - 1) > 0.01  # the inertial block is the wrong comparison


def test_trim_balances_the_pitch_plane(default):
    tr = trim(default, 60.0)
    assert tr.residual <= 1e-10
    assert abs(tr.delta_p) < default.vehicle.actuator.gimbal_limit
    # independent check: the pitch moment of the trimmed state vanishes in the plant
    xdot = default.plant.rhs(tr.state, [tr.delta_p, 0.0], default.params(60.0))
    assert abs(xdot[11]) <= 1e-10


def test_trim_outside_the_gimbal_limit_says_so(tmp_path):
    text = (VEHICLE_DIR / "default.toml").read_text().replace("gimbal_limit_deg = 6.0", "gimbal_limit_deg = 0.01")
    path = tmp_path / "tight.toml"
    path.write_text(text)
    with pytest.raises(TrimError, match="outside the gimbal limit"):
        trim(Schedule(path), 60.0)


def test_pitch_tf_names_missing_and_unknown_parameters():
    values, u0 = random_pitch_params(np.random.default_rng(0), 1)
    del values["x_cp"]
    values["x_cpp"] = 1.0
    with pytest.raises(ValueError, match="missing x_cp; unknown x_cpp"):
        pitch_tf(values, u0, 1)


def test_linearize_rejects_times_outside_the_schedule(default):
    with pytest.raises(InputError, match=r"^linearize: t = 200.0: must lie in the span 0 .. 150 s$"):
        linearize(default, [10.0, 200.0])


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "slosh", *args], capture_output=True, text=True)


def test_cli_prints_json_and_plots(tmp_path):
    png = tmp_path / "lin.png"
    run = run_cli("linearize", "--vehicle", "textbook", "--t", "10", "--json", "--plot", str(png))
    assert run.returncode == 0, run.stderr
    report = json.loads(run.stdout)
    assert len(report["num"]) == 3 and len(report["den"]) == 4  # the s = 0 root cancelled
    frequency, _ = coupled_slosh_frequency(15000.0, 9e5, 1000.0, 3.0, 2.0, 0.005, 9e5)
    assert report["slosh_modes"][0]["frequency_hz"] == pytest.approx(frequency / (2 * np.pi), rel=1e-9)
    assert png.stat().st_size > 10_000


def test_cli_time_outside_schedule_is_a_one_line_error(tmp_path):
    png = tmp_path / "lin.png"
    run = run_cli("linearize", "--vehicle", "textbook", "--t", "1000", "--plot", str(png))
    assert run.returncode == 2 and run.stdout == ""
    assert run.stderr.count("\n") == 1 and "t = 1000" in run.stderr
    assert not png.exists()
