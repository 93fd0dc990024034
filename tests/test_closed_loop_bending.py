"""The closed loop with bending modes: both paths, the gyro's reading, the stiff and the uncoupled limits, bad keys."""

import dataclasses
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy import signal

from slosh.errors import InputError
from slosh.gnc.autopilot import LoopConfig
from slosh.gnc.design import design
from slosh.gnc.stability import bending_margins
from slosh.sim import closed_loop as cl
from slosh.sim import inputs as inputs_mod
from slosh.sim import loop as loop_mod
from slosh.sim.scenario import load_scenario, loads_scenario
from slosh.vehicle.schedule import Schedule

T_END = 2.0  # s: 200 steps, enough for several periods of a 3 Hz mode


@pytest.fixture(scope="module")
def default(default_schedule):
    scenario = load_scenario("default")
    config = LoopConfig.from_mapping(scenario.autopilot | {"dt": scenario.dt}, scenario.source)
    return scenario, default_schedule, config, design(default_schedule, config, times=[0.0, 5.0, 10.0])


def _setup(default, bending, case="pid", conditions="nominal", bending_filter="lowpass"):
    """The mechanics tests fly the rate path's low-pass alone: what they compare does not pass a bending notch."""
    scenario, schedule, config, gains = default
    scenario = dataclasses.replace(scenario, bending=bending, flight_conditions=conditions, bending_filter=bending_filter)
    loop = loop_mod.make_loop(case, schedule, scenario, config, gains)
    fi = inputs_mod.case_inputs(inputs_mod.flight_inputs(schedule, scenario, loop, gains, T_END), loop)
    return loop, fi.inputs.copy(), inputs_mod.initial_state(loop, schedule, scenario)


def _set(loop, inputs, name, value):
    inputs[loop.input_rows("p")[loop.plant.index(name)]] = value


def _numpy(loop, inputs, x0):
    return cl.numpy_flight(loop, loop.plant, x0, inputs)


def _rigid_part(loop_b, states_b, loop_r):
    """The rigid plant's states, read by name from a flexible flight's plant state."""
    x = loop_b.state_parts(states_b)["x"]
    return np.array([x[loop_b.plant.index(n)] for n in loop_r.plant.state_names])


def test_compiled_and_numpy_paths_agree_with_bending_and_engine_inertia(default):
    """Two modes and an engine with inertia, so the actuator's acceleration (tail-wags-dog) is flown too."""
    loop, inputs, x0 = _setup(default, 2)
    _set(loop, inputs, "S_e", 2500.0 * 0.8)  # a 2.5 t engine with its centre of mass 0.8 m aft of the gimbal
    _set(loop, inputs, "J_e", 2500.0 * 0.8**2 + 800.0)
    states, outputs = _numpy(loop, inputs, x0)
    c_states, c_outputs = cl.fly_chunks(cl.compiled_flight(loop, loop.plant), x0[None], inputs.T[None])
    scale = np.abs(states).max(axis=1, keepdims=True) + 1e-300
    assert np.max(np.abs(c_states[0].T - states) / scale) <= 1e-9
    np.testing.assert_allclose(c_outputs[0].T, outputs, rtol=1e-9, atol=1e-12)
    eta = loop.state_parts(states)["x"][loop.plant.index("eta")]
    assert np.abs(eta).max() > 1e-6  # the modes were excited, so the comparison covers them


def _free_mode(default, sigma_gyro, conditions="nominal"):
    """One mode cut from everything but (optionally) the gyro, at a constant 20 rad/s and 2 % damping, started
    at 1 cm; and the rigid loop with the same inputs."""
    loop, inputs, x0 = _setup(default, 1, conditions=conditions)
    for name in ("phi_g1", "sigma_g1", "phi_s1_b1", "phi_s2_b1"):
        _set(loop, inputs, name, 0.0)
    _set(loop, inputs, "omega_b1", 20.0)
    _set(loop, inputs, "zeta_b1", 0.02)
    _set(loop, inputs, "sigma_gyro1", sigma_gyro)
    x0[loop.plant.index("eta1")] = 0.01
    rigid, r_inputs, r_x0 = _setup(default, 0, conditions=conditions)
    return loop, inputs, x0, rigid, r_inputs, r_x0


