"""The closed-loop flight: both execution paths, targets on a short scenario, limits, divergence."""

import dataclasses
import json
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from slosh.gnc.autopilot import LoopConfig
from slosh.gnc.design import design
from slosh.sim import closed_loop as cl
from slosh.sim import inputs as inputs_mod
from slosh.sim import loop as loop_mod
from slosh.sim.closed_loop import run, run_cases
from slosh.sim.loop import attitude_error
from slosh.sim.metrics import db, energy_db, energy_parts, running_mean, slosh_band_rms, slosh_energy, within
from slosh.sim.scenario import load_scenario, loads_scenario
from slosh.vehicle.schedule import Schedule


@pytest.fixture(scope="module")
def textbook(textbook_schedule):
    scenario = load_scenario("textbook")
    schedule = textbook_schedule
    config = LoopConfig.from_mapping(scenario.autopilot, scenario.source)
    return scenario, schedule, config, design(schedule, config)


@pytest.fixture(scope="module")
def textbook_flights(textbook):
    scenario, schedule, config, gains = textbook
    return {case: run(schedule, scenario, case, gains, config) for case in ("pid", "adaptive")}


def test_compiled_and_numpy_paths_agree(textbook):
    scenario, schedule, config, gains = textbook
    a = run(schedule, scenario, "adaptive", gains, config, backend="compiled", t_end=6.0)
    b = run(schedule, scenario, "adaptive", gains, config, backend="numpy", t_end=6.0)
    scale = np.abs(b.states).max(axis=1, keepdims=True) + 1e-300
    assert np.max(np.abs(a.states - b.states) / scale) <= 1e-9
    np.testing.assert_allclose(a.outputs, b.outputs, rtol=1e-9, atol=1e-12)


def test_compiled_and_numpy_paths_agree_through_a_scheduled_switch_of_the_notch_shape(textbook):
    """A schedule that switches the applied notch off, on with another width and off again within 6 s:
    both paths fly it alike, no notch is reported where none is applied, and switching on leaves no kick."""
    scenario, schedule, config, gains = textbook
    loop = loop_mod.make_loop("adaptive", schedule, scenario, config, gains)
    t = np.array([0.0, 1.5, 3.0, 4.5])
    switching = dataclasses.replace(loop.placement, t=t, mode=np.zeros(4, int), offset=np.array([0.0, 0.8, 0.0, 1.0]),
                                    rho=np.array([0.98, 0.95, 0.98, 0.97]))
    loop = dataclasses.replace(loop, placement=switching)
    fi = inputs_mod.case_inputs(inputs_mod.flight_inputs(schedule, scenario, loop, gains, 6.0), loop)
    x0 = inputs_mod.initial_state(loop, schedule, scenario)
    states, outputs = cl.numpy_flight(loop, schedule.plant, x0, fi.inputs, None)
    c_states, c_outputs = cl.fly_chunks(cl.compiled_flight(loop, schedule.plant), x0[None], fi.inputs.T[None])
    scale = np.abs(states).max(axis=1, keepdims=True) + 1e-300
    assert np.max(np.abs(c_states[0].T - states) / scale) <= 1e-9
    np.testing.assert_allclose(c_outputs[0].T, outputs, rtol=1e-9, atol=1e-12)
    out = dict(zip(loop_mod.Loop.OUTPUTS, outputs))
    offset, _ = switching.at(fi.t)
    assert np.all(out["f_notch"][offset == 0] == 0) and np.all(out["f_notch"][offset > 0] > 0)
    assert np.all(np.isfinite(out["y"]))
    # the notch runs on the estimate while off, so the output is the input's size at every switch
    on = (fi.t > 0.75) & (fi.t < 2.25)
    assert np.abs(out["y"][on]).max() <= 2 * np.abs(out["y"][fi.t <= 0.75]).max() + 1e-3


def test_adaptive_notch_meets_the_reduction_target_on_a_short_flight(textbook_flights):
    pid, ad = textbook_flights["pid"], textbook_flights["adaptive"]
    band = {k: db(slosh_band_rms(f.t, f.output("delta_cmd_p"), f.slosh_frequency)) for k, f in textbook_flights.items()}
    assert band["pid"] - band["adaptive"] >= 20.0
    assert np.abs(ad.part("x")[14]).max() < 0.1 * np.abs(pid.part("x")[14]).max()


def test_actuator_limits_hold(textbook, textbook_flights):
    actuator = textbook[0].vehicle.actuator
    for flight in textbook_flights.values():
        act = flight.part("act")
        assert np.abs(act[[0, 2]]).max() <= actuator.gimbal_limit * (1 + 1e-12)
        assert np.abs(act[[1, 3]]).max() <= actuator.rate_limit * (1 + 1e-12)


