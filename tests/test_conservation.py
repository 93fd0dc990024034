"""Energy and momentum of the free vehicle (no thrust, aero, gravity or damping).

2.5 s of RK4 at 1 ms (2 500 steps, as Basilisk's conservation tests), more than
one period of every slosh mode, with the tolerances at 1e-10.
"""

import casadi as ca
import newton_euler
import numpy as np
import pytest

from slosh.plant import Plant

DT, STEPS = 1e-3, 2_500  # 2.5 s


def rk4_flight(plant, x0, p):
    """All RK4 states over the flight, the loop inside CasADi."""
    x = ca.SX.sym("x", len(x0))
    u = ca.DM.zeros(2)
    f = lambda s: plant.casadi_rhs(s, u, p)  # noqa: E731
    k1 = f(x)
    k2 = f(x + DT / 2 * k1)
    k3 = f(x + DT / 2 * k2)
    k4 = f(x + DT * k3)
    step = ca.Function("step", [x], [x + DT / 6 * (k1 + 2 * k2 + 2 * k3 + k4)])
    return np.asarray(step.mapaccum(STEPS)(x0))


def free_case(modes, damping):
    plant = Plant(modes=modes)
    values = dict.fromkeys(plant.param_names, 0.0)
    values.update(m=2.0e4, I_xx=3.0e4, I_yy=6.0e5, I_zz=5.0e5, R_e=6.371e6)
    for i in range(1, modes + 1):
        values.update({f"m_s{i}": 1500.0 * i, f"x_s{i}": 4.0 - 3.0 * i, f"omega_y{i}": 3.0 + i,
                       f"omega_z{i}": 2.5 + i, f"zeta_y{i}": damping, f"zeta_z{i}": 2 * damping})
    x0 = np.zeros(13 + 4 * modes)
    x0[0:3] = [100.0, -20.0, -3000.0]
    quat = np.array([0.9, 0.1, 0.3, -0.2])
    x0[3:7] = quat / np.linalg.norm(quat)
    x0[7:13] = [60.0, 3.0, -4.0, 0.05, -0.08, 0.04]
    x0[13:13 + 2 * modes] = 0.1
    x0[13 + 2 * modes:] = -0.2
    return plant, x0, plant.params(**values)


@pytest.mark.parametrize("modes", [1, 2])
def test_energy_and_momenta_conserved(modes):
    plant, x0, p = free_case(modes, damping=0.0)
    xs = rk4_flight(plant, x0, p)
    E0 = newton_euler.energy(x0, p, modes)
    P0, H0 = newton_euler.momenta(x0, p, modes)
    for k in range(0, STEPS, STEPS // 50):
        x = xs[:, k]
        P, H = newton_euler.momenta(x, p, modes)
        assert abs(newton_euler.energy(x, p, modes) - E0) <= 1e-10 * E0
        assert np.linalg.norm(P - P0) <= 1e-10 * np.linalg.norm(P0)
        assert np.linalg.norm(H - H0) <= 1e-10 * np.linalg.norm(H0)
    assert np.ptp(xs[13:13 + 2 * modes]) > 0.1  # the slosh really moved


def test_damping_never_adds_energy():
    plant, x0, p = free_case(2, damping=0.1)
    xs = rk4_flight(plant, x0, p)
    E = np.array([newton_euler.energy(xs[:, k], p, 2) for k in range(0, STEPS, 25)])
    assert np.all(np.diff(E) <= 1e-12 * E[0])
    # most of the initial slosh energy is gone (the rigid motion keeps the rest)
    n = 2
    m_s, om_y, om_z = p[16::6], p[18::6], p[19::6]
    e, de = x0[13:13 + 2 * n].reshape(n, 2), x0[13 + 2 * n:].reshape(n, 2)
    slosh = 0.5 * np.sum(m_s * (om_y**2 * e[:, 0] ** 2 + om_z**2 * e[:, 1] ** 2 + de[:, 0] ** 2 + de[:, 1] ** 2))
    assert E[0] - E[-1] > 0.5 * slosh
