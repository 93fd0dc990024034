"""Generalized forces of thrust, gravity and aerodynamics (``docs/conventions.md``).

A force ``f`` (body components) applied at body point ``r`` does virtual work
``f . (dR + dtheta x r)``, so it adds ``f`` to F and ``r x f`` to M; applied to
slosh mass *i* it also adds ``f . de_i`` to that mass's coordinates.
"""

from dataclasses import dataclass, field

import sympy as sp

__all__ = ["GeneralizedForces", "thrust", "gravity", "aerodynamics", "SPEED_FLOOR"]

# m/s: V_a = sqrt(v_a.v_a + SPEED_FLOOR^2) is smooth at v_a = 0, where sqrt(v_a.v_a) has no derivative
SPEED_FLOOR = sp.Rational(1, 10**6)


@dataclass
class GeneralizedForces:
    """Accumulated F (3), M (3) and Q (2 per slosh mode)."""

    modes: int
    F: sp.Matrix = field(init=False)
    M: sp.Matrix = field(init=False)
    Q: sp.Matrix = field(init=False)

    def __post_init__(self):
        self.F = sp.zeros(3, 1)
        self.M = sp.zeros(3, 1)
        self.Q = sp.zeros(2 * self.modes, 1)

    def apply(self, f, r, mode=None):
        """Add force ``f`` at body point ``r``; ``mode`` is the slosh index it acts on (0-based)."""
        f, r = sp.Matrix(f), sp.Matrix(r)
        self.F += f
        self.M += r.cross(f)
        if mode is not None:
            self.Q[2 * mode] += f[1]
            self.Q[2 * mode + 1] += f[2]


def thrust(T, x_g, delta_p, delta_y):
    """Thrust force in B and its point of application, the gimbal ``[x_g, 0, 0]``."""
    d = sp.Matrix([sp.cos(delta_p) * sp.cos(delta_y), -sp.sin(delta_y), sp.sin(delta_p) * sp.cos(delta_y)])
    return T * d, sp.Matrix([x_g, 0, 0])


def gravity(C, z_I, g0, R_e):
    """Gravitational acceleration in body components, inverse-square in altitude ``-z_I``."""
    g = g0 * (R_e / (R_e - z_I)) ** 2
    return C.T * sp.Matrix([0, 0, g])


def aerodynamics(V, C, wind, rho, S_ref, C_A, C_N_alpha, x_cp):
    """Aerodynamic force in B, applied at ``[x_cp, 0, 0]``.

    ``F_a = -1/2 rho S_ref V_a [C_A u_a, C_N_alpha v_a, C_N_alpha w_a]`` with the
    air-relative velocity ``v_a = V - C^T wind``.  The force is quadratic in
    ``v_a``, so its exact Jacobian at ``v_a = 0`` is zero, but the derivative of
    ``sqrt(v_a.v_a)`` there is ``0/0`` (NaN in CasADi's AD).  ``V_a`` is therefore
    ``sqrt(v_a.v_a + SPEED_FLOOR^2)``: smooth everywhere, the Jacobian at rest is
    ``-1/2 rho S_ref SPEED_FLOOR diag(C_A, C_N_alpha, C_N_alpha)`` (1e-6 of the
    exact zero's scale at 1 m/s), and above 1 m/s the force changes by less than
    ``SPEED_FLOOR^2 / (2 V_a^2) = 5e-13`` relative.
    """
    v_a = sp.Matrix(V) - C.T * sp.Matrix(wind)
    V_a = sp.sqrt(v_a.dot(v_a) + SPEED_FLOOR**2)
    coeff = sp.Matrix([C_A, C_N_alpha, C_N_alpha])
    force = -sp.Rational(1, 2) * rho * S_ref * V_a * sp.Matrix([coeff[k] * v_a[k] for k in range(3)])
    return force, sp.Matrix([x_cp, 0, 0])
