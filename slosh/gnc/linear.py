"""Linear analysis: the pitch transfer function (paper eq. 10), full linearization, trim.

The pitch model is the generated frozen-time linearization of the derived
equations (``derive/pitch_linear.py``): states ``[w, q, e_z.., de_z..]``, input
``delta_p``, output ``q``, about ``u = u0`` with thrust and drag acting and the
attitude-gravity coupling neglected.  For one mode the transfer-function
coefficients are the generated closed forms (the paper's ``a_n1..a_n4``,
``a_d1..a_d5``); for more modes they are formed numerically from the generated
``E, A, B``.  The full linearization ``.ss`` is CasADi's Jacobian of the
generated nonlinear plant about the nominal flight, attitude and gravity
included.  Results are python-control ``TransferFunction`` and ``StateSpace``
objects.

A flexible plant (``bending > 0``, ``docs/bending.md``) adds the bending
coordinates to both models; its pitch transfer function is the rate gyro's,
``(q + sum sigma_j(x_gyro) deta_j) / delta_p``, with the engine's inertia
entering through ``delta_p_ddot = s^2 delta_p`` (tail-wags-dog).
"""

from collections.abc import Mapping
from dataclasses import dataclass
from functools import cache
from os import PathLike

import casadi as ca
import control
import numpy as np

from slosh.errors import InputError, bounded_integer, front_door, real_number, real_times
from slosh.plant import Plant

__all__ = ["pitch_coefficients", "pitch_tf", "slosh_modes", "slosh_poles", "Linearization", "linearize", "Trim",
           "TrimError", "trim", "reference_state"]


def _pitch_vector(plant, params):
    """Parameter vector from a name mapping; names the pitch model ignores may be omitted."""
    unknown = sorted(set(params) - set(plant.param_names))
    missing = [n for n in plant.pitch_param_names if n not in params]
    if unknown or missing:
        parts = (["missing " + ", ".join(missing)] if missing else []) + (
            ["unknown " + ", ".join(unknown)] if unknown else [])
        raise InputError("pitch_tf", "params", sorted(params), "; ".join(parts))
    values = {name: real_number("pitch_tf", f"params[{name!r}]", value) for name, value in params.items()}
    ignored = dict.fromkeys(plant.param_names, 0.0)
    return plant.params(**(ignored | values))


def _poly_from_roots(roots):
    """Monic polynomial coefficients, highest power first, for each row of ``roots``."""
    c = np.ones(roots.shape[:-1] + (1,), dtype=complex)
    for k in range(roots.shape[-1]):
        r = roots[..., k:k + 1]
        c = np.concatenate([c, np.zeros_like(r)], axis=-1) - r * np.concatenate([np.zeros_like(r), c], axis=-1)
    return c.real


def _numeric_coefficients(E, A, B):
    """``num, den`` of ``q/delta_p`` from ``E x_dot = A x + B delta``, scaled as ``det(sE - A)``.

    ``num = det(E) [det(sI - A~ + B~ C) - det(sI - A~)]`` with ``A~ = E^-1 A``,
    ``B~ = E^-1 B`` and ``C`` picking ``q``: the SISO identity
    ``det(sI - A + BC) = det(sI - A) (1 + C (sI - A)^-1 B)``.
    """
    # batch axes first for numpy.linalg
    E, A = (np.moveaxis(a, (0, 1), (-2, -1)) for a in (E, A))
    At = np.linalg.solve(E, A)
    Bt = np.linalg.solve(E, np.moveaxis(B, 0, -1)[..., None])
    closed = At.copy()
    closed[..., :, 1] -= Bt[..., :, 0]
    detE = np.linalg.det(E)[..., None]
    den = _poly_from_roots(np.linalg.eigvals(At)) * detE
    num = (_poly_from_roots(np.linalg.eigvals(closed)) - den / detE)[..., 1:] * detE
    return np.moveaxis(num, -1, 0), np.moveaxis(den, -1, 0)


