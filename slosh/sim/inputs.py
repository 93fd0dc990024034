"""What a flight is fed at each step, precomputed before it flies.

Everything that varies with time but not with the state is computed per step
and fed to the loop of :mod:`slosh.sim.loop` as inputs: the plant parameters
from the schedule (frozen-time, held over the step; the true plant's where a
scenario's ``[truth]`` makes it differ from the vehicle file), the attitude
command, the scheduled PID gains, the seeded gyro and navigation noise, the
notch's prior and placement, and the reference model's discretized matrices.
"""

from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm
from threadpoolctl import threadpool_limits

from slosh.gnc import notch as notch_mod
from slosh.gnc.autopilot import (
    initial_pid_state,
    initial_rate_filter_state,
)
from slosh.gnc.linear import slosh_poles
from slosh.sim.loop import PLACED

__all__ = ["FlightInputs", "reference_matrices", "FREQUENCY_GRID_S", "time_grid", "interpolate_rows",
           "BENDING_GRID_S", "true_params", "flown_schedule", "slosh_pole_frequency", "REFERENCE_GRID_S", "reference_inputs",
           "flight_inputs", "case_inputs", "initial_state"]


@dataclass(frozen=True)
class FlightInputs:
    """Per-step inputs of a flight (columns) and what is logged beside them.

    Attributes
    ----------
    t : ndarray, shape ``(N,)``
    inputs : ndarray, shape ``(n_in, N)``
    slosh_frequency : ndarray, shape ``(modes, N)``
        True slosh frequency of each mode: the slosh pole of the pitch model, Hz.
    """

    t: np.ndarray
    inputs: np.ndarray
    slosh_frequency: np.ndarray


def reference_matrices(schedule, t, loop):
    """ZOH matrices ``(phi, gamma)`` of the reference model at each time ``t``.

    States ``[w, q, theta, delta, delta_dot]``, inputs ``[delta_cmd, q_nom]``:
    the rigid pitch dynamics of ``Plant.pitch_state_space`` with the slosh
    masses removed, about the nominal air-relative axial speed, plus the linear TVC actuator.
    ``w`` is driven by ``q - q_nom`` so the nominal turn of the trajectory does
    not count as angle of attack.

    Parameters
    ----------
    schedule : slosh.vehicle.schedule.Schedule
    t : ndarray, shape ``(N,)``
        Flight times, s.
    loop : Loop
        Its actuator and ``dt``.

    Returns
    -------
    phi : ndarray, shape ``(N, 5, 5)``
    gamma : ndarray, shape ``(N, 5, 2)``
    """
    p = schedule.params(t).copy()
    p[schedule.plant.index("m_s")] = 0.0
    E, A, B = schedule.plant.pitch_state_space(p, schedule.axial_air_speed(t))
    E_inv = np.linalg.inv(np.moveaxis(E[:2, :2], -1, 0))
    Ar = np.einsum("nij,jkn->nik", E_inv, A[:2, :2])
    Br = np.einsum("nij,jn->ni", E_inv, B[:2])
    M = np.zeros((t.size, 7, 7))  # [w, q, theta, delta, delta_dot | delta_cmd, q_nom]
    M[:, 0:2, 0:2] = Ar
    M[:, 0:2, 3] = Br
    M[:, 0, 6] = -Ar[:, 0, 1]
    M[:, 2, 1] = 1.0
    M[:, 3, 4] = 1.0
    M[:, 4, 3] = -loop.omega_a**2
    M[:, 4, 4] = -2 * loop.zeta_a * loop.omega_a
    M[:, 4, 5] = loop.omega_a**2
    # thousands of 7 x 7 products: a multithreaded BLAS only fights itself (40 s against 0.3 s
    # on two busy cores), so one BLAS thread here
    with threadpool_limits(1, user_api="blas"):
        Z = expm(M * loop.dt)  # batched over the leading axis
    return Z[:, :5, :5], Z[:, :5, 5:]


