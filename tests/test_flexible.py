"""The flexible plant (slosh and bending together) against hand-written forms, a second formulation,
conservation, and the rigid plant it must reduce to."""

import subprocess
import sys

import casadi as ca
import flexible_newton_euler as fne
import numpy as np
import pytest
from conftest import random_case

from slosh.errors import InputError
from slosh.gnc.linear import linearize, pitch_tf
from slosh.plant import Plant

N = 2  # slosh modes of the flexible plants generated (the default vehicle's)


def flexible_case(rng, k, coupled=True):
    """A random state, input and parameter set of ``Plant(2, k)`` with every load active."""
    rigid = Plant(N)
    x, u, p = random_case(rng, rigid)
    eta, deta = rng.uniform(-0.05, 0.05, k), rng.uniform(-0.3, 0.3, k)
    x = np.concatenate([x[:13 + 2 * N], eta, x[13 + 2 * N:], deta])
    u = np.concatenate([u, rng.uniform(-2, 2, 2)])
    engine = [rng.uniform(50, 500), rng.uniform(200, 3000)] if coupled else [0.0, 0.0]
    modal = []
    for _ in range(k):
        shapes = [rng.uniform(-1, 1), rng.uniform(-0.2, 0.2), rng.uniform(-0.2, 0.2)] if coupled else [0, 0, 0]
        modal += [rng.uniform(2e3, 1e4), rng.uniform(15, 70), rng.uniform(0, 0.05), *shapes]
        modal += list(rng.uniform(-1, 1, N)) if coupled else [0.0] * N
    return x, u, np.concatenate([p, engine, modal])


def named(plant, p):
    return dict(zip(plant.param_names, p))


# (a) the linear bending equation in Greensite's form, written by hand -------------------------------------------

@pytest.mark.parametrize("k", [1, 2])
def test_pitch_bending_rows_are_greensites_equation(k):
    """Mode j, per unit modal mass, in the pitch state ``[w, q, e_z1, e_z2, eta.., de_z1, de_z2, deta..]``:

        eta'' + 2 zeta omega eta' + omega^2 eta = (T/M) phi_g (delta + sum_l sigma_gl eta_l)
                                                  + (S_e phi_g - J_e sigma_g)/M delta'' - sum_i (m_si phi_si / M) a_zi,

    ``a_zi = w' - u0 q - x_si q' + e_zi'' + sum_l phi_si,l eta_l''``: the lateral acceleration of slosh mass i, which
    its spring passes to the tank.  The gyro reads ``q + sum sigma_gyro_j eta_j'``.
    """
    rng = np.random.default_rng(19 + k)
    plant = Plant(N, k)
    worst = 0.0
    for _ in range(5):
        _, _, p = flexible_case(rng, k)
        u0 = rng.uniform(50, 900)
        E, A, B, B_dd, C = plant.pitch_state_space(p, u0)
        v = named(plant, p)
        size = 2 + 2 * (N + k)
        for j in range(1, k + 1):
            M, om, ze = v[f"M_b{j}"], v[f"omega_b{j}"], v[f"zeta_b{j}"]
            mu = [v[f"m_s{i}"] * v[f"phi_s{i}_b{j}"] / M for i in range(1, N + 1)]
            row_E, row_A = np.zeros(size), np.zeros(size)
            row_E[0] = sum(mu)
            row_E[1] = -sum(m * v[f"x_s{i}"] for i, m in enumerate(mu, start=1))
            row_E[2 + N + k:2 + 2 * N + k] = mu
            for other in range(1, k + 1):
                row_E[2 + 2 * N + k + other - 1] = (other == j) + sum(
                    m * v[f"phi_s{i}_b{other}"] for i, m in enumerate(mu, start=1))
            row_A[1] = u0 * sum(mu)
            for other in range(1, k + 1):  # the thrust turned with the slope at the gimbal, of every mode
                row_A[2 + N + other - 1] = v["T"] * v[f"phi_g{j}"] * v[f"sigma_g{other}"] / M
            row_A[2 + N + j - 1] -= om**2
            row_A[2 + 2 * N + k + j - 1] = -2 * ze * om
            row = 2 + 2 * N + k + j - 1
            hand = np.concatenate([row_E, row_A, [v["T"] * v[f"phi_g{j}"] / M,
                                                  (v["S_e"] * v[f"phi_g{j}"] - v["J_e"] * v[f"sigma_g{j}"]) / M]])
            derived = np.concatenate([E[row], A[row], [B[row], B_dd[row]]])
            worst = max(worst, np.max(np.abs(derived - hand)) / np.max(np.abs(hand)))
        gyro = np.zeros(size)
        gyro[1] = 1.0
        gyro[2 + 2 * N + k:] = [v[f"sigma_gyro{j}"] for j in range(1, k + 1)]
        np.testing.assert_array_equal(C[0], gyro)
        # each slosh mass rides on the deflected tank: its row has phi_si,j at eta_j''
        for i in range(1, N + 1):
            np.testing.assert_allclose(E[2 + N + k + i - 1, 2 + 2 * N + k:], [v[f"phi_s{i}_b{j}"] for j in range(1, k + 1)],
                                       rtol=1e-14)
    assert worst <= 1e-10, worst