def _flexible_coefficients(E, A, B, B_dd, C):
    """``num, den`` of the gyro's ``y/delta_p`` from ``E x_dot = A x + B delta + B_dd delta_ddot``, ``y = C x``.

    With ``A~ = E^-1 A`` and ``C`` a general row, ``C adj(sI - A~) b = det(sI - A~ + b C) - det(sI - A~)``
    for each input column ``b``; the acceleration's numerator is multiplied by ``s^2``.
    """
    E, A = (np.moveaxis(a, (0, 1), (-2, -1)) for a in (E, A))
    C = np.moveaxis(C, (0, 1), (-2, -1))  # (..., 1, k)
    At = np.linalg.solve(E, A)
    detE = np.linalg.det(E)[..., None]
    open_loop = _poly_from_roots(np.linalg.eigvals(At))

    def numerator(b):
        bt = np.linalg.solve(E, np.moveaxis(b, 0, -1)[..., None])
        return (_poly_from_roots(np.linalg.eigvals(At - bt @ C)) - open_loop)[..., 1:] * detE

    angle, acceleration = numerator(B), numerator(B_dd)
    pad = np.zeros(angle.shape[:-1] + (2,))
    num = np.concatenate([pad, angle], axis=-1) + np.concatenate([acceleration, pad], axis=-1)
    return np.moveaxis(num, -1, 0), np.moveaxis(open_loop * detE, -1, 0)


def pitch_coefficients(p, u0, modes, bending=0):
    """Coefficients of ``q/delta_p`` (with bending: the rate gyro's) for parameter vector(s) ``p`` and speed(s) ``u0``.

    Parameters
    ----------
    p : array_like, shape ``(n_p,)`` or ``(n_p, N)``
        In ``Plant(modes, bending).param_names`` order.
    u0 : float or array_like, shape ``(N,)``
        Reference speed: the air-relative axial speed, m/s.
    modes : int
    bending : int

    Returns
    -------
    num : ndarray, shape ``(2 modes + 2[, N])``, with bending ``(2 (modes + bending) + 4[, N])``
    den : ndarray, shape ``(2 (modes + bending) + 3[, N])``
        Highest power of ``s`` first; ``den[0] = det(E)``. With bending the
        numerator is one degree above the denominator (``s^2`` of the
        engine's inertia); its leading coefficients vanish when ``S_e = J_e = 0``.
    """
    plant = Plant(modes, bending)
    if bending:
        return _flexible_coefficients(*plant.pitch_state_space(p, u0))
    if plant.pitch_tf_closed_form is not None:
        return plant.pitch_tf_closed_form(p, u0)
    return _numeric_coefficients(*plant.pitch_state_space(p, u0))


def _polynomials(num, den):
    """``num, den`` without leading zero numerator coefficients or common roots at s = 0."""
    num = np.trim_zeros(np.where(np.abs(num) <= 1e-14 * np.abs(num).max(initial=0.0), 0.0, num), "f")
    den = np.asarray(den, dtype=float)
    # without aerodynamics both polynomials carry exact factors of s: cancel them
    while num.size > 1 and num[-1] == 0.0 and den[-1] == 0.0:
        num, den = num[:-1], den[:-1]
    return (num if num.size else np.zeros(1)), den


def _tf(num, den):
    """TransferFunction of :func:`_polynomials`."""
    return control.tf(*_polynomials(num, den))


@front_door
def pitch_tf(params, u0, modes=1, bending=0):
    """The pitch transfer function ``q/delta_p`` as a ``control.TransferFunction``.

    Parameters
    ----------
    params : mapping of str to float
        Names of ``docs/conventions.md`` to values; names the pitch model does not read may be omitted.
    u0 : float
        Reference speed: the air-relative axial speed, m/s.
    modes : int
        Number of slosh modes of the model.
    bending : int
        Number of bending modes: the output is then the rate gyro,
        ``q + sum sigma_gyro_j deta_j``, and the engine's inertia acts through
        ``s^2 delta_p``.

    Returns
    -------
    control.TransferFunction
        SISO ``q/delta_p`` (rad/s per rad), numerator of order ``2 modes + 1``
        and denominator of order ``2 modes + 2`` (less any exact factors of
        ``s`` shared without aerodynamics); with bending, denominator order
        ``2 (modes + bending) + 2`` and a numerator one order above it if the
        engine has inertia (improper: series it with the actuator).

    Raises
    ------
    slosh.errors.InputError
        Naming missing and unknown parameters, or a value that is not a finite
        real number.
    """
    if not isinstance(params, Mapping):
        raise InputError("pitch_tf", "params", params, "must be a mapping of parameter names to numbers")
    plant = Plant(modes, bending)
    p = _pitch_vector(plant, params)
    u0 = real_number("pitch_tf", "u0", u0)
    num, den = pitch_coefficients(p, u0, modes, bending)
    return _tf(num, den)


