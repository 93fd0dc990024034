"""The derived plant against an independent Newton-Euler formulation."""

import newton_euler
import numpy as np
import pytest
from conftest import random_case

from slosh.plant import Plant


def _rhs(plant, backend):
    """``(x, u, p) -> xdot`` of the NumPy backend (LAPACK's solve of ``M nu_dot = f``) or of the CasADi one (the
    sparse LDL^T of ``M``, without pivoting)."""
    if backend == "numpy":
        return plant.rhs
    return lambda x, u, p: np.asarray(plant.casadi_rhs(x, u, p)).ravel()


@pytest.mark.parametrize("backend", ["numpy", "casadi"])
@pytest.mark.parametrize("modes", [1, 2, 3])
def test_accelerations_match_newton_euler(modes, backend):
    """Each random case as drawn, and again with every slosh mass at the burnout floor (1e-6 of its value), where
    the mass matrix is worst conditioned."""
    plant = Plant(modes)
    rhs = _rhs(plant, backend)
    rng = np.random.default_rng(20261213 + modes)
    n = modes
    masses = [plant.param_names.index(f"m_s{i + 1}") for i in range(n)]
    worst = 0.0
    for _ in range(60):
        x, u, p = random_case(rng, plant)
        floor = p.copy()
        floor[masses] *= 1e-6
        for params in (p, floor):
            xdot = rhs(x, u, params)
            nu_dot = np.concatenate([xdot[7:13], xdot[13 + 2 * n:]])
            ref = newton_euler.accelerations(x, u, params, n)
            worst = max(worst, np.max(np.abs(nu_dot - ref)) / np.max(np.abs(ref)))
            np.testing.assert_allclose(xdot[:7], newton_euler.kinematics(x), rtol=1e-12,
                                       atol=1e-12 * np.abs(x[7:10]).max())
            np.testing.assert_array_equal(xdot[13:13 + 2 * n], x[13 + 2 * n:])
    assert worst <= 1e-10, worst


def test_newton_euler_loads_follow_the_conventions():
    """The gimbal rotations against the thrust direction of the conventions; alpha against w/u."""
    rng = np.random.default_rng(5)
    plant = Plant(1)
    x, _, p = random_case(rng, plant)
    s = newton_euler.unpack(x, p, 1)
    p = p.copy()
    p[6] = 0.0  # S_ref: thrust and gravity only
    for dp, dy in rng.uniform(-0.2, 0.2, (5, 2)):
        force, moment, g_B = newton_euler.external_loads(x, [dp, dy], p, 1)
        d = np.array([np.cos(dp) * np.cos(dy), -np.sin(dy), np.sin(dp) * np.cos(dy)])
        np.testing.assert_allclose(force - s["m"] * g_B, s["T"] * d, rtol=1e-12, atol=1e-9 * s["T"])
        np.testing.assert_allclose(moment, np.cross([s["x_g"], 0, 0], s["T"] * d), rtol=1e-12, atol=1e-9 * s["T"])


def test_batched_columns_equal_single_evaluations(plant):
    rng = np.random.default_rng(7)
    cases = [random_case(rng, plant) for _ in range(6)]
    X, U, P = (np.column_stack(c) for c in zip(*cases))
    batched = plant.rhs(X, U, P)
    for k, (x, u, p) in enumerate(cases):
        np.testing.assert_allclose(batched[:, k], plant.rhs(x, u, p), rtol=1e-14, atol=0)
    # a single state against many parameter sets broadcasts too
    assert plant.rhs(X[:, 0], U[:, 0], P).shape == X.shape