def test_attitude_error_matches_an_independent_rotation():
    rng = np.random.default_rng(0)
    for _ in range(20):
        theta_cmd = rng.uniform(0.3, 1.6)
        small = rng.uniform(-0.01, 0.01, 3)
        body = Rotation.from_rotvec([0, theta_cmd, 0]) * Rotation.from_rotvec(small)
        x, y, z, w = body.as_quat()
        ops = SimpleNamespace(cos=np.cos, sin=np.sin, where=np.where)
        e_pitch, e_yaw = attitude_error(np.array([w, x, y, z]), theta_cmd, ops)
        assert e_pitch == pytest.approx(-small[1], abs=1e-6)
        assert e_yaw == pytest.approx(-small[2], abs=1e-6)


def test_a_diverging_flight_stops_and_names_the_time_and_state(textbook):
    """At the default 1.5 rad/s bandwidth the textbook slosh is unstable under PID alone."""
    scenario, schedule, _, _ = textbook
    config = LoopConfig()
    flight = run(schedule, dataclasses.replace(scenario, t_end=100.0), "pid", design(schedule, config), config)
    assert flight.divergence is not None
    assert flight.divergence.state.startswith("e_")
    assert flight.t[-1] == pytest.approx(flight.divergence.t)
    assert f"t = {flight.divergence.t:.2f} s" in str(flight.divergence)