def test_tail_wags_dog_zeros():
    """Thrust T at the gimbal, l = -x_g aft of O (``arm``), and the engine's reaction: the pitch moment is
    ``T l delta + J delta''`` with ``J = J_e + S_e l``, zero at ``s = +-j sqrt(T l / J)``."""
    rng = np.random.default_rng(4)
    plant = Plant(N, 1)
    _, _, p = flexible_case(rng, 1)
    v = named(plant, p)
    E, A, B, B_dd, C = plant.pitch_state_space(p, 300.0)
    arm = -v["x_g"]
    J = v["J_e"] + v["S_e"] * arm
    assert abs(B[1] - v["T"] * arm) <= 1e-12 * v["T"] * arm
    assert abs(B_dd[1] - J) <= 1e-12 * J
    # the rigid body alone (no aerodynamics, slosh and bending uncoupled): q/delta has exactly that zero pair
    v.update(S_ref=0.0, phi_g1=0.0, sigma_g1=0.0, sigma_gyro1=0.0, phi_s1_b1=0.0, phi_s2_b1=0.0,
             m_s1=1e-9, m_s2=1e-9)
    tf = pitch_tf(v, 300.0, modes=N, bending=1)
    twd = 1j * np.sqrt(v["T"] * arm / J)
    nearest = min(tf.zeros(), key=lambda z: abs(z - twd))
    assert abs(nearest - twd) <= 1e-8 * abs(twd), (nearest, twd)


def test_gyro_transfer_function_is_the_state_space_response():
    """``pitch_tf`` with bending against ``C (sE - A)^-1 (B + s^2 B_dd)`` solved directly at a few frequencies."""
    rng = np.random.default_rng(8)
    plant = Plant(N, 2)
    _, _, p = flexible_case(rng, 2)
    u0 = 400.0
    E, A, B, B_dd, C = plant.pitch_state_space(p, u0)
    tf = pitch_tf(named(plant, p), u0, modes=N, bending=2)
    for s in (0.3j, 4j, 25j, 80j, 1 + 10j):
        direct = C[0] @ np.linalg.solve(s * E - A, B + s**2 * B_dd)
        assert abs(tf(s) - direct) <= 1e-9 * abs(direct), (s, tf(s), direct)


# (b) energy conservation with bending and slosh, loads off --------------------------------------------------------

DT, STEPS = 2.5e-3, 40_000  # 100 s; RK4 loses (omega DT)^6 / 72 of an oscillation's energy per step: 1e-13 here


