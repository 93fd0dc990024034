"""The closed-loop flight: 6-DOF + slosh plant, TVC actuator, sensors, autopilot, notch.

One sample of the loop (``dt``, 0.01 s by default) is a pure function of
``(state, inputs)`` written with an operations namespace, so the very same code
runs on NumPy (the transparent reference path) and on CasADi SX (the compiled
path: the step becomes one ``casadi.Function``, looped over the flight with
``mapaccum`` and compiled to C by :func:`slosh.compiled.compiled`).

Everything that varies with time but not with the state is precomputed per step
and fed as inputs: the plant parameters from the schedule (frozen-time, held
over the step), the attitude command, the scheduled PID gains, the seeded gyro
and navigation noise, and the reference model's discretized matrices.

In signal order at step ``k`` (``docs/simulation.md``):

1. gyro input: true body rates ``q, r`` plus noise and bias; rate filters
   (gyro and bending low-passes, :mod:`slosh.gnc.autopilot`);
2. reference model (the rigid vehicle flown by the same autopilot on the same
   command, online): its filtered pitch rate is ``y_m``;
3. notch on each filtered rate: none, fixed, the paper's or the project's adaptive
   one (:mod:`slosh.gnc.notch`), the pitch one tuned against ``y_m``, the yaw one
   against 0, both relaxing toward the scheduled prior (:mod:`slosh.gnc.prior`);
4. attitude error from the quaternion against the commanded attitude (no Euler
   singularity at the vertical lift-off), plus navigation noise; PID;
5. one sample of computation delay, then RK4 over the step of the plant and the
   second-order TVC actuator with its rate and position limits.
"""

import dataclasses
from dataclasses import dataclass
from functools import cache
from types import SimpleNamespace

import casadi as ca
import numpy as np
from scipy.linalg import expm
from threadpoolctl import threadpool_limits

from slosh.errors import InputError
from slosh.gnc import notch as notch_mod
from slosh.gnc.autopilot import (
    initial_pid_state,
    initial_rate_filter_state,
    pid_update,
    rate_filter_update,
)
from slosh.gnc.estimator import SCALES, ScaleEstimator
from slosh.gnc.linear import slosh_poles
from slosh.gnc.placement import design_placement
from slosh.gnc.prior import slosh_prior
from slosh.gnc.stability import line_ratio, rigid_margins
from slosh.plant import Plant
from slosh.rk4 import rk4_step

__all__ = ["CASES", "CHUNK", "Loop", "Flight", "FlightInputs", "Divergence", "make_loop", "flight_inputs", "case_inputs",
           "initial_state", "reference_matrices", "reference_inputs", "time_grid", "interpolate_rows", "step",
           "step_function", "casadi_ops", "envelope",
           "Estimation", "estimation", "step_code", "compiled_flight", "fly_chunks", "finish", "run_cases", "run",
           "lift_off_frequency", "slosh_pole_frequency", "true_params", "PLACED"]

CASES = ("rigid", "pid", "fixed", "paper", "scheduled", "informed", "adaptive")
"""rigid: no slosh; pid: slosh, PID alone; fixed: PID + notch at the lift-off frequency;
paper: PID + the paper's adaptive notch (11)-(16) as written, with the safety rules only
(band clamp, input saturation, non-finite rejection); scheduled: PID + a notch on the
scheduled prior, its shape placed for damping (:mod:`slosh.gnc.placement`), estimation
off; informed: the same with the prior taken from the true plant (the limit that
adaptation can reach); adaptive: the scheduled notch on the prior times the scale that
:mod:`slosh.gnc.estimator` learns from the reference error."""

ADAPTIVE = ("paper", "adaptive")
"""The cases that estimate the slosh frequency."""

PLACED = ("scheduled", "informed", "adaptive")
"""The cases whose notch sits at the placement's shape on a per-step frequency (``f_prior``)."""


def _numpy_ops(plant):
    return SimpleNamespace(**vars(notch_mod.NUMPY_OPS), rhs=plant.rhs, concat=np.concatenate,
                           sin=np.sin, sqrt=np.sqrt)


def casadi_ops(plant):
    """The operations namespace that runs :func:`step` on ``casadi.SX``.

    Parameters
    ----------
    plant : slosh.plant.Plant

    Returns
    -------
    types.SimpleNamespace
        The notch's CasADi operations, ``rhs`` (``plant.casadi_rhs``), ``concat``,
        ``sin`` and ``sqrt``.
    """
    return SimpleNamespace(**vars(notch_mod.CASADI_OPS), rhs=plant.casadi_rhs,
                           concat=lambda parts: ca.vertcat(*parts), sin=ca.sin, sqrt=ca.sqrt)


