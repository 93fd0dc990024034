"""Tests of the sampled-loop analysis: margins, pole placement with negligible lags, slosh damping."""

import dataclasses
from functools import cache
from pathlib import Path

import control
import numpy as np
import pytest
from conftest import shared_schedule
from scipy.optimize import linear_sum_assignment

from slosh.gnc import root_locus, sampled_loop
from slosh.gnc.autopilot import LoopConfig, second_order_lowpass
from slosh.gnc.design import design
from slosh.gnc.linear import linearize, slosh_modes
from slosh.gnc.placement import (
    HYSTERESIS,
    design_placement,
    lightest_as_flown,
    lightest_damping,
    placement_table,
)
from slosh.gnc.prior import slosh_prior
from slosh.gnc.sections import FixedNotch
from slosh.gnc.stability import open_loop, rigid_margins, slosh_damping, slosh_dampings, tf_arrays
from slosh.sim.loop import lift_off_frequency
from slosh.vehicle.perturbation import disperse_params
from slosh.vehicle.schedule import Schedule

CONFIG = LoopConfig()
TIMES = {"default": np.linspace(0.0, 149.0, 7), "textbook": np.array([0.0, 50.0, 100.0])}


@cache
def schedule_of(name):
    """One shared Schedule per vehicle (flying the trajectory is the slow part); not to be modified."""
    return shared_schedule(name)


@pytest.fixture(scope="module", params=["default", "textbook"])
def designed(request):
    schedule = schedule_of(request.param)
    return schedule, design(schedule, CONFIG, TIMES[request.param])


def test_rigid_loop_meets_margins_at_every_point(designed):
    """python-control's stability_margins of the loop assembled by control.interconnect (a second formulation of
    the loop and a second margin routine) give rigid_margins' numbers at every design point, and these meet the
    targets: GM >= 6 dB, PM >= 30 deg, gain-reduction margin >= 6 dB where aero-unstable; the closed loop's
    eigenvalues lie inside the unit circle."""
    schedule, gains = designed
    m = rigid_margins(schedule, gains, CONFIG)
    omega = np.geomspace(1e-3, 0.999 * np.pi / CONFIG.dt, 1000)
    for k, t in enumerate(gains.t):
        loop = _interconnected_loop(linearize(schedule, t).pitch_tf_rigid, schedule.vehicle.actuator, gains.at(t),
                                    CONFIG)
        assert np.abs(control.feedback(loop, 1).poles()).max() < 1
        # the FRD form: the polynomial form of stability_margins loses the poles clustered at z = 1
        gm, pm, *_ = control.stability_margins(control.frd(loop, omega), returnall=True)
        upper, pm = 20 * np.log10(gm[gm > 1].min()), pm.min()
        low = -20 * np.log10(gm[gm < 1].max()) if np.any(gm < 1) else np.inf
        assert (upper, pm, low) == pytest.approx((m.gm_db[k], m.pm_deg[k], m.gm_low_db[k]), abs=1e-4)
        assert upper >= CONFIG.gm_min_db and pm >= CONFIG.pm_min_deg
        if gains.mu_alpha[k] > 0:
            assert low >= CONFIG.gm_min_db


def test_gain_margins_put_a_closed_loop_pole_on_the_unit_circle():
    """Scaling the loop by the reported upper (or reduction) margin makes max |z| = 1 (1e-3)."""
    schedule = schedule_of("default")
    gains = design(schedule, CONFIG, [50.0])
    m = rigid_margins(schedule, gains, CONFIG)
    loop = open_loop(linearize(schedule, 50.0).pitch_tf_rigid, schedule.vehicle.actuator, gains.at(50.0), CONFIG)
    for db in (m.gm_db[0], -m.gm_low_db[0]):
        radius = np.abs(control.feedback(10 ** (db / 20) * loop, 1).poles()).max()
        assert radius == pytest.approx(1.0, abs=1e-3)


