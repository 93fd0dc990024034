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
file order). Times outside the span hold the end values.
"""

import numpy as np

from slosh.vehicle.environment import G0, R_E, density, wind_velocity
from slosh.vehicle.mass_properties import mass_properties, tank_slosh
from slosh.plant import Plant
from slosh.vehicle.trajectory import fly
from slosh.errors import InputError
from slosh.vehicle.definition import Vehicle, load

__all__ = ["Schedule", "SLOSH_MASS_FLOOR"]

SLOSH_MASS_FLOOR = 1e-6  # fraction of a tank's initial load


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
        If the vehicle is invalid or no plant was generated for its mode count.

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
    """

    def __init__(self, vehicle, dt=0.1):
        self.vehicle = vehicle if isinstance(vehicle, Vehicle) else load(vehicle)
        v = self.vehicle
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

        self.trajectory = fly(self.plant, along, v.pitch_program, v.wind, self.t_start, self.t_end, dt)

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

    def params(self, t):
        """Plant parameter vector(s) at time ``t``.

        Parameters
        ----------
        t : float or array_like
            Flight time, s; scalar or 1-D.

        Returns
        -------
        numpy.ndarray
            Shape ``(n_p,)`` for a scalar ``t``, ``(n_p, len(t))`` otherwise,
            rows in ``param_names`` order.
        """
        t = np.asarray(t, float)
        h = self.altitude(t)
        values = self._condition(self._structural(t), t, density(h), wind_velocity(self.vehicle.wind, h),
                                 self.mach(t), self.accel(t))
        return self._vector(values)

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
                values.update({f"m_s{i}": np.maximum(m_s, lo), f"x_s{i}": station - mp.x_cg, f"zeta_y{i}": z, f"zeta_z{i}": z})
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
