"""Frozen-time pitch-plane linearization of the derived equations (paper eq. 10).

The reference motion of ``docs/conventions.md``: ``u = u0 > 0``, every other
velocity, rate and slosh coordinate zero, ``delta = 0``, thrust and drag acting,
the attitude-gravity coupling neglected (``g0 = 0``, no wind, so no attitude
state is needed).  The reference is not an equilibrium: the vehicle
accelerates along its axis at

    a_x = (T - 1/2 rho u0^2 S_ref C_A) / (m + sum m_s),

so the perturbation of ``M(e) nu_dot`` around ``nu_dot_ref = [a_x, 0, ...]``
contributes ``(dM/de delta_e) nu_dot_ref``: the ``m_s a_x e_z`` pendulum moment.

With ``x = [w, q, e_z1..e_zn, de_z1..de_zn]`` the result is
``E x_dot = A x + B delta_p``, output ``q``.  The transfer function is
``q/delta_p = num(s)/den(s)`` with ``den = det(sE - A)`` and ``num`` the same
determinant with the ``q`` column replaced by ``B`` (Cramer's rule).  Its
coefficients are expanded symbolically for one mode, the paper's
``a_n1..a_n4`` and ``a_d1..a_d5``; for more modes the expansion swells (two
modes take minutes), so the generated code gives ``E, A, B`` and the runtime
forms the polynomials numerically.  The slosh rows are written per unit slosh
mass, so the model stays regular as a tank empties (``m_s -> 0``): the mode then
decouples and its pole cancels against a zero.

A flexible model (``k`` bending modes) appends ``eta_1..eta_k`` after the slosh
coordinates and ``deta_1..deta_k`` after their rates,
``x = [w, q, e_z.., eta.., de_z.., deta..]``, writes the bending rows per unit
modal mass, adds the input of the gimbal's angular acceleration,
``E x_dot = A x + B delta_p + B_dd delta_p_ddot``, and reads the rate gyro,
``y = C x = q + sum sigma_j(x_gyro) deta_j``.
"""

from dataclasses import dataclass

import sympy as sp

__all__ = ["PitchLinearization", "linearize_pitch", "a_x_symbol", "u0_symbol", "s_symbol"]

a_x_symbol = sp.Symbol("a_x", real=True)
u0_symbol = sp.Symbol("u0", positive=True)
s_symbol = sp.Symbol("s")


@dataclass(frozen=True)
class PitchLinearization:
    """``E x_dot = A x + B delta_p (+ B_dd delta_p_ddot)``, ``y = C x``, and for one rigid mode the coefficients.

    Attributes
    ----------
    states : tuple of sympy.Symbol
        ``(w, q, e_z1..e_zn, eta_1..eta_k, de_z1..de_zn, deta_1..deta_k)``, ``2 + 2 (n + k)`` of them.
    E, A, B, C : sympy.Matrix
        Shapes ``(size, size)``, same, ``(size, 1)``, ``(1, size)``; written
        with ``a_x`` as a symbol; ``a_x_definition`` gives it.  ``C`` is the
        rate gyro: ``q`` plus the slope of each bending mode at the gyro.
    B_dd : sympy.Matrix or None
        Shape ``(size, 1)``: the input of ``delta_p_ddot`` (the engine's
        inertia); ``None`` for a rigid model.
    a_x_definition : sympy.Expr
        Axial acceleration of the reference motion, m/s^2, in ``p`` and ``u0``.
    num, den : tuple of sympy.Expr or None
        Coefficients of ``q/delta_p``, highest power of ``s`` first; ``None``
        for more than one mode or for a flexible model.
    """

    states: tuple
    E: sp.Matrix
    A: sp.Matrix
    B: sp.Matrix
    C: sp.Matrix
    a_x_definition: sp.Expr
    num: tuple | None
    den: tuple | None
    B_dd: sp.Matrix | None = None