FREQUENCY_GRID_S = 2.0  # s: spacing of the frequency grid, interpolated in between


def time_grid(t, spacing):
    """A uniform grid over the span of ``t``, about ``spacing`` apart, ends included.

    Parameters
    ----------
    t : ndarray, shape ``(N,)``
        Increasing times, s.
    spacing : float
        Wanted spacing, s.

    Returns
    -------
    ndarray, shape ``(G,)``, ``G >= 2``
    """
    return np.linspace(t[0], t[-1], max(2, int((t[-1] - t[0]) / spacing) + 1))


def interpolate_rows(t, grid, values):
    """Piecewise-linear interpolation in time of many rows at once.

    Parameters
    ----------
    t : ndarray, shape ``(N,)``
        Times inside ``[grid[0], grid[-1]]``, s.
    grid : ndarray, shape ``(G,)``
        Increasing times of the samples, s.
    values : ndarray, shape ``(k, G)`` (or ``(..., G)``)
        Samples on ``grid``.

    Returns
    -------
    ndarray, shape ``(k, N)`` (``values.shape[:-1] + (N,)``)
    """
    i = np.clip(np.searchsorted(grid, t, side="right") - 1, 0, grid.size - 2)
    w = (t - grid[i]) / (grid[i + 1] - grid[i])
    return values[..., i] * (1 - w) + values[..., i + 1] * w


BENDING_GRID_S = 1.0
"""s: the bending modes (a beam eigenproblem per time) are solved this far apart
and interpolated linearly per step. On the default vehicle, at the grid's
midpoints (the worst place for linear interpolation) the largest error of a
bending row is 1.7e-4 of that row's range with one mode, 6.7e-4 with two (a
slosh mass's mode shape near burnout; the frequencies 5e-5 and 7e-5)."""


def true_params(schedule, t, truth, bending=0):
    """The flown plant's parameters at times ``t``: the schedule's, with the scenario's ``[truth]`` applied.

    Parameters
    ----------
    schedule : slosh.vehicle.schedule.Schedule
    t : ndarray, shape ``(N,)``
    truth : dict or tuple of dict
        ``{name: value}`` in the vocabulary of :mod:`slosh.vehicle.perturbation`
        (empty: the plant is the model); several are applied in order, as a
        campaign applies a run's dispersions to its scenario's ``[truth]``
        (:meth:`slosh.vehicle.schedule.Schedule.perturbed`).
    bending : int
        Bending modes of the flown plant (0: rigid). Its rigid rows are those of
        the rigid plant at every ``t``; the bending rows
        (:meth:`slosh.vehicle.schedule.Schedule.flexible_params`) are solved
        :data:`BENDING_GRID_S` apart and interpolated linearly, then the
        bending scales of ``truth`` (``bending_frequency``, ``bending_mass``,
        ``gyro_slope``) are applied to them. ``[truth]`` does not change the
        structure.

    Returns
    -------
    ndarray, shape ``(n_p, N)``
        In ``Plant(modes, bending).param_names`` order.
    """
    flown = flown_schedule(schedule, truth)
    p = flown.params(t)
    if not bending:
        return p
    grid = time_grid(t, BENDING_GRID_S) if t.size > 1 else np.array([t[0], t[0]])
    grid = np.clip(grid, schedule.t_start, schedule.t_end)  # a flight's last step may pass burnout by a rounding
    flexible = flown.flexible_params(grid, bending)[len(schedule.param_names):]
    return np.vstack([p, flexible[:, :1] if t.size == 1 else interpolate_rows(t, grid, flexible)])


def flown_schedule(schedule, truth):
    """The flown plant's schedule: the model's with a scenario's ``[truth]`` applied.

    Parameters
    ----------
    schedule : slosh.vehicle.schedule.Schedule
        The design model.
    truth : dict or tuple of dict
        A ``[truth]``, or several applied in order (a replayed campaign run: its
        scenario's ``[truth]``, then its draw).

    Returns
    -------
    slosh.vehicle.schedule.Schedule
        :meth:`~slosh.vehicle.schedule.Schedule.perturbed` by them.
    """
    return schedule.perturbed(*((truth,) if isinstance(truth, dict) else tuple(truth or ())))


