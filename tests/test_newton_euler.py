"""The derived plant against an independent Newton-Euler formulation."""

import numpy as np

import newton_euler
from conftest import random_case


def test_accelerations_match_newton_euler(plant):
    rng = np.random.default_rng(20261213 + plant.modes)
    n = plant.modes
    worst = 0.0
    for _ in range(100):
        x, u, p = random_case(rng, plant)
        xdot = plant.rhs(x, u, p)
        nu_dot = np.concatenate([xdot[7:13], xdot[13 + 2 * n:]])
        ref = newton_euler.accelerations(x, u, p, n)
        worst = max(worst, np.max(np.abs(nu_dot - ref)) / np.max(np.abs(ref)))
        np.testing.assert_allclose(xdot[:7], newton_euler.kinematics(x), rtol=1e-12, atol=1e-12 * np.abs(x[7:10]).max())
        np.testing.assert_array_equal(xdot[13:13 + 2 * n], x[13 + 2 * n:])
    assert worst <= 1e-10, worst


def test_batched_columns_equal_single_evaluations(plant):
    rng = np.random.default_rng(7)
    cases = [random_case(rng, plant) for _ in range(6)]
    X, U, P = (np.column_stack(c) for c in zip(*cases))
    batched = plant.rhs(X, U, P)
    for k, (x, u, p) in enumerate(cases):
        np.testing.assert_allclose(batched[:, k], plant.rhs(x, u, p), rtol=1e-14, atol=0)
    # a single state against many parameter sets broadcasts too
    assert plant.rhs(X[:, 0], U[:, 0], P).shape == X.shape