def test_sim_cli_bad_scenario_is_one_line_and_writes_nothing(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('vehicle = "textbook"\n[notch]\nrho = 1.5\n')
    out = tmp_path / "out"
    run_ = subprocess.run([sys.executable, "-m", "slosh", "sim", "--scenario", str(bad), "--out", str(out)],
                          capture_output=True, text=True)
    assert run_.returncode == 2
    assert run_.stderr.strip() == f"{bad}: notch.rho = 1.5: must be < 1"
    assert not out.exists()


def test_sim_cli_writes_the_results_contract(tmp_path):
    out = tmp_path / "out"
    run_ = subprocess.run([sys.executable, "-m", "slosh", "sim", "--scenario", "textbook", "--out", str(out)],
                          capture_output=True, text=True)
    assert run_.returncode == 0, run_.stderr
    summary = json.loads((out / "summary.json").read_text())
    for key in ("slosh_energy_db", "slosh_damping_flown", "estimate", "notch",
                "slosh_band_rms_db", "reduction_db", "slosh_damping", "frequency_error_pct_median",
                "convergence_time_s", "max_slosh_displacement_m", "max_delta_deg", "max_delta_rate_deg_s",
                "reference_error_rms", "rigid_margins"):
        assert key in summary
    assert {"slosh_energy_adaptive_vs_pid", "slosh_energy_adaptive_vs_fixed", "slosh_energy_adaptive_vs_paper",
            "segments", "actuator_adaptive_vs_pid", "actuator_adaptive_vs_fixed"} <= set(summary["reduction_db"])
    energy = summary["slosh_energy_db"]
    assert set(energy) == {"rigid", "pid", "fixed", "paper", "scheduled", "informed", "adaptive"}
    # the metric moves with the slosh: the rigid case (slosh masses 1e-6) sits 60 dB below
    assert energy["rigid"] < min(energy[c] for c in ("pid", "fixed", "paper", "adaptive")) - 40
    # never lose a flight the fixed notch keeps
    cases = summary["cases"]
    assert cases["fixed"]["diverged"] is not None or cases["adaptive"]["diverged"] is None
    flown = summary["slosh_damping_flown"]["adaptive"]
    assert len(flown["t_s"]) == len(flown["min_over_modes"]) and flown["min_to_5s_before_burnout"] is not None
    # every slosh pole is a pole: the lightest of any kind is at most the lightest slosh mode, point by point
    for case in ("pid", "fixed", "paper", "adaptive"):
        d = summary["slosh_damping_flown"][case]
        pairs = [(a, b) for a, b in zip(d["lightest_pole"], d["min_over_modes"]) if a is not None and b is not None]
        assert pairs and all(a <= b + 1e-9 for a, b in pairs)
    for name in ("fig4", "fig5", "fig6", "fig7", "fig8", "fig9", "stability", "bode"):
        assert (out / f"{name}.png").stat().st_size > 5000
    header = (out / "timeseries.csv").open().readline().strip().split(",")
    assert header[:2] == ["case", "t"] and {"k0", "f_est", "f_notch", "y", "y_m", "e", "f_true1"} <= set(header)


def test_sim_cli_refuses_a_fixed_notch_above_nyquist_and_f_init_outside_the_band(tmp_path):
    for body, message in (("fixed = 1000.0", "notch.fixed = 1000.0: must be below Nyquist, 50 Hz"),
                          ("f_min = 0.5\nf_max = 1.0\nf_init = 2.0", "notch.f_init = 2.0: must be inside the band")):
        bad = tmp_path / "bad.toml"
        bad.write_text(f'vehicle = "textbook"\n[notch]\n{body}\n')
        run_ = subprocess.run([sys.executable, "-m", "slosh", "sim", "--scenario", str(bad), "--out",
                               str(tmp_path / "out")], capture_output=True, text=True)
        assert run_.returncode == 2 and message in run_.stderr and len(run_.stderr.strip().splitlines()) == 1
        assert not (tmp_path / "out").exists()


VEHICLES = Path(__file__).parent / "vehicles"


@pytest.fixture(scope="module", params=["slender", "wide"])
def untuned(request):
    """A test vehicle of our own with a scenario that has no [notch] or [autopilot] table, 30 s."""
    text = f'vehicle = "{VEHICLES / (request.param + ".toml")}"\n[simulation]\nseed = 2\nt_end = 30.0\n'
    scenario = loads_scenario(text, f"{request.param}.toml", request.param)
    schedule = Schedule(scenario.vehicle)
    config = LoopConfig.from_mapping(scenario.autopilot, scenario.source)
    gains = design(schedule, config)
    return scenario, schedule, run_cases(schedule, scenario, ("fixed", "adaptive"), gains, config, backend="numpy")


def test_untuned_vehicle_keeps_every_flight_the_fixed_notch_keeps(untuned):
    _, _, flights = untuned
    assert flights["fixed"].divergence is not None or flights["adaptive"].divergence is None


def test_untuned_vehicle_estimate_stays_on_a_true_mode(untuned):
    """The band and prior come from the vehicle's own schedule: within 10 % of a mode >= 90 % after 20 s."""
    _, schedule, flights = untuned
    ad = flights["adaptive"]
    late = ad.t >= 20.0
    share = np.mean(within(ad.output("f_est")[late], ad.slosh_frequency[:, late], 0.10))
    assert share >= 0.9
    offset, _ = ad.loop.placement.at(ad.t)
    assert np.all(ad.output("f_notch")[offset > 0] > 0) and np.all(ad.output("f_notch")[offset == 0] == 0)
    assert np.all(np.isfinite(ad.output("f_est")))


def test_slosh_energy_is_kinetic_plus_spring_and_the_quasi_static_part_of_a_held_offset_is_all_of_it():
    """Closed forms: a mass held at 0.1 m on a 5 rad/s spring has 1/2 m w^2 e^2, all quasi-static;
    a free oscillation of amplitude A has 1/2 m w^2 A^2 at every instant and almost no quasi-static part."""
    t = np.arange(0, 20, 0.01)
    m, w = np.full((1, t.size), 200.0), np.full((1, t.size), 5.0)
    held = np.vstack([0 * t, 0 * t + 0.1])
    e_held = slosh_energy(held, 0 * held, m, w, w)
    np.testing.assert_allclose(e_held, 0.5 * 200 * 25 * 0.01)
    np.testing.assert_allclose(slosh_energy(running_mean(held, 400), 0 * held, m, w, w), e_held)
    swing = np.vstack([0.1 * np.sin(w[0] * t), 0 * t])
    rate = np.vstack([0.1 * w[0] * np.cos(w[0] * t), 0 * t])
    np.testing.assert_allclose(slosh_energy(swing, rate, m, w, w), 0.5 * 200 * 25 * 0.01, rtol=1e-12)
    static = slosh_energy(running_mean(swing, 400), 0 * swing, m, w, w)
    # a 4 s box over 3.2 periods passes at most 1/(pi 3.2) of the amplitude: 20 dB in energy
    assert energy_db(static[400:-400]) < energy_db(slosh_energy(swing, rate, m, w, w)) - 20
    # the oscillating part: none of the held offset; of the swing, the box of T = 4 s passes sinc = sin(w T / 2) /
    # (w T / 2) of it, so the displacement less its mean swings (1 - sinc) A and the mean energy is
    # 1/2 m w^2 A^2 ((1 - sinc)^2 + 1) / 2; the swing's on top of the offset equals the swing's alone
    assert np.all(energy_parts(held, 0 * held, m, w, w, 400)[2] < 1e-20)
    _, _, swing_part = energy_parts(swing, rate, m, w, w, 400)
    sinc = np.sin(5.0 * 2.0) / (5.0 * 2.0)
    expected = 0.5 * 200 * 25 * 0.01 * ((1 - sinc) ** 2 + 1) / 2
    assert abs(energy_db(swing_part[400:-400]) - 10 * np.log10(expected)) < 0.01
    _, _, both = energy_parts(swing + held, rate, m, w, w, 400)
    np.testing.assert_allclose(both, swing_part, rtol=1e-9, atol=1e-12)
