"""The 6-DOF launch vehicle with n spring-mass slosh modes in mass-matrix form.

``M(e) nu_dot = f(x, u, p)`` with ``nu = [V, omega, de]``, plus the position and
quaternion kinematics.  ``f = f_inertial + Q``: the velocity-dependent and
elastic terms of the quasi-Lagrange equations, and the generalized loads.  A
flexible vehicle (``bending = k > 0``, :mod:`.flexible`) adds ``k`` bending
coordinates after the slosh ones: ``nu = [V, omega, de, deta]``.
"""

from dataclasses import dataclass

import sympy as sp

from . import energies, flexible, loads
from .names import input_names, param_names, state_names
from .quasi_lagrange import mass_matrix_form, quasi_lagrange
from .rotation import dcm, quaternion_rate

__all__ = ["EquationsOfMotion", "derive"]


@dataclass(frozen=True)
class EquationsOfMotion:
    """Everything the emitters need for one mode count.

    Attributes
    ----------
    modes : int
    bending : int
        Number of bending modes (0: rigid).
    x, u, p : tuple of sympy.Symbol
        State, input and parameter symbols in contract order.
    T, U, D : sympy.Expr
        Kinetic, potential and dissipation energy.
    translation, rotation, slosh, elastic : sympy.Matrix
        Quasi-Lagrange residuals with the generalized forces left as the
        symbols ``F``, ``M`` and ``Q`` (for the equations document);
        ``elastic`` has one row per bending mode (none when rigid).
    F_sym, M_sym, Q_sym : sympy.Matrix
        Those symbols.
    accelerations : tuple of sympy.Symbol
        ``nu_dot`` symbols.
    M : sympy.Matrix
        Mass matrix for ``nu``.
    f_inertial : sympy.Matrix
        Forcing without loads.
    loads : sympy.Matrix
        Generalized loads ``[F, M, Q_e]`` written with the body-frame gravity
        ``g_B`` and aerodynamic force ``F_a`` as symbols.
    load_terms : dict
        ``g_B`` and ``F_a`` symbols mapped to their expressions.
    kinematics : sympy.Matrix
        ``[r_I_dot, q_dot]``.
    """

    modes: int
    bending: int
    x: tuple
    u: tuple
    p: tuple
    T: sp.Expr
    U: sp.Expr
    D: sp.Expr
    translation: sp.Matrix
    rotation: sp.Matrix
    slosh: sp.Matrix
    elastic: sp.Matrix
    F_sym: sp.Matrix
    M_sym: sp.Matrix
    Q_sym: sp.Matrix
    accelerations: tuple
    M: sp.Matrix
    f_inertial: sp.Matrix
    loads: sp.Matrix
    load_terms: dict
    kinematics: sp.Matrix

    @property
    def Q(self):
        """Generalized loads in the state, input and parameters."""
        return self.loads.xreplace(self.load_terms)

    @property
    def f(self):
        """Full forcing ``f_inertial + Q``."""
        return self.f_inertial + self.Q