def slosh_pole_frequency(schedule, t, truth=None):
    """Frequency of each slosh pole of the flown plant's pitch model along ``t``, Hz.

    Parameters
    ----------
    schedule : slosh.vehicle.schedule.Schedule
    t : ndarray, shape ``(N,)``
        Flight times, s.
    truth : dict or tuple of dict, optional
        The scenario's ``[truth]``, or several applied in order (:func:`true_params`).

    Returns
    -------
    ndarray, shape ``(modes, N)``
        Computed every :data:`FREQUENCY_GRID_S` (:func:`slosh.gnc.linear.slosh_poles`)
        and interpolated in between.
    """
    grid = time_grid(t, FREQUENCY_GRID_S)
    return interpolate_rows(t, grid, slosh_poles(flown_schedule(schedule, truth), grid))


REFERENCE_GRID_S = 0.5
"""s: the reference model's ZOH matrices are computed (``expm``) this far apart and
interpolated linearly per step. Against the exact ``expm`` at each of the 15 000
steps of the default flight the largest entry error is 1e-3 of that entry's range
(at kinks of the tabulated flight conditions), and the reference output ``y_m``
stays within 4e-6 of its range (``tests/test_flight_inputs.py``)."""


def reference_inputs(schedule, t, loop):
    """The reference model's per-step ``phi`` and ``gamma`` input rows.

    Parameters
    ----------
    schedule : slosh.vehicle.schedule.Schedule
    t : ndarray, shape ``(N,)``
        Step times, s.
    loop : Loop

    Returns
    -------
    ndarray, shape ``(35, N)``
        ``phi`` (row-major 5 x 5) then ``gamma`` (row-major 5 x 2), from
        :func:`reference_matrices` at every step :data:`REFERENCE_GRID_S` apart
        and the last, interpolated linearly in time in between.
    """
    stride = max(1, int(round(REFERENCE_GRID_S / (t[1] - t[0])))) if t.size > 1 else 1
    grid = t[np.unique(np.r_[np.arange(0, t.size, stride), t.size - 1])]  # every stride-th step and the last
    if grid.size < 2:
        grid = np.array([t[0], t[0] + 1.0])
    phi, gamma = reference_matrices(schedule, grid, loop)
    return interpolate_rows(t, grid, np.hstack([phi.reshape(grid.size, 25), gamma.reshape(grid.size, 10)]).T)


def flight_inputs(schedule, scenario, loop, gains, t_end, rng=None):
    """Per-step inputs of a scenario: schedule, command, gains, seeded noise, reference model.

    They are the same for every case (see :func:`case_inputs` for the one
    difference), so a scenario computes them once.

    Parameters
    ----------
    schedule : slosh.vehicle.schedule.Schedule
    scenario : slosh.sim.scenario.Scenario
    loop : Loop
        Any case's loop of the scenario (its actuator, ``dt`` and prior are used).
    gains : slosh.gnc.design.GainSchedule
    t_end : float
        End time, s.
    rng : numpy.random.Generator, optional
        Of the gyro and navigation noise (gyro rows first); default
        ``default_rng(scenario.seed)``. A campaign's replay gives its run's.

    Returns
    -------
    FlightInputs
        ``inputs`` rows laid out by ``Loop.input_layout``, one column per step.
    """
    dt = scenario.dt
    t = np.arange(0, int(round((t_end - schedule.t_start) / dt))) * dt + schedule.t_start
    p = true_params(schedule, t, scenario.truth, loop.bending)
    theta = schedule.theta(t)
    kp, ki_dt, kd = gains.pid_gains(t)
    rng = np.random.default_rng(scenario.seed) if rng is None else rng
    sens = scenario.vehicle.sensors
    gyro = rng.normal(scale=sens.gyro_noise_density / np.sqrt(dt), size=(2, t.size)) + sens.gyro_bias
    nav = rng.normal(scale=scenario.nav_noise, size=(2, t.size))
    q_nom = schedule.pitch_rate(t)
    f_prior = loop.prior.at(t)
    inputs = np.vstack([p, theta, kp, ki_dt, kd, gyro, nav, reference_inputs(schedule, t, loop), q_nom, f_prior,
                        _shape_rows(loop, t), _bending_filter_rows(loop, t)])
    return FlightInputs(t=t, inputs=inputs, slosh_frequency=slosh_pole_frequency(schedule, t, scenario.truth))


