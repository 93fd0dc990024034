"""A Newton-Euler formulation of the flexible vehicle with slosh, independent of the Lagrangian derivation.

The same model as ``docs/bending.md``, built another way: every body gets its own
force balance and the structure's modes are driven by the forces applied to it,
projected on the mode shapes.

- The structure, in mean axes (its modes carry no momentum): the rigid momentum
  balances about O with every force applied to it, at the deflected points where
  they act; each mode ``M_j (eta_j'' + 2 zeta_j omega_j eta_j' + omega_j^2 eta_j)``
  equals the virtual work of those forces and couples per unit ``eta_j``.
- Each slosh mass: Newton's law in inertial space, with the body-frame
  acceleration of a point at ``[x_s, e_y, e_z + sum phi_sj eta_j]``; the spring and
  damper act laterally and an unknown axial constraint force keeps the mass in the
  tank's y-z plane; their reaction acts on the structure, on the same line.
- The thrust: the gimbal rotations applied to the structure's axis at the
  gimbal, itself turned by the structural slope; at the deflected gimbal.
- The engine: its centre of mass, ``l_e`` aft of the gimbal, moves with the
  engine's rotation vector ``theta_E = [0, -delta_p, -delta_y]``; the structure
  feels minus the engine's relative momentum rates, ``S_e theta_E'' x x_B`` at
  the gimbal and ``-J_e theta_E''``.

Aerodynamics and gravity on the rigid part come from :mod:`newton_euler`.
"""

import newton_euler
import numpy as np
from scipy.spatial.transform import Rotation

__all__ = ["unpack", "accelerations", "energy"]


def unpack(x, p, modes, bending):
    """Named parts of the state and parameters, laid out from ``docs/bending.md`` by hand.

    Parameters
    ----------
    x : ndarray, shape ``(13 + 4 modes + 2 bending,)``
    p : ndarray, shape ``(16 + 6 modes + 2 + bending (6 + modes),)``
    modes, bending : int

    Returns
    -------
    dict
        ``V, w, e (modes, 2), de (modes, 2), eta, deta (bending,)``, the rigid
        parameters by name, ``slosh`` ``(modes, 6)``, ``S_e, J_e`` and per bending
        mode ``M_b, omega_b, zeta_b, phi_g, sigma_g, sigma_gyro`` ``(bending,)`` and
        ``phi_s`` ``(bending, modes)``; ``x_rigid``, ``p_rigid``: the rigid model's state and parameters.
    """
    n, k = modes, bending
    s = dict(V=x[7:10], w=x[10:13])
    s["e"] = x[13:13 + 2 * n].reshape(n, 2)
    s["eta"] = x[13 + 2 * n:13 + 2 * n + k]
    rates = 13 + 2 * n + k
    s["de"] = x[rates:rates + 2 * n].reshape(n, 2)
    s["deta"] = x[rates + 2 * n:]
    names = ("m", "I_xx", "I_yy", "I_zz", "T", "x_g", "S_ref", "C_A", "C_N_alpha", "x_cp",
             "rho", "wind_x", "wind_y", "wind_z", "g0", "R_e")
    s.update(zip(names, p[:16]))
    s["slosh"] = p[16:16 + 6 * n].reshape(n, 6)
    s["S_e"], s["J_e"] = p[16 + 6 * n:18 + 6 * n]
    per_mode = p[18 + 6 * n:].reshape(k, 6 + n)
    for c, name in enumerate(("M_b", "omega_b", "zeta_b", "phi_g", "sigma_g", "sigma_gyro")):
        s[name] = per_mode[:, c]
    s["phi_s"] = per_mode[:, 6:]
    s["x_rigid"] = np.concatenate([x[:13 + 2 * n], x[rates:rates + 2 * n]])
    s["p_rigid"] = p[:16 + 6 * n]
    return s


def _loads_on_structure(x, u, p, modes, bending):
    """Force, moment about O (body axes), modal forces and gravity, before the slosh reactions."""
    s = unpack(x, p, modes, bending)
    p_no_thrust = s["p_rigid"].copy()
    p_no_thrust[4] = 0.0
    force, moment, g_B = newton_euler.external_loads(s["x_rigid"], u[:2], p_no_thrust, modes)
    dp, dy, ddp, ddy = u
    slope = s["sigma_g"] @ s["eta"]
    r_g = np.array([s["x_g"], 0.0, s["phi_g"] @ s["eta"]])
    # the engine mount turned with the structure's axis, then the gimbal rotations
    axis = Rotation.from_euler("y", -slope)
    thrust = s["T"] * axis.apply(Rotation.from_euler("zy", [-dy, -dp]).apply([1.0, 0.0, 0.0]))
    theta_ddot = np.array([0.0, -ddp, -ddy])
    engine_force = s["S_e"] * np.cross(theta_ddot, [1.0, 0.0, 0.0])
    engine_couple = -s["J_e"] * theta_ddot
    at_gimbal = thrust + engine_force
    force = force + at_gimbal
    moment = moment + np.cross(r_g, at_gimbal) + engine_couple
    # virtual work per unit eta_j: the gimbal moves by phi_g along z and turns by -sigma_g about y
    modal = at_gimbal[2] * s["phi_g"] - engine_couple[1] * s["sigma_g"]
    return s, force, moment, modal, g_B


