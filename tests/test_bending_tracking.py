"""The tracking bending filter: the notch moved onto the flown mode by a scale learnt in flight.

A synthetic reference error against the closed form of the notch's sections, then the default vehicle with a
structure 10 % stiffer than its model (the case the schedule alone loses), against the designed schedule flown
on the same plant (the case without tracking) and against the frozen-time analysis of the loop as flown.
"""

import dataclasses

import numpy as np
import pytest
from conftest import shared_schedule
from scipy import signal

from slosh.gnc.autopilot import LoopConfig
from slosh.gnc.bending_filter import TRACK_SPAN, BendingFilter
from slosh.gnc.design import design
from slosh.gnc.linear import linearize
from slosh.gnc.stability import bending_margins
from slosh.sim.closed_loop import CHUNK, BendingTracking, run_cases
from slosh.sim.inputs import flown_schedule
from slosh.sim.loop import Loop
from slosh.sim.scenario import loads_scenario

DT = 0.01
FILTER = BendingFilter(t=np.array([0.0, 60.0]), frequency=np.array([3.0, 4.0]), rho=np.array([0.85, 0.9]),
                       lowpass=True, dt=DT, tracking=True)


def _track(scale, amplitude, seconds=40.0, seed=1):
    """Chunk by chunk over a unit white noise plus a line at ``scale`` times the designed frequency."""
    t = np.arange(0.0, seconds, DT)
    f = FILTER.at(t)[0]
    r = (np.random.default_rng(seed).normal(0.0, 1.0, t.size)
         + amplitude * np.sin(2 * np.pi * np.cumsum(scale * f) * DT))
    outputs = np.zeros((1, t.size, len(Loop.OUTPUTS)))
    outputs[0, :, Loop.OUTPUTS.index("r")] = r
    tracking = BendingTracking(FILTER.tracker(t, 1), FILTER, np.arange(5), t)
    args = []
    for k in range(0, t.size, CHUNK):
        arg = np.zeros((1, min(CHUNK, t.size - k), 5))
        tracking.apply(k, outputs, arg)
        args.append(arg[0])
    return t, tracking, np.concatenate(args)


