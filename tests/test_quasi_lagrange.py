"""The generic quasi-coordinate Lagrange operator on textbook systems."""

import sympy as sp
from slosh.derive.quasi_lagrange import mass_matrix_form, quasi_lagrange


def test_free_rigid_body_gives_euler_equations():
    V = sp.symbols("u v w", real=True)
    w = sp.symbols("p q r", real=True)
    m, A, B, C = sp.symbols("m A B C", positive=True)
    F = sp.symbols("F_x F_y F_z", real=True)
    M = sp.symbols("M_x M_y M_z", real=True)
    p, q, r = w
    L = sp.Rational(1, 2) * (m * sum(c**2 for c in V) + A * p**2 + B * q**2 + C * r**2)
    eqs = quasi_lagrange(L, V, w, [], [], F, M, [])
    ud, vd, wd, pd, qd, rd = eqs.accelerations
    u, v, ww = V
    # Newton in a rotating frame and Euler's equations, written out by hand
    newton = [m * (ud + q * ww - r * v) - F[0], m * (vd + r * u - p * ww) - F[1], m * (wd + p * v - q * u) - F[2]]
    euler = [A * pd + (C - B) * q * r - M[0], B * qd + (A - C) * r * p - M[1], C * rd + (B - A) * p * q - M[2]]
    for got, want in zip(list(eqs.translation) + list(eqs.rotation), newton + euler):
        assert sp.expand(got - want) == 0
    Mm, f = mass_matrix_form(eqs.residual, eqs.accelerations)
    assert Mm == sp.diag(m, m, m, A, B, C)


def test_spring_mass_on_a_cart_coordinates_equation():
    """A mass on a spring riding a translating body: the coordinate equation is Newton's."""
    V = sp.symbols("u v w", real=True)
    w = sp.symbols("p q r", real=True)
    y, yd = sp.symbols("y y_d", real=True)
    m, M0, k, c = sp.symbols("m M0 k c", positive=True)
    zero = [0, 0, 0]
    L = sp.Rational(1, 2) * M0 * sum(s**2 for s in V) + sp.Rational(1, 2) * m * (
        V[0] ** 2 + (V[1] + yd) ** 2 + V[2] ** 2) - sp.Rational(1, 2) * k * y**2
    eqs = quasi_lagrange(L, V, w, [y], [yd], zero, zero, [0], dissipation=sp.Rational(1, 2) * c * yd**2)
    vd, ydd = eqs.accelerations[1], eqs.accelerations[-1]
    rest = {s: 0 for s in w}
    assert sp.expand(eqs.coordinates[0].xreplace(rest) - (m * (vd + ydd) + k * y + c * yd)) == 0
