"""What the bending modes did in a flight: deflection, the gyro's pickup, the load at max q, the damping as flown.

With the normalization of :mod:`slosh.vehicle.bending` (each mode's largest
deflection along the vehicle is 1), ``|eta_j|`` is mode j's largest deflection
anywhere along the vehicle, m. The gyro station deflects by
``sum_j phi_j(x_gyro) eta_j`` and the gyro turns at ``sum_j sigma_j(x_gyro) deta_j``.
The bending moment is the mode-displacement one, ``EI(x) sum_j phi_j''(x) eta_j``
(the flown modes' share of the elastic load; the quasi-static share of the
higher modes is left out). The damping as flown is the frozen-time closed
loop's bending pole at the gain schedule's times, with the notch each case
flew there and the autopilot's bending notch (:func:`slosh.gnc.stability.bending_margins`).
"""

import numpy as np

from slosh.sim.inputs import BENDING_GRID_S, interpolate_rows, time_grid
from slosh.vehicle.bending import Beam, beam_mass

__all__ = ["MOMENT_WINDOW_S", "deflection_measures", "moment_at_max_q"]

MOMENT_WINDOW_S = 2.0
"""s: the bending moment is taken at its largest within this far either side of the time of maximum dynamic
pressure (the mode's period is a fraction of a second, so the window holds several swings)."""


def deflection_measures(schedule, flight):
    """Largest and RMS modal deflection, gyro-station deflection and gyro pickup of one flight.

    Parameters
    ----------
    schedule : slosh.vehicle.schedule.Schedule
        Of a vehicle with bending data (:meth:`~slosh.vehicle.schedule.Schedule.bending_modes`).
    flight : slosh.sim.closed_loop.Flight
        Flown with ``flight.loop.bending > 0`` modes.

    Returns
    -------
    dict
        ``eta_max_m``, ``eta_rms_m`` (lists, one per mode), ``gyro_deflection_max_m``,
        ``gyro_deflection_rms_m``, ``gyro_pickup_max_deg_s`` (largest ``|sum sigma_gyro deta|``)
        and ``rate_limited_share`` (share of the steps with the pitch actuator at its rate limit).
    """
    loop, t = flight.loop, flight.t
    ix, x = loop.plant.index, flight.part("x")
    eta, deta = x[ix("eta")], x[ix("deta")]
    grid = time_grid(t, BENDING_GRID_S) if t.size > 1 else np.array([t[0], t[0] + 1.0])
    modes = schedule.bending_modes(grid)
    shape = interpolate_rows(t, grid, modes.shape_gyro[:loop.bending])
    slope = interpolate_rows(t, grid, modes.slope_gyro[:loop.bending])
    gyro = np.sum(shape * eta, axis=0)
    pickup = np.sum(slope * deta, axis=0)
    rate = flight.part("act")[1]
    return {"eta_max_m": [float(v) for v in np.abs(eta).max(axis=1)],
            "eta_rms_m": [float(v) for v in np.sqrt(np.mean(eta**2, axis=1))],
            "gyro_deflection_max_m": float(np.abs(gyro).max()),
            "gyro_deflection_rms_m": float(np.sqrt(np.mean(gyro**2))),
            "gyro_pickup_max_deg_s": float(np.degrees(np.abs(pickup).max())),
            "rate_limited_share": float(np.mean(np.abs(rate) >= loop.rate_limit * (1 - 1e-9)))}


def moment_at_max_q(schedule, flight):
    """The largest mode-displacement bending moment along the beam near maximum dynamic pressure.

    Parameters
    ----------
    schedule : slosh.vehicle.schedule.Schedule
        Of a physical vehicle with a ``[bending]`` beam.
    flight : slosh.sim.closed_loop.Flight
        Flown with bending modes.

    Returns
    -------
    dict or None
        ``max_q_s`` (time of maximum dynamic pressure), ``moment_Nm`` (largest ``|M|``
        within :data:`MOMENT_WINDOW_S` of it) and ``station_m`` (where); None for a
        lumped vehicle (no beam) or a flight that ended before.
    """
    v = schedule.vehicle
    if v.form != "physical":
        return None
    tr = schedule.trajectory
    t_q = float(tr.t[np.argmax(tr.qbar)])
    near = np.abs(flight.t - t_q) <= MOMENT_WINDOW_S
    if not near.any():
        return None
    b = v.bending
    beam = Beam(b.station, b.EI, b.mass_per_length)
    vectors = beam.modes(beam_mass(v, beam, t_q), flight.loop.bending).vectors
    stations = beam.nodes
    per_mode = np.interp(stations, b.station, b.EI) * beam.curvature(vectors, stations)  # (n_b, nodes), N m per m
    eta = flight.part("x")[flight.loop.plant.index("eta")][:, near]
    moment = per_mode.T @ eta  # (nodes, steps)
    k = np.unravel_index(np.argmax(np.abs(moment)), moment.shape)
    return {"max_q_s": t_q, "moment_Nm": float(np.abs(moment[k])), "station_m": float(stations[k[0]])}
