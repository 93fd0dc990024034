"""Plant parameters of a vehicle against flight time.

``Schedule(vehicle)`` flies the nominal trajectory (:mod:`slosh.vehicle.trajectory`)
once and then evaluates every plant parameter at any time:

- mass properties: physical vehicles from :mod:`slosh.vehicle.mass_properties`, lumped
  ones by linear interpolation of their tables;
- slosh frequencies of a physical vehicle from SP-106 (:mod:`slosh.vehicle.sp106`) with
  the nominal axial specific force ``a(t)``. The trajectory does not need them
  (the slosh is locked while it is flown), so there is no circularity: first
  the trajectory, then ``a(t)``, then the frequencies. ``omega_y = omega_z``
  and ``zeta_y = zeta_z`` (axisymmetric tanks);
- flight condition at the nominal altitude and Mach number: ``rho`` (US
  Standard Atmosphere 1976), ``wind_*`` (the vehicle's wind profile and gust
  at the nominal altitude), ``C_A``, ``C_N_alpha``, ``x_cp`` from the Mach
  tables; a lumped vehicle has no aerodynamics (``S_ref = 0``).

Stations ``x_g``, ``x_cp``, ``x_s<i>`` are relative to O, the rigid-part CG at
that time (frozen-time treatment, see :mod:`slosh.vehicle.mass_properties`). Modes are
numbered tanks in file order, then modes within a tank, lowest first (lumped:
file order). :meth:`Schedule.params` refuses times outside the span (as
:func:`slosh.gnc.linear.linearize` does); the trajectory's own quantities
(altitude, speed, ...) hold the end values there.
"""

import copy

import casadi as ca
import numpy as np

from slosh.errors import InputError, bounded_integer, front_door, real_times
from slosh.plant import Plant
from slosh.vehicle.bending import bending_modes
from slosh.vehicle.definition import Vehicle, load
from slosh.vehicle.environment import G0, R_E, air, density, wind_velocity
from slosh.vehicle.mass_properties import mass_properties, tank_slosh
from slosh.vehicle.perturbation import PER_BENDING_MODE, base_name, disperse_params
from slosh.vehicle.trajectory import fly

__all__ = ["Schedule", "SLOSH_MASS_FLOOR", "FLOWN_CONDITION_PARAMS"]

SLOSH_MASS_FLOOR = 1e-6  # fraction of a tank's initial load
FLOWN_CONDITION_PARAMS = ("rho", "wind_x", "wind_y", "wind_z", "C_A", "C_N_alpha", "x_cp")
_ATMOSPHERE_STEP = 25.0  # m: table step of the flown-state atmosphere (log-linear density: 1e-6 relative)


def _lookup(name, grid, values):
    """Linear interpolation on SX, held beyond the ends (as ``numpy.interp``)."""
    grid, values = np.asarray(grid, float), np.asarray(values, float)
    if grid.size == 1:
        return lambda z: ca.DM(values[0])
    table = ca.interpolant(name, "linear", [grid], values)
    return lambda z: table(ca.fmin(ca.fmax(z, grid[0]), grid[-1]))


