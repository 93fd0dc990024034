"""Campaign files: validation messages, reproducible draws, and what each dispersion does to the inputs."""

from pathlib import Path

import numpy as np
import pytest

from slosh.campaign.dispersion import (
    PARAMETERS,
    PER_BENDING_MODE,
    disperse_params,
    draw,
    load_campaign,
    loads_campaign,
    noise_rng,
)
from slosh.errors import InputError
from slosh.plant import Plant
from slosh.sim.scenario import SCENARIO_DIR
from slosh.vehicle.environment import wind_velocity

SMALL = Path(str(SCENARIO_DIR / "montecarlo_small.toml"))
HEAD = SMALL.read_text().split("[dispersions]\n")[0]
BENDING_HEAD = HEAD.replace("[simulation]\n", "[simulation]\nbending = 1\n")  # one bending mode flown


def campaign(dispersions, head=HEAD):
    return loads_campaign(head + "[dispersions]\n" + dispersions, "mc.toml", "mc")


def error(dispersions, head=HEAD):
    with pytest.raises(InputError) as info:
        campaign(dispersions, head)
    return str(info.value)


def test_small_scenario_covers_every_parameter_of_a_rigid_flight():
    c = load_campaign("montecarlo_small")
    assert {d.name for d in c.dispersions} == set(PARAMETERS) - set(PER_BENDING_MODE)
    assert c.case == "adaptive" and c.chunk == 4 and c.seed == 1
    assert c.scenario.name == "montecarlo_small" and c.scenario.source == "scenarios/montecarlo_small.toml"


def test_draws_reproducible_per_run_and_independent_of_other_dispersions():
    one = campaign('x_cp = { distribution = "normal", sigma = 0.01, bounds = [-0.1, 0.1] }\n')
    two = campaign('wind = { choices = [0.5, 1.5] }\nx_cp = { distribution = "normal", sigma = 0.01, bounds = [-0.1, 0.1] }\n')
    assert draw(one, 5, 3) == draw(one, 5, 3)
    assert draw(one, 5, 3)["x_cp"] == draw(two, 5, 3)["x_cp"]
    assert draw(one, 5, 3) != draw(one, 5, 4) and draw(one, 5, 3) != draw(one, 6, 3)
    a, b = noise_rng({}, 5, 3).normal(size=3), noise_rng({}, 5, 3).normal(size=3)
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(noise_rng({"noise_seed": 9}, 5, 3).normal(size=3),
                                  np.random.default_rng(9).normal(size=3))


def test_distributions_respect_their_bounds():
    c = campaign('thrust = { distribution = "normal", sigma = 0.05, bounds = [0.99, 1.2] }\n'
                 'cg = { distribution = "uniform", bounds = [-0.1, 0.1] }\n'
                 'wind = { choices = [0.5, 1.5] }\nnoise_seed = { distribution = "uniform", bounds = [3, 5] }\n')
    draws = [draw(c, 1, i) for i in range(400)]
    thrust = np.array([d["thrust"] for d in draws])
    assert thrust.min() >= 0.99 and thrust.max() <= 1.2 and thrust.std() > 0.01
    assert all(-0.1 <= d["cg"] <= 0.1 for d in draws)
    assert {d["wind"] for d in draws} == {0.5, 1.5}
    assert {d["noise_seed"] for d in draws} == {3, 4, 5}
    plain = campaign('x_s = { distribution = "normal", sigma = 0.02, mean = 1.1, bounds = [0.9, 1.3] }\n')  # 10 sigma
    masses = np.array([draw(plain, 1, i)["x_s"] for i in range(2000)])
    assert abs(masses.mean() - 1.1) < 0.003 and abs(masses.std() - 0.02) < 0.002


@pytest.mark.parametrize("lines, field, rule", [
    ('nope = { choices = [1.0] }', "dispersions.nope = ", "unknown parameter"),
    ('slosh_mass3 = { choices = [1.0] }', "dispersions.slosh_mass3 = ", "2 slosh mode(s)"),
    ('thrust = { distribution = "normal", sigma = -1, bounds = [0.9, 1.1] }', "dispersions.thrust.sigma = -1",
     "must be >= 0"),
    ('thrust = { distribution = "normal", bounds = [0.9, 1.1] }', "dispersions.thrust.sigma", "required"),
    ('cg = { distribution = "uniform", bounds = [1.0, 1.0] }', "dispersions.cg.bounds = [1.0, 1.0]", "low < high"),
    ('cg = { distribution = "uniform" }', "dispersions.cg.bounds", "[low, high]"),
    ('cg = { distribution = "uniform", bounds = [0, 1], sigma = 1 }', "dispersions.cg.sigma", "unknown key"),
    ('cg = { distribution = "gamma" }', "dispersions.cg.distribution = 'gamma'", "must be"),
    ('noise_seed = { distribution = "normal", sigma = 1 }', "dispersions.noise_seed.distribution", "'uniform'"),
    ('noise_seed = { choices = [1.5] }', "dispersions.noise_seed.choices[0] = 1.5", "integer"),
    ('wind = { choices = [] }', "dispersions.wind.choices", "non-empty"),
    ('mass = { distribution = "normal", sigma = 0.01, bounds = [2.0, 3.0] }', "dispersions.mass.bounds",
     "overlap"),
])
def test_invalid_dispersions(lines, field, rule):
    message = error(lines + "\n")
    assert message.startswith(f"mc.toml: {field}") and rule in message, message
    assert "\n" not in message


