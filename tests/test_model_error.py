"""A plant that differs from the model: the scenario's [truth], and the estimator finding it in flight."""

import numpy as np
import pytest
from conftest import shared_schedule

from slosh.errors import InputError
from slosh.gnc.autopilot import LoopConfig
from slosh.gnc.design import design
from slosh.sim.closed_loop import run_cases
from slosh.sim.inputs import true_params
from slosh.sim.metrics import within
from slosh.sim.scenario import load_scenario, loads_scenario, read_scenario


def test_truth_scales_the_flown_plant_and_nothing_else():
    """slosh_frequency = 1.3 multiplies every tank's omega by 1.3 exactly and changes nothing else."""
    schedule = shared_schedule("default")
    t = np.linspace(0, 140, 8)
    p0 = true_params(schedule, t, {})
    p = true_params(schedule, t, {"slosh_frequency": 1.3})
    ix = schedule.plant.index
    omega = np.r_[ix("omega_y"), ix("omega_z")]
    np.testing.assert_allclose(p[omega], 1.3 * p0[omega], rtol=1e-15)
    rest = np.setdiff1d(np.arange(p.shape[0]), omega)
    np.testing.assert_array_equal(p[rest], p0[rest])


def test_a_lighter_slosh_mass_raises_the_frequencies_through_the_acceleration():
    """SP-106: omega^2 follows the axial specific force a = (T - D) / M; half of mode 2's slosh mass makes M
    smaller, a larger and every omega sqrt(a' / a) higher (D from the nominal flight: T - a M)."""
    schedule = shared_schedule("default")
    t = np.linspace(0, 140, 8)
    p0 = true_params(schedule, t, {})
    p = true_params(schedule, t, {"slosh_mass2": 0.5})
    ix = schedule.plant.index
    m_s = p0[ix("m_s")]
    np.testing.assert_allclose(p[ix("m_s")], m_s * np.array([[1.0], [0.5]]), rtol=1e-15)
    a = schedule.accel(t)
    total = p0[ix("m")] + m_s.sum(axis=0)
    drag = p0[ix("T")] - a * total
    a_new = (p0[ix("T")] - drag) / (total - 0.5 * m_s[1])
    omega = np.r_[ix("omega_y"), ix("omega_z")]
    np.testing.assert_allclose(p[omega], p0[omega] * np.sqrt(a_new / a), rtol=1e-12)


@pytest.mark.parametrize("body, field, rule", [
    ("slosh_frequency = 2.5", "truth.slosh_frequency", "2"),
    ("slosh_frequency = 0.2", "truth.slosh_frequency", "0.5"),
    ("slosh_mass = -1.0", "truth.slosh_mass", "0"),
    ("slosh_damping3 = 1.0", "truth.slosh_damping3", "unknown"),
    ("thrust = 1.1", "truth.thrust", "unknown"),
    ('slosh_frequency = "high"', "truth.slosh_frequency", "number"),
    ("x_s = 9.0", "truth.x_s", "5"),
])
def test_bad_truth_is_one_line_naming_file_field_value_and_rule(body, field, rule):
    with pytest.raises(InputError) as error:
        loads_scenario(f'vehicle = "default"\n[truth]\n{body}\n', "my.toml", "my")
    text = str(error.value)
    assert text.startswith(f"my.toml: {field}") and rule in text and "\n" not in text


@pytest.fixture(scope="module")
def model_error():
    """The default scenario flown with every tank's slosh frequency 30 % above the model's."""
    text, _, _ = read_scenario("default")
    scenario = loads_scenario(text + "\n[truth]\nslosh_frequency = 1.3\n", "error.toml", "error")
    schedule = shared_schedule("default")
    config = LoopConfig.from_mapping(scenario.autopilot | {"dt": scenario.dt}, scenario.source)
    gains = design(schedule, config)
    return run_cases(schedule, scenario, ("scheduled", "informed", "adaptive"), gains, config)


def test_informed_flies_the_true_plants_lowest_pole(model_error):
    informed = model_error["informed"]
    np.testing.assert_array_equal(informed.output("f_est"), informed.slosh_frequency.min(axis=0))
    # and the truth is not the model: the scheduled prior is 30 % off it
    scheduled = model_error["scheduled"]
    assert np.mean(np.abs(scheduled.output("f_est") / scheduled.slosh_frequency.min(axis=0) - 1) > 0.2) > 0.95


def test_the_estimate_finds_the_true_slosh_and_stays_on_it(model_error):
    """Once the line stands in the reference error (after about 100 s in this flight), the estimate leaves the
    model's prior for the true plant's poles and stays within 5 % of one."""
    ad = model_error["adaptive"]
    late = (ad.t >= 110.0) & (ad.t <= ad.t[-1] - 5.0)
    share = np.mean(within(ad.output("f_est")[late], ad.slosh_frequency[:, late], 0.05))
    assert share >= 0.9
    early = ad.t < 60.0  # before the line shows, the estimate is the prior: no lock onto the loop's own dynamics
    np.testing.assert_array_equal(ad.output("f_est")[early], model_error["scheduled"].output("f_est")[early])


def test_no_false_lock_in_the_nominal_flight():
    """The model is right: the estimate stays on the true poles (here the prior's) all flight."""
    scenario = load_scenario("default")
    schedule = shared_schedule("default")
    config = LoopConfig.from_mapping(scenario.autopilot | {"dt": scenario.dt}, scenario.source)
    flights = run_cases(schedule, scenario, ("scheduled", "adaptive"), design(schedule, config), config)
    ad = flights["adaptive"]
    late = ad.t >= 20.0
    assert np.mean(within(ad.output("f_est")[late], ad.slosh_frequency[:, late], 0.03)) >= 0.95
    np.testing.assert_array_equal(ad.output("f_est"), flights["scheduled"].output("f_est"))