def test_textbook_poles_on_target_with_negligible_lags():
    """dt = 1 ms, no delay, filters and actuator at 2000 rad/s: rigid poles within 1 % of the target."""
    schedule = Schedule("textbook")
    fast = dataclasses.replace(schedule.vehicle.actuator, natural_frequency=2000.0)
    schedule.vehicle = dataclasses.replace(schedule.vehicle, actuator=fast)
    cfg = LoopConfig(dt=1e-3, gyro_omega=2000.0, bending_omega=2000.0, delay_steps=0)
    gains = design(schedule, cfg, [10.0])
    z = control.feedback(open_loop(linearize(schedule, 10.0).pitch_tf_rigid, fast, gains.at(10.0), cfg), 1).poles()
    s = np.log(z.astype(complex)) / cfg.dt
    wc, zc = cfg.omega_c, cfg.zeta_c
    for target in (wc * (-zc + 1j * np.sqrt(1 - zc**2)), -cfg.integral_fraction * wc):
        assert np.min(np.abs(s - target)) < 0.01 * abs(target)


def _interconnected_loop(pitch_tf, actuator, gains, cfg, notch_hz=()):
    """The loop broken at the actuator input, assembled by control.interconnect from named blocks."""
    dt, (kp, ki, kd) = cfg.dt, gains
    wa, za = actuator.natural_frequency, actuator.damping
    act = control.ss(control.tf([wa**2], [1, 2 * za * wa, wa**2]), inputs="u", outputs="d", name="act")
    body = control.ss(pitch_tf, inputs="d", outputs="q", name="body")
    integ = control.ss(control.tf([1], [1, 0]), inputs="q", outputs="theta", name="integ")
    plant = control.sample_system(control.interconnect([act, body, integ], inputs="u", outputs=["q", "theta"]),
                                  dt, method="zoh")
    plant = control.ss(plant, inputs="u", outputs=["q", "theta"], name="plant")
    blocks, signal_in = [plant], "q"
    stages = [second_order_lowpass(cfg.gyro_omega, cfg.gyro_zeta, dt),
              second_order_lowpass(cfg.bending_omega, cfg.bending_zeta, dt)]
    stages += [FixedNotch(dt, f).coefficients() for f in notch_hz]
    for i, (b, a) in enumerate(stages):
        blocks.append(control.tf(b, a, dt, inputs=signal_in, outputs=f"r{i}", name=f"filter{i}"))
        signal_in = f"r{i}"
    blocks.append(control.tf([kd], [1], dt, inputs=signal_in, outputs="d_rate", name="kd"))
    blocks.append(control.tf([kp + ki * dt, -kp], [1, -1], dt, inputs="theta", outputs="d_att", name="pi"))
    blocks.append(control.summing_junction(inputs=["d_rate", "d_att"], output="cmd", dt=dt))
    blocks.append(control.tf([1], [1] + [0] * cfg.delay_steps, dt, inputs="cmd", outputs="loop", name="delay"))
    return control.interconnect(blocks, inputs="u", outputs="loop")


@pytest.mark.parametrize("slosh, notch_hz", [(False, ()), (True, ()), (True, (0.7, 0.9))])
def test_closed_loop_poles_equal_interconnect(slosh, notch_hz):
    """The assembly's poles equal those of control.interconnect of the blocks.

    2e-6 in z: the filter, integrator and rigid poles cluster within 0.01 of
    z = 1 at 100 Hz, where eigenvalues of two different realizations differ
    by about 1e-7 (5e-7 on the slosh poles, i.e. 1e-5 in damping ratio).
    """
    schedule = schedule_of("default")
    lin = linearize(schedule, 60.0)
    g = lin.pitch_tf if slosh else lin.pitch_tf_rigid
    gains = (0.85, 0.16, 0.59)
    mine = control.feedback(open_loop(g, schedule.vehicle.actuator, gains, CONFIG, notch_hz), 1).poles()
    ref = control.feedback(_interconnected_loop(g, schedule.vehicle.actuator, gains, CONFIG, notch_hz), 1).poles()
    assert mine.size == ref.size
    rows, cols = linear_sum_assignment(np.abs(mine[:, None] - ref[None, :]))
    assert np.abs(mine[rows] - ref[cols]).max() < 2e-6


@pytest.mark.parametrize("vehicle, omega_c, times", [("default", CONFIG.omega_c, [110.0, 125.0]),
                                                      ("textbook", 0.7, [0.0])])