@pytest.mark.parametrize("lines, head, field, rule", [
    # bending names are numbered by the bending modes flown, not by the slosh modes (2 here)
    ('bending_frequency2 = { choices = [1.0] }', BENDING_HEAD, "dispersions.bending_frequency2 = ",
     "unknown parameter: the flight has 1 bending mode(s)"),
    ('gyro_slope = { choices = [1.0] }', HEAD, "dispersions.gyro_slope = ", "the flight is rigid"),
    ('bending_mass1 = { choices = [1.0] }', HEAD, "dispersions.bending_mass1 = ", "the flight is rigid"),
    ('bending_frequency = { distribution = "uniform", bounds = [0.0, 1.1] }', BENDING_HEAD,
     "dispersions.bending_frequency.bounds = [0.0, 1.1]", "must stay > 0"),
    ('bending_mass = { distribution = "normal", sigma = 0.1 }', BENDING_HEAD, "dispersions.bending_mass.bounds",
     "give bounds"),
    ('gyro_slope1 = { choices = [-0.5, 1.0] }', BENDING_HEAD, "dispersions.gyro_slope1.choices = [-0.5, 1.0]",
     "must stay >= 0"),
    ('', HEAD + "max_bending_deflection_m = 0.1\n", "montecarlo.max_bending_deflection_m = 0.1",
     "the flight is rigid"),
    ('', BENDING_HEAD + "max_bending_moment_Nm = -1.0\n", "montecarlo.max_bending_moment_Nm = -1", "must be > 0"),
])
def test_invalid_bending_dispersions(lines, head, field, rule):
    message = error(lines + "\n", head=head)
    assert message.startswith(f"mc.toml: {field}") and rule in message, message
    assert "\n" not in message


def test_bending_scales_multiply_their_rows_and_nothing_else():
    """Against the closed form on a plant with two bending modes: a plain name scales that row of every mode,
    a numbered one of its mode only, both together their product; every other row is untouched, bit for bit."""
    names = Plant(2, 2).param_names
    row = {n: k for k, n in enumerate(names)}
    p = np.arange(1.0, len(names) + 1)[:, None] * np.array([[1.0, 2.0, 3.0]])
    values = {"bending_frequency": 1.1, "bending_frequency2": 0.5, "bending_mass2": 1.5, "gyro_slope1": 0.8}
    out = disperse_params(p, names, values)
    expected = p.copy()
    expected[row["omega_b1"]] *= 1.1
    expected[row["omega_b2"]] *= 1.1 * 0.5
    expected[row["M_b2"]] *= 1.5
    expected[row["sigma_gyro1"]] *= 0.8
    np.testing.assert_allclose(out, expected, rtol=1e-15, atol=0)
    changed = {n for n in names if not np.array_equal(out[row[n]], p[row[n]])}
    assert changed == {"omega_b1", "omega_b2", "M_b2", "sigma_gyro1"}
    rigid = Plant(2).param_names  # a rigid plant has no bending rows: nothing to scale
    np.testing.assert_array_equal(disperse_params(p[:len(rigid)], rigid, values), p[:len(rigid)])
    for name, value, rule in (("bending_mass", 0.0, "> 0"), ("bending_frequency1", -1.0, "> 0"),
                              ("gyro_slope", -0.1, ">= 0")):
        with pytest.raises(ValueError, match=f"dispersed {name} = {value:.6g}: must be {rule}"):
            disperse_params(p, names, {name: value})


def test_other_file_errors_name_the_campaign_file():
    assert error("", head=HEAD.replace("dt = 0.01", "dt = -1")).startswith("mc.toml: simulation.dt = -1: must be > 0")
    assert "montecarlo.case = 'rigid'" in error("", head=HEAD.replace('case = "adaptive"', 'case = "rigid"'))
    assert "montecarlo.bogus" in error("", head=HEAD + "bogus = 1\n")
    no_gust = HEAD.split("[wind.gust]")[0] + "[montecarlo]\n"
    assert "no [wind.gust]" in error("gust_start = { choices = [1.0] }\n", head=no_gust)


