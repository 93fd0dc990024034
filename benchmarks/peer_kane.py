"""Peer model for the benchmarks: the vehicle-slosh plant built with ``sympy.physics.mechanics``.

The same model as the project's (docs: docs/conventions.md, and
``tests/newton_euler.py``), formulated independently with Kane's method:

- generalized coordinates ``x_I y_I z_I q_w q_x q_y q_z e_y1 e_z1 ...``;
- generalized speeds the body velocity ``u v w``, the body rates ``p q r`` and the
  slosh rates ``de_y1 de_z1 ...``. Seven attitude-and-position coordinates against
  six rigid-body speeds: the kinematic differential equations are
  ``r_I' = C(q) V`` and ``q' = 1/2 q (x) (0, omega)``, solved for ``q'`` by
  ``KanesMethod`` (its ``k_kqdot`` is square, ``k_ku`` is 7+2n by 6+2n);
- a rigid body (mass ``m``, principal inertia about O) and one ``Particle`` per slosh
  mass at ``O + x_s B.x + e_y B.y + e_z B.z``;
- loads: thrust at the gimbal point, aerodynamic force at the centre of pressure,
  gravity on every mass, and each spring-damper as an equal and opposite pair on
  the slosh mass and on the rigid body's point that coincides with it.

Every vector is written in body components with the explicit DCM ``C(q)`` of the
conventions (``1 - 2(q_y^2 + q_z^2)`` form, as the plant), so the sympy frame's own
DCM never enters and a quaternion that drifts off unit norm under RK4 is treated
the same way as by the plant.

State order here is Kane's ``[q, u]``; :func:`plant_order` and :func:`kane_order`
permute to and from the plant's ``x_I..q_z | u..r | e | de``.
"""

import numpy as np
import sympy as sp
from sympy.physics import mechanics as me

__all__ = ["KaneModel", "kane_model", "kane_order", "plant_order"]

RIGID_PARAMS = ("m", "I_xx", "I_yy", "I_zz", "T", "x_g", "S_ref", "C_A", "C_N_alpha", "x_cp",
                "rho", "wind_x", "wind_y", "wind_z", "g0", "R_e")
MODE_PARAMS = ("m_s", "x_s", "omega_y", "omega_z", "zeta_y", "zeta_z")