@pytest.mark.parametrize("conditions", ["nominal", "flown"])
def test_an_uncoupled_mode_rings_as_a_damped_oscillator_and_leaves_the_rigid_flight_alone(default, conditions):
    """Also with the flight condition read from the flown state: the rigid part of the flexible plant's state and
    parameters is what ``Schedule.flown_conditions`` reads."""
    loop, inputs, x0, rigid, r_inputs, r_x0 = _free_mode(default, 0.0, conditions)
    states, _ = _numpy(loop, inputs, x0)
    r_states, _ = _numpy(rigid, r_inputs, r_x0)
    t = np.arange(states.shape[1]) * loop.dt
    w, z = 20.0, 0.02
    wd = w * np.sqrt(1 - z**2)
    exact = 0.01 * np.exp(-z * w * t) * (np.cos(wd * t) + z * w / wd * np.sin(wd * t))
    eta = loop.state_parts(states)["x"][loop.plant.index("eta1")]
    # RK4's phase error is (w dt)^5 / 120 per step: 2.7e-6 rad, 5.3e-4 rad over the 200 steps
    assert np.abs(eta - exact).max() <= 1e-3 * 0.01
    x_r = rigid.state_parts(r_states)["x"]
    scale = np.abs(x_r).max(axis=1, keepdims=True) + 1e-300
    assert np.max(np.abs(_rigid_part(loop, states, rigid) - x_r) / scale) <= 1e-9


def test_the_gyro_reads_the_body_rate_plus_the_slope_times_the_modal_rate(default):
    """A mode that only the inertial unit at the gyro station sees is an extra rate sigma eta_dot and an extra
    attitude sigma eta (the unit turns with the local slope): the rigid loop fed those on its gyro-noise row and,
    as an attitude error theta_cmd - theta, minus it on its navigation-error row, flies the same flight."""
    sigma = 0.05
    loop, inputs, x0, rigid, r_inputs, r_x0 = _free_mode(default, sigma)
    states, _ = _numpy(loop, inputs, x0)
    x = loop.state_parts(states)["x"]
    r_inputs[rigid.input_rows("gyro")[0]] += sigma * x[loop.plant.index("deta1")]
    r_inputs[rigid.input_rows("nav")[0]] -= sigma * x[loop.plant.index("eta1")]
    r_states, _ = _numpy(rigid, r_inputs, r_x0)
    x_r = rigid.state_parts(r_states)["x"]
    scale = np.abs(x_r).max(axis=1, keepdims=True) + 1e-300
    assert np.max(np.abs(_rigid_part(loop, states, rigid) - x_r) / scale) <= 1e-9
    # and the pickup mattered: the pitch rate differs from the flight without it by far more than that
    q_free = _rigid_part(loop, _numpy(*_free_mode(default, 0.0)[:3])[0], rigid)[rigid.plant.index("q")]
    assert np.abs(x_r[rigid.plant.index("q")] - q_free).max() > 1e-3 * np.abs(q_free).max()


def test_a_stiff_structure_flies_the_rigid_pitch_rate_with_the_inverse_square_of_its_frequency(default):
    """A mode's quasi-static deflection under a load F is F / (M omega^2): every coupling of the flight (the gyro's
    pickup, the thrust turned by the gimbal's slope, the slosh riding on the tanks) falls as 1 / omega^2. So scaling
    the structure's frequencies by k takes the flexible pitch rate to the rigid one as 1 / k^2."""
    rigid, r_inputs, r_x0 = _setup(default, 0)
    q_rigid = rigid.state_parts(_numpy(rigid, r_inputs, r_x0)[0])["x"][rigid.plant.index("q")]
    gaps = []
    for k in (2.0, 4.0):
        loop, inputs, x0 = _setup(default, 1)
        inputs[loop.input_rows("p")[loop.plant.index("omega_b1")]] *= k
        states, _ = _numpy(loop, inputs, x0)
        gaps.append(np.abs(_rigid_part(loop, states, rigid)[rigid.plant.index("q")] - q_rigid).max())
    assert 3.0 <= gaps[0] / gaps[1] <= 5.0  # 4 for 1 / k^2
    assert gaps[1] <= 0.05 * np.abs(q_rigid).max()