def test_energy_conserved_with_bending_and_slosh():
    plant = Plant(N, 1)
    values = dict.fromkeys(plant.param_names, 0.0)
    values.update(m=2.0e4, I_xx=3.0e4, I_yy=6.0e5, I_zz=5.0e5, R_e=6.371e6,
                  M_b1=4.0e3, omega_b1=6.0, phi_g1=0.8, sigma_g1=0.1, phi_s1_b1=0.6, phi_s2_b1=-0.4)
    for i in range(1, N + 1):
        values.update({f"m_s{i}": 1500.0 * i, f"x_s{i}": 4.0 - 3.0 * i, f"omega_y{i}": 3.0 + i,
                       f"omega_z{i}": 2.5 + i})
    p = plant.params(**values)
    x0 = np.zeros(len(plant.state_names))
    x0[0:3] = [100.0, -20.0, -3000.0]
    quat = np.array([0.9, 0.1, 0.3, -0.2])
    x0[3:7] = quat / np.linalg.norm(quat)
    x0[7:13] = [3.0, 0.5, -0.4, 0.05, -0.08, 0.04]
    x0[plant.index("e")], x0[plant.index("de")] = 0.1, -0.2
    x0[plant.index("eta")], x0[plant.index("deta")] = 0.05, 0.0
    x = ca.SX.sym("x", len(x0))
    f = lambda s: plant.casadi_rhs(s, ca.DM.zeros(4), p)  # noqa: E731
    k1 = f(x)
    k2 = f(x + DT / 2 * k1)
    k3 = f(x + DT / 2 * k2)
    k4 = f(x + DT * k3)
    step = ca.Function("step", [x], [x + DT / 6 * (k1 + 2 * k2 + 2 * k3 + k4)])
    xs = np.asarray(step.mapaccum(STEPS)(x0))
    E0 = fne.energy(x0, p, N, 1)
    E = np.array([fne.energy(xs[:, k], p, N, 1) for k in range(0, STEPS, STEPS // 200)])
    drift = np.max(np.abs(E - E0)) / E0
    assert drift <= 1e-10, drift
    # energy really moved between the structure and the slosh: the mode's own energy changed by a large fraction
    eta, deta = xs[plant.index("eta")][0], xs[plant.index("deta")][0]
    modal = 0.5 * values["M_b1"] * (deta**2 + values["omega_b1"] ** 2 * eta**2)
    assert np.ptp(modal) > 0.3 * modal[0]


# (c) a second formulation: Newton-Euler with the modes driven by the forces on the structure ----------------------

@pytest.mark.parametrize("backend", ["numpy", "casadi"])
@pytest.mark.parametrize("k", [1, 2])
def test_accelerations_match_newton_euler_with_bending(k, backend):
    """Both backends: the NumPy one solves ``M nu_dot = f`` with LAPACK, the CasADi one by the sparse LDL^T of M."""
    plant = Plant(N, k)
    rhs = plant.rhs if backend == "numpy" else (lambda x, u, p: np.asarray(plant.casadi_rhs(x, u, p)).ravel())
    rng = np.random.default_rng(20261216 + k)
    worst = 0.0
    for _ in range(30):
        x, u, p = flexible_case(rng, k)
        xdot = rhs(x, u, p)
        rates = 13 + 2 * N + k
        nu_dot = np.concatenate([xdot[7:13], xdot[rates:]])
        ref = fne.accelerations(x, u, p, N, k)
        worst = max(worst, np.max(np.abs(nu_dot - ref)) / np.max(np.abs(ref)))
        np.testing.assert_array_equal(xdot[13:rates], x[rates:])
    assert worst <= 1e-10, worst


# (d) no coupling: the rigid plant plus independent oscillators ---------------------------------------------------

def test_uncoupled_modes_leave_the_rigid_plant_and_ring_alone():
    rng = np.random.default_rng(3)
    rigid, plant = Plant(N), Plant(N, 2)
    worst = 0.0
    for _ in range(20):
        x, u, p = flexible_case(rng, 2, coupled=False)
        s = fne.unpack(x, p, N, 2)
        xdot = plant.rhs(x, u, p)
        rates = 13 + 2 * N + 2
        rigid_part = np.concatenate([xdot[:13 + 2 * N], xdot[rates:rates + 2 * N]])
        ref = rigid.rhs(s["x_rigid"], u[:2], s["p_rigid"])
        worst = max(worst, np.max(np.abs(rigid_part - ref)) / np.max(np.abs(ref)))
        ring = -2 * s["zeta_b"] * s["omega_b"] * s["deta"] - s["omega_b"] ** 2 * s["eta"]
        np.testing.assert_allclose(xdot[rates + 2 * N:], ring, rtol=1e-12)
    assert worst <= 1e-12, worst
    # and the pitch model's poles are the rigid ones with the two lightly damped pairs added
    x, u, p = flexible_case(rng, 2, coupled=False)
    s = fne.unpack(x, p, N, 2)
    E, A, B, _, _ = plant.pitch_state_space(p, 300.0)
    E_r, A_r, _ = rigid.pitch_state_space(s["p_rigid"], 300.0)
    poles = np.sort_complex(np.linalg.eigvals(np.linalg.solve(E, A)))
    rings = [-z * w + sign * 1j * w * np.sqrt(1 - z**2) for z, w in zip(s["zeta_b"], s["omega_b"]) for sign in (1, -1)]
    expected = np.sort_complex(np.concatenate([np.linalg.eigvals(np.linalg.solve(E_r, A_r)), rings]))
    np.testing.assert_allclose(poles, expected, rtol=1e-9)


# names, groups and the equations document ----------------------------------------------------------------------

@pytest.mark.parametrize("k", [1, 2])
def test_flexible_names_and_groups_follow_the_conventions(k):
    plant = Plant(N, k)
    for names in (plant.state_names, plant.input_names, plant.param_names):
        assert [plant.index(name) for name in names] == list(range(len(names)))
    x, p = np.array(plant.state_names, dtype=object), np.array(plant.param_names, dtype=object)
    coordinates = [f"e_{a}{i}" for i in range(1, N + 1) for a in "yz"] + [f"eta{j}" for j in range(1, k + 1)]
    assert list(x[13:]) == coordinates + ["d" + c for c in coordinates]
    assert list(x[plant.index("eta")]) == [f"eta{j}" for j in range(1, k + 1)]
    assert list(x[plant.index("deta")]) == [f"deta{j}" for j in range(1, k + 1)]
    assert list(x[plant.index("de_z")]) == [f"de_z{i}" for i in range(1, N + 1)]
    for group in ("M_b", "omega_b", "zeta_b", "phi_g", "sigma_g", "sigma_gyro"):
        assert list(p[plant.index(group)]) == [f"{group}{j}" for j in range(1, k + 1)]
    assert list(p[plant.index("m_s")]) == [f"m_s{i}" for i in range(1, N + 1)]
    assert plant.input_names == ("delta_p", "delta_y", "dd_delta_p", "dd_delta_y")
    # the rigid plant's names are the flexible plant's without the bending ones
    rigid = Plant(N)
    assert [n for n in plant.state_names if "eta" not in n] == list(rigid.state_names)
    assert plant.param_names[:len(rigid.param_names)] == rigid.param_names


def test_equations_document_prints_the_bending_energies_and_equation():
    from pathlib import Path

    text = (Path(__file__).resolve().parent.parent / "generated" / "equations_2_b1.md").read_text()
    assert text.startswith("<!-- generated by make derive")
    assert "# Equations of motion: launch vehicle with 2 slosh mode(s) and 1 bending mode(s)" in text
    for term in (r"\frac{M_{b1} \dot{\eta}_{1}^{2}}{2}", r"\frac{M_{b1} \eta_{1}^{2} \omega_{b1}^{2}}{2}",
                 r"M_{b1} \dot{\eta}_{1}^{2} \omega_{b1} \zeta_{b1}", "= Q_{\\eta_{1}}$$", "## Bending\n"):
        assert term in text, term


# linearize with bending -----------------------------------------------------------------------------------------

def test_linearize_carries_the_bending_states(default_schedule):
    flexible, rigid = linearize(default_schedule, 60.0, bending=1), linearize(default_schedule, 60.0)
    assert flexible.ss.nstates == rigid.ss.nstates + 2 and flexible.ss.ninputs == 4
    assert [name for name in flexible.ss.state_labels if "eta" in name] == ["eta1", "deta1"]
    # the rigid-body reference is the same model either way
    np.testing.assert_array_equal(flexible.pitch_tf_rigid.num[0][0], rigid.pitch_tf_rigid.num[0][0])
    np.testing.assert_array_equal(flexible.pitch_tf_rigid.den[0][0], rigid.pitch_tf_rigid.den[0][0])
    # one more pole pair: the bending mode, a few percent above the beam's (the slosh masses ride on it)
    assert len(flexible.poles) == len(rigid.poles) + 2
    beam = default_schedule.flexible_params(60.0, 1)[Plant(N, 1).index("omega_b1")] / (2 * np.pi)
    assert 1.0 <= flexible.bending_frequency[0] / beam <= 1.05
    assert 0.004 <= flexible.bending_damping[0] <= 0.006  # the structure's 0.005
    np.testing.assert_allclose(flexible.slosh_frequency, rigid.slosh_frequency, rtol=0.01)


# (e) bad input ---------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("bad", [-1, 1.5, "1", True])
def test_bad_bending_count_is_one_line(bad):
    with pytest.raises(InputError, match=r"^Plant: bending = .*: ") as error:
        Plant(N, bad)
    assert "\n" not in str(error.value)


def test_missing_flexible_model_names_the_derive_command():
    with pytest.raises(InputError, match=r"^Plant: bending = 3: no generated model: .*--bending .*2:3.*"
                                         r'make derive MODES="1 2 3" BENDING="2:1 2:2 2:3"'):
        Plant(N, 3)


def test_linearize_refuses_bending_the_vehicle_does_not_have(default_schedule, textbook_schedule):
    with pytest.raises(InputError, match=r"default\.toml: bending = 3: "):
        linearize(default_schedule, 60.0, bending=3)
    with pytest.raises(InputError, match=r"bending = -1: "):
        linearize(default_schedule, 60.0, bending=-1)
    with pytest.raises(InputError, match=r"textbook\.toml: bending = 1: the vehicle has no bending data"):
        linearize(textbook_schedule, textbook_schedule.t_start, bending=1)


@pytest.mark.parametrize("bad", ["2:0", "2"])
def test_derive_rejects_bad_bending_entries(tmp_path, bad):
    out = tmp_path / "generated"
    out.mkdir()
    run = subprocess.run([sys.executable, "-m", "slosh.derive", "--out", str(out), "1", "--bending", bad],
                         capture_output=True, text=True)
    assert run.returncode == 2
    assert run.stderr.count("\n") == 1 and "BENDING" in run.stderr
    assert list(out.iterdir()) == []