@dataclass(frozen=True)
class Loop:
    """The constant structure of one case's loop and the layout of its vectors.

    Attributes
    ----------
    case : str
        One of :data:`CASES`.
    n_x, n_p : int
        Plant state and parameter sizes.
    modes : int
        Slosh modes of the plant.
    config : slosh.gnc.autopilot.LoopConfig
    notch_settings : slosh.gnc.notch.NotchSettings or None
        The ``paper`` case's adaptive notch settings.
    fixed_k0, rho : float
        Fixed-notch coefficient and the notch width parameter.
    f_init : float
        Initial estimate of the ``paper`` notch, Hz.
    gimbal_limit, rate_limit, omega_a, zeta_a : float
        TVC actuator: limits (rad, rad/s), natural frequency and damping.
    dt : float
    conditions : casadi.Function or None
        ``Schedule.flown_conditions()`` when the scenario takes the flight
        condition from the flown state; ``None`` keeps the scheduled one.
    placement : slosh.gnc.placement.Placement or None
        The ``adaptive`` notch's scheduled shape, fed per step (the ``shape``
        inputs); not part of the step's code, so not compared.
    prior : slosh.gnc.prior.SloshPrior
        The vehicle's scheduled slosh prior, fed per step (``f_prior``); not
        compared either.
    crossover : (ndarray, ndarray) or None
        The ``adaptive`` case's rigid-loop gain crossover, ``(t, Hz)`` at the
        gain schedule's times: its estimator searches above it.
    lines : slosh.gnc.stability.LineRatio or None
        The ``adaptive`` case's closed-loop slosh lines over their poles, at the
        gain schedule's times: where its estimator expects the line of each
        scale.
    offset : float
        The scenario's ``[notch] offset``, one shape for the whole flight of the
        placed cases when it overrides the placement (``placement`` is then None).
    """

    case: str
    n_x: int
    n_p: int
    modes: int
    config: object
    notch_settings: object
    fixed_k0: float
    rho: float
    f_init: float
    gimbal_limit: float
    rate_limit: float
    omega_a: float
    zeta_a: float
    dt: float
    conditions: object = None
    placement: object = dataclasses.field(default=None, compare=False)
    prior: object = dataclasses.field(default=None, compare=False)
    offset: float = dataclasses.field(default=1.0, compare=False)
    crossover: tuple = dataclasses.field(default=None, compare=False)
    lines: object = dataclasses.field(default=None, compare=False)

    def notch_shape(self, t):
        """The placed notch's frequency over the estimate, and its width, at times ``t``.

        Parameters
        ----------
        t : array_like, shape ``(N,)``

        Returns
        -------
        offset, rho : ndarray, shape ``(N,)``
            The placement's (:meth:`slosh.gnc.placement.Placement.at`), or the
            scenario's ``[notch] offset`` and ``rho`` for the whole flight.
        """
        t = np.asarray(t, float)
        if self.placement is not None:
            return self.placement.at(t)
        return np.full(t.shape, self.offset), np.full(t.shape, self.rho)

    @property
    def plant(self):
        """The :class:`slosh.plant.Plant` this loop flies, whose ``index`` names every position."""
        return Plant(self.modes)

    @property
    def n_notch(self):
        """Size of one axis' notch state (0 without a notch)."""
        if self.case == "paper":
            return len(notch_mod.state_names(self.notch_settings))
        return 2 if self.case == "fixed" or self.case in PLACED else 0

    @property
    def state_layout(self):
        """Name and size of each part of the loop state, in order."""
        return (("x", self.n_x), ("act", 4), ("rf_p", 4), ("rf_y", 4), ("notch_p", self.n_notch),
                ("notch_y", self.n_notch), ("pid_p", 1), ("pid_y", 1), ("cmd", 2),
                ("ref", 5), ("rf_r", 4), ("pid_r", 1), ("cmd_r", 1))

    @property
    def input_layout(self):
        """Name and size of each part of one step's inputs."""
        return (("p", self.n_p), ("theta_cmd", 1), ("gains", 3), ("gyro", 2), ("nav", 2),
                ("phi", 25), ("gamma", 10), ("q_nom", 1), ("f_prior", 1), ("shape", 2))

    OUTPUTS = ("delta_cmd_p", "delta_cmd_y", "y", "y_m", "e", "r", "k0", "f_est", "f_notch")
    """``y``: the pitch notch's output; ``e = y - y_m``; ``r = u - y_m``, the reference error before the
    notch (what the estimator reads: a notch on the line removes it from ``y``)."""

    def input_rows(self, name):
        """Row indices of one part of the per-step inputs.

        Parameters
        ----------
        name : str
            A name of :attr:`input_layout` (``"p"``, ``"gyro"``, ...).

        Returns
        -------
        ndarray of int, shape ``(size,)``
        """
        return _split(np.arange(_size(self.input_layout)), self.input_layout)[name]


def _split(vec, layout):
    parts, k = {}, 0
    for name, size in layout:
        parts[name] = vec[k:k + size]
        k += size
    return parts


def _size(layout):
    return sum(size for _, size in layout)