def test_bending_rows_follow_the_schedule_between_their_grid_points(default_schedule):
    """The per-step bending rows are the beam's modes solved on a 1 s grid and interpolated: at the grid's
    midpoints, the worst place for linear interpolation, they stay within 1e-3 of the modes solved there."""
    t = np.arange(0.0, 20.0, 0.01)
    flown = inputs_mod.true_params(default_schedule, t, {}, 1)
    mid = np.arange(0.5, 19.5, 1.0)
    exact = default_schedule.flexible_params(mid, 1)
    at = np.searchsorted(t, mid - 1e-9)
    n_p = len(default_schedule.param_names)
    np.testing.assert_array_equal(flown[:n_p], default_schedule.params(t))
    scale = np.abs(exact[n_p:]).max(axis=1, keepdims=True) + 1e-300
    assert np.max(np.abs(flown[n_p:, at] - exact[n_p:]) / scale) <= 1e-3


@pytest.mark.parametrize("vehicle, value, rule", [
    ("default", "3", "must be <= 2"),
    ("default", "-1", "must be >= 0"),
    ("default", "1.5", "must be an integer"),
    ("textbook", "1", "must be 0: vehicle textbook has no bending structure, it flies rigid"),
])
def test_a_bad_bending_key_is_one_line(vehicle, value, rule):
    with pytest.raises(InputError) as err:
        loads_scenario(f'vehicle = "{vehicle}"\n[simulation]\nbending = {value}\n', "s.toml", "s")
    assert str(err.value) == f"s.toml: simulation.bending = {value}: {rule}"


@pytest.mark.parametrize("value, shown, rule", [('"notch"', "'notch'", 'must be "designed", "tracking", "fixed" or "lowpass"'),
                                                ("1", "1", "must be a string")])
def test_a_bad_bending_filter_key_is_one_line(value, shown, rule):
    with pytest.raises(InputError) as err:
        loads_scenario(f'vehicle = "default"\n[simulation]\nbending = 1\nbending_filter = {value}\n', "s.toml", "s")
    assert str(err.value) == f"s.toml: simulation.bending_filter = {shown}: {rule}"