def _rigid(p, plant):
    """The same parameters with every slosh mass removed."""
    p = np.array(p, dtype=float, copy=True)
    p[plant.index("m_s")] = 0.0
    return p


def reference_state(schedule, t, modes, bending=0):
    """Nominal state at time(s) ``t``: trajectory position, attitude and velocity, slosh and bending at rest.

    Parameters
    ----------
    schedule : slosh.vehicle.schedule.Schedule
    t : float or array_like, shape ``(N,)``
        Flight time(s), s.
    modes : int
        Slosh modes of the state.
    bending : int
        Bending modes of the state.

    Returns
    -------
    numpy.ndarray
        Shape ``(13 + 4 modes + 2 bending, N)`` (``N = 1`` for a scalar ``t``), rows in
        ``Plant(modes, bending).state_names`` order.
    """
    plant = Plant(modes, bending)
    t = np.atleast_1d(np.asarray(t, dtype=float))
    theta = schedule.theta(t)
    u, w = schedule.body_velocity(t)
    x = np.zeros((len(plant.state_names), t.size))
    x[plant.index("x_I")] = np.interp(t, schedule.trajectory.t, schedule.trajectory.downrange)
    x[plant.index("z_I")] = -schedule.altitude(t)
    x[plant.index("q_w")], x[plant.index("q_y")] = np.cos(theta / 2), np.sin(theta / 2)  # about y_I by theta
    x[plant.index("u")], x[plant.index("w")] = u, w
    x[plant.index("q")] = schedule.pitch_rate(t)  # q = theta_dot for a rotation about y_I
    return x


@dataclass(frozen=True)
class Linearization:
    """Linear models of a vehicle at flight time(s) ``t``.

    Array-valued attributes have a leading axis over ``t`` when ``t`` was an
    array; the model attributes are then lists.

    Attributes
    ----------
    t : float or ndarray
    u0 : float or ndarray
        Reference speed of the pitch model: the nominal air-relative axial
        speed ``u - (C^T wind)_x``, m/s.
    pitch_tf, pitch_tf_rigid : control.TransferFunction or list
        ``q/delta_p`` with and without slosh.
    ss : control.StateSpace or list
        Jacobian of the full nonlinear plant about the nominal flight
        (states ``Plant.state_names``, inputs ``delta_p, delta_y``, all states out).
    poles, zeros : ndarray
        Of ``pitch_tf``, sorted by real part.
    coefficients : dict of str to ndarray
        ``a_n1..`` and ``a_d1..`` of ``pitch_tf`` (``den[0] = det(E)`` scaling).
    slosh_frequency : ndarray, shape ``([len(t),] modes)``
        Natural frequency of each slosh pole pair, Hz.
    slosh_damping : ndarray, shape ``([len(t),] modes)``
        Its damping ratio.
    bending_frequency, bending_damping : ndarray, shape ``([len(t),] bending)``
        The same for each bending pole pair (empty for a rigid linearization).

    With bending, ``pitch_tf`` is the rate gyro's ``y/delta_p`` with slosh and
    bending, and ``pitch_tf_rigid`` stays the rigid body's ``q/delta_p``
    (neither slosh nor bending).
    """

    t: object
    u0: object
    pitch_tf: object
    pitch_tf_rigid: object
    ss: object
    poles: np.ndarray
    zeros: np.ndarray
    coefficients: dict
    slosh_frequency: np.ndarray
    slosh_damping: np.ndarray
    bending_frequency: np.ndarray = None
    bending_damping: np.ndarray = None


def _as_schedule(vehicle, source):
    from slosh.vehicle.definition import Vehicle
    from slosh.vehicle.schedule import Schedule

    if isinstance(vehicle, Schedule):
        return vehicle
    if not isinstance(vehicle, (Vehicle, str, PathLike)):
        raise InputError(source, "vehicle", vehicle, "must be a Schedule, a Vehicle, a vehicle name or a path")
    return Schedule(vehicle)



