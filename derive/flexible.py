"""Elastic bending: assumed-mode coordinates, their energies, and the loads of the deflected gimbal.

The structure (the vehicle without its slosh masses) deflects along body z by
``w(x, t) = sum_j phi_j(x) eta_j(t)``, with the free-free modes of
:mod:`slosh.vehicle.bending`.  Those modes carry no linear or angular momentum
of the structure (they are mass-orthogonal to its rigid motions), so the body
axes are mean axes: the structure's kinetic energy is the rigid one plus
``1/2 sum M_j eta_dot_j^2`` with no rigid-elastic cross terms, its weight does
no work on the modes, and ``eta_j`` enters the rest of the model only where
something is attached to the structure:

- each slosh mass rides on its deflected tank station, ``phi_j(x_s) eta_j``
  (``SloshMode.deflection``): this is what couples slosh and bending;
- the thrust acts at the deflected gimbal ``[x_g, 0, sum phi_j(x_g) eta_j]``
  along the gimbal angle measured from the local, rotated axis: the pitch
  angle becomes ``delta_p + sum sigma_j(x_g) eta_j``;
- the engine's inertia reacts at the gimbal to its angular acceleration
  (tail-wags-dog, :func:`engine_reaction`).

Only the pitch plane bends (``docs/bending.md``).  The section rotation that
goes with a deflection is ``[0, -sum sigma_j eta_j, 0]``: the axis's tangent
``[1, 0, dw/dx]`` is ``x`` turned about ``y`` by ``-dw/dx``.
"""

from dataclasses import dataclass, replace

import sympy as sp

__all__ = ["BendingMode", "bending_modes", "ride_on_structure", "kinetic", "potential", "dissipation", "gimbal",
           "engine_reaction"]


@dataclass(frozen=True)
class BendingMode:
    """Symbols of one elastic bending mode.

    Attributes
    ----------
    M_b, omega_b, zeta_b : sympy.Symbol
        Modal mass (kg), natural frequency (rad/s), damping ratio.
    phi_g, sigma_g : sympy.Symbol
        Shape (m per unit ``eta``) and slope (1/m) at the gimbal.
    sigma_gyro : sympy.Symbol
        Slope at the rate gyro, 1/m.
    phi_s : tuple of sympy.Symbol
        Shape at each slosh mass's station, slosh mode 1 first.
    eta, deta : sympy.Symbol
        Modal coordinate (m) and its rate (m/s).
    """

    M_b: sp.Symbol
    omega_b: sp.Symbol
    zeta_b: sp.Symbol
    phi_g: sp.Symbol
    sigma_g: sp.Symbol
    sigma_gyro: sp.Symbol
    phi_s: tuple
    eta: sp.Symbol
    deta: sp.Symbol


def bending_modes(n, slosh_modes):
    """Create the symbols of ``n`` bending modes, named as in ``derive/names.py``.

    Parameters
    ----------
    n : int
        Number of bending modes (0: a rigid vehicle).
    slosh_modes : int
        Number of slosh masses riding on the structure.

    Returns
    -------
    tuple of BendingMode
        Length ``n``; the symbols of mode ``j`` end in ``j`` (1-based), e.g. ``M_b1``, ``phi_s2_b1``.
    """
    sym = lambda name: sp.Symbol(name, real=True)  # noqa: E731
    return tuple(
        BendingMode(
            *(sym(f"{name}{j}") for name in ("M_b", "omega_b", "zeta_b", "phi_g", "sigma_g", "sigma_gyro")),
            phi_s=tuple(sym(f"phi_s{i}_b{j}") for i in range(1, slosh_modes + 1)),
            eta=sym(f"eta{j}"), deta=sym(f"deta{j}"),
        )
        for j in range(1, n + 1)
    )


