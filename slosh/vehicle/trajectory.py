"""Nominal trajectory: pitch program flown by the generated plant, slosh locked.

The pitch program is piecewise linear in time through the points
``(0, 90 deg)``, ``(vertical_rise, 90 deg)``,
``(vertical_rise + kick_duration, 90 deg - kick)`` and then the table
``(time, pitch)``, held after its last point; without a program the flight is
vertical. The attitude is prescribed (quaternion from the commanded pitch
``theta``, pitch rate ``q = dtheta/dt``, no yaw or roll) rather than
controlled, so the nominal angle of attack is whatever the program implies.

The translational motion in the pitch plane is integrated with the generated
plant's ``M nu_dot = f`` (:class:`slosh.plant.Plant`): the slosh masses are
locked at their neutral points (``e = de = 0``, their accelerations
constrained to zero, so only the velocity rows of ``M`` are solved) and the
angular acceleration is the program's, zero between its points. Positions
follow ``r_dot_I = C(q) v_B``. Classical RK4 with the parameters held over
each step, as ``docs/conventions.md`` prescribes. The vehicle starts at rest
on the pad; ground contact is not modelled (the loader demands thrust above
the lift-off weight).

The parameters come from a callback of the flight condition. They need the
mass properties and the flight condition but not the slosh frequencies (the
slosh is locked), so the trajectory can be flown before the axial specific
force that sets those frequencies is known.
"""

from dataclasses import dataclass

import numpy as np

from slosh.rk4 import rk4_step
from slosh.vehicle.environment import air, wind_velocity

__all__ = ["Trajectory", "pitch_knots", "pitch_command", "fly"]


@dataclass(frozen=True)
class Trajectory:
    """Nominal flight sampled at the times ``t`` (s).

    Attributes
    ----------
    t : numpy.ndarray
        Time, s.
    downrange, altitude : numpy.ndarray
        ``x_I`` and ``h = -z_I``, m.
    speed : numpy.ndarray
        Inertial speed ``|v_B|``, m/s.
    u, w : numpy.ndarray
        Body velocity components, m/s.
    mach : numpy.ndarray
        Air-relative Mach number.
    qbar : numpy.ndarray
        Dynamic pressure (air-relative), Pa.
    accel : numpy.ndarray
        Axial specific force ``(T - axial aerodynamic force) / total mass``, m/s^2.
    theta : numpy.ndarray
        Commanded pitch angle, rad.
    """

    t: np.ndarray
    downrange: np.ndarray
    altitude: np.ndarray
    speed: np.ndarray
    u: np.ndarray
    w: np.ndarray
    mach: np.ndarray
    qbar: np.ndarray
    accel: np.ndarray
    theta: np.ndarray


def pitch_knots(program):
    """Times (s), pitch angles (rad) and slopes (rad/s) of the piecewise-linear program.

    Parameters
    ----------
    program : slosh.vehicle.definition.PitchProgram or None
        ``None`` means vertical flight.

    Returns
    -------
    times : numpy.ndarray, shape (k,)
        Knot times, increasing, s; the first is 0.
    angles : numpy.ndarray, shape (k,)
        Pitch ``theta`` at the knots, rad.
    slopes : numpy.ndarray, shape (k,)
        Slope of the segment starting at each knot, rad/s; zero after the last one.
    """
    if program is None:
        times, angles = np.array([0.0]), np.array([np.pi / 2])
    else:
        kick_end = program.vertical_rise + program.kick_duration
        times = np.concatenate([[0.0, program.vertical_rise, kick_end], program.time])
        angles = np.concatenate([[np.pi / 2, np.pi / 2, np.pi / 2 - program.kick], program.pitch])
        if program.vertical_rise == 0:
            times, angles = times[1:], angles[1:]
    return times, angles, np.append(np.diff(angles) / np.diff(times), 0.0)


