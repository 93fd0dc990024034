"""An independent Newton-Euler formulation of the vehicle-slosh model, in NumPy.

Written from first principles, not from the derivation: the rigid part and each
slosh mass get their own momentum balances, the x-direction constraint force
that keeps each mass in the body y-z plane is an unknown, and the attitude
matrix comes from SciPy's quaternion rotation.
"""

import numpy as np
from scipy.spatial.transform import Rotation

__all__ = ["dcm", "unpack", "external_loads", "accelerations", "kinematics", "energy", "momenta"]


def dcm(quat):
    """Body-to-inertial rotation matrix of a scalar-first quaternion, by SciPy.

    Parameters
    ----------
    quat : ndarray, shape ``(4,)``
        ``(q_w, q_x, q_y, q_z)``.

    Returns
    -------
    ndarray, shape ``(3, 3)``
    """
    qw, qx, qy, qz = quat
    return Rotation.from_quat([qx, qy, qz, qw]).as_matrix()


def unpack(x, p, modes):
    """Named parts of the state and parameters, laid out from the conventions by hand.

    Parameters
    ----------
    x : ndarray, shape ``(13 + 4 modes,)``
        State in the order of ``docs/conventions.md``.
    p : ndarray, shape ``(16 + 6 modes,)``
        Parameters in the order of ``docs/conventions.md``.
    modes : int

    Returns
    -------
    dict
        ``r, quat, V, w, e (modes, 2), de (modes, 2)``, the rigid parameters by
        name, and ``modes`` (``(modes, 6)``: m_s, x_s, omega_y, omega_z, zeta_y, zeta_z).
    """
    s = dict(r=x[0:3], quat=x[3:7], V=x[7:10], w=x[10:13])
    s["e"] = x[13:13 + 2 * modes].reshape(modes, 2)
    s["de"] = x[13 + 2 * modes:].reshape(modes, 2)
    names = ("m", "I_xx", "I_yy", "I_zz", "T", "x_g", "S_ref", "C_A", "C_N_alpha", "x_cp",
             "rho", "wind_x", "wind_y", "wind_z", "g0", "R_e")
    s.update(zip(names, p[:16]))
    s["modes"] = p[16:].reshape(modes, 6)  # m_s, x_s, omega_y, omega_z, zeta_y, zeta_z
    return s


def external_loads(x, u, p, modes):
    """Body-frame loads: (force and moment on the rigid part about O, gravity accel).

    Formed another way than the derivation's: the wind triangle, the forces and
    the moments ``r x F`` are taken in inertial axes and rotated into the body at
    the end; the aerodynamic force comes from the angles of attack and sideslip,
    the thrust direction from the two gimbal rotations.

    Parameters
    ----------
    x : ndarray, shape ``(13 + 4 modes,)``
        State in the order of ``docs/conventions.md``.
    u : ndarray, shape ``(2,)``
        Gimbal angles ``delta_p, delta_y``, rad.
    p : ndarray, shape ``(16 + 6 modes,)``
        Parameters in the order of ``docs/conventions.md``.
    modes : int

    Returns
    -------
    force, moment, g_B : ndarray, shape ``(3,)``
        Body components: N, N m about O, m/s^2.
    """
    s = unpack(x, p, modes)
    qw, qx, qy, qz = s["quat"]
    body_to_inertial = Rotation.from_quat([qx, qy, qz, qw])
    to_body = body_to_inertial.inv().apply
    h = -s["r"][2]
    g_I = np.array([0.0, 0.0, s["g0"] * (s["R_e"] / (s["R_e"] + h)) ** 2])
    # thrust along x_B turned by -delta_y about z_B, then by -delta_p about y_B
    dp, dy = u
    gimbal = Rotation.from_euler("zy", [-dy, -dp])  # extrinsic: about z first, then about y
    F_T_I = body_to_inertial.apply(s["T"] * gimbal.apply([1.0, 0.0, 0.0]))
    # wind triangle in I; angles from the air velocity in body axes
    v_air_I = body_to_inertial.apply(s["V"]) - np.array([s["wind_x"], s["wind_y"], s["wind_z"]])
    speed = np.linalg.norm(v_air_I)
    u_a, v_a, w_a = to_body(v_air_I)
    alpha, beta = np.arctan2(w_a, u_a), np.arcsin(v_a / speed)
    qbar_S = 0.5 * s["rho"] * speed**2 * s["S_ref"]
    F_a_B = -qbar_S * np.array([s["C_A"] * np.cos(alpha) * np.cos(beta), s["C_N_alpha"] * np.sin(beta),
                                s["C_N_alpha"] * np.sin(alpha) * np.cos(beta)])
    F_a_I = body_to_inertial.apply(F_a_B)
    arm = lambda x_b: body_to_inertial.apply([x_b, 0.0, 0.0])  # noqa: E731
    moment_I = np.cross(arm(s["x_g"]), F_T_I) + np.cross(arm(s["x_cp"]), F_a_I)
    force = to_body(F_T_I + F_a_I + s["m"] * g_I)
    return force, to_body(moment_I), to_body(g_I)


