"""One sample of the closed loop: 6-DOF + slosh plant, TVC actuator, sensors, autopilot, notch.

One sample of the loop (``dt``, 0.01 s by default) is a pure function of
``(state, inputs)`` written with an operations namespace, so the very same code
runs on NumPy (the transparent reference path) and on CasADi SX (the compiled
path: the step becomes one ``casadi.Function``, looped over the flight with
``mapaccum`` and compiled to C by :func:`slosh.compiled.compiled`, see
:mod:`slosh.sim.closed_loop`). What varies with time but not with the state is
fed per step (:mod:`slosh.sim.inputs`).

In signal order at step ``k`` (``docs/simulation.md``):

1. gyro input: true body rates ``q, r`` plus noise and bias (with bending modes,
   the pitch gyro also turns with the local slope of the deflected axis:
   ``q + sum_j sigma_gyro_j deta_j``); rate filters (gyro and bending
   low-passes, :mod:`slosh.gnc.autopilot`);
2. reference model (the rigid vehicle flown by the same autopilot on the same
   command, online): its filtered pitch rate is ``y_m``;
3. notch on each filtered rate: none, fixed, the paper's or the project's adaptive
   one (:mod:`slosh.gnc.notch`), the pitch one tuned against ``y_m``, the yaw one
   against 0, both relaxing toward the scheduled prior (:mod:`slosh.gnc.prior`);
4. attitude error from the quaternion against the commanded attitude (no Euler
   singularity at the vertical lift-off), plus navigation noise; PID;
5. one sample of computation delay, then RK4 over the step of the plant and the
   second-order TVC actuator with its rate and position limits; a flexible plant
   is also fed the actuator's angular accelerations (tail-wags-dog inputs
   ``dd_delta_p, dd_delta_y``).

:func:`make_loop` builds a case's :class:`Loop` from a scenario: its constant
structure, and for the placed cases the notch's placement and prior.
"""

import dataclasses
from dataclasses import dataclass
from types import SimpleNamespace

import casadi as ca
import numpy as np

from slosh.errors import InputError
from slosh.gnc import notch as notch_mod
from slosh.gnc.autopilot import (
    pid_update,
    rate_filter_update,
)
from slosh.gnc.bending_filter import bending_lines, design_bending_filter
from slosh.gnc.placement import design_placement
from slosh.gnc.prior import slosh_prior
from slosh.gnc.sections import CASADI_OPS, NUMPY_OPS, biquads, notch_section, tracking_notch
from slosh.gnc.stability import line_ratio, rigid_margins
from slosh.plant import Plant
from slosh.rk4 import rk4_step

__all__ = ["CASES", "PLACED", "numpy_ops", "casadi_ops", "Loop", "attitude_error", "step", "make_loop",
           "scenario_placement", "scenario_bending_filter", "lift_off_frequency", "step_function", "step_code"]


CASES = ("rigid", "pid", "fixed", "paper", "scheduled", "informed", "adaptive")
"""rigid: no slosh; pid: slosh, PID alone; fixed: PID + notch at the lift-off frequency;
paper: PID + the paper's adaptive notch (11)-(16) as written, with the safety rules only
(band clamp, input saturation, non-finite rejection); scheduled: PID + a notch on the
scheduled prior, its shape placed for damping (:mod:`slosh.gnc.placement`), estimation
off; informed: the same with the prior taken from the true plant (the limit that
adaptation can reach); adaptive: the scheduled notch on the prior times the scale that
:mod:`slosh.gnc.estimator` learns from the reference error."""

PLACED = ("scheduled", "informed", "adaptive")
"""The cases whose notch sits at the placement's shape on a per-step frequency (``f_prior``)."""


