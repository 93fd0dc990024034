"""Per-step inputs of a flight and the chunk runner: the reference model's grid, shared cases, batches."""

import numpy as np
import pytest

from slosh.gnc.autopilot import LoopConfig
from slosh.gnc.design import design
from slosh.sim import closed_loop as cl
from slosh.sim import inputs as inputs_mod
from slosh.sim import loop as loop_mod
from slosh.sim.scenario import load_scenario


def _setup(name, schedule):
    scenario = load_scenario(name)
    config = LoopConfig.from_mapping(scenario.autopilot | {"dt": scenario.dt}, scenario.source)
    gains = design(schedule, config)
    return scenario, schedule, config, gains, loop_mod.make_loop("adaptive", schedule, scenario, config, gains)


@pytest.fixture(scope="module")
def setup(textbook_schedule):
    return _setup("textbook", textbook_schedule)


@pytest.fixture(scope="module")
def default(default_schedule):
    return _setup("default", default_schedule)


def exact_reference_rows(schedule, t, loop):
    phi, gamma = inputs_mod.reference_matrices(schedule, t, loop)
    return np.hstack([phi.reshape(t.size, 25), gamma.reshape(t.size, 10)]).T


def test_reference_grid_against_exact_expm_at_every_step(default):
    scenario, schedule, _, _, loop = default
    t = np.arange(int(round(schedule.t_end / scenario.dt))) * scenario.dt
    exact = exact_reference_rows(schedule, t, loop)
    grid = inputs_mod.reference_inputs(schedule, t, loop)
    span = np.ptp(exact, axis=1, keepdims=True) + np.abs(exact).max(axis=1, keepdims=True)
    error = np.abs(grid - exact) / np.where(span > 0, span, 1.0)
    assert error.max() <= 1e-3, error.max()
    # on the grid points themselves it is the exact expm
    on = np.arange(0, t.size, int(round(inputs_mod.REFERENCE_GRID_S / scenario.dt)))
    assert np.abs(grid - exact)[:, on].max() <= 1e-12 * np.abs(exact).max()


def test_reference_output_with_the_grid_follows_the_exact_model(default):
    """The flown reference output y_m with the interpolated matrices against per-step expm."""
    scenario, schedule, config, gains, loop = default
    fi = inputs_mod.flight_inputs(schedule, scenario, loop, gains, 40.0)
    exact = fi.inputs.copy()
    rows = np.r_[loop.input_rows("phi"), loop.input_rows("gamma")]
    exact[rows] = exact_reference_rows(schedule, fi.t, loop)
    fn = cl.compiled_flight(loop, loop.plant, width=2)
    x0 = np.repeat(inputs_mod.initial_state(loop, schedule, scenario)[None], 2, axis=0)
    _, out = cl.fly_chunks(fn, x0, np.stack([fi.inputs.T, exact.T]))
    y_m = out[:, :, loop_mod.Loop.OUTPUTS.index("y_m")]
    assert np.ptp(y_m[1]) > 1e-3  # the reference model moved
    assert np.abs(y_m[0] - y_m[1]).max() <= 1e-5 * np.ptp(y_m[1])


def test_batch_columns_equal_single_flights_and_cases_share_inputs(setup):
    scenario, schedule, config, gains, loop = setup
    # the notch's placement designed once (the fixture's), as a campaign shares it
    flights = cl.run_cases(schedule, scenario, ["rigid", "adaptive"], gains, config, t_end=3.05,
                           placement=loop.placement)
    alone = cl.run(schedule, scenario, "adaptive", gains, config, t_end=3.05, placement=loop.placement)
    np.testing.assert_array_equal(flights["adaptive"].states, alone.states)
    assert flights["rigid"].t.size == alone.t.size == 305
    fi = inputs_mod.flight_inputs(schedule, scenario, loop, gains, 3.05)
    rigid = inputs_mod.case_inputs(fi, loop_mod.make_loop("rigid", schedule, scenario, config))
    slosh_rows = loop.input_rows("p")[16::6]
    np.testing.assert_array_equal(rigid.inputs[slosh_rows], 1e-6 * fi.inputs[slosh_rows])
    others = np.setdiff1d(np.arange(fi.inputs.shape[0]), slosh_rows)
    np.testing.assert_array_equal(rigid.inputs[others], fi.inputs[others])
    # a flight in a batch of three (the last chunk padded) is the flight alone, bit for bit
    inputs = np.stack([fi.inputs.T] * 3)
    inputs[1, :, loop.input_rows("gyro")] *= 2.0
    x0 = np.repeat(inputs_mod.initial_state(loop, schedule, scenario)[None], 3, axis=0)
    states, outputs = cl.fly_chunks(cl.compiled_flight(loop, schedule.plant, width=3), x0, inputs)
    np.testing.assert_array_equal(states[0].T, alone.states)
    np.testing.assert_array_equal(states[2], states[0])
    assert not np.array_equal(states[1], states[0])
    np.testing.assert_array_equal(outputs[0].T, alone.outputs)