def _notch(loop, state, u, y_m, f_prior, shape, ops):
    """Returns (new state, output, K0, estimate in Hz, applied notch frequency in Hz)."""
    if loop.case == "paper":
        new, y = notch_mod.notch_update(state, u, y_m, loop.notch_settings, ops)
        f_est, f_notch = notch_mod.notch_frequencies(new, loop.notch_settings, ops)
        return new, y, new[2], f_est, f_notch
    if loop.case in PLACED:
        offset, rho = shape[0], shape[1]
        # with no filter applied the notch still runs on the estimate, so that it starts from a settled
        # state when the placement switches it on (near 0 Hz its state would integrate u)
        on = offset > 0
        k0 = -ops.cos(2 * np.pi * loop.dt * f_prior * ops.where(on, offset, 1.0))
        new, y = notch_mod.tracking_notch(state, u, k0, rho)
        return ops.stack(new), ops.where(on, y, u), k0, f_prior, ops.where(on, offset * f_prior, 0 * f_prior)
    if loop.case == "fixed":
        y, new = notch_mod.biquads((notch_mod.notch_section(loop.fixed_k0, loop.rho),), u, [state[0], state[1]])
        f = np.arccos(-loop.fixed_k0) / (2 * np.pi * loop.dt) + 0 * u
        return ops.stack(new), y, loop.fixed_k0 + 0 * u, f, f
    return state, u, 0 * u, 0 * u, 0 * u


def _attitude_error(quat, theta_cmd, ops):
    """Small-angle rotation from the commanded attitude to the body, body axes: (pitch, yaw).

    The command is a rotation by ``theta_cmd`` about ``y_I``; ``q = q_cmd (x) q_err``.
    """
    c, s = ops.cos(theta_cmd / 2), ops.sin(theta_cmd / 2)
    w, x, y, z = quat[0], quat[1], quat[2], quat[3]
    # conj(q_cmd) (x) q with q_cmd = (c, 0, s, 0)
    ew, ey, ez = c * w + s * y, c * y - s * w, c * z + s * x
    sign = ops.where(ew >= 0, 1.0, -1.0)
    # theta_cmd - theta is minus the rotation about y; likewise for yaw
    return -2 * sign * ey, -2 * sign * ez


def _actuator_rates(loop, act, cmd, ops):
    """Second-order TVC actuator; acceleration cut when the rate limit is reached."""
    out = []
    for k in range(2):
        d, v = act[2 * k], act[2 * k + 1]
        a = loop.omega_a**2 * (cmd[k] - d) - 2 * loop.zeta_a * loop.omega_a * v
        at_limit = (v >= loop.rate_limit) * (a > 0) + (v <= -loop.rate_limit) * (a < 0)
        out += [v, ops.where(at_limit, 0 * a, a)]
    return ops.stack(out)


def _clip_actuator(loop, act, ops):
    out = []
    for k in range(2):
        d = ops.fmin(ops.fmax(act[2 * k], -loop.gimbal_limit), loop.gimbal_limit)
        v = ops.fmin(ops.fmax(act[2 * k + 1], -loop.rate_limit), loop.rate_limit)
        pushing = (d >= loop.gimbal_limit) * (v > 0) + (d <= -loop.gimbal_limit) * (v < 0)
        out += [d, ops.where(pushing, 0 * v, v)]
    return ops.stack(out)