def test_a_strong_line_moves_the_notch_and_its_sections_are_the_closed_form():
    """A line at 1.1 times the schedule standing far above the floor: the scale is learnt within 0.2 % once the
    10 s window has filled and three updates have confirmed it, and every step's sections are the unit-gain
    notch at 1.1 f(t), ``(1 + rho)/2 (1, -2 cos w dt, 1)`` over ``(1, -(1 + rho) cos w dt, rho)``, written here."""
    t, tracking, rows = _track(1.1, 0.5)
    scale = np.array(tracking.scales)[:, 0]
    moved = np.flatnonzero(scale != 1.0)
    assert moved.size and moved[0] * CHUNK * DT <= 13.0
    assert scale[-1] == pytest.approx(1.1, rel=2e-3)
    per_step = np.repeat(scale, CHUNK)[:t.size]
    c = np.cos(2 * np.pi * per_step * FILTER.at(t)[0] * DT)
    rho = FILTER.at(t)[1]
    expected = np.stack([(1 + rho) / 2, -(1 + rho) * c, (1 + rho) / 2, -(1 + rho) * c, rho], axis=1)
    np.testing.assert_allclose(rows, expected, rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(tracking.notch(t.size)[0], per_step * FILTER.at(t)[0], rtol=1e-15)


@pytest.mark.parametrize("scale, amplitude, why", [
    (1.1, 0.0, "noise alone"),
    (1.1, 0.3, "a line 10-30 times the floor: the slosh estimator's threshold would take it"),
    (1.0 - TRACK_SPAN - 0.05, 1.0, "a strong line outside the span, where slosh harmonics lie"),
])
def test_what_does_not_move_the_notch(scale, amplitude, why):
    _, tracking, _ = _track(scale, amplitude)
    assert np.all(np.array(tracking.scales) == 1.0), why
    if amplitude == 0.3:  # the same line does pass the slosh estimator's acquisition ratio
        t = np.arange(0.0, 40.0, DT)
        r = (np.random.default_rng(1).normal(0.0, 1.0, t.size)
             + amplitude * np.sin(2 * np.pi * np.cumsum(scale * FILTER.at(t)[0]) * DT))
        estimator = dataclasses.replace(FILTER.tracker(t, 1), acquire_ratio=10.0)
        for k in range(CHUNK, t.size, CHUNK):
            estimator.update(k, r[None, :k])
        assert estimator.scale[0] == pytest.approx(1.1, rel=5e-3)


STIFF = 1.1
T_END = 45.0


@pytest.fixture(scope="module")
def stiff():
    """The default vehicle's structure 10 % stiffer than its file, the PID case flown 45 s with the tracking and
    with the designed (scheduled only) bending notch."""
    schedule = shared_schedule("default")
    flights, scenarios = {}, {}
    for kind in ("tracking", "designed"):
        scenario = loads_scenario(f'vehicle = "default"\n[simulation]\nbending = 1\nbending_filter = "{kind}"\n'
                                  f"[truth]\nbending_frequency = {STIFF}\n", "s.toml", "s")
        config = LoopConfig.from_mapping(scenario.autopilot | {"dt": scenario.dt}, scenario.source)
        gains = design(schedule, config, times=np.arange(0.0, T_END + 1, 5.0))
        flights[kind] = run_cases(schedule, scenario, ("pid",), gains, config, t_end=T_END)["pid"]
        scenarios[kind] = scenario
    return schedule, scenarios, config, gains, flights


def _mode_band(flight, f_mode):
    eta = flight.part("x")[flight.loop.plant.index("eta1")]
    sos = signal.butter(4, [0.7 * f_mode, 1.4 * f_mode], "bandpass", fs=1 / DT, output="sos")
    return np.abs(signal.hilbert(signal.sosfiltfilt(sos, eta)))


def test_a_structure_stiffer_than_its_model_is_followed_and_held(stiff):
    """Judged against the true plant: the flown notch within 1 % of the flown structure's first bending pole
    (``linearize`` of the perturbed schedule) once it has moved, within 35 s; the mode's oscillation 38-45 s
    more than three times smaller (4.4 measured) than under the designed schedule on the same plant; and the
    frozen-time analysis of the loop as flown at 40 s: the designed notch leaves the mode above 0 dB and
    unstable, the tracked one gives at least the design's 6 dB and its 0.005 damping."""
    schedule, scenarios, config, gains, flights = stiff
    flown = flown_schedule(schedule, scenarios["tracking"].truth)
    times = np.array([35.0, 38.0, 41.0, 44.0])
    true_hz = np.atleast_2d(linearize(flown, times, bending=1).bending_frequency)[:, 0]
    notch = np.interp(times, flights["tracking"].t, flights["tracking"].bending_notch)
    np.testing.assert_allclose(notch, true_hz, rtol=0.01)
    designed = np.interp(times, flights["designed"].t, flights["designed"].bending_notch)
    assert np.all(np.abs(designed / true_hz - 1) > 0.07)  # the case without tracking: the model's mode
    late = flights["tracking"].t >= 38.0
    band = {kind: _mode_band(f, true_hz[0])[late].max() for kind, f in flights.items()}
    assert band["designed"] > 3 * band["tracking"]
    flt = flights["tracking"].loop.bending_filter
    rho = flt.at([40.0])[1]
    for kind, f in flights.items():
        f_notch = np.interp([40.0], f.t, f.bending_notch)
        imu = BendingFilter(t=np.array([40.0]), frequency=f_notch, rho=rho, lowpass=flt.lowpass, dt=DT).sections([40.0])
        m = bending_margins(flown, gains, 1, config, [40.0], rate=None if flt.lowpass else np.zeros((1, 0, 5)), imu=imu)
        if kind == "designed":
            assert m.margin_db[0, 0] < 0 and m.damping[0, 0] < 0
        else:
            assert m.margin_db[0, 0] >= 6.0 and m.damping[0, 0] >= 0.005


@pytest.mark.parametrize("vehicle", ["default", "slender_flex"])
def test_the_model_s_own_structure_never_moves_the_notch(vehicle):
    """No false lock: on the nominal plant of the default and the slender test vehicle (not tuned on), 60 s of the
    adaptive case leave the tracking notch on the designed schedule at every step."""
    from pathlib import Path

    name = vehicle if vehicle == "default" else str(Path(__file__).parent / "vehicles" / f"{vehicle}.toml")
    scenario = loads_scenario(f'vehicle = "{name}"\n[simulation]\nbending = 1\n', "s.toml", "s")
    assert scenario.bending_filter == "tracking"  # the default
    schedule = shared_schedule(name)
    config = LoopConfig.from_mapping(scenario.autopilot | {"dt": scenario.dt}, scenario.source)
    gains = design(schedule, config, times=np.arange(0.0, 61.0, 10.0))
    flight = run_cases(schedule, scenario, ("adaptive",), gains, config, t_end=60.0)["adaptive"]
    np.testing.assert_array_equal(flight.bending_notch, flight.loop.bending_filter.at(flight.t)[0])


def test_compiled_and_numpy_paths_fly_the_tracked_notch_alike():
    """A tracking whose estimate already stands at 1.1: both paths set the same sections chunk by chunk (a
    2.5 s flight crosses two chunk boundaries) and fly the same states, to 1e-9 of each state's range; and the
    notch they flew is not the designed one, so the comparison covers the tracked sections."""
    from slosh.sim import closed_loop as cl
    from slosh.sim import inputs as inputs_mod
    from slosh.sim import loop as loop_mod

    schedule = shared_schedule("default")
    scenario = loads_scenario('vehicle = "default"\n[simulation]\nbending = 1\n', "s.toml", "s")
    config = LoopConfig.from_mapping(scenario.autopilot | {"dt": scenario.dt}, scenario.source)
    gains = design(schedule, config, times=[0.0, 5.0])
    loop = loop_mod.make_loop("pid", schedule, scenario, config, gains)
    fi = inputs_mod.case_inputs(inputs_mod.flight_inputs(schedule, scenario, loop, gains, 2.5), loop)
    x0 = inputs_mod.initial_state(loop, schedule, scenario)

    def tracking():
        track = cl.bending_tracking([loop], fi.t)
        track.estimator.scale[:] = 1.1
        return track

    np_states, _ = cl.numpy_flight(loop, loop.plant, x0, fi.inputs, tracking=tracking())
    track = tracking()
    c_states, _ = cl.fly_chunks(cl.compiled_flight(loop, loop.plant), x0[None], fi.inputs.T[None], tracking=track)
    scale = np.abs(np_states).max(axis=1, keepdims=True) + 1e-300
    assert np.max(np.abs(c_states[0].T - np_states) / scale) <= 1e-9
    np.testing.assert_allclose(track.notch(fi.t.size)[0], 1.1 * loop.bending_filter.at(fi.t)[0], rtol=1e-15)
    plain, _ = cl.fly_chunks(cl.compiled_flight(loop, loop.plant), x0[None], fi.inputs.T[None])
    assert np.max(np.abs(plain[0].T - np_states) / scale) > 1e-6


def test_a_softer_structure_is_followed_to_its_pole_not_to_the_line_the_offset_notch_made():
    """The structure 0.9 times its model: with the notch 10 % above the mode the loop pulls the mode's line
    about 2 % below its pole, and once the notch sits on that line the mode no longer shows. The tracking
    moves the notch to the pole whose line rings there (``BendingFilter.lines``): within 1 % of the flown
    plant's pole after the move; without the lines (the case without the correction) the same flight leaves
    it 1.5-3 % below, where the frozen-time analysis gives less of the design's 6 dB gain margin."""
    from slosh.sim import closed_loop as cl
    from slosh.sim import inputs as inputs_mod
    from slosh.sim import loop as loop_mod

    schedule = shared_schedule("default")
    scenario = loads_scenario('vehicle = "default"\n[simulation]\nbending = 1\n[truth]\nbending_frequency = 0.9\n',
                              "s.toml", "s")
    config = LoopConfig.from_mapping(scenario.autopilot | {"dt": scenario.dt}, scenario.source)
    gains = design(schedule, config, times=np.arange(0.0, 61.0, 5.0))
    tracked = loop_mod.scenario_bending_filter(schedule, scenario, config, gains)
    assert tracked.tracking and tracked.lines is not None
    flown = flown_schedule(schedule, scenario.truth)
    t_check = np.array([52.0, 56.0, 60.0])
    true_hz = np.atleast_2d(linearize(flown, t_check, bending=1).bending_frequency)[:, 0]
    error, margin = {}, {}
    for kind, flt in (("lines", tracked), ("none", dataclasses.replace(tracked, lines=None))):
        loop = loop_mod.make_loop("pid", schedule, scenario, config, gains, bending_filter=flt)
        fi = inputs_mod.case_inputs(inputs_mod.flight_inputs(schedule, scenario, loop, gains, 60.5), loop)
        track = cl.bending_tracking([loop], fi.t)
        cl.fly_chunks(cl.compiled_flight(loop, loop.plant), inputs_mod.initial_state(loop, schedule, scenario)[None],
                      fi.inputs.T[None], tracking=track)
        notch = np.interp(t_check, fi.t, track.notch(fi.t.size)[0])
        error[kind] = notch / true_hz - 1
        imu = BendingFilter(t=t_check, frequency=notch, rho=flt.at(t_check)[1], lowpass=flt.lowpass, dt=DT)
        margin[kind] = bending_margins(flown, gains, 1, config, t_check, rate=None if flt.lowpass else
                                       np.zeros((t_check.size, 0, 5)), imu=imu.sections(t_check)).margin_db[:, 0]
    assert np.all(np.abs(error["lines"]) <= 0.01), error
    assert np.all((error["none"] < -0.015) & (error["none"] > -0.03))
    assert np.all(margin["lines"] >= 6.0) and np.all(margin["none"] < 6.0)