def linearize_pitch(eom):
    """Linearize an :class:`~.equations_of_motion.EquationsOfMotion` in pitch.

    Parameters
    ----------
    eom : EquationsOfMotion
        From :func:`~.equations_of_motion.derive`, ``n = eom.modes``, ``k = eom.bending``.

    Returns
    -------
    PitchLinearization
        States ``[w, q, e_z1..e_zn, eta_1..eta_k, de_z1..de_zn, deta_1..deta_k]`` (``2 + 2 (n + k)``),
        input ``delta_p`` (and its second derivative when flexible), output the rate gyro; ``num`` and
        ``den`` only for ``n = 1``, ``k = 0``.
    """
    n, k = eom.modes, eom.bending
    x = {s.name: s for s in eom.x}
    p = {s.name: s for s in eom.p}
    reference = {s: 0 for s in eom.x + eom.u}
    reference.update({x["u"]: u0_symbol, x["q_w"]: 1})
    no_gravity_no_wind = {p["g0"]: 0, p["wind_x"]: 0, p["wind_y"]: 0, p["wind_z"]: 0}
    f = eom.f.xreplace(no_gravity_no_wind)

    nu_dot_ref = sp.Matrix([a_x_symbol] + [0] * (eom.M.rows - 1))
    m_total = p["m"] + sum(p[f"m_s{i}"] for i in range(1, n + 1))
    a_x = (f[0] / m_total).xreplace(reference)

    coords = [x[f"e_z{i}"] for i in range(1, n + 1)] + [x[f"eta{j}"] for j in range(1, k + 1)]
    rates = [x[f"de_z{i}"] for i in range(1, n + 1)] + [x[f"deta{j}"] for j in range(1, k + 1)]
    states = (x["w"], x["q"]) + tuple(coords) + tuple(rates)
    # w, q, de_z and deta rows of nu
    rows = [2, 4] + [6 + 2 * i + 1 for i in range(n)] + [6 + 2 * n + j for j in range(k)]
    count = n + k
    dynamic = [0, 1] + [2 + count + i for i in range(count)]  # their places in the pitch state
    stiffness = (f - eom.M * nu_dot_ref).jacobian(states).xreplace(reference)
    forcing = f.jacobian([eom.u[0]]).xreplace(reference)
    M0 = eom.M.xreplace(reference)

    size = 2 + 2 * count
    E, A, B = sp.zeros(size, size), sp.zeros(size, size), sp.zeros(size, 1)
    B_dd = sp.zeros(size, 1) if k else None
    accel = f.jacobian([eom.u[2]]).xreplace(reference) if k else None  # dd_delta_p
    for r, i in zip(rows, dynamic):
        for r2, j in zip(rows, dynamic):
            E[i, j] = M0[r, r2]
        A[i, :] = stiffness[r, :]
        B[i] = forcing[r]
        if k:
            B_dd[i] = accel[r]
    # per unit slosh mass, so an emptied tank (m_s -> 0) leaves E regular; per unit modal mass likewise
    scale = [p[f"m_s{i}"] for i in range(1, n + 1)] + [p[f"M_b{j}"] for j in range(1, k + 1)]
    for i in range(count):
        E[2 + i, 2 + i] = 1
        A[2 + i, 2 + count + i] = 1
        row = 2 + count + i
        for mat in (E, A, B) + ((B_dd,) if k else ()):
            mat[row, :] = mat[row, :] / scale[i]
    # entries are small: expansion cancels m_s / m_s and u0 (m + m_s) - m u0 - m_s u0
    E, A, B = (mat.applyfunc(sp.expand) for mat in (E, A, B))
    if k:
        B_dd = B_dd.applyfunc(sp.expand)
    C = sp.zeros(1, size)
    C[1] = 1
    for j in range(k):
        C[2 + count + n + j] = p[f"sigma_gyro{j + 1}"]

    num = den = None
    if n == 1 and k == 0:
        pencil = s_symbol * E - A
        den = _coefficients(pencil.det(method="berkowitz"))
        pencil[:, 1] = B
        num = _coefficients(pencil.det(method="berkowitz"))
    return PitchLinearization(states, E, A, B, C, a_x, num, den, B_dd)


def _coefficients(poly_in_s):
    return tuple(sp.Poly(sp.expand(poly_in_s), s_symbol).all_coeffs())