def ride_on_structure(slosh, bending):
    """The slosh modes with their tank stations deflected by the bending modes.

    Parameters
    ----------
    slosh : sequence of slosh.derive.energies.SloshMode
    bending : sequence of BendingMode

    Returns
    -------
    tuple of slosh.derive.energies.SloshMode
        Mode ``i`` with ``deflection = sum_j phi_si_bj eta_j`` and its rate; unchanged for no bending.
    """
    if not bending:
        return tuple(slosh)
    return tuple(
        replace(mode, deflection=sum((b.phi_s[i] * b.eta for b in bending), sp.S.Zero),
                deflection_rate=sum((b.phi_s[i] * b.deta for b in bending), sp.S.Zero))
        for i, mode in enumerate(slosh)
    )


def kinetic(bending):
    """``1/2 sum M_j eta_dot_j^2``: the structure's elastic kinetic energy in mean axes.

    Parameters
    ----------
    bending : sequence of BendingMode

    Returns
    -------
    sympy.Expr
        J; zero for no modes.
    """
    return sum((sp.Rational(1, 2) * b.M_b * b.deta**2 for b in bending), sp.S.Zero)


def potential(bending):
    """``1/2 sum M_j omega_j^2 eta_j^2``: the strain energy.

    Parameters
    ----------
    bending : sequence of BendingMode

    Returns
    -------
    sympy.Expr
        J; zero for no modes.
    """
    return sum((sp.Rational(1, 2) * b.M_b * b.omega_b**2 * b.eta**2 for b in bending), sp.S.Zero)


def dissipation(bending):
    """``sum zeta_j omega_j M_j eta_dot_j^2``: structural damping as a Rayleigh function.

    Parameters
    ----------
    bending : sequence of BendingMode

    Returns
    -------
    sympy.Expr
        W (``dD/d(eta_dot_j) = 2 zeta_j omega_j M_j eta_dot_j``); zero for no modes.
    """
    return sum((b.zeta_b * b.omega_b * b.M_b * b.deta**2 for b in bending), sp.S.Zero)


def gimbal(bending):
    """Deflection of the gimbal and rotation of the structure's axis there.

    Parameters
    ----------
    bending : sequence of BendingMode

    Returns
    -------
    deflection : sympy.Expr
        ``sum phi_j(x_g) eta_j``, m, along body z.
    slope : sympy.Expr
        ``sum sigma_j(x_g) eta_j``, rad: the local axis is turned toward + z by this angle, so a gimbal
        angle ``delta_p`` from it points the thrust at ``delta_p + slope`` from the body axis.
    """
    return (sum((b.phi_g * b.eta for b in bending), sp.S.Zero),
            sum((b.sigma_g * b.eta for b in bending), sp.S.Zero))


def engine_reaction(S_e, J_e, dd_delta_p, dd_delta_y):
    """Force and couple the swivelling engine exerts on the structure at the gimbal (tail-wags-dog).

    The engine (mass ``m_e``, centre of mass ``l_e`` aft of the gimbal on the thrust line) turns with
    the gimbal angles relative to the structure; the structure must supply the force and torque of that
    relative angular acceleration, and feels their reaction.  To first order in the gimbal angles, with
    ``S_e = m_e l_e`` and ``J_e`` the engine's inertia about the gimbal:

        force  = S_e [0, -dd_delta_y, dd_delta_p]    (at the gimbal)
        couple = J_e [0,  dd_delta_p, dd_delta_y]

    The centripetal terms (``S_e delta_dot^2``) and the reaction to the vehicle's own rotation (already in
    the rigid part's inertia, the engine being part of it at zero gimbal) are left out.

    Parameters
    ----------
    S_e : sympy.Expr
        ``m_e l_e``, kg m.
    J_e : sympy.Expr
        Engine inertia about the gimbal, kg m^2.
    dd_delta_p, dd_delta_y : sympy.Expr
        Gimbal angular accelerations, rad/s^2.

    Returns
    -------
    force, couple : sympy.Matrix, shape (3, 1)
        Body components, N and N m.
    """
    return S_e * sp.Matrix([0, -dd_delta_y, dd_delta_p]), J_e * sp.Matrix([0, dd_delta_p, dd_delta_y])
