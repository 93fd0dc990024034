"""What a flight's bending did (``slosh.sim.bending_response``), read from a prescribed modal motion.

The flight is written by hand: every state zero but the first mode, ``eta = A sin(2 pi f t)``, and the
pitch actuator's rate, held at its limit for the first quarter of the flight. The measures then have closed
forms: the largest and RMS modal deflection ``A`` and ``A / sqrt 2``, the gyro's deflection and pickup
``A max|phi_gyro|`` and ``A 2 pi f max|sigma_gyro|`` over the flight (from beam solves at each second,
not from the measures' own interpolated grid), the rate-limited share 1/4, and the bending moment near max q
against a second formulation, the beam's statics.
"""

import dataclasses

import numpy as np
import pytest

from slosh.gnc.autopilot import LoopConfig
from slosh.gnc.design import design
from slosh.sim import loop as loop_mod
from slosh.sim.bending_response import deflection_measures, moment_at_max_q
from slosh.sim.closed_loop import Flight
from slosh.sim.scenario import load_scenario
from slosh.vehicle.bending import Beam, beam_mass, bending_modes

A, F_HZ, T_END = 0.01, 3.0, 60.0  # m, Hz, s: 180 whole periods, max q (56.7 s) inside


@pytest.fixture(scope="module")
def flight(default_schedule):
    scenario = dataclasses.replace(load_scenario("default"), bending=1, bending_filter="lowpass")
    config = LoopConfig.from_mapping(scenario.autopilot | {"dt": scenario.dt}, scenario.source)
    loop = loop_mod.make_loop("pid", default_schedule, scenario, config,
                              design(default_schedule, config, times=[0.0, 30.0, 60.0]))
    return default_schedule, _flight(loop, A)


def _flight(loop, amplitude):
    t = np.arange(int(round(T_END / loop.dt))) * loop.dt
    states = np.zeros((sum(size for _, size in loop.state_layout), t.size))
    parts = loop.state_parts(states)  # views into states
    w = 2 * np.pi * F_HZ
    parts["x"][loop.plant.index("eta1")] = amplitude * np.sin(w * t)
    parts["x"][loop.plant.index("deta1")] = amplitude * w * np.cos(w * t)
    parts["act"][1, t < T_END / 4] = loop.rate_limit
    return Flight(case="pid", t=t, states=states, outputs=np.zeros((len(loop.OUTPUTS), t.size)),
                  slosh_frequency=np.ones((loop.modes, t.size)), loop=loop)


def test_deflection_and_pickup_of_a_prescribed_mode_motion(flight):
    schedule, fl = flight
    m = deflection_measures(schedule, fl)
    assert m["eta_max_m"][0] == pytest.approx(A, rel=1e-3)
    assert m["eta_rms_m"][0] == pytest.approx(A / np.sqrt(2), rel=1e-6)
    solved = bending_modes(schedule.vehicle, np.arange(0.0, T_END + 0.5, 1.0))
    assert m["gyro_deflection_max_m"] == pytest.approx(A * np.abs(solved.shape_gyro[0]).max(), rel=5e-3)
    pickup = np.degrees(A * 2 * np.pi * F_HZ * np.abs(solved.slope_gyro[0]).max())
    assert m["gyro_pickup_max_deg_s"] == pytest.approx(pickup, rel=5e-3)
    assert m["rate_limited_share"] == pytest.approx(0.25, abs=1e-9)


def _equilibrium_moment(schedule, t):
    """Largest section moment of mode 1 per unit modal coordinate, from statics instead of curvature: the
    free-free beam vibrating in its mode carries the inertial load ``omega^2 M phi`` (nodal forces and couples of
    the consistent mass), and the moment at a cut is that of the loads on one side of it (cuts between nodes)."""
    b = schedule.vehicle.bending
    beam = Beam(b.station, b.EI, b.mass_per_length)
    mass = beam_mass(schedule.vehicle, beam, t)
    mode = beam.modes(mass, 1)
    load = mode.omega[0] ** 2 * (mass @ mode.vectors[:, 0])
    x = beam.nodes
    cuts = 0.5 * (x[:-1] + x[1:])
    moment = [np.sum(load[0::2][x < c] * (c - x[x < c])) + np.sum(load[1::2][x < c]) for c in cuts]
    return np.abs(moment).max()


def test_bending_moment_at_max_q_against_the_beams_equilibrium(flight):
    """The mode-displacement moment EI phi'' A against the statics of the inertial load (0.3 % apart on the
    default mesh), linear in the motion, and inside the beam: its free ends carry none."""
    schedule, fl = flight
    one = moment_at_max_q(schedule, fl)
    t_q = float(schedule.trajectory.t[np.argmax(schedule.trajectory.qbar)])
    assert one["max_q_s"] == pytest.approx(t_q)
    assert one["moment_Nm"] == pytest.approx(A * _equilibrium_moment(schedule, t_q), rel=0.01)
    two = moment_at_max_q(schedule, _flight(fl.loop, 2 * A))
    assert two["moment_Nm"] == pytest.approx(2 * one["moment_Nm"], rel=1e-12)
    stations = schedule.vehicle.bending.station
    assert stations[0] < one["station_m"] < stations[-1]