class Schedule:
    """Plant parameters and nominal trajectory of a vehicle against time.

    Parameters
    ----------
    vehicle : slosh.vehicle.definition.Vehicle or str or os.PathLike
        A loaded vehicle, or a name or path for :func:`slosh.vehicle.definition.load`.
    dt : float
        Trajectory integration step, s.

    Raises
    ------
    slosh.errors.InputError
        If the vehicle is invalid, no plant was generated for its mode count, or
        its nominal flight is not finite (it diverges).

    Attributes
    ----------
    vehicle : slosh.vehicle.definition.Vehicle
    modes : int
        Total number of slosh modes.
    mode_labels : tuple of str
        ``"<tank> mode <k>"`` per mode, in parameter order.
    param_names : tuple of str
        Equal to ``Plant(modes).param_names``.
    t_start, t_end : float
        Time span, s: lift-off to burnout, or the lumped table's span.
    plant : slosh.plant.Plant
        The plant the trajectory was flown with.
    trajectory : slosh.vehicle.trajectory.Trajectory
    perturbations : tuple of dict
        What :meth:`params` applies to the vehicle's parameters, in order
        (:meth:`perturbed`); empty for the vehicle itself.
    """

    perturbations = ()

    def __init__(self, vehicle, dt=0.1):
        self.vehicle = vehicle if isinstance(vehicle, Vehicle) else load(vehicle)
        v = self.vehicle
        self._bending = {}  # the beam's modes per set of times; shared by perturbed copies (the same structure)
        if v.form == "physical":
            self.modes = sum(tank.modes for tank in v.tanks)
            self.t_start, self.t_end = 0.0, v.burn_time
        else:
            self.modes = len(v.lumped.modes)
            self.t_start, self.t_end = float(v.lumped.time[0]), float(v.lumped.time[-1])
        try:
            self.plant = Plant(self.modes)
        except ValueError as error:  # valid file, but no plant generated for its mode count
            raise InputError(v.source, "modes", self.modes, str(error)) from None
        self.param_names = self.plant.param_names
        if v.form == "physical":
            self.mode_labels = tuple(f"{tank.name} mode {k}" for tank in v.tanks for k in range(1, tank.modes + 1))
        else:
            self.mode_labels = tuple(f"mode {k}" for k in range(1, self.modes + 1))
        # Mass properties do not depend on the flight condition: tabulate them once.
        grid = np.linspace(self.t_start, self.t_end, int(np.ceil((self.t_end - self.t_start) / dt)) + 1)
        structural = self._structural(grid)
        keys = tuple(structural)
        table = np.array([np.broadcast_to(structural[key], grid.shape) for key in keys])

        def along(t, h, rho, wind, mach):
            i = min(np.searchsorted(grid, t, side="right") - 1, len(grid) - 2)
            w = (t - grid[i]) / (grid[i + 1] - grid[i])
            values = dict(zip(keys, (1 - w) * table[:, i] + w * table[:, i + 1]))
            return self._vector(self._condition(values, t, rho, wind, mach, None))

        with np.errstate(over="ignore", invalid="ignore"):  # a diverging flight is reported below, in one line
            self.trajectory = fly(self.plant, along, v.pitch_program, v.wind, self.t_start, self.t_end, dt)
        tr = self.trajectory
        finite = np.isfinite(tr.altitude) & np.isfinite(tr.speed) & np.isfinite(tr.accel)
        if not finite.all():
            raise InputError(v.source, "nominal flight", f"not finite at t = {tr.t[np.argmin(finite)]:g} s",
                             "check the thrust, the aerodynamics and the pitch program")

    def _along(self, name, t):
        return np.interp(t, self.trajectory.t, getattr(self.trajectory, name))

    def altitude(self, t):
        """Nominal altitude, m.

        Parameters
        ----------
        t : float or array_like
            Flight time, s; outside the span the end value is held.

        Returns
        -------
        float or numpy.ndarray, shape of ``t``
            ``h = -z_I``, m.
        """
        return self._along("altitude", t)

    def speed(self, t):
        """Nominal inertial speed, m/s.

        Parameters
        ----------
        t : float or array_like
            Flight time, s; outside the span the end value is held.

        Returns
        -------
        float or numpy.ndarray, shape of ``t``
            ``|v_B|``, m/s.
        """
        return self._along("speed", t)

    def air_velocity(self, t):
        """Nominal air-relative velocity in body axes, ``v_B - C(q)^T wind_I`` in the pitch plane.

        Parameters
        ----------
        t : float or array_like, shape ``(N,)``
            Flight time, s.

        Returns
        -------
        u_a, w_a : numpy.ndarray
            Axial and normal components, m/s, each of the shape of ``t``.
        """
        t = np.asarray(t, float)
        theta = self.theta(t)
        x = np.zeros((len(self.plant.state_names),) + t.shape)
        x[self.plant.index("q_w")], x[self.plant.index("q_y")] = np.cos(theta / 2), np.sin(theta / 2)
        wind = np.asarray(wind_velocity(self.vehicle.wind, self.altitude(t)), float)
        wind_body = np.einsum("ji...,j...->i...", self.plant.dcm(x), wind)
        u, w = self.body_velocity(t)
        return u - wind_body[0], w - wind_body[2]

    def axial_air_speed(self, t):
        """Nominal air-relative axial speed ``u_a``, m/s: the ``u0`` of the pitch linearization.

        Parameters
        ----------
        t : float or array_like, shape ``(N,)``
            Flight time, s.

        Returns
        -------
        numpy.ndarray
            Shape of ``t``.
        """
        return self.air_velocity(t)[0]

    def mach(self, t):
        """Nominal Mach number.

        Parameters
        ----------
        t : float or array_like
            Flight time, s; outside the span the end value is held.

        Returns
        -------
        float or numpy.ndarray, shape of ``t``
            Air-relative Mach number.
        """
        return self._along("mach", t)

    def qbar(self, t):
        """Nominal dynamic pressure, Pa.

        Parameters
        ----------
        t : float or array_like
            Flight time, s; outside the span the end value is held.

        Returns
        -------
        float or numpy.ndarray, shape of ``t``
            Air-relative dynamic pressure, Pa.
        """
        return self._along("qbar", t)

    def accel(self, t):
        """Nominal axial specific force, m/s^2.

        Parameters
        ----------
        t : float or array_like
            Flight time, s; outside the span the end value is held.

        Returns
        -------
        float or numpy.ndarray, shape of ``t``
            ``(T - axial aerodynamic force) / total mass``, m/s^2.
        """
        return self._along("accel", t)

    def theta(self, t):
        """Commanded pitch angle, rad.

        Parameters
        ----------
        t : float or array_like
            Flight time, s; outside the span the end value is held.

        Returns
        -------
        float or numpy.ndarray, shape of ``t``
            Pitch angle ``theta`` of the program, rad.
        """
        return self._along("theta", t)

    def pitch_rate(self, t):
        """Rate of the commanded pitch angle, rad/s (finite differences of the trajectory).

        Parameters
        ----------
        t : float or array_like
            Flight time, s; outside the span the end value is held.

        Returns
        -------
        float or numpy.ndarray, shape of ``t``
            ``dtheta/dt``, rad/s.
        """
        return np.interp(t, self.trajectory.t, np.gradient(self.trajectory.theta, self.trajectory.t))

    def body_velocity(self, t):
        """Nominal body velocity components ``(u, w)``, m/s.

        Parameters
        ----------
        t : float or array_like
            Flight time, s; outside the span the end value is held.

        Returns
        -------
        u, w : float or numpy.ndarray, shape of ``t``
            Velocity of O along ``x_B`` and ``z_B``, m/s.
        """
        return self._along("u", t), self._along("w", t)

    @front_door
    def params(self, t):
        """Plant parameter vector(s) at time ``t``.

        Parameters
        ----------
        t : float or array_like
            Flight time, s; scalar or 1-D, finite, inside the span
            ``t_start .. t_end`` (as :func:`slosh.gnc.linear.linearize` requires).

        Returns
        -------
        numpy.ndarray
            Shape ``(n_p,)`` for a scalar ``t``, ``(n_p, len(t))`` otherwise,
            rows in ``param_names`` order.

        Raises
        ------
        slosh.errors.InputError
            If ``t`` is not that (a flight's last step may pass ``t_end`` by a
            rounding error: 1e-9 of the span is allowed).
        """
        slack = 1e-9 * max(1.0, self.t_end - self.t_start)
        t = real_times("Schedule.params", "t", t, self.t_start - slack, self.t_end + slack)
        h = self.altitude(t)
        values = self._condition(self._structural(t), t, density(h), wind_velocity(self.vehicle.wind, h),
                                 self.mach(t), self.accel(t))
        p = self._vector(values)
        for change in self.perturbations:
            p = disperse_params(p.reshape(len(self.param_names), -1), self.param_names, change,
                                self.vehicle.wind, np.atleast_1d(h), np.atleast_1d(self.accel(t))).reshape(p.shape)
        return p

    def perturbed(self, *changes):
        """The same nominal flight with a plant that differs from the vehicle's.

        The trajectory, flight condition and everything but :meth:`params` are
        the vehicle's: a model error or a dispersion changes the plant the
        autopilot flies, not the guidance's nominal flight.

        Parameters
        ----------
        *changes : dict
            ``{name: value}`` in the vocabulary of :mod:`slosh.vehicle.perturbation`
            (a scenario's ``[truth]``, a run's dispersions), applied in order
            through its physics; empty ones are ignored.

        Returns
        -------
        Schedule
            A shallow copy whose :meth:`params` applies ``changes`` after this
            schedule's own.
        """
        other = copy.copy(self)
        other.perturbations = self.perturbations + tuple(dict(c) for c in changes if c)
        return other

    @front_door
    def flexible_params(self, t, bending):
        """Parameter vector(s) of the flexible plant ``Plant(modes, bending)`` at time ``t``.

        The rigid parameters of :meth:`params`, then the bending modes of
        :func:`slosh.vehicle.bending.bending_modes` at ``t`` (the beam solved at
        each time, or the lumped tables). The engine's static moment and inertia
        about the gimbal, ``S_e`` and ``J_e``, are zero: no vehicle file gives
        them yet, so its engine has no tail-wags-dog reaction.

        Parameters
        ----------
        t : float or array_like
            Flight time, s, as for :meth:`params`.
        bending : int
            Bending modes, ``1 .. vehicle.elastic_modes``.

        Returns
        -------
        numpy.ndarray
            Shape ``(n_p,)`` for a scalar ``t``, ``(n_p, len(t))`` otherwise, rows in
            ``Plant(modes, bending).param_names`` order.

        Raises
        ------
        slosh.errors.InputError
            If ``t`` is not as :meth:`params` wants, or ``bending`` is not an integer in that range
            (a rigid vehicle has none).
        """
        v = self.vehicle
        if not v.elastic_modes:
            raise InputError(v.source, "bending", bending, "the vehicle has no bending data: it flies rigid")
        bending = bounded_integer(v.source, "bending", bending, 1, v.elastic_modes)
        p = self.params(t)
        modes = self.bending_modes(t)
        at = (lambda a: a[0]) if p.ndim == 1 else (lambda a: a)  # one time, or a row per time
        values = dict(zip(self.param_names, p), S_e=np.zeros_like(p[0]), J_e=np.zeros_like(p[0]))
        for j in range(1, bending + 1):
            b = j - 1
            values.update({f"M_b{j}": at(modes.modal_mass[b]), f"omega_b{j}": at(modes.omega[b]),
                           f"zeta_b{j}": at(modes.zeta[b]), f"phi_g{j}": at(modes.shape_gimbal[b]),
                           f"sigma_g{j}": at(modes.slope_gimbal[b]), f"sigma_gyro{j}": at(modes.slope_gyro[b])})
            values.update({f"phi_s{i}_b{j}": at(modes.shape_slosh[b, i - 1]) for i in range(1, self.modes + 1)})
        plant = Plant(self.modes, bending)
        out = plant.params(**values)
        # the perturbations' bending scales (params applied the rest to the rigid rows)
        for change in self.perturbations:
            scales = {k: v for k, v in change.items() if base_name(k) in PER_BENDING_MODE}
            if scales:
                out = disperse_params(out.reshape(len(plant.param_names), -1), plant.param_names,
                                      scales).reshape(out.shape)
        return out

    def bending_modes(self, t):
        """The vehicle's elastic modes at the times ``t``, solved once per set of times.

        :func:`slosh.vehicle.bending.bending_modes` of the vehicle; a perturbed
        copy (:meth:`perturbed`) shares them, since a perturbation changes the
        plant's rigid and slosh rows, not the structure. The arrays are shared:
        never modify them.

        Parameters
        ----------
        t : float or array_like, shape ``(n_t,)``
            Flight time, s.

        Returns
        -------
        slosh.vehicle.bending.BendingModes

        Raises
        ------
        ValueError
            If the vehicle flies rigid.
        """
        t = np.atleast_1d(np.asarray(t, float))
        key = t.tobytes()
        if key not in self._bending:
            self._bending[key] = bending_modes(self.vehicle, t)
        return self._bending[key]

    def flown_conditions(self):
        """The flight condition read from the flown state instead of the nominal trajectory.

        Altitude ``h = -z_I`` gives the density and speed of sound (US Standard
        Atmosphere 1976, the tables of :mod:`slosh.vehicle.environment`) and the
        wind; the air-relative speed ``|C(q) v_B - wind_I|`` over the speed of
        sound gives the Mach number, and with it ``C_A``, ``C_N_alpha`` and the
        centre of pressure (its station relative to O, ``x_cp - (x_gimbal - x_g)``).
        Mass properties, thrust and the SP-106 frequencies stay those of the
        schedule at that time. The wind is tabulated at its profile's
        breakpoints and every 1/200 of the gust's length.

        Returns
        -------
        casadi.Function
            ``flown_conditions(x, p) -> p_flown``: ``x`` of shape ``(n_x,)``, ``p`` of
            shape ``(n_p,)``, the same ``p`` with the rows of
            :data:`FLOWN_CONDITION_PARAMS` replaced (for a lumped vehicle only
            ``rho`` and the wind; it has no aerodynamics).
        """
        plant, v = self.plant, self.vehicle
        x, p = ca.SX.sym("x", len(plant.state_names)), ca.SX.sym("p", len(plant.param_names))
        h = -x[plant.index("z_I")]
        grid = np.arange(-5000.0, 81020.0 + _ATMOSPHERE_STEP, _ATMOSPHERE_STEP)
        rho_grid, sound_grid = air(grid)
        rho = ca.exp(_lookup("log_density", grid, np.log(rho_grid))(h))
        sound = _lookup("speed_of_sound", grid, sound_grid)(h)
        if v.wind is None:
            wind = ca.DM.zeros(3)
        else:
            heights = [v.wind.altitude]
            if v.wind.gust is not None:
                g = v.wind.gust
                heights.append(np.linspace(g.start, g.start + g.length, 201))
            heights = np.unique(np.concatenate(heights))
            table = wind_velocity(v.wind, heights)
            wind = ca.vertcat(_lookup("wind_x", heights, table[0])(h), _lookup("wind_y", heights, table[1])(h), 0)
        out = ca.SX(p)
        out[plant.index("rho")] = rho
        for k, name in enumerate(("wind_x", "wind_y", "wind_z")):
            out[plant.index(name)] = wind[k]
        if v.form == "physical":
            v_air = ca.mtimes(plant.casadi_attitude(x), x[plant.index("velocity")]) - wind
            mach = ca.sqrt(ca.dot(v_air, v_air) + 1e-12) / sound  # smooth at rest, as the plant's air speed
            a = v.aero
            out[plant.index("C_A")] = _lookup("C_A", a.mach, a.C_A)(mach)
            out[plant.index("C_N_alpha")] = _lookup("C_N_alpha", a.mach, a.C_N_alpha)(mach)
            x_cg = v.engine.gimbal_station - p[plant.index("x_g")]
            out[plant.index("x_cp")] = _lookup("x_cp", a.mach, a.x_cp)(mach) - x_cg
        return ca.Function("flown_conditions", [x, p], [out], ["x", "p"], ["p_flown"])

    def _vector(self, values):
        shape = np.broadcast_shapes(*(np.shape(value) for value in values.values()))
        return np.array([np.broadcast_to(values[name], shape) for name in self.param_names], float)

    def _structural(self, t):
        """Parameters that depend on time only, plus the station ``_x_cg`` of O."""
        v = self.vehicle
        values = {"g0": G0, "R_e": R_E}
        if v.form == "physical":
            mp = mass_properties(v, t)
            values.update(m=mp.m, I_xx=mp.I_xx, I_yy=mp.I_yy, I_zz=mp.I_zz, T=v.engine.thrust,
                          x_g=v.engine.gimbal_station - mp.x_cg, S_ref=v.aero.S_ref, _x_cg=mp.x_cg)
            zeta = [tank.damping for tank in v.tanks for _ in range(tank.modes)]
            # an empty tank has m_s = 0, which makes the plant's mass matrix singular at
            # burnout: keep a floor of 1e-6 of the tank's load, far below any physical effect
            floor = [SLOSH_MASS_FLOOR * tank.mass for tank in v.tanks for _ in range(tank.modes)]
            for i, (m_s, station, z, lo) in enumerate(zip(mp.slosh_mass, mp.slosh_station, zeta, floor), start=1):
                values.update({f"m_s{i}": np.maximum(m_s, lo), f"x_s{i}": station - mp.x_cg,
                               f"zeta_y{i}": z, f"zeta_z{i}": z})
            return values
        tab = v.lumped
        for key in ("m", "I_xx", "I_yy", "I_zz", "T", "x_g"):
            values[key] = np.interp(t, tab.time, getattr(tab, key))
        values.update(S_ref=0.0, C_A=0.0, C_N_alpha=0.0, x_cp=0.0)
        for i, mode in enumerate(tab.modes, start=1):
            omega, zeta = np.interp(t, tab.time, mode.omega), np.interp(t, tab.time, mode.zeta)
            values.update({f"m_s{i}": np.interp(t, tab.time, mode.m_s), f"x_s{i}": np.interp(t, tab.time, mode.x_s),
                           f"omega_y{i}": omega, f"omega_z{i}": omega, f"zeta_y{i}": zeta, f"zeta_z{i}": zeta})
        return values

    def _condition(self, values, t, rho, wind, mach, accel):
        """Add the flight-condition parameters and the SP-106 frequencies to ``values``.

        ``accel = None`` (locked slosh) sets the frequencies of a physical
        vehicle to 1 rad/s: they do not enter the locked dynamics.
        """
        v = self.vehicle
        values = dict(values, rho=rho, wind_x=wind[0], wind_y=wind[1], wind_z=wind[2])
        x_cg = values.pop("_x_cg", None)
        if v.form == "physical":
            values["C_A"] = np.interp(mach, v.aero.mach, v.aero.C_A)
            values["C_N_alpha"] = np.interp(mach, v.aero.mach, v.aero.C_N_alpha)
            values["x_cp"] = np.interp(mach, v.aero.mach, v.aero.x_cp) - x_cg
            if accel is None:
                omega = np.ones(self.modes)
            else:
                omega = np.concatenate([a.omega for a in tank_slosh(v, t, accel)])
            for i, w in enumerate(omega, start=1):
                values[f"omega_y{i}"] = values[f"omega_z{i}"] = w
        return values