def case_inputs(fi, loop):
    """The inputs one case flies: ``rigid`` has its slosh masses removed, the placed cases their notch shape.

    Parameters
    ----------
    fi : FlightInputs
        From :func:`flight_inputs`.
    loop : Loop

    Returns
    -------
    FlightInputs
        ``fi`` itself, or a copy: for ``rigid`` with every ``m_s`` scaled by
        1e-6, for the placed cases with the ``shape`` rows of their placement,
        for ``informed`` with ``f_prior`` the true plant's lowest slosh pole.
    """
    if loop.case not in ("rigid",) + PLACED:
        return fi
    inputs = fi.inputs.copy()
    if loop.case == "rigid":
        inputs[loop.input_rows("p")[loop.plant.index("m_s")]] *= 1e-6  # slosh masses removed
    else:
        inputs[loop.input_rows("shape")] = _shape_rows(loop, fi.t)
    if loop.case == "informed":  # the prior of the true plant: its lowest slosh pole
        inputs[loop.input_rows("f_prior")] = fi.slosh_frequency.min(axis=0)
    return FlightInputs(t=fi.t, inputs=inputs, slosh_frequency=fi.slosh_frequency)


def _bending_filter_rows(loop, t):
    """The bending notch's section per step, ``(5, N)`` (none without bending; a pass-through without a design)."""
    if not loop.bending:
        return np.zeros((0, t.size))
    if loop.bending_filter is None:
        return np.vstack([np.ones((1, t.size)), np.zeros((4, t.size))])
    return loop.bending_filter.sections(t)[:, 0, :].T


def _shape_rows(loop, t):
    """The ``shape`` input rows, ``(2, N)``: the adaptive notch's (offset, rho), scheduled or the scenario's."""
    if loop.placement is not None:
        return np.vstack(loop.placement.at(t))
    return np.vstack([np.full(t.size, loop.offset), np.full(t.size, loop.rho)])


def initial_state(loop, schedule, scenario):
    """The loop state at lift-off: on the pad, vertical, everything at rest.

    Parameters
    ----------
    loop : Loop
    schedule : slosh.vehicle.schedule.Schedule
    scenario : slosh.sim.scenario.Scenario
        Its ``[notch] f_init`` starts the adaptive notch (default: the lift-off frequency).

    Returns
    -------
    ndarray, shape ``(n_s,)``
        Laid out by ``Loop.state_layout``.
    """
    theta0 = float(schedule.theta(schedule.t_start))
    x = np.zeros(loop.n_x)
    ix = loop.plant.index
    x[ix("q_w")], x[ix("q_y")] = np.cos(theta0 / 2), np.sin(theta0 / 2)  # pitched by theta0 about y
    if loop.case == "paper":
        notch0 = notch_mod.initial_state(loop.notch_settings, loop.f_init)
    else:
        notch0 = np.zeros(loop.n_notch)
    parts = [x, np.zeros(4), initial_rate_filter_state(loop.config), initial_rate_filter_state(loop.config),
             notch0, notch0, initial_pid_state(), initial_pid_state(), np.zeros(2),
             np.array([0.0, 0.0, theta0, 0.0, 0.0]), initial_rate_filter_state(loop.config),
             initial_pid_state(), np.zeros(1), np.zeros(2 if loop.bending else 0)]
    return np.concatenate(parts)