def _slosh_poles(poles, omegas):
    """Assign to each mode, lowest frequency first, the nearest unused upper-half-plane pole.

    The rigid poles of a launch vehicle are real or well below the slosh band,
    so the oscillatory poles nearest the tank frequencies are the slosh ones.
    """
    freq, damp = np.full(omegas.shape, np.nan), np.full(omegas.shape, np.nan)
    for k in range(omegas.shape[0]):
        upper = sorted(poles[k][poles[k].imag > 0], key=abs)
        for i in np.argsort(omegas[k]):
            if not upper:
                break
            lam = min(upper, key=lambda z: abs(abs(z) - omegas[k][i]))
            upper.remove(lam)
            freq[k, i] = np.abs(lam) / (2 * np.pi)
            damp[k, i] = -lam.real / np.abs(lam)
    return freq, damp


def slosh_modes(p, u0, modes):
    """Frequency and damping of each slosh pole of the pitch model.

    Parameters
    ----------
    p : ndarray, shape ``(n_p, N)``
        Parameter vectors in ``Plant(modes).param_names`` order.
    u0 : ndarray, shape ``(N,)``
        Reference speeds (air-relative axial), m/s.
    modes : int

    Returns
    -------
    frequency, damping : ndarray, shape ``(N, modes)``
        Hz and damping ratio, from the generalized eigenvalues of ``(A, E)``.
    """
    plant = Plant(modes)
    E, A, _ = plant.pitch_state_space(p, u0)
    # E is the pitch model's mass matrix (invertible): one batched eigenvalue call for all columns
    poles = np.linalg.eigvals(np.linalg.solve(np.moveaxis(E, -1, 0), np.moveaxis(A, -1, 0)))
    return _slosh_poles(poles, p[plant.index("omega_z")].T)


def slosh_poles(schedule, t):
    """Frequency of each slosh pole of a schedule's plant along its nominal flight.

    The one place the poles of a flight are computed from: the prior of the
    design model, the true plant of a ``[truth]`` (a :meth:`Schedule.perturbed
    <slosh.vehicle.schedule.Schedule.perturbed>` schedule) and the closed-loop
    lines all start here, at the air-relative axial speed the pitch model is
    linearized at.

    Parameters
    ----------
    schedule : slosh.vehicle.schedule.Schedule
    t : ndarray, shape ``(N,)``
        Flight times, s.

    Returns
    -------
    ndarray, shape ``(modes, N)``
        Hz, in the schedule's mode order.
    """
    t = np.asarray(t, float)
    f, _ = slosh_modes(schedule.params(t), schedule.axial_air_speed(t), schedule.modes)
    return np.asarray(f, float).T


@cache
def _jacobian(modes, bending=0):
    """``(x, u, p) -> (df/dx, df/du)`` of the plant, built once per process and mode count."""
    plant = Plant(modes, bending)
    x, pp = ca.SX.sym("x", len(plant.state_names)), ca.SX.sym("p", len(plant.param_names))
    u = ca.SX.sym("u", len(plant.input_names))
    xdot = plant.casadi_rhs(x, u, pp)
    return ca.Function("plant_jacobian", [x, u, pp], [ca.jacobian(xdot, x), ca.jacobian(xdot, u)])