def test_tracking_notch_beats_pid_alone_where_pid_alone_is_unstable(vehicle, omega_c, times):
    """Where a slosh mode's closed-loop damping under PID alone is negative, the tracking notch's is higher.

    The textbook slosh (2.1 rad/s) needs the attitude bandwidth well below it: see the next test.
    """
    schedule = schedule_of(vehicle)
    config = dataclasses.replace(CONFIG, omega_c=omega_c)
    gains = design(schedule, config)
    pid = slosh_damping(schedule, gains, config, times)
    tracking = slosh_damping(schedule, gains, config, times, notch="tracking")
    unstable = pid.damping < 0
    assert unstable.any()
    assert (tracking.damping[unstable] > pid.damping[unstable]).all()
    assert (tracking.damping > 0).all()


def test_a_notch_too_close_to_the_attitude_bandwidth_destabilizes():
    """Textbook at 1.5 rad/s: the notch's own poles near 2 rad/s go unstable, faster than PID alone.

    The closed-loop simulation shows the same growth (tests/test_closed_loop.py).
    """
    schedule = schedule_of("textbook")
    gains = design(schedule, CONFIG)
    pid = slosh_damping(schedule, gains, CONFIG, [10.0])
    tracking = slosh_damping(schedule, gains, CONFIG, [10.0], notch="tracking")
    assert tracking.damping[0, 0] < pid.damping[0, 0] < 0
    loop = open_loop(linearize(schedule, 10.0).pitch_tf, schedule.vehicle.actuator, gains.at(10.0), CONFIG,
                     tuple(tracking.open_loop_frequency[0]))
    poles = control.feedback(loop, 1).poles()
    worst = np.log(poles.astype(complex)).real.max() / CONFIG.dt
    assert worst == pytest.approx(-tracking.damping[0, 0] * 2 * np.pi * tracking.frequency[0, 0], rel=1e-6)


def test_open_loop_slosh_poles_are_the_start_of_tracking(designed):
    """With zero gains the 'closed-loop' slosh poles are the plant's (linearize's frequency and damping)."""
    schedule, gains = designed
    zero = dataclasses.replace(gains, kp=0 * gains.kp, ki=0 * gains.ki, kd=0 * gains.kd)
    d = slosh_damping(schedule, zero, CONFIG, gains.t[:2])
    np.testing.assert_allclose(d.frequency, d.open_loop_frequency, rtol=1e-9)
    np.testing.assert_allclose(d.damping, d.open_loop_damping, rtol=1e-6)


def test_bad_notch_argument():
    schedule = schedule_of("textbook")
    gains = design(schedule, CONFIG, [0.0])
    with pytest.raises(ValueError, match="notch = 'adaptive'"):
        slosh_damping(schedule, gains, CONFIG, notch="adaptive")


def test_a_per_point_notch_list_is_the_fixed_notch_at_each_point():
    """The flown-filter form (one tuple per point) gives the fixed notch's damping when it holds that notch."""
    schedule = schedule_of("default")
    gains = design(schedule, CONFIG, [20.0, 90.0])
    fixed = slosh_damping(schedule, gains, CONFIG, gains.t, 0.68)
    flown = slosh_damping(schedule, gains, CONFIG, gains.t, [(0.68,), (0.68,)])
    np.testing.assert_allclose(flown.damping, fixed.damping, rtol=1e-12)
    none = slosh_damping(schedule, gains, CONFIG, gains.t, [(float("nan"),), ()])
    np.testing.assert_allclose(none.damping, slosh_damping(schedule, gains, CONFIG, gains.t).damping, rtol=1e-12)


VEHICLES = {name: str(Path(__file__).parent / "vehicles" / f"{name}.toml") for name in ("slender", "wide", "threetank")}


@pytest.mark.parametrize("name", ["default", *VEHICLES])
def test_prior_band_holds_every_slosh_pole_of_the_dispersed_tanks(name):
    """The band holds each mode's pole up to 5 s before burnout with the tanks' frequencies dispersed by +-15 %
    (the Monte Carlo default's range), each pole computed on the dispersed plant: through the coupling with the
    rigid body a pole does not move by the tank's 15 % exactly. The prior is linearize's lowest pole."""
    schedule = schedule_of(VEHICLES.get(name, name))
    prior = slosh_prior(schedule)
    t = np.linspace(schedule.t_start, schedule.t_end - 5.0, 30)
    lin = linearize(schedule, t)
    for scale in (0.85, 1.15):
        dispersed = disperse_params(schedule.params(t), schedule.param_names, {"slosh_frequency": scale})
        f, _ = slosh_modes(dispersed, lin.u0, schedule.modes)
        assert prior.f_min <= np.nanmin(f) and np.nanmax(f) <= prior.f_max
    np.testing.assert_allclose(prior.at(t), np.asarray(lin.slosh_frequency).min(axis=1), rtol=0.02)  # on a 2 s grid


