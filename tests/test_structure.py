"""Structural properties of the generated plant."""

import newton_euler
import numpy as np
import pytest
from conftest import random_case

from slosh.plant import Plant


def test_mass_matrix_symmetric_positive_definite(plant):
    rng = np.random.default_rng(3)
    for _ in range(50):
        x, u, p = random_case(rng, plant)
        M = plant.mass_matrix(x, p)
        np.testing.assert_array_equal(M, M.T)
        assert np.linalg.eigvalsh(M).min() > 0


def test_vanishing_slosh_mass_gives_euler_rigid_body(plant):
    rng = np.random.default_rng(4)
    n = plant.modes
    for _ in range(20):
        x, u, p = random_case(rng, plant)
        p = p.copy()
        p[16::6] = 1e-9  # every m_s
        xdot = plant.rhs(x, u, p)
        force, moment, g_B = newton_euler.external_loads(x, u, p, n)
        m, inertia = p[0], np.diag(p[1:4])
        V, w = x[7:10], x[10:13]
        V_dot = force / m - np.cross(w, V)
        w_dot = np.linalg.solve(inertia, moment - np.cross(w, inertia @ w))
        np.testing.assert_allclose(xdot[7:10], V_dot, rtol=1e-6, atol=1e-6 * np.abs(V_dot).max())
        np.testing.assert_allclose(xdot[10:13], w_dot, rtol=1e-6, atol=1e-6 * np.abs(w_dot).max())


def test_numpy_and_casadi_backends_agree(plant):
    rng = np.random.default_rng(5)
    for _ in range(50):
        x, u, p = random_case(rng, plant)
        a = plant.rhs(x, u, p)
        b = np.asarray(plant.casadi_rhs(x, u, p)).ravel()
        assert np.max(np.abs(a - b)) <= 1e-12 * np.max(np.abs(a))
        M = np.asarray(plant.casadi_mass_matrix(x, p))
        np.testing.assert_allclose(M, plant.mass_matrix(x, p), rtol=1e-12, atol=0)
        f = np.asarray(plant.casadi_forcing(x, u, p)).ravel()
        assert np.max(np.abs(f - plant.forcing(x, u, p))) <= 1e-12 * np.max(np.abs(f))


def test_names_follow_conventions():
    plant = Plant(modes=2)
    assert len(plant.state_names) == 13 + 4 * 2
    assert plant.state_names[13:] == ("e_y1", "e_z1", "e_y2", "e_z2", "de_y1", "de_z1", "de_y2", "de_z2")
    assert plant.input_names == ("delta_p", "delta_y")
    assert plant.param_names[-6:] == ("m_s2", "x_s2", "omega_y2", "omega_z2", "zeta_y2", "zeta_z2")


def test_params_names_missing_and_unknown():
    plant = Plant(modes=1)
    values = dict.fromkeys(plant.param_names, 1.0)
    assert plant.params(**values)[plant.param_names.index("x_cp")] == 1.0
    del values["x_s1"]
    values["x_s2"] = 1.0
    with pytest.raises(ValueError, match=r"missing x_s1; unknown x_s2"):
        plant.params(**values)


@pytest.mark.parametrize("modes", [0, 5, "1", True])
def test_plant_rejects_bad_mode_counts(modes):
    with pytest.raises(ValueError, match="make derive" if modes == 5 else "must be an integer"):
        Plant(modes=modes)


def test_thrust_sign_conventions():
    """delta_p > 0 pitches the nose up, delta_y > 0 yaws positive (docs/conventions.md)."""
    plant = Plant(modes=1)
    values = dict.fromkeys(plant.param_names, 0.0)
    values.update(m=1e4, I_xx=1e4, I_yy=1e5, I_zz=1e5, T=1e5, x_g=-5.0, R_e=6.371e6, m_s1=10.0, x_s1=1.0)
    p = plant.params(**values)
    x = np.zeros(17)
    x[3] = 1.0
    assert plant.rhs(x, [0.05, 0.0], p)[11] > 0
    assert plant.rhs(x, [0.0, 0.05], p)[12] > 0