def derive(modes, bending=0):
    """Derive the equations of motion for ``modes`` slosh modes and ``bending`` bending modes.

    Parameters
    ----------
    modes : int
        Number of slosh modes, ``>= 1``.
    bending : int
        Number of bending modes, ``>= 0``.

    Returns
    -------
    EquationsOfMotion
    """
    if modes < 1 or bending < 0:
        raise ValueError(f"modes = {modes}, bending = {bending}: must be >= 1 and >= 0")
    names = state_names(modes, bending) + input_names(bending) + param_names(modes, bending)
    sym = {name: sp.Symbol(name, real=True) for name in names}
    s = lambda *names: [sym[n] for n in names]  # noqa: E731
    V, omega = s("u", "v", "w"), s("p", "q", "r")
    quat = s("q_w", "q_x", "q_y", "q_z")
    structure = flexible.bending_modes(bending, modes)
    modes_ = flexible.ride_on_structure(energies.slosh_modes(modes), structure)
    q = [c for mode in modes_ for c in mode.e] + [b.eta for b in structure]
    dq = [c for mode in modes_ for c in mode.de] + [b.deta for b in structure]

    m = sym["m"]
    inertia = sp.diag(*s("I_xx", "I_yy", "I_zz"))
    T = energies.kinetic(m, inertia, V, omega, modes_) + flexible.kinetic(structure)
    U = energies.potential(modes_) + flexible.potential(structure)
    D = energies.dissipation(modes_) + flexible.dissipation(structure)

    F_sym = sp.Matrix(sp.symbols("F_x F_y F_z", real=True))
    M_sym = sp.Matrix(sp.symbols("M_x M_y M_z", real=True))
    Q_sym = sp.Matrix([sp.Symbol(f"Q_{c.name}", real=True) for c in q])
    eqs = quasi_lagrange(T - U, V, omega, q, dq, F_sym, M_sym, Q_sym, dissipation=D)
    M, f_with_loads = mass_matrix_form(eqs.residual, eqs.accelerations)
    load_symbols = list(F_sym) + list(M_sym) + list(Q_sym)
    f_inertial = f_with_loads.xreplace({load: 0 for load in load_symbols})

    C = dcm(*quat)
    forces = loads.GeneralizedForces(modes, tuple(b.eta for b in structure))
    if structure:
        # the thrust at the deflected gimbal, its angle measured from the structure's rotated axis there
        deflection, slope = flexible.gimbal(structure)
        force, r_g = loads.thrust(sym["T"], sym["x_g"], sym["delta_p"] + slope, sym["delta_y"])
        r_g = r_g + sp.Matrix([0, 0, deflection])
        forces.apply(force, r_g)
        reaction, couple = flexible.engine_reaction(*s("S_e", "J_e", "dd_delta_p", "dd_delta_y"))
        forces.apply(reaction, r_g)
        forces.apply_couple(couple, [0, -slope, 0])
    else:
        forces.apply(*loads.thrust(*s("T", "x_g", "delta_p", "delta_y")))
    # gravity and aero stay symbols here so the equations document can show them
    g_B = sp.Matrix(sp.symbols("g_Bx g_By g_Bz", real=True))
    F_a = sp.Matrix(sp.symbols("F_ax F_ay F_az", real=True))
    forces.apply(m * g_B, [0, 0, 0])  # in mean axes the structure's weight does no work on the modes
    for i, mode in enumerate(modes_):
        forces.apply(mode.m_s * g_B, mode.position, mode=i)
    aero, r_cp = loads.aerodynamics(
        V, C, s("wind_x", "wind_y", "wind_z"), *s("rho", "S_ref", "C_A", "C_N_alpha", "x_cp"))
    forces.apply(F_a, r_cp)  # at the undeflected centre of pressure: no aeroelastic loads (docs/bending.md)
    load_terms = dict(zip(list(g_B) + list(F_a), list(loads.gravity(C, *s("z_I", "g0", "R_e"))) + list(aero)))

    kinematics = sp.Matrix.vstack(C * sp.Matrix(V), quaternion_rate(*quat, omega))
    n_e = 2 * modes
    return EquationsOfMotion(
        modes=modes,
        bending=bending,
        x=tuple(s(*state_names(modes, bending))),
        u=tuple(s(*input_names(bending))),
        p=tuple(s(*param_names(modes, bending))),
        T=T, U=U, D=D,
        translation=eqs.translation, rotation=eqs.rotation,
        slosh=eqs.coordinates[:n_e, :], elastic=eqs.coordinates[n_e:, :],
        F_sym=F_sym, M_sym=M_sym, Q_sym=Q_sym,
        accelerations=eqs.accelerations,
        M=M, f_inertial=f_inertial,
        loads=sp.Matrix.vstack(forces.F, forces.M, forces.Q), load_terms=load_terms,
        kinematics=kinematics,
    )