@cache
def placement_of(name, omega_c):
    schedule = schedule_of(VEHICLES.get(name, name))
    config = dataclasses.replace(CONFIG, omega_c=omega_c)
    gains = design(schedule, config)
    return schedule, config, gains, design_placement(schedule, gains, config, slosh_prior(schedule))


PLACED = [("textbook", 0.7), ("default", CONFIG.omega_c), ("slender", CONFIG.omega_c), ("wide", CONFIG.omega_c),
          ("threetank", CONFIG.omega_c)]


@pytest.mark.parametrize("name, omega_c", PLACED)
def test_scheduled_placement_never_worse_than_the_fixed_notch(name, omega_c):
    """Linear analysis over the flight: the scheduled shape's lightest pole over the flight is at least as
    damped as with the fixed notch, a design it does not choose among (scored by python-control's
    interconnection, a second formulation of the loop)."""
    schedule, config, gains, placement = placement_of(name, omega_c)
    lin = linearize(schedule, placement.t)
    fixed = np.array([lightest_damping(open_loop(lin.pitch_tf[k], schedule.vehicle.actuator, gains.at(t), config,
                                                 (lift_off_frequency(schedule),)), config.dt, placement.f_top)
                      for k, t in enumerate(placement.t)])
    # the fixed notch knows its frequency; the scheduled shape is compared on the nominal estimate too, each
    # point's notch at its pole as flown (the estimate times that pole's scheduled ratio), through python-control
    offset, rho = placement.at(placement.t)
    f = offset * slosh_prior(schedule).at(placement.t)
    nominal = np.array([lightest_damping(open_loop(lin.pitch_tf[k], schedule.vehicle.actuator, gains.at(t), config,
                                                   (f[k],) if f[k] > 0 else (), rho[k]), config.dt, placement.f_top)
                        for k, t in enumerate(placement.t)])
    assert nominal.min() >= fixed.min()
    assert np.all(nominal >= fixed - 2 * HYSTERESIS)


def test_placement_on_a_higher_pole_where_the_lowest_one_is_not_the_mode_that_matters():
    """Three-tank test vehicle: the lowest pole is the small MMH tank's; late in the flight PID alone
    destabilizes a heavier tank's mode far above it, which no notch placed relative to the lowest pole
    reaches (its best shape there leaves an unstable pole), and the scheduled placement moves the notch to
    the higher pole and keeps the closed loop stable (every eigenvalue of python-control's loop with the
    scheduled shape inside the unit circle). The shape on a higher pole sits at the estimate times that pole's
    scheduled ratio to the lowest."""
    schedule, config, gains, placement = placement_of("threetank", CONFIG.omega_c)
    lowest = np.array([m == 0 for m, _, _ in placement.candidates])
    assert placement.damping[lowest].max(axis=0).min() < 0
    assert np.any(placement.mode > 0)
    prior = slosh_prior(schedule)
    lin = linearize(schedule, placement.t)
    offset, rho = placement.at(placement.t)
    f = offset * prior.at(placement.t)
    for k, t in enumerate(placement.t):
        loop = open_loop(lin.pitch_tf[k], schedule.vehicle.actuator, gains.at(t), config, (f[k],) if f[k] > 0 else (),
                         rho[k])
        assert np.abs(control.feedback(loop, 1).poles()).max() < 1
    poles = prior.poles(placement.t)
    np.testing.assert_allclose(poles[0], np.asarray(linearize(schedule, placement.t).slosh_frequency).min(axis=1),
                               rtol=0.02)
    offset, _ = placement.at(placement.t)
    k = np.flatnonzero(placement.mode > 0)
    np.testing.assert_allclose(offset[k] * poles[0, k], placement.offset[k] * poles[placement.mode[k], k],
                               rtol=1e-3)  # the ratio is interpolated on the prior's 2 s grid