class KaneModel:
    """The symbolic Kane model: ``M(q) u' = F(q, u, r, p)``, ``q' = G(q, u)``.

    Attributes
    ----------
    coordinates, speeds : list of sympy functions of time
    specifieds : list ``[delta_p, delta_y]`` (functions of time)
    constants : list of sympy Symbols, in the plant's ``param_names`` order
    mass_matrix : sympy.Matrix (6+2n square)
    forcing : sympy.Matrix (6+2n by 1)
    coordinate_derivatives : sympy.Matrix (7+2n by 1)
    """

    def __init__(self, modes):
        self.modes = modes
        t = me.dynamicsymbols._t
        pos = me.dynamicsymbols("x_I y_I z_I")
        quat = me.dynamicsymbols("q_w q_x q_y q_z")
        vel = me.dynamicsymbols("u v w")
        rate = me.dynamicsymbols("p q r")
        e = [me.dynamicsymbols(f"e_{a}{i}") for i in range(1, modes + 1) for a in "yz"]
        de = [me.dynamicsymbols(f"de_{a}{i}") for i in range(1, modes + 1) for a in "yz"]
        delta_p, delta_y = me.dynamicsymbols("delta_p delta_y")
        c = {name: sp.Symbol(name) for name in RIGID_PARAMS}
        per_mode = [{k: sp.Symbol(f"{k}{i}") for k in MODE_PARAMS} for i in range(1, modes + 1)]

        qw, qx, qy, qz = quat
        C = sp.Matrix([
            [1 - 2 * (qy**2 + qz**2), 2 * (qx * qy - qw * qz), 2 * (qx * qz + qw * qy)],
            [2 * (qx * qy + qw * qz), 1 - 2 * (qx**2 + qz**2), 2 * (qy * qz - qw * qx)],
            [2 * (qx * qz - qw * qy), 2 * (qy * qz + qw * qx), 1 - 2 * (qx**2 + qy**2)],
        ])
        N = me.ReferenceFrame("N")
        B = me.ReferenceFrame("B")
        B.orient_quaternion(N, quat)
        B.set_ang_vel(N, rate[0] * B.x + rate[1] * B.y + rate[2] * B.z)

        def body(components):
            return components[0] * B.x + components[1] * B.y + components[2] * B.z

        O = me.Point("O")  # noqa: E741 (the body origin of docs/conventions.md)
        O.set_vel(N, body(vel))
        omega = B.ang_vel_in(N)

        # kinematic differential equations
        half = sp.Rational(1, 2)
        p_, q_, r_ = rate
        quat_rate = [-half * (qx * p_ + qy * q_ + qz * r_), half * (qw * p_ + qy * r_ - qz * q_),
                     half * (qw * q_ + qz * p_ - qx * r_), half * (qw * r_ + qx * q_ - qy * p_)]
        pos_rate = list(C * sp.Matrix(vel))
        kd = [s.diff(t) - g for s, g in zip(pos + quat, pos_rate + quat_rate)]
        kd += [a.diff(t) - b for a, b in zip(e, de)]

        # loads on the rigid part
        h = -pos[2]
        g_I = sp.Matrix([0, 0, c["g0"] * (c["R_e"] / (c["R_e"] + h)) ** 2])
        g_B = C.T * g_I
        thrust = c["T"] * sp.Matrix([sp.cos(delta_p) * sp.cos(delta_y), -sp.sin(delta_y),
                                     sp.sin(delta_p) * sp.cos(delta_y)])
        v_a = sp.Matrix(vel) - C.T * sp.Matrix([c["wind_x"], c["wind_y"], c["wind_z"]])
        q_S = half * c["rho"] * c["S_ref"] * sp.sqrt(v_a.dot(v_a))
        aero = -q_S * sp.Matrix([c["C_A"] * v_a[0], c["C_N_alpha"] * v_a[1], c["C_N_alpha"] * v_a[2]])
        G = O.locatenew("G", c["x_g"] * B.x)
        G.v2pt_theory(O, N, B)
        CP = O.locatenew("CP", c["x_cp"] * B.x)
        CP.v2pt_theory(O, N, B)
        loads = [(G, body(thrust)), (CP, body(aero)), (O, body(c["m"] * g_B))]

        rigid = me.RigidBody("rigid", O, B, c["m"], (me.inertia(B, c["I_xx"], c["I_yy"], c["I_zz"]), O))
        bodies = [rigid]
        for i, k in enumerate(per_mode):
            ey, ez, dey, dez = e[2 * i], e[2 * i + 1], de[2 * i], de[2 * i + 1]
            rho_i = k["x_s"] * B.x + ey * B.y + ez * B.z
            S = O.locatenew(f"S{i + 1}", rho_i)
            S.set_vel(N, O.vel(N) + omega.cross(rho_i) + dey * B.y + dez * B.z)
            P = O.locatenew(f"P{i + 1}", rho_i)  # rigid-body point under the mass
            P.set_vel(N, O.vel(N) + omega.cross(rho_i))
            spring = body([0,
                           -k["m_s"] * k["omega_y"] ** 2 * ey - 2 * k["m_s"] * k["zeta_y"] * k["omega_y"] * dey,
                           -k["m_s"] * k["omega_z"] ** 2 * ez - 2 * k["m_s"] * k["zeta_z"] * k["omega_z"] * dez])
            loads += [(S, spring), (P, -spring), (S, body(k["m_s"] * g_B))]
            bodies.append(me.Particle(f"slosh{i + 1}", S, k["m_s"]))

        self.coordinates = pos + quat + e
        self.speeds = vel + rate + de
        self.specifieds = [delta_p, delta_y]
        self.constants = [c[n] for n in RIGID_PARAMS] + [k[n] for k in per_mode for n in MODE_PARAMS]
        kane = me.KanesMethod(N, q_ind=self.coordinates, u_ind=self.speeds, kd_eqs=kd)
        kane.kanes_equations(bodies, loads)
        self.kane = kane
        self.mass_matrix = kane.mass_matrix
        self.forcing = kane.forcing
        qdot = kane.kindiffdict()
        self.coordinate_derivatives = sp.Matrix([qdot[s.diff(t)] for s in self.coordinates])

    def count_ops(self):
        """Operation counts of ``mass_matrix``, ``forcing`` and ``coordinate_derivatives``."""
        return {name: int(sp.count_ops(getattr(self, name)))
                for name in ("mass_matrix", "forcing", "coordinate_derivatives")}

    def pydy_rhs(self, generator="cython", **options):
        """PyDy's generated ``rhs(x, t, r, p)`` (Kane state order) for this model."""
        from pydy.codegen.ode_function_generators import generate_ode_function

        return generate_ode_function(self.forcing, self.coordinates, self.speeds, self.constants,
                                     mass_matrix=self.mass_matrix,
                                     coordinate_derivatives=self.coordinate_derivatives,
                                     specifieds=self.specifieds, generator=generator, **options)

    def lambdified(self):
        """``sympy.lambdify(..., cse=True)`` NumPy functions ``(M, F, G)`` of ``(q, u, r, p)``.

        Returns
        -------
        callable
            ``rhs(x, r, p)`` in Kane state order: ``[G, solve(M, F)]``.
        """
        q_syms = sp.symbols(f"q0:{len(self.coordinates)}")
        u_syms = sp.symbols(f"u0:{len(self.speeds)}")
        r_syms = sp.symbols(f"r0:{len(self.specifieds)}")
        subs = dict(zip(self.coordinates + self.speeds + self.specifieds, q_syms + u_syms + r_syms))
        args = (q_syms, u_syms, r_syms, self.constants)
        both = sp.Matrix.vstack(self.forcing.xreplace(subs), self.coordinate_derivatives.xreplace(subs))
        mass = sp.lambdify(args, self.mass_matrix.xreplace(subs), modules="numpy", cse=True)
        rest = sp.lambdify(args, both, modules="numpy", cse=True)
        n_q, n_u = len(q_syms), len(u_syms)

        def rhs(x, r, p):
            q, u = x[:n_q], x[n_q:]
            F_G = rest(q, u, r, p)[:, 0]
            u_dot = np.linalg.solve(mass(q, u, r, p), F_G[:n_u])
            return np.concatenate([F_G[n_u:], u_dot])

        return rhs


def kane_model(modes=1):
    """Build the :class:`KaneModel` with ``modes`` slosh masses."""
    return KaneModel(modes)


def kane_order(modes):
    """Index array: ``x_kane = x_plant[kane_order(modes)]``."""
    n = 2 * modes
    return np.r_[0:7, 13:13 + n, 7:13, 13 + n:13 + 2 * n]


def plant_order(modes):
    """Index array: ``x_plant = x_kane[plant_order(modes)]``."""
    return np.argsort(kane_order(modes))