def test_what_each_dispersion_does():
    c = load_campaign("montecarlo_small")
    names = ("m", "I_xx", "I_yy", "I_zz", "T", "x_g", "C_N_alpha", "x_cp", "wind_x", "wind_y", "wind_z",
             "m_s1", "x_s1", "omega_y1", "omega_z1", "zeta_y1", "zeta_z1",
             "m_s2", "x_s2", "omega_y2", "omega_z2", "zeta_y2", "zeta_z2")
    p = np.arange(1.0, len(names) + 1)[:, None] * np.ones((1, 3))
    row = {n: k for k, n in enumerate(names)}
    wind = c.scenario.vehicle.wind
    altitude = np.array([500.0, 1000.0, 1200.0])
    out = disperse_params(p, names, {"thrust": 1.1, "cg": 0.2, "slosh_mass1": 2.0, "slosh_frequency": 0.5,
                                     "wind": 2.0, "x_s2": 0.3, "inertia": 1.5}, wind, altitude)
    assert np.allclose(out[row["T"]], 1.1 * p[row["T"]])
    for n in ("x_g", "x_cp", "x_s1"):
        assert np.allclose(out[row[n]], p[row[n]] - 0.2)
    assert np.allclose(out[row["x_s2"]], p[row["x_s2"]] - 0.2 + 0.3)
    assert np.allclose(out[row["m_s1"]], 2 * p[row["m_s1"]]) and np.allclose(out[row["m_s2"]], p[row["m_s2"]])
    for n in ("omega_y1", "omega_z1", "omega_y2", "omega_z2"):
        assert np.allclose(out[row[n]], 0.5 * p[row[n]])
    assert np.allclose(out[row["I_xx"]], 1.5 * p[row["I_xx"]])
    for n in ("I_yy", "I_zz"):  # about the moved CG: parallel-axis theorem
        assert np.allclose(out[row[n]], 1.5 * p[row[n]] - p[row["m"]] * 0.2**2)
    assert np.allclose(out[row["wind_x"]], 2 * p[row["wind_x"]])
    assert np.allclose(out[row["m"]], p[row["m"]]) and np.allclose(out[row["zeta_y1"]], p[row["zeta_y1"]])
    shifted = disperse_params(p, names, {"gust_start": 200.0}, wind, altitude)
    moved = wind_velocity(type(wind)(wind.altitude, wind.wind_x, wind.wind_y,
                                     type(wind.gust)(wind.gust.amplitude, 1000.0, wind.gust.length)), altitude)
    np.testing.assert_allclose(shifted[[row["wind_x"], row["wind_y"], row["wind_z"]]], moved)
    with pytest.raises(ValueError, match="dispersed mass = -1: must be > 0"):
        disperse_params(p, names, {"mass": -1.0})


def test_slosh_frequencies_follow_the_dispersed_specific_force():
    """+5 % thrust, -3 % mass, +20 % slosh mass: the SP-106 frequencies of the dispersed
    specific force (computed afresh from the tanks), times the model-uncertainty term."""
    from slosh.vehicle.mass_properties import tank_slosh
    from slosh.vehicle.schedule import Schedule

    c = load_campaign("montecarlo_small")
    schedule = Schedule(c.scenario.vehicle)
    names = schedule.param_names
    row = {n: k for k, n in enumerate(names)}
    t = np.array([5.0, 40.0, 80.0, 120.0])
    p, accel = schedule.params(t), schedule.accel(t)
    values = {"thrust": 1.05, "mass": 0.97, "slosh_mass": 1.2, "slosh_frequency2": 1.1}
    out = disperse_params(p, names, values, accel=accel)
    slosh = [row[f"m_s{i}"] for i in range(1, schedule.modes + 1)]
    drag = p[row["T"]] - accel * (p[row["m"]] + p[slosh].sum(axis=0))
    a = (1.05 * p[row["T"]] - drag) / (0.97 * p[row["m"]] + 1.2 * p[slosh].sum(axis=0))
    expected = np.concatenate([an.omega for an in tank_slosh(schedule.vehicle, t, a)])
    expected[1] *= 1.1
    for i in range(schedule.modes):
        for axis in "yz":
            np.testing.assert_allclose(out[row[f"omega_{axis}{i + 1}"]], expected[i], rtol=1e-12)
    # thrust alone: about half its change in frequency
    ratio = disperse_params(p, names, {"thrust": 1.05}, accel=accel)[row["omega_y1"]] / p[row["omega_y1"]]
    assert np.all((ratio > 1.024) & (ratio < 1.03)), ratio
    with pytest.raises(ValueError, match="specific force is not positive"):
        disperse_params(p, names, {"thrust": 0.01}, accel=accel)


def test_a_runs_draw_on_top_of_the_truth_gives_the_true_slosh_frequency_of_both(default_schedule):
    """A replayed run flies its scenario's [truth] and then its draw (a tuple of perturbations): its true slosh
    poles are those of the two applied one after the other, here 1.2 then 0.9 on the frequency scale, that is the
    poles of 1.08 at once."""
    from slosh.sim.inputs import slosh_pole_frequency

    t = np.linspace(20.0, 24.0, 5)
    both = slosh_pole_frequency(default_schedule, t, ({"slosh_frequency": 1.2}, {"slosh_frequency": 0.9}))
    np.testing.assert_allclose(both, slosh_pole_frequency(default_schedule, t, {"slosh_frequency": 1.08}), rtol=1e-12)