def test_batched_placement_scores_equal_python_control_interconnection():
    """Candidates of the batched table against feedback(open_loop(...)) at a few points, the estimate 10 % low."""
    schedule, config, gains, placement = placement_of("default", CONFIG.omega_c)
    t = placement.t[[0, 20, 40]]
    candidates = ((0.0, 0.98), (0.7, 0.98), (1.0, 0.95))
    f = 0.9 * slosh_prior(schedule).at(t)
    table = placement_table(schedule, gains, config, t, f, candidates, placement.f_top)
    lin = linearize(schedule, t)
    for c, (offset, rho) in enumerate(candidates):
        for k in range(t.size):
            loop = open_loop(lin.pitch_tf[k], schedule.vehicle.actuator, gains.at(t[k]), config,
                             (offset * f[k],) if offset else (), rho)
            assert table[c, k] == pytest.approx(lightest_damping(loop, config.dt, placement.f_top), abs=1e-6)


def test_lightest_pole_as_flown_equals_python_control_and_marks_what_was_not_flown():
    """Per point one notch (or none, or not flown): the batched lightest pole of any kind equals
    lightest_damping(open_loop(...)) through python-control, the second formulation of the loop."""
    schedule, config, gains, placement = placement_of("default", CONFIG.omega_c)
    t = placement.t[[2, 15, 30, 38]]
    f = np.array([0.0, 0.9, 0.75, np.nan])
    rho = np.array([0.98, 0.95, 0.98, 0.97])
    got = lightest_as_flown(schedule, gains, config, t, f, rho, placement.f_top)
    lin = linearize(schedule, t)
    for k in range(3):
        loop = open_loop(lin.pitch_tf[k], schedule.vehicle.actuator, gains.at(t[k]), config,
                         (f[k],) if f[k] > 0 else (), rho[k])
        assert got[k] == pytest.approx(lightest_damping(loop, config.dt, placement.f_top), abs=1e-6)
    assert np.isnan(got[3])


def test_scheduled_placement_keeps_a_notch_near_the_mode_where_pid_alone_destabilizes_it():
    """Textbook vehicle (PID alone unstable slosh over the flight): a notch within 20 % of the mode throughout
    (gain stabilization); the shape between design points is the nearest point's."""
    schedule, config, gains, placement = placement_of("textbook", 0.7)
    assert slosh_damping(schedule, gains, config, placement.t).damping.min() < 0
    assert np.all((placement.offset >= 0.8) & (placement.offset <= 1.2))
    _, _, _, placement = placement_of("default", CONFIG.omega_c)
    mid = 0.5 * (placement.t[:-1] + placement.t[1:])
    on_lowest = placement.mode[:-1] == 0
    offset, rho = placement.at(mid - 1e-6)
    np.testing.assert_array_equal(offset[on_lowest], placement.offset[:-1][on_lowest])
    np.testing.assert_array_equal(rho, placement.rho[:-1])
    assert placement.at([placement.t[-1] + 10.0])[0][0] == placement.offset[-1]


def test_lightest_damping_is_the_slosh_damping_of_pid_alone_where_slosh_is_lightest():
    """With no notch the lightest pole below 3 Hz of the default vehicle at 60 s is a slosh mode."""
    schedule = schedule_of("default")
    gains = design(schedule, CONFIG, [60.0])
    loop = open_loop(linearize(schedule, [60.0]).pitch_tf[0], schedule.vehicle.actuator, gains.at(60.0), CONFIG)
    expected = slosh_damping(schedule, gains, CONFIG, [60.0]).damping.min()
    assert lightest_damping(loop, CONFIG.dt, 3.0) == pytest.approx(expected, rel=1e-6)


def _track_by_assignment(loop, start, steps=100):
    """The root-locus tracking of slosh_damping with the assignment solver at every step and time."""
    current = []
    for eig, s in zip(np.linalg.eigvals(loop[0]), start):
        rows, cols = linear_sum_assignment(np.abs(s[:, None] - eig[None, :]))
        current.append(eig[cols[np.argsort(rows)]])
    for k in np.linspace(0, 1, steps + 1)[1:]:
        for j, eig in enumerate(np.linalg.eigvals(sampled_loop.closed_loop_matrix(loop, k))):
            eig = eig[eig.imag >= 0]
            rows, cols = linear_sum_assignment(np.abs(current[j][:, None] - eig[None, :]))
            current[j] = eig[cols[np.argsort(rows)]]
    return np.array(current)