def numpy_ops(plant):
    """The operations namespace that runs :func:`step` on NumPy arrays (the reference path).

    Parameters
    ----------
    plant : slosh.plant.Plant

    Returns
    -------
    types.SimpleNamespace
        The notch's NumPy operations, ``rhs`` (``plant.rhs``), ``concat``, ``sin`` and ``sqrt``.
    """
    return SimpleNamespace(**vars(NUMPY_OPS), rhs=plant.rhs, concat=np.concatenate,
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
    return SimpleNamespace(**vars(CASADI_OPS), rhs=plant.casadi_rhs,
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
    bending : int
        Bending modes of the plant (0: rigid), ``Plant(modes, bending)``.
    bending_filter : slosh.gnc.bending_filter.BendingFilter or None
        With bending, the autopilot's bending notch on the pitch command, fed per
        step (the ``bend_f`` inputs); None flies the rate path's low-pass alone.
        Not part of the step's code, so not compared.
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
    bending: int = 0
    bending_filter: object = dataclasses.field(default=None, compare=False)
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
        return Plant(self.modes, self.bending)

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
                ("ref", 5), ("rf_r", 4), ("pid_r", 1), ("cmd_r", 1), ("bend_f", 2 if self.bending else 0))

    @property
    def input_layout(self):
        """Name and size of each part of one step's inputs."""
        return (("p", self.n_p), ("theta_cmd", 1), ("gains", 3), ("gyro", 2), ("nav", 2),
                ("phi", 25), ("gamma", 10), ("q_nom", 1), ("f_prior", 1), ("shape", 2),
                ("bend_f", 5 if self.bending else 0))

    OUTPUTS = ("delta_cmd_p", "delta_cmd_y", "y", "y_m", "e", "r", "k0", "f_est", "f_notch")
    """``y``: the pitch notch's output; ``e = y - y_m``; ``r = u - y_m``, the reference error before the
    notch (what the estimator reads: a notch on the line removes it from ``y``)."""

    def state_parts(self, states):
        """The loop state split by :attr:`state_layout`.

        Parameters
        ----------
        states : ndarray, shape ``(n_s, ...)``

        Returns
        -------
        dict of str to ndarray
            Each part's rows, ``(size, ...)``.
        """
        return _split(states, self.state_layout)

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
        new, y = tracking_notch(state, u, k0, rho)
        return ops.stack(new), ops.where(on, y, u), k0, f_prior, ops.where(on, offset * f_prior, 0 * f_prior)
    if loop.case == "fixed":
        y, new = biquads((notch_section(loop.fixed_k0, loop.rho),), u, [state[0], state[1]])
        f = np.arccos(-loop.fixed_k0) / (2 * np.pi * loop.dt) + 0 * u
        return ops.stack(new), y, loop.fixed_k0 + 0 * u, f, f
    return state, u, 0 * u, 0 * u, 0 * u


def attitude_error(quat, theta_cmd, ops):
    """Small-angle rotation from the commanded attitude to the body, body axes: (pitch, yaw).

    The command is a rotation by ``theta_cmd`` about ``y_I``; ``q = q_cmd (x) q_err``.

    Parameters
    ----------
    quat : array_like, shape ``(4,)``
        Body attitude quaternion ``(w, x, y, z)``, inertial to body.
    theta_cmd : float or casadi.SX
        Commanded pitch attitude, rad.
    ops : types.SimpleNamespace
        :func:`numpy_ops` or :func:`casadi_ops` (``cos``, ``sin``, ``where``).

    Returns
    -------
    e_pitch, e_yaw : float or casadi.SX
        rad: ``theta_cmd - theta`` and the yaw error, with no Euler singularity.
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
    q_gyro = x[ix("q")]
    for j in range(1, loop.bending + 1):  # the gyro turns with the deflected axis at its station
        q_gyro = q_gyro + p[ix(f"sigma_gyro{j}")] * x[ix(f"deta{j}")]
    rf_p, q_f = rate_filter_update(s["rf_p"], q_gyro + i["gyro"][0], loop.config, ops)
    rf_y, r_f = rate_filter_update(s["rf_y"], x[ix("r")] + i["gyro"][1], loop.config, ops)
    rf_r, y_m = rate_filter_update(s["rf_r"], s["ref"][1], loop.config, ops)
    f_prior = i["f_prior"][0]
    notch_p, y, k0, f_est, f_notch = _notch(loop, s["notch_p"], q_f, y_m, f_prior, i["shape"], ops)
    notch_y, r_n, *_ = _notch(loop, s["notch_y"], r_f, 0 * y_m, f_prior, i["shape"], ops)

    e_pitch, e_yaw = attitude_error(x[ix("quaternion")], theta_cmd, ops)
    for j in range(1, loop.bending + 1):  # the inertial unit sits with the gyro: its attitude turns by the slope
        e_pitch = e_pitch - p[ix(f"sigma_gyro{j}")] * x[ix(f"eta{j}")]
    limit = loop.gimbal_limit
    pid_p, d_p = pid_update(s["pid_p"], e_pitch + i["nav"][0], 0 * theta_cmd, y, gains, limit, ops)
    pid_y, d_y = pid_update(s["pid_y"], e_yaw + i["nav"][1], 0 * theta_cmd, r_n, gains, limit, ops)
    bend_f = []
    if loop.bending:  # the bending notch on the pitch command: the sensed rate and attitude both pass it
        b = i["bend_f"]
        d_p, bend_f = biquads([(b[0], b[1], b[2], b[3], b[4])], d_p, [s["bend_f"][0], s["bend_f"][1]])
    cmd = s["cmd"]  # computed last step: one sample of delay

    xa = ops.concat([x, s["act"]])

    def f(z, _tau):
        return ops.concat([ops.rhs(z[:loop.n_x], ops.stack([z[loop.n_x], z[loop.n_x + 2]]), p),
                           _actuator_rates(loop, z[loop.n_x:], cmd, ops)])

    def f_flexible(z, _tau):  # the modes are also forced by the gimbal's angular acceleration
        rates = _actuator_rates(loop, z[loop.n_x:], cmd, ops)
        u = ops.stack([z[loop.n_x], z[loop.n_x + 2], rates[1], rates[3]])
        return ops.concat([ops.rhs(z[:loop.n_x], u, p), rates])

    xa = rk4_step(f_flexible if loop.bending else f, xa, dt)
    act = _clip_actuator(loop, xa[loop.n_x:], ops)

    # reference model: the rigid vehicle in pitch under the same PID, no noise, no notch
    ref = s["ref"]
    pid_r, d_r = pid_update(s["pid_r"], theta_cmd, ref[2], y_m, gains, limit, ops)
    phi, gamma = i["phi"], i["gamma"]
    u_r = [s["cmd_r"][0], i["q_nom"][0]]
    ref_new = ops.stack([sum(phi[5 * r + c] * ref[c] for c in range(5))
                         + sum(gamma[2 * r + c] * u_r[c] for c in range(2)) for r in range(5)])

    new = ops.concat([xa[:loop.n_x], act, rf_p, rf_y, notch_p, notch_y, pid_p, pid_y,
                      ops.stack([d_p, d_y]), ref_new, rf_r, pid_r, ops.stack([d_r])] + ([ops.stack(bend_f)] if bend_f else []))
    outputs = ops.stack([cmd[0], cmd[1], y, y_m, y - y_m, q_f - y_m, k0, f_est, f_notch])
    return new, outputs


def scenario_placement(schedule, scenario, config, gains):
    """The placed cases' notch shape for a scenario, designed once for all of them.

    Parameters
    ----------
    schedule : slosh.vehicle.schedule.Schedule
    scenario : slosh.sim.scenario.Scenario
    config : slosh.gnc.autopilot.LoopConfig
    gains : slosh.gnc.design.GainSchedule

    Returns
    -------
    slosh.gnc.placement.Placement or None
        With its ``lines``, where the closed loop puts the slosh lines the
        ``adaptive`` estimator reads. None when the scenario's ``[notch] offset``
        fixes one shape for the whole flight.
    """
    if scenario.notch.offset is not None:
        return None
    prior = slosh_prior(schedule)
    placement = design_placement(schedule, gains, config, prior)
    return dataclasses.replace(placement, lines=_lines(schedule, gains, config, prior, placement.at))


def _lines(schedule, gains, config, prior, shape):
    """The line ratio of a notch shape ``shape(t) -> (offset, rho)``."""
    # every other design point, about 10 s apart: the ratio changes by at most 1-2 % over 30 s
    t = np.append(gains.t[:-1:2], gains.t[-1])
    return line_ratio(schedule, gains, config, prior, shape(t), t)


def scenario_bending_filter(schedule, scenario, config, gains, placement=None):
    """The autopilot's bending notch for a scenario that flies bending, designed once for every case.

    Parameters
    ----------
    schedule : slosh.vehicle.schedule.Schedule
    scenario : slosh.sim.scenario.Scenario
        Its ``[simulation] bending`` modes are in the design's plant.
    config : slosh.gnc.autopilot.LoopConfig
    gains : slosh.gnc.design.GainSchedule
    placement : slosh.gnc.placement.Placement, optional
        The slosh notch's shape it is designed with (:func:`scenario_placement` when omitted).

    Returns
    -------
    slosh.gnc.bending_filter.BendingFilter or None
        None for a rigid flight and for ``[simulation] bending_filter = "lowpass"``;
        for ``"fixed"``, the design held at its point nearest maximum dynamic
        pressure (:meth:`~slosh.gnc.bending_filter.BendingFilter.held`); for
        ``"tracking"``, the design that follows the flown mode
        (``tracking`` and its ``lines`` set).
    """
    if not scenario.bending or scenario.bending_filter == "lowpass":
        return None
    placement = placement if placement is not None else scenario_placement(schedule, scenario, config, gains)
    designed = design_bending_filter(schedule, gains, config, placement, slosh_prior(schedule),
                                     bending=scenario.bending)
    if scenario.bending_filter == "fixed":
        trajectory = schedule.trajectory
        return designed.held(float(trajectory.t[np.argmax(trajectory.qbar)]))
    if scenario.bending_filter != "tracking":
        return designed
    # every fourth design point, about 20 s apart: the line's offset from its pole changes by 1 % over the flight
    times = np.append(gains.t[:-1:4], gains.t[-1])
    lines = bending_lines(schedule, gains, config, designed, placement, slosh_prior(schedule), times)
    return dataclasses.replace(designed, tracking=True, lines=lines)


def make_loop(case, schedule, scenario, config, gains=None, placement=None, bending_filter=None):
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
        the gains (:func:`scenario_placement`); designed here when omitted, and
        its ``lines`` computed here when it has none. Unused when the scenario's
        ``[notch] offset`` fixes one shape.
    bending_filter : slosh.gnc.bending_filter.BendingFilter, optional
        The bending notch of a scenario that flies bending
        (:func:`scenario_bending_filter`); designed here when omitted.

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
    if gains is None and (case in PLACED or scenario.bending):
        from slosh.gnc.design import design

        gains = design(schedule, config)
    if bending_filter is None:
        bending_filter = scenario_bending_filter(schedule, scenario, config, gains, placement)
    if case in PLACED:
        shape = scenario_placement(schedule, scenario, config, gains) if placement is None else placement
        shape = None if opts.offset is not None else shape
    crossover = None
    if case == "adaptive":
        m = gains.margins or rigid_margins(schedule, gains, config, gains.t)
        crossover = (np.asarray(m.t, float), np.asarray(m.w_pm, float) / (2 * np.pi))
    f_init = opts.f_init if opts.f_init is not None else min(max(prior.f_init, f_min), f_max)
    if settings is not None and not f_min <= f_init <= f_max:
        raise InputError(src, "notch.f_init", f_init, f"must be inside the band [{f_min:g}, {f_max:g}] Hz")
    fixed = opts.fixed if opts.fixed is not None else lift_off_frequency(schedule)
    if not 0 < fixed < 0.5 / scenario.dt:
        raise InputError(src, "notch.fixed", fixed, f"must be in (0, {0.5 / scenario.dt:g}) Hz (Nyquist)")
    plant = Plant(schedule.modes, scenario.bending)
    conditions = schedule.flown_conditions() if scenario.flight_conditions == "flown" else None
    if conditions is not None and scenario.bending:
        conditions = _flexible_conditions(conditions, schedule.plant, plant)
    loop = Loop(case=case, n_x=len(plant.state_names), n_p=len(plant.param_names), modes=schedule.modes,
                bending=scenario.bending, config=config,
                notch_settings=settings, fixed_k0=-float(np.cos(2 * np.pi * fixed * scenario.dt)), rho=opts.rho,
                f_init=float(f_init), gimbal_limit=v.actuator.gimbal_limit, rate_limit=v.actuator.rate_limit,
                omega_a=v.actuator.natural_frequency, zeta_a=v.actuator.damping, dt=scenario.dt,
                conditions=conditions,
                placement=shape, prior=prior, crossover=crossover, offset=1.0 if opts.offset is None else opts.offset,
                bending_filter=bending_filter)
    if case == "adaptive":
        lines = shape.lines if shape is not None else None
        if lines is None:
            lines = _lines(schedule, gains, config, prior, loop.notch_shape)
        loop = dataclasses.replace(loop, lines=lines)
    return loop


def _flexible_conditions(conditions, rigid, flexible):
    """``conditions(x, p)`` of the rigid plant as a function of the flexible plant's ``x`` and ``p``.

    The flexible plant's parameters start with the rigid plant's, in the same
    order, and the flight condition does not touch the bending ones; its states
    are the rigid plant's with the bending ones among them, read by name.
    """
    n_p = len(rigid.param_names)
    x, p = ca.SX.sym("x", len(flexible.state_names)), ca.SX.sym("p", len(flexible.param_names))
    x_rigid = ca.vertcat(*(x[flexible.index(name)] for name in rigid.state_names))
    out = ca.vertcat(conditions(x_rigid, p[:n_p]), p[n_p:])
    return ca.Function("flown_conditions", [x, p], [out], ["x", "p"], ["p_flown"])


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