def accelerations(x, u, p, modes):
    """``[V_dot, omega_dot, dde]`` from momentum balances of every body.

    Parameters
    ----------
    x : ndarray, shape ``(13 + 4 modes,)``
        State in the order of ``docs/conventions.md``.
    u : ndarray, shape ``(2,)``
        Gimbal angles ``delta_p, delta_y``, rad.
    p : ndarray, shape ``(16 + 6 modes,)``
        Parameters in the order of ``docs/conventions.md``.
    modes : int

    Returns
    -------
    ndarray, shape ``(6 + 2 modes,)``
    """
    s = unpack(x, p, modes)
    V, w = s["V"], s["w"]
    inertia = np.diag([s["I_xx"], s["I_yy"], s["I_zz"]])
    force, moment, g_B = external_loads(x, u, p, modes)
    n_z = 6 + 3 * modes  # V_dot, omega_dot, then per mass (e_y'', e_z'', N)

    def residual(z):
        Vd, wd = z[0:3], z[3:6]
        res_rigid_f = s["m"] * (Vd + np.cross(w, V)) - force
        res_rigid_m = inertia @ wd + np.cross(w, inertia @ w) - moment
        res_masses = []
        for i in range(modes):
            m_s, x_s, om_y, om_z, ze_y, ze_z = s["modes"][i]
            ey, ez = s["e"][i]
            dey, dez = s["de"][i]
            ddey, ddez, N = z[6 + 3 * i: 9 + 3 * i]
            rho = np.array([x_s, ey, ez])
            rel_v = np.array([0.0, dey, dez])
            rel_a = np.array([0.0, ddey, ddez])
            acc = Vd + np.cross(w, V) + np.cross(wd, rho) + np.cross(w, np.cross(w, rho)) \
                + 2 * np.cross(w, rel_v) + rel_a
            spring = np.array([N,
                               -m_s * om_y**2 * ey - 2 * m_s * ze_y * om_y * dey,
                               -m_s * om_z**2 * ez - 2 * m_s * ze_z * om_z * dez])
            res_masses.append(m_s * acc - m_s * g_B - spring)
            # reaction on the rigid part, along the same line through the mass
            res_rigid_f = res_rigid_f + spring
            res_rigid_m = res_rigid_m + np.cross(rho, spring)
        return np.concatenate([res_rigid_f, res_rigid_m, *res_masses])

    r0 = residual(np.zeros(n_z))
    A = np.column_stack([residual(col) - r0 for col in np.eye(n_z)])
    z = np.linalg.solve(A, -r0)
    dde = np.concatenate([z[6 + 3 * i: 8 + 3 * i] for i in range(modes)])
    return np.concatenate([z[0:6], dde])


def kinematics(x):
    """``[r_I_dot, q_dot]`` via the Hamilton product written out by components.

    Parameters
    ----------
    x : ndarray, shape ``(13 + 4 modes,)``
        State in the order of ``docs/conventions.md``.

    Returns
    -------
    ndarray, shape ``(7,)``
    """
    quat, V, w = x[3:7], x[7:10], x[10:13]
    qw, qv = quat[0], quat[1:]
    q_dot = 0.5 * np.concatenate([[-qv @ w], qw * w + np.cross(qv, w)])
    return np.concatenate([dcm(quat) @ V, q_dot])


def energy(x, p, modes):
    """Kinetic plus elastic energy.

    Parameters
    ----------
    x : ndarray, shape ``(13 + 4 modes,)``
        State in the order of ``docs/conventions.md``.
    p : ndarray, shape ``(16 + 6 modes,)``
        Parameters in the order of ``docs/conventions.md``.
    modes : int

    Returns
    -------
    float
        J.
    """
    s = unpack(x, p, modes)
    V, w = s["V"], s["w"]
    E = 0.5 * s["m"] * V @ V + 0.5 * w @ np.diag([s["I_xx"], s["I_yy"], s["I_zz"]]) @ w
    for i in range(modes):
        m_s, x_s, om_y, om_z, _, _ = s["modes"][i]
        rho = np.array([x_s, *s["e"][i]])
        v = V + np.cross(w, rho) + np.array([0.0, *s["de"][i]])
        E += 0.5 * m_s * v @ v + 0.5 * m_s * (om_y**2 * s["e"][i][0] ** 2 + om_z**2 * s["e"][i][1] ** 2)
    return E


def momenta(x, p, modes):
    """Inertial linear momentum and angular momentum about the inertial origin.

    Parameters
    ----------
    x : ndarray, shape ``(13 + 4 modes,)``
        State in the order of ``docs/conventions.md``.
    p : ndarray, shape ``(16 + 6 modes,)``
        Parameters in the order of ``docs/conventions.md``.
    modes : int

    Returns
    -------
    P, H : ndarray, shape ``(3,)``
        Inertial components.
    """
    s = unpack(x, p, modes)
    C = dcm(s["quat"])
    R, V, w = s["r"], s["V"], s["w"]
    P = C @ (s["m"] * V)
    H = np.cross(R, P) + C @ (np.diag([s["I_xx"], s["I_yy"], s["I_zz"]]) @ w)
    for i in range(modes):
        m_s, x_s = s["modes"][i][:2]
        rho = np.array([x_s, *s["e"][i]])
        p_i = C @ (m_s * (V + np.cross(w, rho) + np.array([0.0, *s["de"][i]])))
        P = P + p_i
        H = H + np.cross(R + C @ rho, p_i)
    return P, H