def test_tracking_takes_the_poles_the_assignment_solver_takes():
    """The batched matching of the root locus picks, at every gain step, the eigenvalues linear_sum_assignment picks:
    on the loop with a notch on the mode (its own poles close by) and on crafted near ties."""
    schedule = schedule_of("default")
    t = np.array([10.0, 60.0, 110.0, 140.0])
    gains = design(schedule, CONFIG, t)
    lin = linearize(schedule, t)
    (ks, num, den), = tf_arrays(lin.pitch_tf)
    loop = sampled_loop.loop_matrices(num, den, schedule.vehicle.actuator, gains.at(t[ks]), CONFIG,
                                      np.asarray(lin.slosh_frequency)[ks, :1], 0.9)
    f, z = np.asarray(lin.slosh_frequency)[ks], np.asarray(lin.slosh_damping)[ks]
    start = np.exp(2 * np.pi * f * (-z + 1j * np.sqrt(1 - z**2)) * CONFIG.dt)
    tracked, closed = root_locus.track(loop, start)
    np.testing.assert_array_equal(tracked, _track_by_assignment(loop, start))
    np.testing.assert_array_equal(closed, np.linalg.eigvals(sampled_loop.closed_loop_matrix(loop)))
    rng = np.random.default_rng(5)
    eig = rng.normal(size=(200, 9)) + 1j * np.abs(rng.normal(size=(200, 9))) * np.r_[np.ones(6), -np.ones(3)]
    previous = eig[:, :2] + 1e-3 * rng.normal(size=(200, 2))
    previous[:50, 1] = previous[:50, 0]  # both poles nearest the same eigenvalue
    previous[50:100, 0] = 0.5 * (eig[50:100, 0] + eig[50:100, 1])  # equally near two
    previous[100:150, 0] = eig[100:150, 7]  # nearest one below the real axis
    for upper in (False, True):
        expected = []
        for p, e in zip(previous, eig):
            e = e[e.imag >= 0] if upper else e
            rows, cols = linear_sum_assignment(np.abs(p[:, None] - e[None, :]))
            expected.append(e[cols[np.argsort(rows)]])
        np.testing.assert_array_equal(root_locus.match(previous, eig, upper), np.array(expected))


def test_a_strided_step_needs_every_pole_clearly_nearest_its_own_continuation():
    """unambiguous: each pole's nearest upper-half eigenvalue nearer than AMBIGUITY times the next one."""
    previous = np.array([[0.5 + 0.5j]])
    near, far = previous[0, 0] + 0.01, previous[0, 0] + 0.2
    assert root_locus.unambiguous(previous, np.array([[near, far, np.conj(near)]]))
    assert not root_locus.unambiguous(previous, np.array([[near, previous[0, 0] - 0.03]]))  # 0.01 / 0.03 > 0.25
    # the conjugate below the real axis is no candidate, however near
    assert root_locus.unambiguous(np.array([[0.9 + 1e-3j]]), np.array([[0.9 + 2e-3j, 0.9 - 1e-3j, 0.5 + 0.3j]]))


def test_several_analyses_on_one_linearization_equal_each_alone():
    """slosh_dampings (one linearization, shared and stacked loops) gives each analysis's slosh_damping exactly."""
    schedule = schedule_of("default")
    gains = design(schedule, CONFIG, [20.0, 60.0, 100.0, 140.0])
    analyses = {"pid": {}, "fixed": {"notch": 0.68, "rho": 0.9}, "tracking": {"notch": "tracking"},
                "flown": {"notch": [(0.7,), (), (float("nan"),), (0.9,)], "rho": [0.9, 0.95, 0.95, 0.98]},
                "pid again": {"notch": [(), (), (), ()]}}
    together = slosh_dampings(schedule, gains, analyses, CONFIG)
    for name, kwargs in analyses.items():
        alone = slosh_damping(schedule, gains, CONFIG, **kwargs)
        np.testing.assert_array_equal(together[name].damping, alone.damping)
        np.testing.assert_array_equal(together[name].frequency, alone.frequency)
        assert together[name].notch_hz == alone.notch_hz
    np.testing.assert_array_equal(together["pid again"].damping, together["pid"].damping)
