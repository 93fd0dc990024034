"""Rotation algebra: skew matrices, the quaternion DCM and quaternion kinematics."""

import sympy as sp

__all__ = ["skew", "dcm", "quaternion_rate"]


def skew(a):
    """Cross-product matrix: ``skew(a) @ b == a x b``.

    Parameters
    ----------
    a : sequence of 3 sympy.Expr

    Returns
    -------
    sympy.Matrix, shape (3, 3)
        Antisymmetric.
    """
    return sp.Matrix([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])


def dcm(qw, qx, qy, qz):
    """``C(q)`` rotating body components into inertial ones (Hamilton, scalar first).

    Written for a unit quaternion; the runtime keeps the norm near one.

    Parameters
    ----------
    qw, qx, qy, qz : sympy.Expr
        Attitude quaternion, scalar first.

    Returns
    -------
    sympy.Matrix, shape (3, 3)
        ``C(q)`` with ``v_I = C(q) v_B``.
    """
    return sp.Matrix([
        [1 - 2 * (qy**2 + qz**2), 2 * (qx * qy - qw * qz), 2 * (qx * qz + qw * qy)],
        [2 * (qx * qy + qw * qz), 1 - 2 * (qx**2 + qz**2), 2 * (qy * qz - qw * qx)],
        [2 * (qx * qz - qw * qy), 2 * (qy * qz + qw * qx), 1 - 2 * (qx**2 + qy**2)],
    ])


def quaternion_rate(qw, qx, qy, qz, omega):
    """``q_dot = 1/2 q (x) (0, omega)`` with body rates ``omega``.

    Parameters
    ----------
    qw, qx, qy, qz : sympy.Expr
        Attitude quaternion, scalar first.
    omega : sequence of 3 sympy.Expr
        Body rates ``[p, q, r]``, rad/s.

    Returns
    -------
    sympy.Matrix, shape (4, 1)
        ``[q_w_dot, q_x_dot, q_y_dot, q_z_dot]``, 1/s.
    """
    p, q, r = omega
    half = sp.Rational(1, 2)
    return sp.Matrix([
        -half * (qx * p + qy * q + qz * r),
        half * (qw * p + qy * r - qz * q),
        half * (qw * q + qz * p - qx * r),
        half * (qw * r + qx * q - qy * p),
    ])
