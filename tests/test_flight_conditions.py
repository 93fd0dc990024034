"""Flight conditions from the flown state (Schedule.flown_conditions) against the schedule and the tables."""

import numpy as np
import pytest

from slosh.errors import InputError
from slosh.gnc.linear import reference_state
from slosh.sim import inputs as inputs_mod
from slosh.sim import loop as loop_mod
from slosh.sim.scenario import load_scenario
from slosh.vehicle.environment import air, wind_velocity
from slosh.vehicle.schedule import FLOWN_CONDITION_PARAMS, Schedule


@pytest.fixture(scope="module")
def default():
    return Schedule("default")


@pytest.fixture(scope="module")
def flown(default):
    return default.flown_conditions()


def evaluate(fn, x, p):
    return np.asarray(fn(x, p)).ravel()


def test_on_the_nominal_state_the_flown_condition_is_the_scheduled_one(default, flown):
    plant = default.plant
    rows = [plant.index(n) for n in FLOWN_CONDITION_PARAMS]
    others = [k for k in range(len(plant.param_names)) if k not in rows]
    for t in np.random.default_rng(3).uniform(0, default.t_end, 6):
        x, p = reference_state(default, t, default.modes)[:, 0], default.params(t)
        q = evaluate(flown, x, p)
        np.testing.assert_array_equal(q[others], p[others])
        # density from a 25 m table against the schedule's 5 m one; Mach from the state against the trajectory's
        np.testing.assert_allclose(q[rows], p[rows], rtol=1e-6, atol=1e-9)


def test_the_flown_condition_follows_altitude_and_speed(default, flown):
    plant, v = default.plant, default.vehicle
    t = 45.0
    x, p = reference_state(default, t, default.modes)[:, 0], default.params(t)
    x[plant.index("z_I")] -= 1500.0  # 1.5 km higher than the nominal flight
    x[plant.index("velocity")] *= 1.1  # and 10 % faster
    q = dict(zip(plant.param_names, evaluate(flown, x, p)))
    h = -x[plant.index("z_I")]
    rho, sound = air(h)
    assert q["rho"] == pytest.approx(rho, rel=1e-6)
    wind = wind_velocity(v.wind, h)
    np.testing.assert_allclose([q["wind_x"], q["wind_y"], q["wind_z"]], wind, rtol=1e-6, atol=1e-9)
    # the wind triangle in the inertial frame, the rotation about y_I by theta written out
    theta = default.theta(t)
    u, w = x[plant.index("u")], x[plant.index("w")]
    v_inertial = np.array([u * np.cos(theta) + w * np.sin(theta), 0.0, -u * np.sin(theta) + w * np.cos(theta)])
    mach = np.linalg.norm(v_inertial - wind) / sound  # the lookup's 25 m sound table: 3e-9 off this Mach
    assert q["C_A"] == pytest.approx(np.interp(mach, v.aero.mach, v.aero.C_A), rel=1e-7)
    assert q["C_N_alpha"] == pytest.approx(np.interp(mach, v.aero.mach, v.aero.C_N_alpha), rel=1e-7)
    x_cg = v.engine.gimbal_station - p[plant.index("x_g")]
    assert q["x_cp"] == pytest.approx(np.interp(mach, v.aero.mach, v.aero.x_cp) - x_cg, rel=1e-7)
    assert q["rho"] < 0.9 * p[plant.index("rho")]  # the lookup really moved


def test_one_loop_step_is_the_same_on_numpy_and_casadi_with_flown_conditions(tmp_path):
    path = tmp_path / "flown.toml"
    path.write_text('vehicle = "default"\n[simulation]\nflight_conditions = "flown"\n')
    scenario = load_scenario(path)
    schedule = Schedule(scenario.vehicle)
    from slosh.gnc.autopilot import LoopConfig
    from slosh.gnc.design import design

    config = LoopConfig.from_mapping(scenario.autopilot | {"dt": scenario.dt}, scenario.source)
    loop = loop_mod.make_loop("pid", schedule, scenario, config)
    assert loop.conditions is not None
    fi = inputs_mod.flight_inputs(schedule, scenario, loop, design(schedule, config), schedule.t_start + 0.05)
    state = inputs_mod.initial_state(loop, schedule, scenario)
    state[:loop.n_x] = reference_state(schedule, 30.0, schedule.modes)[:, 0]
    sx = loop_mod.step_function(loop, loop_mod.casadi_ops(schedule.plant), "one")
    new_sx, out_sx = (np.asarray(a).ravel() for a in sx(state, fi.inputs[:, 0]))
    new_np, out_np = loop_mod.step(loop, state, fi.inputs[:, 0], loop_mod.numpy_ops(schedule.plant))
    np.testing.assert_allclose(new_np, new_sx, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(out_np, out_sx, rtol=1e-12, atol=1e-12)


def test_a_bad_flight_conditions_option_is_one_line(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text('vehicle = "default"\n[simulation]\nflight_conditions = "flwn"\n')
    with pytest.raises(InputError, match="simulation.flight_conditions = 'flwn': must be \"nominal\" or \"flown\""):
        load_scenario(path)


def test_a_campaign_refuses_flown_conditions_that_would_discard_its_dispersions(tmp_path):
    from slosh.campaign.dispersion import loads_campaign

    text = ('vehicle = "default"\n[simulation]\nflight_conditions = "flown"\n'
            '[dispersions]\nC_N_alpha = { distribution = "normal", sigma = 0.1, mean = 1.0 }\n')
    with pytest.raises(InputError, match="simulation.flight_conditions = 'flown': .*dispersions of C_N_alpha"):
        loads_campaign(text, "c.toml", "c")
