"""The quasi-coordinate Lagrange equations (paper eq. 6; Meirovitch 1991).

For a body whose translational and rotational velocities are described by the
body-frame quasi-velocities ``V`` and ``omega``, plus ordinary coordinates ``q``
with rates ``qdot``:

    d/dt(dL/dV)     + omega~ dL/dV                   = F
    d/dt(dL/domega) + V~ dL/dV + omega~ dL/domega    = M
    d/dt(dL/dqdot)  - dL/dq + dD/dqdot               = Q

``D`` is Rayleigh's dissipation function.  The Lagrangian may depend on ``V``,
``omega``, ``q`` and ``qdot`` but not on the body's position or attitude: loads
that depend on the pose (gravity, aerodynamics) enter through ``F``, ``M``
and ``Q``.  Nothing here is specific to launch vehicles.
"""

from dataclasses import dataclass

import sympy as sp

from .rotation import skew

__all__ = ["QuasiLagrange", "quasi_lagrange", "mass_matrix_form"]


@dataclass(frozen=True)
class QuasiLagrange:
    """Equations ``residual == 0`` and the acceleration symbols they contain.

    Attributes
    ----------
    translation, rotation, coordinates : sympy.Matrix
        Left side minus right side of each group of equations.
    accelerations : tuple of sympy.Symbol
        Symbols standing for ``dV/dt``, ``domega/dt`` and ``d(qdot)/dt``, in that
        order; every residual is linear in them.
    """

    translation: sp.Matrix
    rotation: sp.Matrix
    coordinates: sp.Matrix
    accelerations: tuple

    @property
    def residual(self):
        """All equations stacked: translation, rotation, coordinates."""
        return sp.Matrix.vstack(self.translation, self.rotation, self.coordinates)


def _rate_symbol(s):
    return sp.Symbol(f"{s.name}_dot", real=True)


def quasi_lagrange(L, V, omega, q, qdot, F, M, Q, dissipation=0):
    """Apply the quasi-coordinate Lagrange operator.

    Parameters
    ----------
    L : sympy.Expr
        Lagrangian ``T - U`` in terms of ``V``, ``omega``, ``q`` and ``qdot``.
    V, omega : sequence of 3 sympy.Symbol
        Body-frame translational and angular quasi-velocities.
    q, qdot : sequence of sympy.Symbol
        Ordinary coordinates and their rates (may be empty).
    F, M : sequence of 3 sympy.Expr
        Generalized force and moment, body components.
    Q : sequence of sympy.Expr
        Generalized forces conjugate to ``q``.
    dissipation : sympy.Expr, optional
        Rayleigh dissipation function in ``qdot``.

    Returns
    -------
    QuasiLagrange
    """
    V, omega, q, qdot = (sp.Matrix(list(a)) for a in (V, omega, q, qdot))
    speeds = list(V) + list(omega) + list(qdot)
    accelerations = tuple(_rate_symbol(s) for s in speeds)

    def d_dt(expr):
        # chain rule: L is free of the pose, so only speeds and q evolve
        out = sum((sp.diff(expr, s) * a for s, a in zip(speeds, accelerations)), sp.S.Zero)
        return out + sum((sp.diff(expr, c) * cd for c, cd in zip(q, qdot)), sp.S.Zero)

    def grad(expr, wrt):
        return sp.Matrix([sp.diff(expr, s) for s in wrt])

    L_V, L_w = grad(L, V), grad(L, omega)
    translation = L_V.applyfunc(d_dt) + skew(omega) * L_V - sp.Matrix(list(F))
    rotation = L_w.applyfunc(d_dt) + skew(V) * L_V + skew(omega) * L_w - sp.Matrix(list(M))
    coordinates = sp.Matrix([
        d_dt(sp.diff(L, cd)) - sp.diff(L, c) + sp.diff(dissipation, cd) - Qi
        for c, cd, Qi in zip(q, qdot, Q)
    ])
    return QuasiLagrange(translation, rotation, coordinates.reshape(len(q), 1), accelerations)


def mass_matrix_form(residual, accelerations):
    """Split ``residual(a) = 0``, linear in ``a``, into ``M a = f``.

    Parameters
    ----------
    residual : sympy.Matrix, shape (n, 1)
        Equations ``residual == 0``, e.g. :attr:`QuasiLagrange.residual`.
    accelerations : sequence of sympy.Symbol, length k
        The symbols ``a``, e.g. :attr:`QuasiLagrange.accelerations`.

    Returns
    -------
    M, f : sympy.Matrix, shapes (n, k) and (n, 1)
        ``M = d residual / d a`` and ``f = -residual(a = 0)``.
    """
    M = residual.jacobian(list(accelerations))
    f = -residual.xreplace({a: 0 for a in accelerations})
    return M, f