def pitch_command(knots, t):
    """Commanded pitch angle and rate at time ``t``.

    Parameters
    ----------
    knots : tuple of 3 numpy.ndarray
        ``(times, angles, slopes)`` from :func:`pitch_knots`.
    t : float or array_like
        Time, s.

    Returns
    -------
    theta : numpy.ndarray, shape of ``t``
        Commanded pitch, rad.
    rate : numpy.ndarray, shape of ``t``
        ``dtheta/dt``, rad/s: the slope of the segment that starts at or
        before ``t`` (zero before the first and after the last point).
    """
    times, angles, slopes = knots
    segment = np.searchsorted(times, t, side="right") - 1
    rate = np.where(segment >= 0, slopes[np.maximum(segment, 0)], 0.0)
    return np.interp(t, times, angles), rate


def fly(plant, params, program, wind, t_start, t_end, dt=0.1):
    """Integrate the nominal trajectory from rest on the pad.

    Parameters
    ----------
    plant : slosh.plant.Plant
    params : callable
        ``params(t, altitude, rho, wind, mach)`` returning the plant parameter
        vector; ``wind`` is the wind velocity in I, shape ``(3,)``.
    program : slosh.vehicle.definition.PitchProgram or None
    wind : slosh.vehicle.definition.Wind or None
    t_start, t_end : float
        Time span, s.
    dt : float
        Step, s; the last step is shortened to end at ``t_end``.

    Returns
    -------
    Trajectory
    """
    ix = plant.index
    i_T, i_S, i_CA, i_m = (ix(n) for n in ("T", "S_ref", "C_A", "m"))
    slosh_masses = ix("m_s")
    n_x = len(plant.state_names)
    knots = pitch_knots(program)
    times = np.append(np.arange(t_start, t_end - 1e-9, dt), t_end)

    def deriv(t, y, p):
        theta, rate = pitch_command(knots, t)
        x = np.zeros(n_x)
        x[ix("x_I")], x[ix("z_I")] = y[0], y[1]
        x[ix("q_w")], x[ix("q_y")] = np.cos(theta / 2), np.sin(theta / 2)  # rotation by theta about y
        x[ix("u")], x[ix("w")], x[ix("q")] = y[2], y[3], rate
        M = plant.mass_matrix(x, p)
        f = plant.forcing(x, np.zeros(2), p)
        v_dot = np.linalg.solve(M[:3, :3], f[:3])  # slosh locked, omega_dot = 0
        c, s = np.cos(theta), np.sin(theta)
        return np.array([c * y[2] + s * y[3], -s * y[2] + c * y[3], v_dot[0], v_dot[2]])

    y = np.zeros(4)  # x_I, z_I, u, w
    rows = []
    for k, t in enumerate(times):
        h = 0.0 - y[1]  # not -0.0 on the pad
        theta = pitch_command(knots, t)[0]
        rho, sound = air(h)
        w_i = wind_velocity(wind, h)
        c, s = np.cos(theta), np.sin(theta)
        # v_a = v_B - C(q)^T wind_I with C a rotation by theta about y.
        u_a = y[2] - (c * w_i[0] - s * w_i[2])
        w_a = y[3] - (s * w_i[0] + c * w_i[2])
        v_a = np.hypot(u_a, w_a)
        p = params(t, h, rho, w_i, v_a / sound)
        axial = 0.5 * rho * p[i_S] * p[i_CA] * v_a * u_a
        total = p[i_m] + p[slosh_masses].sum()
        rows.append((t, y[0], h, np.hypot(y[2], y[3]), y[2], y[3], v_a / sound, 0.5 * rho * v_a**2,
                     (p[i_T] - axial) / total, theta))
        if k + 1 == len(times):
            break
        y = rk4_step(lambda z, tau, t=t, p=p: deriv(t + tau, z, p), y, times[k + 1] - t)
    return Trajectory(*(np.array(column, float) for column in zip(*rows)))