def step(loop, state, inputs, ops):
    """Advance the loop by one sample.

    Parameters
    ----------
    loop : Loop
    state : sequence, length ``sum of Loop.state_layout``
        Loop state (numpy array or ``casadi.SX`` column).
    inputs : sequence, length ``sum of Loop.input_layout``
        This step's inputs.
    ops : SimpleNamespace
        NumPy operations with the plant, or :func:`casadi_ops`.

    Returns
    -------
    new_state : same kind as ``state``
    outputs : same kind, length ``len(Loop.OUTPUTS)``
    """
    s = _split(state, loop.state_layout)
    i = _split(inputs, loop.input_layout)
    x, p, dt = s["x"], i["p"], loop.dt
    if loop.conditions is not None:  # density, wind and aerodynamics at the flown altitude and Mach
        p = loop.conditions(x, p)
        p = p if isinstance(p, ca.SX) else np.asarray(p).ravel()
    gains = (i["gains"][0], i["gains"][1], i["gains"][2])
    theta_cmd = i["theta_cmd"][0]

    ix = loop.plant.index
    rf_p, q_f = rate_filter_update(s["rf_p"], x[ix("q")] + i["gyro"][0], loop.config, ops)
    rf_y, r_f = rate_filter_update(s["rf_y"], x[ix("r")] + i["gyro"][1], loop.config, ops)
    rf_r, y_m = rate_filter_update(s["rf_r"], s["ref"][1], loop.config, ops)
    f_prior = i["f_prior"][0]
    notch_p, y, k0, f_est, f_notch = _notch(loop, s["notch_p"], q_f, y_m, f_prior, i["shape"], ops)
    notch_y, r_n, *_ = _notch(loop, s["notch_y"], r_f, 0 * y_m, f_prior, i["shape"], ops)

    e_pitch, e_yaw = _attitude_error(x[ix("quaternion")], theta_cmd, ops)
    limit = loop.gimbal_limit
    pid_p, d_p = pid_update(s["pid_p"], e_pitch + i["nav"][0], 0 * theta_cmd, y, gains, limit, ops)
    pid_y, d_y = pid_update(s["pid_y"], e_yaw + i["nav"][1], 0 * theta_cmd, r_n, gains, limit, ops)
    cmd = s["cmd"]  # computed last step: one sample of delay

    xa = ops.concat([x, s["act"]])

    def f(z, _tau):
        return ops.concat([ops.rhs(z[:loop.n_x], ops.stack([z[loop.n_x], z[loop.n_x + 2]]), p),
                           _actuator_rates(loop, z[loop.n_x:], cmd, ops)])

    xa = rk4_step(f, xa, dt)
    act = _clip_actuator(loop, xa[loop.n_x:], ops)

    # reference model: the rigid vehicle in pitch under the same PID, no noise, no notch
    ref = s["ref"]
    pid_r, d_r = pid_update(s["pid_r"], theta_cmd, ref[2], y_m, gains, limit, ops)
    phi, gamma = i["phi"], i["gamma"]
    u_r = [s["cmd_r"][0], i["q_nom"][0]]
    ref_new = ops.stack([sum(phi[5 * r + c] * ref[c] for c in range(5))
                         + sum(gamma[2 * r + c] * u_r[c] for c in range(2)) for r in range(5)])

    new = ops.concat([xa[:loop.n_x], act, rf_p, rf_y, notch_p, notch_y, pid_p, pid_y,
                      ops.stack([d_p, d_y]), ref_new, rf_r, pid_r, ops.stack([d_r])])
    outputs = ops.stack([cmd[0], cmd[1], y, y_m, y - y_m, q_f - y_m, k0, f_est, f_notch])
    return new, outputs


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


def make_loop(case, schedule, scenario, config, gains=None, placement=None):
    """The loop of one case for a scenario.

    Parameters
    ----------
    case : str
        One of :data:`CASES`.
    schedule : slosh.vehicle.schedule.Schedule
    scenario : slosh.sim.scenario.Scenario
    config : slosh.gnc.autopilot.LoopConfig
    gains : slosh.gnc.design.GainSchedule, optional
        The gains the placement of the ``adaptive`` notch is designed with;
        designed here when omitted and needed.
    placement : slosh.gnc.placement.Placement, optional
        The ``adaptive`` notch's scheduled shape, designed once per scenario like
        the gains (:func:`design_placement`); designed here when omitted. Unused
        when the scenario's ``[notch] offset`` fixes one shape.

    Returns
    -------
    Loop

    Raises
    ------
    slosh.errors.InputError
        A notch setting of the scenario that breaks a rule, e.g. ``f_init``
        outside the band or a fixed notch at or above Nyquist.
    """
    if case not in CASES:
        raise ValueError(f"case = {case!r}: must be one of {', '.join(CASES)}")
    v, opts, src = scenario.vehicle, scenario.notch, scenario.source
    prior = slosh_prior(schedule)
    f_min = opts.f_min if opts.f_min is not None else prior.f_min
    f_max = opts.f_max if opts.f_max is not None else prior.f_max
    settings, shape = None, None
    if case == "paper":
        settings = notch_mod.notch_settings(scenario.dt, rho=opts.rho, lam=opts.lam, f_min=f_min, f_max=f_max,
                                            decimate=1, source=src)
    elif case in PLACED:
        if opts.offset is None:  # else the scenario's override: one shape for the whole flight
            if placement is None:
                if gains is None:
                    from slosh.gnc.design import design

                    gains = design(schedule, config)
                placement = design_placement(schedule, gains, config, prior)
            shape = placement
    crossover = None
    if case == "adaptive":
        if gains is None:
            from slosh.gnc.design import design

            gains = design(schedule, config)
        m = gains.margins or rigid_margins(schedule, gains, config, gains.t)
        crossover = (np.asarray(m.t, float), np.asarray(m.w_pm, float) / (2 * np.pi))
    f_init = opts.f_init if opts.f_init is not None else min(max(prior.f_init, f_min), f_max)
    if settings is not None and not f_min <= f_init <= f_max:
        raise InputError(src, "notch.f_init", f_init, f"must be inside the band [{f_min:g}, {f_max:g}] Hz")
    fixed = opts.fixed if opts.fixed is not None else lift_off_frequency(schedule)
    if not 0 < fixed < 0.5 / scenario.dt:
        raise InputError(src, "notch.fixed", fixed, f"must be in (0, {0.5 / scenario.dt:g}) Hz (Nyquist)")
    loop = Loop(case=case, n_x=len(schedule.plant.state_names), n_p=len(schedule.param_names), modes=schedule.modes,
                config=config,
                notch_settings=settings, fixed_k0=-float(np.cos(2 * np.pi * fixed * scenario.dt)), rho=opts.rho,
                f_init=float(f_init), gimbal_limit=v.actuator.gimbal_limit, rate_limit=v.actuator.rate_limit,
                omega_a=v.actuator.natural_frequency, zeta_a=v.actuator.damping, dt=scenario.dt,
                conditions=schedule.flown_conditions() if scenario.flight_conditions == "flown" else None,
                placement=shape, prior=prior, crossover=crossover, offset=1.0 if opts.offset is None else opts.offset)
    if case == "adaptive":
        loop = dataclasses.replace(loop, lines=line_ratio(schedule, gains, config, prior, loop.notch_shape(gains.t),
                                                          gains.t))
    return loop