@front_door
def linearize(vehicle, t, *, bending=0):
    """Linearize a vehicle about its nominal flight at time(s) ``t``.

    Parameters
    ----------
    vehicle : slosh.vehicle.schedule.Schedule or slosh.vehicle.definition.Vehicle or str
        A schedule, or anything ``Schedule`` accepts.
    t : float or array_like
        Flight time(s), s, inside the schedule span.
    bending : int
        Bending modes of the plant, ``0 .. vehicle.elastic_modes``; their data
        come from :meth:`slosh.vehicle.schedule.Schedule.flexible_params`.

    Returns
    -------
    Linearization

    Raises
    ------
    slosh.errors.InputError
        If ``vehicle`` is not one of those, a time is not a finite real
        number inside the schedule span, or ``bending`` is not an integer in
        that range.
    """
    schedule = _as_schedule(vehicle, "linearize")
    t = real_times("linearize", "t", t, schedule.t_start, schedule.t_end)
    bending = bounded_integer("linearize", "bending", bending, 0)
    scalar = t.ndim == 0
    tt = np.atleast_1d(t)
    modes = schedule.modes
    p_rigid = schedule.params(tt).reshape(len(schedule.param_names), tt.size)
    p = schedule.flexible_params(tt, bending) if bending else p_rigid
    plant = Plant(modes, bending)
    u0 = schedule.axial_air_speed(tt)
    num, den = pitch_coefficients(p, u0, modes, bending)
    num_r, den_r = _numeric_coefficients(*(a[:2, :2] if a.ndim == 3 else a[:2]
                                           for a in Plant(modes).pitch_state_space(_rigid(p_rigid, Plant(modes)), u0)))
    kept = [_polynomials(num[:, k], den[:, k]) for k in range(tt.size)]
    tfs = [control.tf(n, d) for n, d in kept]
    rigid = [_tf(num_r[:, k], den_r[:, k]) for k in range(tt.size)]
    # the roots of the kept polynomials, as TransferFunction.poles() and zeros() give them, without their common-denominator pass
    poles = np.array([np.sort_complex(np.roots(d)) for _, d in kept])
    zeros = np.array([np.sort_complex(np.roots(n)) for n, _ in kept])
    omegas = p[plant.index("omega_z")].T
    if bending:
        omegas = np.concatenate([omegas, p[plant.index("omega_b")].T], axis=1)
    freq, damp = _slosh_poles(poles, omegas)

    jac = _jacobian(modes, bending)
    xref = reference_state(schedule, tt, modes, bending)
    n_x = len(plant.state_names)
    n_u = len(plant.input_names)
    # one call for every time: the blocks of each Jacobian side by side
    A, B = (np.asarray(m).reshape(n_x, tt.size, -1).transpose(1, 0, 2)
            for m in jac.map(tt.size)(xref, np.zeros((n_u, tt.size)), p))
    ss = [control.ss(A[k], B[k], np.eye(n_x), np.zeros((n_x, n_u)), states=list(plant.state_names),
                     inputs=list(plant.input_names), outputs=list(plant.state_names)) for k in range(tt.size)]

    names = [f"a_n{k + 1}" for k in range(num.shape[0])] + [f"a_d{k + 1}" for k in range(den.shape[0])]
    coeffs = dict(zip(names, np.concatenate([num, den])))
    pick = (lambda a: a[0]) if scalar else (lambda a: a)
    return Linearization(
        t=float(t) if scalar else tt, u0=pick(u0), pitch_tf=pick(tfs), pitch_tf_rigid=pick(rigid), ss=pick(ss),
        poles=pick(poles), zeros=pick(zeros), coefficients={k: pick(v) for k, v in coeffs.items()},
        slosh_frequency=pick(freq[:, :modes]), slosh_damping=pick(damp[:, :modes]),
        bending_frequency=pick(freq[:, modes:]), bending_damping=pick(damp[:, modes:]))


class TrimError(ValueError):
    """No trim exists (inside the gimbal limit, or at all)."""


@dataclass(frozen=True)
class Trim:
    """Frozen-time pitch trim at time ``t``.

    Attributes
    ----------
    t : float
    delta_p : float
        Gimbal angle, rad.
    alpha : float
        Angle between ``x_B`` and the inertial velocity, rad.
    alpha_air : float
        Aerodynamic angle of attack (air-relative), rad.
    e_z : ndarray
        Static slosh displacements, m.
    state : ndarray
        The trimmed state.
    residual : float
        Largest ``|w_dot|, |q_dot|, |dde_z|`` at the trim.
    """

    t: float
    delta_p: float
    alpha: float
    alpha_air: float
    e_z: np.ndarray
    state: np.ndarray
    residual: float


