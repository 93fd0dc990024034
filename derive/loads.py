"""Generalized forces of thrust, gravity and aerodynamics (``docs/conventions.md``).

A force ``f`` (body components) applied at body point ``r`` does virtual work
``f . (dR + dtheta x r)``, so it adds ``f`` to F and ``r x f`` to M; applied to
slosh mass *i* it also adds ``f . de_i`` to that mass's coordinates.  On a
flexible vehicle ``r`` may depend on the bending coordinates ``eta``: the force
then adds ``f . dr/deta_j`` to each, and a couple ``tau`` on a structural
section turned by ``theta(eta)`` adds ``tau`` to M and ``tau . dtheta/deta_j``.
"""

from dataclasses import dataclass, field

import sympy as sp

__all__ = ["GeneralizedForces", "thrust", "gravity", "aerodynamics", "SPEED_FLOOR"]

# m/s: V_a = sqrt(v_a.v_a + SPEED_FLOOR^2) is smooth at v_a = 0, where sqrt(v_a.v_a) has no derivative
SPEED_FLOOR = sp.Rational(1, 10**6)


@dataclass
class GeneralizedForces:
    """Accumulated F (3), M (3) and Q (2 per slosh mode, then one per bending mode).

    Attributes
    ----------
    modes : int
        Number of slosh modes ``n``.
    elastic : tuple of sympy.Symbol
        Bending coordinates ``eta_1 .. eta_k`` (empty: a rigid vehicle).
    F : sympy.Matrix, shape (3, 1)
        Force, body components, N.
    M : sympy.Matrix, shape (3, 1)
        Moment about O, body components, N m.
    Q : sympy.Matrix, shape (2 n + k, 1)
        Generalized forces on ``[e_y1, e_z1, ..., e_yn, e_zn, eta_1, ..., eta_k]``, N.
    """

    modes: int
    elastic: tuple = ()
    F: sp.Matrix = field(init=False)
    M: sp.Matrix = field(init=False)
    Q: sp.Matrix = field(init=False)

    def __post_init__(self):
        self.F = sp.zeros(3, 1)
        self.M = sp.zeros(3, 1)
        self.Q = sp.zeros(2 * self.modes + len(self.elastic), 1)

    def apply(self, f, r, mode=None):
        """Add force ``f`` at body point ``r``; ``mode`` is the slosh index it acts on (0-based).

        Parameters
        ----------
        f : sequence of 3 sympy.Expr
            Force, body components, N.
        r : sequence of 3 sympy.Expr
            Point of application relative to O, body components, m; for a
            slosh mass, its position ``SloshMode.position``.
        mode : int, optional
            0-based index of the slosh mass the force acts on; ``None`` for the
            rigid part.
        """
        f, r = sp.Matrix(f), sp.Matrix(r)
        self.F += f
        self.M += r.cross(f)
        if mode is not None:
            self.Q[2 * mode] += f[1]
            self.Q[2 * mode + 1] += f[2]
        for j, eta in enumerate(self.elastic):
            self.Q[2 * self.modes + j] += f.dot(r.diff(eta))

    def apply_couple(self, tau, rotation):
        """Add couple ``tau`` acting on a structural section whose small rotation is ``rotation(eta)``.

        Parameters
        ----------
        tau : sequence of 3 sympy.Expr
            Couple, body components, N m.
        rotation : sequence of 3 sympy.Expr
            The section's rotation relative to the body axes, rad, linear in the bending coordinates.
        """
        tau, rotation = sp.Matrix(tau), sp.Matrix(rotation)
        self.M += tau
        for j, eta in enumerate(self.elastic):
            self.Q[2 * self.modes + j] += tau.dot(rotation.diff(eta))


def thrust(T, x_g, delta_p, delta_y):
    """Thrust force in B and its point of application, the gimbal ``[x_g, 0, 0]``.

    Parameters
    ----------
    T : sympy.Expr
        Thrust, N.
    x_g : sympy.Expr
        Gimbal station relative to O, + forward, m.
    delta_p, delta_y : sympy.Expr
        Pitch and yaw gimbal angles, rad.

    Returns
    -------
    force : sympy.Matrix, shape (3, 1)
        ``T [cos dp cos dy, -sin dy, sin dp cos dy]``, N.
    r_g : sympy.Matrix, shape (3, 1)
        ``[x_g, 0, 0]``, m.
    """
    d = sp.Matrix([sp.cos(delta_p) * sp.cos(delta_y), -sp.sin(delta_y), sp.sin(delta_p) * sp.cos(delta_y)])
    return T * d, sp.Matrix([x_g, 0, 0])


def gravity(C, z_I, g0, R_e):
    """Gravitational acceleration in body components, inverse-square in altitude ``-z_I``.

    Parameters
    ----------
    C : sympy.Matrix, shape (3, 3)
        Attitude matrix ``C(q)``, body to inertial.
    z_I : sympy.Expr
        Inertial z of O (down), m.
    g0 : sympy.Expr
        Surface gravity, m/s^2.
    R_e : sympy.Expr
        Earth radius, m.

    Returns
    -------
    sympy.Matrix, shape (3, 1)
        ``g_B = C^T [0, 0, g0 (R_e / (R_e - z_I))^2]``, m/s^2; times a mass, the weight.
    """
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

    Parameters
    ----------
    V : sequence of 3 sympy.Expr
        Velocity of O in body components ``[u, v, w]``, m/s.
    C : sympy.Matrix, shape (3, 3)
        Attitude matrix ``C(q)``, body to inertial.
    wind : sequence of 3 sympy.Expr
        Wind velocity in I ``[wind_x, wind_y, wind_z]``, m/s.
    rho : sympy.Expr
        Air density, kg/m^3.
    S_ref : sympy.Expr
        Reference area, m^2.
    C_A : sympy.Expr
        Axial-force coefficient.
    C_N_alpha : sympy.Expr
        Normal-force slope, 1/rad.
    x_cp : sympy.Expr
        Centre-of-pressure station relative to O, + forward, m.

    Returns
    -------
    force : sympy.Matrix, shape (3, 1)
        ``F_a``, body components, N.
    r_cp : sympy.Matrix, shape (3, 1)
        ``[x_cp, 0, 0]``, m.
    """
    v_a = sp.Matrix(V) - C.T * sp.Matrix(wind)
    V_a = sp.sqrt(v_a.dot(v_a) + SPEED_FLOOR**2)
    coeff = sp.Matrix([C_A, C_N_alpha, C_N_alpha])
    force = -sp.Rational(1, 2) * rho * S_ref * V_a * sp.Matrix([coeff[k] * v_a[k] for k in range(3)])
    return force, sp.Matrix([x_cp, 0, 0])