def lift_off_frequency(schedule):
    """Lowest tank slosh frequency at lift-off, Hz (the fixed notch's).

    Parameters
    ----------
    schedule : slosh.vehicle.schedule.Schedule

    Returns
    -------
    float
    """
    p = schedule.params(schedule.t_start)
    return float(min(p[schedule.param_names.index(f"omega_z{i}")] for i in range(1, schedule.modes + 1))
                 / (2 * np.pi))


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


def true_params(schedule, t, truth):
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

    Returns
    -------
    ndarray, shape ``(n_p, N)``
    """
    return schedule.perturbed(*((truth,) if isinstance(truth, dict) else truth or ())).params(t)


def slosh_pole_frequency(schedule, t, truth=None):
    """Frequency of each slosh pole of the flown plant's pitch model along ``t``, Hz.

    Parameters
    ----------
    schedule : slosh.vehicle.schedule.Schedule
    t : ndarray, shape ``(N,)``
        Flight times, s.
    truth : dict, optional
        The scenario's ``[truth]`` (:func:`true_params`).

    Returns
    -------
    ndarray, shape ``(modes, N)``
        Computed every :data:`FREQUENCY_GRID_S` (:func:`slosh.gnc.linear.slosh_poles`)
        and interpolated in between.
    """
    grid = time_grid(t, FREQUENCY_GRID_S)
    return interpolate_rows(t, grid, slosh_poles(schedule.perturbed(truth or {}), grid))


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
    p = true_params(schedule, t, scenario.truth)
    theta = schedule.theta(t)
    kp, ki_dt, kd = gains.pid_gains(t)
    rng = np.random.default_rng(scenario.seed) if rng is None else rng
    sens = scenario.vehicle.sensors
    gyro = rng.normal(scale=sens.gyro_noise_density / np.sqrt(dt), size=(2, t.size)) + sens.gyro_bias
    nav = rng.normal(scale=scenario.nav_noise, size=(2, t.size))
    q_nom = schedule.pitch_rate(t)
    f_prior = loop.prior.at(t)
    inputs = np.vstack([p, theta, kp, ki_dt, kd, gyro, nav, reference_inputs(schedule, t, loop), q_nom, f_prior,
                        _shape_rows(loop, t)])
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
             initial_pid_state(), np.zeros(1)]
    return np.concatenate(parts)


@dataclass(frozen=True)
class Divergence:
    """Where a flight left the physical envelope.

    Attributes
    ----------
    t : float
        Time, s.
    state : str
        Name of the state (or loop state) that left it.
    value : float
        Its value there.
    rule : str
        The envelope rule broken.
    """

    t: float
    state: str
    value: float
    rule: str

    def __str__(self):
        return f"diverged at t = {self.t:.2f} s: {self.state} = {self.value:.4g} ({self.rule})"


@dataclass(frozen=True)
class Flight:
    """One case flown: states and outputs at the start of each step.

    Attributes
    ----------
    case : str
    t : ndarray, shape ``(N,)``
    states : ndarray, shape ``(n_state, N)``
        Loop state at ``t``; rows laid out by ``Loop.state_layout``.
    outputs : ndarray, shape ``(len(Loop.OUTPUTS), N)``
        Signals computed at ``t``.
    slosh_frequency : ndarray, shape ``(modes, N)``
        True slosh frequency of each mode, Hz.
    loop : Loop
    divergence : Divergence or None
        Set when the flight left the envelope; the arrays stop there.
    """

    case: str
    t: np.ndarray
    states: np.ndarray
    outputs: np.ndarray
    slosh_frequency: np.ndarray
    loop: Loop
    divergence: Divergence | None = None

    def part(self, name):
        """Rows of one part of the loop state.

        Parameters
        ----------
        name : str
            A name of ``Loop.state_layout`` (``"x"``, ``"act"``, ...).

        Returns
        -------
        ndarray, shape ``(size, N)``
        """
        return _split(self.states, self.loop.state_layout)[name]

    def output(self, name):
        """One row of ``outputs``.

        Parameters
        ----------
        name : str
            A name of ``Loop.OUTPUTS``.

        Returns
        -------
        ndarray, shape ``(N,)``
        """
        return self.outputs[Loop.OUTPUTS.index(name)]


CHUNK = 100  # steps per compiled call: the C does not depend on the flight's length


@cache
def _compiled_flight(loop, modes, width):
    from slosh.compiled import compiled

    one = step_function(loop, casadi_ops(Plant(modes)), f"closed_loop_{loop.case}")
    chunk = one.mapaccum(f"closed_loop_{loop.case}_chunk", CHUNK)
    return compiled(chunk if width == 1 else chunk.map(width, "serial"))


def compiled_flight(loop, plant, width=1):
    """``casadi.Function`` running :data:`CHUNK` steps of ``width`` flights, compiled to C.

    Built once per process and ``(loop, modes, width)``; the C library is cached on
    disk by :func:`slosh.compiled.compiled` (CasADi's VM without a C compiler).

    Parameters
    ----------
    loop : Loop
    plant : slosh.plant.Plant
    width : int
        Flights per call (``map`` over them, serial); each flight's column is
        computed by the same step code, so a flight does not depend on its batch.

    Returns
    -------
    casadi.Function
        ``(state (n_s, width), inputs (n_in, CHUNK * width)) -> (states after each
        step (n_s, CHUNK * width), outputs (n_out, CHUNK * width))``; the columns
        of flight ``b`` are ``b * CHUNK .. (b + 1) * CHUNK - 1``.
    """
    return _compiled_flight(loop, plant.modes, int(width))


@dataclass
class Estimation:
    """The link between a batch's chunk loop and its :class:`slosh.gnc.estimator.ScaleEstimator`.

    Attributes
    ----------
    estimator : slosh.gnc.estimator.ScaleEstimator
    row : int
        The ``f_prior`` row of the per-step inputs, which the scale multiplies.
    adapts : ndarray of bool, shape ``(B,)``
        Which flights of the batch adapt (the ``scheduled`` and ``informed``
        cases fly the same step code beside them, unscaled).
    """

    estimator: object
    row: int
    adapts: np.ndarray

    def scale(self, k, outputs):
        """The scale of the steps from ``k`` on, from the outputs of the steps before.

        Parameters
        ----------
        k : int
            Steps flown.
        outputs : ndarray, shape ``(B, N, len(Loop.OUTPUTS))``
            The outputs so far (steps ``0 .. k - 1`` are read).

        Returns
        -------
        ndarray, shape ``(B,)``
        """
        if k == 0:
            scale = self.estimator.scale
        else:
            span = min(k, self.estimator.window * self.estimator.block + CHUNK)
            scale = self.estimator.update(k, outputs[:, k - span:k, Loop.OUTPUTS.index("r")])
        return np.where(self.adapts, scale, 1.0)


def estimation(loops, t):
    """The estimation of a batch of flights, or None if none of them adapts.

    Parameters
    ----------
    loops : sequence of Loop, length ``B``
        The loops of the batch (one step code); the ``adaptive`` ones adapt.
    t : ndarray, shape ``(N,)``
        Step times, s.

    Returns
    -------
    Estimation or None
    """
    adapts = np.array([loop.case == "adaptive" for loop in loops])
    if not adapts.any():
        return None
    loop = loops[int(np.argmax(adapts))]
    t_c, hz = loop.crossover
    ok = np.isfinite(hz)
    crossover = np.interp(t, t_c[ok], hz[ok]) if ok.any() else None
    ratio = None if loop.lines is None else loop.lines.at(t, SCALES)
    return Estimation(ScaleEstimator(loop.prior.poles(t), loop.dt, len(loops), crossover, ratio),
                      int(loop.input_rows("f_prior")[0]), adapts)


def fly_chunks(function, x0, inputs, progress=None, out=None, estimator=None):
    """Fly ``B`` flights through a :func:`compiled_flight` function, chunk by chunk.

    The one chunk loop of the project (single flights and Monte Carlo batches): the
    function is called through ``casadi.Function.buffer()`` straight into NumPy
    arrays, no ``casadi.DM`` on the way.

    Parameters
    ----------
    function : casadi.Function
        From ``compiled_flight(loop, plant, width=B)``.
    x0 : ndarray, shape ``(B, n_s)``
        Initial loop states.
    inputs : ndarray, shape ``(B, N, n_in)``
        Per-step inputs of each flight (step-major: ``inputs[b, k]`` is step ``k``).
    progress : callable, optional
        Called with the fraction done after each chunk.
    out : tuple of ndarray, optional
        ``(states, outputs)`` arrays of the shapes returned, to write into (a
        Monte Carlo worker reuses them from chunk to chunk).
    estimator : Estimation, optional
        The ``adaptive`` case's estimator: before each chunk it reads the
        reference error flown so far and scales the chunk's ``f_prior`` rows.

    Returns
    -------
    states : ndarray, shape ``(B, N, n_s)``
        Loop state at the start of each step.
    outputs : ndarray, shape ``(B, N, len(Loop.OUTPUTS))``
        Signals computed at each step. Once no flight of the batch is finite any
        more the rest is NaN.
    """
    width, n, n_in = inputs.shape
    state = np.array(x0, dtype=float, order="C")
    arg = np.empty((width, CHUNK, n_in))
    xs = np.empty((width, CHUNK, state.shape[1]))
    outs = np.empty((width, CHUNK, function.size1_out(1)))
    buffer, evaluate = function.buffer()
    for i, a in enumerate((state, arg)):
        buffer.set_arg(i, memoryview(a))
    for i, r in enumerate((xs, outs)):
        buffer.set_res(i, memoryview(r))
    states, outputs = out or (np.empty((width, n, state.shape[1])), np.empty((width, n, outs.shape[2])))
    for k in range(0, n, CHUNK):
        m = min(CHUNK, n - k)
        arg[:, :m] = inputs[:, k:k + m]
        arg[:, m:] = inputs[:, n - 1:n]  # the last chunk is padded with the last step's inputs
        if estimator is not None:
            arg[:, :, estimator.row] *= estimator.scale(k, outputs)[:, None]
        states[:, k] = state
        evaluate()
        states[:, k + 1:k + m] = xs[:, :m - 1]
        outputs[:, k:k + m] = outs[:, :m]
        state[:] = xs[:, m - 1]
        if progress:
            progress((k + m) / n)
        if not np.isfinite(state).all(axis=1).any():
            states[:, k + m:] = np.nan
            outputs[:, k + m:] = np.nan
            break
    return states, outputs


def step_function(loop, ops, name):
    """:func:`step` as one ``casadi.Function`` on SX.

    Parameters
    ----------
    loop : Loop
    ops : types.SimpleNamespace
        From :func:`casadi_ops`.
    name : str
        The function's name (a C identifier).

    Returns
    -------
    casadi.Function
        ``(state (n_s,), inputs (n_in,)) -> (new_state (n_s,), outputs (len(Loop.OUTPUTS),))``.
    """
    state = ca.SX.sym("state", _size(loop.state_layout))
    inputs = ca.SX.sym("inputs", _size(loop.input_layout))
    new, out = step(loop, state, inputs, ops)
    return ca.Function(name, [state, inputs], [new, out])


def envelope(flight_states, loop, plant, t):
    """First departure of a flight from the physical envelope.

    Parameters
    ----------
    flight_states : ndarray, shape ``(n_s, N)``
        Loop states at ``t`` (rows by ``Loop.state_layout``); a transposed
        step-major array is read as such, without a copy.
    loop : Loop
    plant : slosh.plant.Plant
    t : ndarray, shape ``(N,)``

    Returns
    -------
    (int, Divergence) or None
        The first step where a state is not finite, a body rate exceeds 2 rad/s
        or a slosh displacement 5 m, and what happened there; None if never.
    """
    steps = flight_states.T  # (N, n_s)
    names = plant.state_names
    checks = [(plant.index("rates"), 2.0, "body rate beyond 2 rad/s"), (plant.index("e"), 5.0,
                                                                       "slosh displacement beyond 5 m")]
    bad = ~np.isfinite(steps).all(axis=1)
    hits = []
    if bad.any():
        first = int(np.argmax(bad))
        row = int(np.argmax(~np.isfinite(steps[first])))
        label = names[row] if row < loop.n_x else f"loop state {row}"
        hits.append((first, Divergence(float(t[first]), label, float(steps[first, row]), "not finite")))
    for rows, bound, rule in checks:
        over = np.abs(steps[:, rows]) > bound  # NaN compares false
        if over.any():
            k = int(np.argmax(over.any(axis=1)))
            row = rows.start + int(np.argmax(over[k]))
            hits.append((k, Divergence(float(t[k]), names[row], float(steps[k, row]), rule)))
    return min(hits, key=lambda h: h[0]) if hits else None


def finish(loop, plant, fi, states, outputs):
    """A :class:`Flight` from one flight's arrays, cut at its first envelope violation.

    Parameters
    ----------
    loop : Loop
    plant : slosh.plant.Plant
    fi : FlightInputs
        Its inputs (times and true slosh frequency).
    states : ndarray, shape ``(n_s, N)``
    outputs : ndarray, shape ``(len(Loop.OUTPUTS), N)``

    Returns
    -------
    Flight
    """
    hit = envelope(states, loop, plant, fi.t)
    end = fi.t.size if hit is None else hit[0] + 1
    return Flight(case=loop.case, t=fi.t[:end], states=states[:, :end], outputs=outputs[:, :end],
                  slosh_frequency=fi.slosh_frequency[:, :end], loop=loop, divergence=None if hit is None else hit[1])


def _numpy_flight(loop, plant, x0, inputs, progress, estimator=None):
    n = inputs.shape[1]
    states = np.full((x0.size, n), np.nan)
    outputs = np.full((len(Loop.OUTPUTS), n), np.nan)
    ops, state = _numpy_ops(plant), x0
    factor = 1.0
    for k in range(n):
        if estimator is not None and k % CHUNK == 0:  # the compiled path's chunks
            factor = estimator.scale(k, outputs.T[None])[0]
        column = inputs[:, k]
        if estimator is not None:
            column = column.copy()
            column[estimator.row] *= factor
        states[:, k] = state
        state, outputs[:, k] = step(loop, state, column, ops)
        if progress and k % CHUNK == 0:
            progress((k + 1) / n)
        if not np.all(np.isfinite(state)):
            break
    return states, outputs


def run_cases(schedule, scenario, cases, gains, config, backend="compiled", t_end=None, progress=None,
              placement=None, rng=None):
    """Fly several cases of one scenario, sharing their per-step inputs.

    On the compiled backend the cases that run the same step code (``rigid`` and
    ``pid``: the same loop, different inputs) fly as one batch through ``map``.

    Parameters
    ----------
    schedule : slosh.vehicle.schedule.Schedule
    scenario : slosh.sim.scenario.Scenario
    cases : sequence of str
        Names from :data:`CASES`.
    gains : slosh.gnc.design.GainSchedule
    config : slosh.gnc.autopilot.LoopConfig
    backend : {"compiled", "numpy"}
    t_end : float, optional
        End time, s; the scenario's, else burnout.
    progress : callable, optional
        ``progress(case, fraction)``.
    placement : slosh.gnc.placement.Placement, optional
        The ``adaptive`` notch's shape (:func:`make_loop`); designed once here
        when omitted.
    rng : numpy.random.Generator, optional
        Of the sensor noise (:func:`flight_inputs`).

    Returns
    -------
    dict
        ``{case: Flight}`` in the order of ``cases``.
    """
    if backend not in ("compiled", "numpy"):
        raise ValueError(f"backend = {backend!r}: must be 'compiled' or 'numpy'")
    loops = [make_loop(case, schedule, scenario, config, gains, placement) for case in cases]
    t_end = t_end or scenario.t_end or schedule.t_end
    shared = flight_inputs(schedule, scenario, loops[0], gains, t_end, rng) if loops else None
    flights = {}
    if backend == "numpy":
        for loop in loops:
            fi = case_inputs(shared, loop)
            report = (lambda f, c=loop.case: progress(c, f)) if progress else None
            states, outputs = _numpy_flight(loop, schedule.plant, initial_state(loop, schedule, scenario),
                                            fi.inputs, report, estimation([loop], fi.t))
            flights[loop.case] = finish(loop, schedule.plant, fi, states, outputs)
        return flights
    groups = {}  # cases that run the same step code fly as one batch
    for loop in loops:
        groups.setdefault(step_code(loop), []).append(loop)
    for code, members in groups.items():
        fis = [case_inputs(shared, loop) for loop in members]
        report = (lambda f, m=members: [progress(loop.case, f) for loop in m]) if progress else None
        states, outputs = fly_chunks(compiled_flight(code, schedule.plant, len(members)),
                                     np.stack([initial_state(loop, schedule, scenario) for loop in members]),
                                     np.stack([fi.inputs.T for fi in fis]), report,
                                     estimator=estimation(members, shared.t))
        for b, (loop, fi) in enumerate(zip(members, fis)):
            flights[loop.case] = finish(loop, schedule.plant, fi, states[b].T, outputs[b].T)
    return {case: flights[case] for case in cases}


def step_code(loop):
    """The loop whose compiled step a case runs.

    ``rigid`` runs ``pid``'s step and the placed cases run ``scheduled``'s:
    they differ in their inputs only, so they share one compiled function.

    Parameters
    ----------
    loop : Loop

    Returns
    -------
    Loop
    """
    if loop.case == "rigid":
        return dataclasses.replace(loop, case="pid")
    return dataclasses.replace(loop, case="scheduled") if loop.case in PLACED else loop


def run(schedule, scenario, case, gains, config, backend="compiled", t_end=None, progress=None, placement=None):
    """Fly one case.

    Parameters
    ----------
    schedule : slosh.vehicle.schedule.Schedule
    scenario : slosh.sim.scenario.Scenario
    case : str
        One of :data:`CASES`.
    gains : slosh.gnc.design.GainSchedule
    config : slosh.gnc.autopilot.LoopConfig
    backend : {"compiled", "numpy"}
    t_end : float, optional
        End time, s; the scenario's, else burnout.
    progress : callable, optional
        Called with the fraction done.
    placement : slosh.gnc.placement.Placement, optional
        The ``adaptive`` notch's shape, designed once per scenario like the
        gains (:func:`slosh.gnc.placement.design_placement`); designed here when
        omitted.

    Returns
    -------
    Flight
        Cut at the first envelope violation (``divergence`` then says where).
    """
    if case not in CASES:
        raise ValueError(f"case = {case!r}: must be one of {', '.join(CASES)}")
    report = (lambda _case, f: progress(f)) if progress else None
    return run_cases(schedule, scenario, [case], gains, config, backend, t_end, report, placement)[case]