@front_door
def trim(vehicle, t):
    """Gimbal angle, angle of attack and static slosh that balance the pitch plane.

    Along the nominal flight at time ``t`` (its attitude, speed and commanded
    pitch rate), solve with a CasADi Newton rootfinder for ``(alpha, delta_p,
    e_z..)`` such that the generated plant (thrust, aerodynamics and gravity)
    has no pitch acceleration, ``q_dot = 0``, no slosh acceleration,
    ``dde_z = 0``, and the normal acceleration of the nominal trajectory,
    ``w_dot = w_dot_nominal``.  The nominal trajectory was flown with the
    attitude prescribed and no gimbal, so this asks what gimbal angle holds that
    attitude and how much the angle of attack must change to keep the flight
    path.  Pitch plane only: the yaw-plane states and ``delta_y`` stay zero.

    Parameters
    ----------
    vehicle : slosh.vehicle.schedule.Schedule or slosh.vehicle.definition.Vehicle or str
        A schedule, or anything ``Schedule`` accepts.
    t : float
        Flight time, s, inside the schedule span.

    Returns
    -------
    Trim
        Gimbal angle, angles of attack, static slosh displacements (shape
        ``(modes,)``) and the trimmed state (shape ``(13 + 4 modes,)``).

    Raises
    ------
    slosh.errors.InputError
        If ``vehicle`` is not one of those, or ``t`` is not a finite real number
        inside the schedule span.
    TrimError
        If Newton fails or the trim gimbal angle exceeds the vehicle's limit.
    """
    schedule = _as_schedule(vehicle, "trim")
    t = float(real_times("trim", "t", real_number("trim", "t", t), schedule.t_start, schedule.t_end))
    plant, n = schedule.plant, schedule.modes
    p = schedule.params(t)
    x0 = reference_state(schedule, t, n)[:, 0]
    traj = schedule.trajectory
    w_dot_nominal = float(np.interp(t, traj.t, np.gradient(traj.w, traj.t)))
    i_u, i_w = plant.index("u"), plant.index("w")
    speed = float(np.hypot(x0[i_u], x0[i_w]))
    if speed < 1.0:
        raise TrimError(f"trim at t = {t:g} s of vehicle {schedule.vehicle.name}: speed {speed:.3g} m/s, "
                        "the angle of attack is undefined below 1 m/s")
    z = ca.SX.sym("z", 2 + n)  # alpha, delta_p, e_z1..
    x = ca.SX(ca.DM(x0))
    x[i_u], x[i_w] = speed * ca.cos(z[0]), speed * ca.sin(z[0])
    for i, k in enumerate(range(len(x0))[plant.index("e_z")]):
        x[k] = z[2 + i]
    xdot = plant.casadi_rhs(x, ca.vertcat(z[1], 0), p)
    rows = [i_w, plant.index("q"), *range(len(x0))[plant.index("de_z")]]
    residual = ca.Function("trim_residual", [z], [xdot[rows] - ca.vertcat(w_dot_nominal, ca.DM.zeros(1 + n))])
    solver = ca.rootfinder("trim", "newton", residual, {"abstol": 1e-12, "max_iter": 50, "error_on_fail": False})
    guess = np.concatenate([[np.arctan2(x0[i_w], x0[i_u]), 0.0], np.zeros(n)])
    sol = np.asarray(solver(guess)).ravel()
    res = float(np.max(np.abs(np.asarray(residual(sol)))))
    stiffness = p[plant.index("omega_z")]
    if np.any(stiffness <= 0):
        raise TrimError(f"trim at t = {t:g} s of vehicle {schedule.vehicle.name}: a slosh mode has no restoring "
                        "stiffness (omega_z = 0: empty tank), so its static displacement is undefined")
    if not np.all(np.isfinite(sol)) or res > 1e-8 or abs(sol[0] - guess[0]) > 0.5:
        raise TrimError(f"trim at t = {t:g} s of vehicle {schedule.vehicle.name}: no trim near the nominal "
                        f"flight (Newton residual {res:.3g})")
    limit = schedule.vehicle.actuator.gimbal_limit
    if abs(sol[1]) > limit:
        raise TrimError(f"trim at t = {t:g} s of vehicle {schedule.vehicle.name}: needs delta_p = "
                        f"{np.degrees(sol[1]):.2f} deg, outside the gimbal limit of +-{np.degrees(limit):.2f} deg")
    state = np.asarray(ca.Function("trim_state", [z], [x])(sol)).ravel()
    wind = p[[plant.index(k) for k in ("wind_x", "wind_y", "wind_z")]]
    v_air = state[plant.index("velocity")] - plant.dcm(state).T @ wind
    return Trim(t=t, delta_p=float(sol[1]), alpha=float(sol[0]), alpha_air=float(np.arctan2(v_air[2], v_air[0])),
                e_z=sol[2:], state=state, residual=res)