def test_sim_cli_refuses_a_bad_bending_key_with_exit_2_and_writes_nothing(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('vehicle = "default"\n[simulation]\nbending = 3\n')
    out = tmp_path / "out"
    run_ = subprocess.run([sys.executable, "-m", "slosh", "sim", "--scenario", str(bad), "--out", str(out)],
                          capture_output=True, text=True)
    assert run_.returncode == 2
    assert run_.stderr.strip() == f"{bad}: simulation.bending = 3: must be <= 2"
    assert not out.exists()


@pytest.fixture(scope="module")
def slender_flex():
    """The slender test vehicle with a beam of its own (``tests/vehicles/slender_flex.toml``): a structure the
    bending filter was not designed on, whose first mode sits at 3.3 Hz at lift-off."""
    path = Path(__file__).parent / "vehicles" / "slender_flex.toml"
    scenario = loads_scenario(f'vehicle = "{path}"\n', "s.toml", "s")
    schedule = Schedule(scenario.vehicle)
    config = LoopConfig.from_mapping(scenario.autopilot | {"dt": scenario.dt}, scenario.source)
    return scenario, schedule, config, design(schedule, config, times=[0.0, 5.0, 10.0])


# per vehicle: the flight's end, the windows the growth rate is fitted over (s), and the span compared after
GROWTH = {"default": (20.0, ((6.0, 12.0), (10.0, 16.0)), 15.0),
          "slender_flex": (30.0, ((8.0, 14.0), (12.0, 18.0), (16.0, 22.0)), 25.0)}


def _band(eta, t, f_mode):
    """Envelope of the mode's band of ``eta`` (0.6-1.6 times its frequency): the oscillation, not the
    quasi-static deflection under thrust."""
    sos = signal.butter(4, [0.6 * f_mode, 1.6 * f_mode], "bandpass", fs=1 / (t[1] - t[0]), output="sos")
    return np.abs(signal.hilbert(signal.sosfiltfilt(sos, eta)))


def _growth_rate(eta, t, window, f_mode):
    """Least-squares slope of the log envelope of the mode's band of ``eta`` over ``window``, 1/s."""
    envelope = _band(eta, t, f_mode)
    k = (t >= window[0]) & (t < window[1])
    return np.polyfit(t[k], np.log(envelope[k]), 1)[0]


@pytest.mark.parametrize("vehicle", list(GROWTH))
def test_the_designed_bending_notch_holds_the_mode_the_low_pass_alone_lets_grow(vehicle, request):
    """A case without the effect, against a second formulation: under the rate path's low-pass alone the first mode
    is unstable from lift-off, and the flight's growth rate of its envelope is the frozen-time sampled-loop
    analysis's, ``-zeta omega`` of :func:`slosh.gnc.stability.bending_margins` (within 15 %: the analysis freezes
    the schedule and ignores the kick's transient; the nonlinear flight and the linear loop share no code past the
    generated plant). That needs the inertial unit's attitude to turn with the slope at the gyro station, as the
    analysis has it: with the rigid attitude the flight grew 20-45 % slower. With the autopilot's notch designed
    from each vehicle's own modes on the pitch command the same flight holds the mode. The compiled and NumPy paths
    fly the notch alike."""
    default = request.getfixturevalue(vehicle)
    scenario, schedule, config, gains = default
    t_end, windows, after = GROWTH[vehicle]
    etas = {}
    for kind in ("lowpass", "designed"):
        loop, inputs, x0 = _setup(default, 1, bending_filter=kind)
        flexible = dataclasses.replace(scenario, bending=1, bending_filter=kind)
        fi = inputs_mod.flight_inputs(schedule, flexible, loop, gains, t_end)
        states, _ = cl.fly_chunks(cl.compiled_flight(loop, loop.plant), x0[None], fi.inputs.T[None])
        etas[kind] = loop.state_parts(states[0].T)["x"][loop.plant.index("eta1")]
        if kind == "designed":
            short = inputs_mod.flight_inputs(schedule, flexible, loop, gains, T_END).inputs
            np_states, _ = _numpy(loop, short, x0)
            c_states, _ = cl.fly_chunks(cl.compiled_flight(loop, loop.plant), x0[None], short.T[None])
            scale = np.abs(np_states).max(axis=1, keepdims=True) + 1e-300
            assert np.max(np.abs(c_states[0].T - np_states) / scale) <= 1e-9
    t = np.arange(etas["lowpass"].size) * scenario.dt
    centres = [0.5 * (a + b) for a, b in windows]
    m = bending_margins(schedule, gains, 1, config, centres)
    for window, f, zeta in zip(windows, m.frequency[:, 0], m.damping[:, 0]):
        assert zeta < 0
        assert _growth_rate(etas["lowpass"], t, window, f) == pytest.approx(-zeta * 2 * np.pi * f, rel=0.15)
    early, late = (t >= windows[0][0]) & (t < windows[0][1]), t >= after
    band = {kind: _band(eta, t, m.frequency[0, 0]) for kind, eta in etas.items()}
    assert band["designed"][late].max() < 2 * band["designed"][early].max()
    assert band["designed"][late].max() < 0.1 * band["lowpass"][late].max()
