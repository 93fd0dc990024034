"""Kinetic, potential and dissipation energies of the rigid part plus n slosh masses.

These are the paper's eqs. (2), (4) and (5) in the form of
``docs/conventions.md``: slosh mass *i* is a point mass at
``rho_i = [x_si, e_yi, e_zi]`` in the body frame, free to move in the body y-z
plane, with springs ``k = m_s omega^2`` and dampers ``c = 2 m_s zeta omega``.
"""

from dataclasses import dataclass

import sympy as sp

__all__ = ["SloshMode", "slosh_modes", "kinetic", "potential", "dissipation"]


@dataclass(frozen=True)
class SloshMode:
    """Symbols of one slosh mode.

    Attributes
    ----------
    m_s, x_s : sympy.Symbol
        Slosh mass (kg) and its station relative to O, + forward (m).
    omega_y, omega_z : sympy.Symbol
        Natural frequencies along body y and z, rad/s.
    zeta_y, zeta_z : sympy.Symbol
        Damping ratios along body y and z.
    e, de : sympy.Matrix, shape (2, 1)
        Displacement ``[e_y, e_z]`` (m) from the neutral point and its rate
        ``[de_y, de_z]`` (m/s).
    deflection, deflection_rate : sympy.Expr
        Body-z deflection of the tank station the mass rides on (m) and its
        rate (m/s): zero on a rigid vehicle, ``sum phi_j(x_s) eta_j`` on a
        flexible one (:mod:`.flexible`); the spring stretches by ``e`` only.
    """

    m_s: sp.Symbol
    x_s: sp.Symbol
    omega_y: sp.Symbol
    omega_z: sp.Symbol
    zeta_y: sp.Symbol
    zeta_z: sp.Symbol
    e: sp.Matrix  # [e_y, e_z]
    de: sp.Matrix  # [de_y, de_z]
    deflection: sp.Expr = sp.S.Zero
    deflection_rate: sp.Expr = sp.S.Zero

    @property
    def position(self):
        """``rho_i``: body-frame position of the slosh mass relative to O."""
        return sp.Matrix([self.x_s, self.e[0], self.e[1] + self.deflection])

    @property
    def velocity(self):
        """Body-frame rate of ``rho_i`` seen in the body frame."""
        return sp.Matrix([0, self.de[0], self.de[1] + self.deflection_rate])

    @property
    def stiffness(self):
        """``(k_y, k_z)``."""
        return self.m_s * self.omega_y**2, self.m_s * self.omega_z**2


def slosh_modes(n):
    """Create the symbols of ``n`` slosh modes, named as in the conventions.

    Parameters
    ----------
    n : int
        Number of slosh modes.

    Returns
    -------
    tuple of SloshMode
        Length ``n``; the symbols of mode ``i`` end in ``i`` (1-based), e.g. ``m_s1``.
    """
    sym = lambda name: sp.Symbol(name, real=True)  # noqa: E731
    return tuple(
        SloshMode(
            *(sym(f"{name}{i}") for name in ("m_s", "x_s", "omega_y", "omega_z", "zeta_y", "zeta_z")),
            e=sp.Matrix([sym(f"e_y{i}"), sym(f"e_z{i}")]),
            de=sp.Matrix([sym(f"de_y{i}"), sym(f"de_z{i}")]),
        )
        for i in range(1, n + 1)
    )


def kinetic(m, inertia, V, omega, modes):
    """``T = 1/2 m V.V + 1/2 w.I w + sum 1/2 m_s |V + w x rho + de|^2`` (eq. 2).

    Parameters
    ----------
    m : sympy.Expr
        Rigid-part mass, kg.
    inertia : sympy.Matrix, shape (3, 3)
        Rigid-part inertia about O, body axes, kg m^2.
    V : sequence of 3 sympy.Expr
        Velocity of O in body components ``[u, v, w]``, m/s.
    omega : sequence of 3 sympy.Expr
        Body rates ``[p, q, r]``, rad/s.
    modes : sequence of SloshMode

    Returns
    -------
    sympy.Expr
        Kinetic energy, J, expanded.
    """
    V, omega = sp.Matrix(V), sp.Matrix(omega)
    T = sp.Rational(1, 2) * m * V.dot(V) + sp.Rational(1, 2) * omega.dot(inertia * omega)
    for mode in modes:
        v = V + omega.cross(mode.position) + mode.velocity
        T += sp.Rational(1, 2) * mode.m_s * v.dot(v)
    return sp.expand(T)


def potential(modes):
    """``U = sum 1/2 (k_y e_y^2 + k_z e_z^2)`` (eq. 4).

    Parameters
    ----------
    modes : sequence of SloshMode

    Returns
    -------
    sympy.Expr
        Spring potential energy, J.
    """
    U = sp.S.Zero
    for mode in modes:
        k_y, k_z = mode.stiffness
        U += sp.Rational(1, 2) * (k_y * mode.e[0] ** 2 + k_z * mode.e[1] ** 2)
    return U


def dissipation(modes):
    """``D = sum m_s (zeta_y omega_y de_y^2 + zeta_z omega_z de_z^2)`` (eq. 5).

    Parameters
    ----------
    modes : sequence of SloshMode

    Returns
    -------
    sympy.Expr
        Rayleigh dissipation function, W (``dD/d(de) = c de``, ``c = 2 m_s zeta omega``).
    """
    D = sp.S.Zero
    for mode in modes:
        D += mode.m_s * (mode.zeta_y * mode.omega_y * mode.de[0] ** 2 + mode.zeta_z * mode.omega_z * mode.de[1] ** 2)
    return D