def accelerations(x, u, p, modes, bending):
    """``[V_dot, omega_dot, dde, ddeta]`` from the momentum balances and the modal equations.

    Parameters
    ----------
    x, p : ndarray
        As :func:`unpack`.
    u : ndarray, shape ``(4,)``
        ``delta_p, delta_y, dd_delta_p, dd_delta_y``.
    modes, bending : int

    Returns
    -------
    ndarray, shape ``(6 + 2 modes + bending,)``
    """
    s, force, moment, modal, g_B = _loads_on_structure(x, u, p, modes, bending)
    V, w = s["V"], s["w"]
    inertia = np.diag([s["I_xx"], s["I_yy"], s["I_zz"]])
    n, k = modes, bending
    n_z = 6 + 3 * n + k  # V_dot, omega_dot, per mass (e_y'', e_z'', N), eta''

    def residual(z):
        Vd, wd = z[0:3], z[3:6]
        etadd = z[6 + 3 * n:]
        res_f = s["m"] * (Vd + np.cross(w, V)) - force
        res_m = inertia @ wd + np.cross(w, inertia @ w) - moment
        res_modal = s["M_b"] * (etadd + 2 * s["zeta_b"] * s["omega_b"] * s["deta"] + s["omega_b"] ** 2 * s["eta"]) \
            - modal
        res_masses = []
        for i in range(n):
            m_s, x_s, om_y, om_z, ze_y, ze_z = s["slosh"][i]
            ey, ez = s["e"][i]
            dey, dez = s["de"][i]
            ddey, ddez, N = z[6 + 3 * i: 9 + 3 * i]
            phi = s["phi_s"][:, i]
            rho = np.array([x_s, ey, ez + phi @ s["eta"]])
            rel_v = np.array([0.0, dey, dez + phi @ s["deta"]])
            rel_a = np.array([0.0, ddey, ddez + phi @ etadd])
            acc = Vd + np.cross(w, V) + np.cross(wd, rho) + np.cross(w, np.cross(w, rho)) \
                + 2 * np.cross(w, rel_v) + rel_a
            spring = np.array([N,
                               -m_s * om_y**2 * ey - 2 * m_s * ze_y * om_y * dey,
                               -m_s * om_z**2 * ez - 2 * m_s * ze_z * om_z * dez])
            res_masses.append(m_s * acc - m_s * g_B - spring)
            # the reaction on the structure, on the line through the mass; it bends the tank station
            res_f = res_f + spring
            res_m = res_m + np.cross(rho, spring)
            res_modal = res_modal + spring[2] * phi
        return np.concatenate([res_f, res_m, *res_masses, res_modal])

    r0 = residual(np.zeros(n_z))
    A = np.column_stack([residual(col) - r0 for col in np.eye(n_z)])
    z = np.linalg.solve(A, -r0)
    dde = np.concatenate([z[6 + 3 * i: 8 + 3 * i] for i in range(n)])
    return np.concatenate([z[0:6], dde, z[6 + 3 * n:]])


def energy(x, p, modes, bending):
    """Kinetic plus elastic energy of the structure, its modes and the slosh masses.

    Parameters
    ----------
    x, p : ndarray
        As :func:`unpack`.
    modes, bending : int

    Returns
    -------
    float
        J.
    """
    s = unpack(x, p, modes, bending)
    V, w = s["V"], s["w"]
    E = 0.5 * s["m"] * V @ V + 0.5 * w @ np.diag([s["I_xx"], s["I_yy"], s["I_zz"]]) @ w
    E += 0.5 * np.sum(s["M_b"] * (s["deta"] ** 2 + s["omega_b"] ** 2 * s["eta"] ** 2))
    for i in range(modes):
        m_s, x_s, om_y, om_z, _, _ = s["slosh"][i]
        phi = s["phi_s"][:, i]
        rho = np.array([x_s, s["e"][i][0], s["e"][i][1] + phi @ s["eta"]])
        v = V + np.cross(w, rho) + np.array([0.0, s["de"][i][0], s["de"][i][1] + phi @ s["deta"]])
        E += 0.5 * m_s * v @ v + 0.5 * m_s * (om_y**2 * s["e"][i][0] ** 2 + om_z**2 * s["e"][i][1] ** 2)
    return E
