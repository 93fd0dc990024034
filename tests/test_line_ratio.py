"""Where the closed loop puts each slosh line, against python-control's closed loop and the model it scales."""

import dataclasses

import control
import numpy as np
import pytest
from conftest import shared_schedule

from slosh.gnc.autopilot import LoopConfig
from slosh.gnc.design import design
from slosh.gnc.linear import linearize, slosh_poles
from slosh.gnc.prior import slosh_prior
from slosh.gnc.stability import line_ratio, open_loop
from slosh.sim.inputs import true_params

CONFIG = LoopConfig()
TIMES = np.array([30.0, 90.0, 120.0])


@pytest.fixture(scope="module")
def design_model():
    schedule = shared_schedule("default")
    gains = design(schedule, CONFIG)
    # a notch 5 % above the estimate, then none: the ratio's property does not need the designed placement
    return schedule, gains, slosh_prior(schedule), (np.array([1.05, 1.05, 0.0]), np.full(TIMES.size, 0.9))


def _branch_end(loop, z, steps=400):
    """Follow the closed-loop pole of ``feedback(k L, 1)`` that starts at the open-loop pole ``z`` from k = 0 to 1."""
    a, b, c, d = (np.asarray(m) for m in control.ssdata(loop))
    for k in np.linspace(0.0, 1.0, steps + 1)[1:]:
        # u = -k y, y = C x + D u: x+ = (A - k B C / (1 + k D)) x
        poles = np.linalg.eigvals(a - k * b @ c / (1 + k * d[0, 0]))
        z = poles[np.argmin(np.abs(poles - z))]
    return z


def test_the_ratio_ends_the_branch_of_each_open_loop_slosh_pole_of_python_controls_loop(design_model):
    """At each scale, the loop python-control assembles (``open_loop``) with the plant of ``slosh_frequency = s``
    and the notch where it flies, its gain raised from 0 to 1 in fine steps: the pole that starts on each open-loop
    slosh pole ends on the closed-loop line, whose damped frequency over the open-loop natural frequency is the
    ratio. (The nearest closed-loop pole is not: the notch's own poles sit beside the slosh.)"""
    schedule, gains, prior, (offset, width) = design_model
    scales = (0.8, 1.2)
    ratio = line_ratio(schedule, gains, CONFIG, prior, (offset, width), TIMES, scales)
    for i, s in enumerate(scales):
        lin = linearize(schedule.perturbed({"slosh_frequency": s}), TIMES)
        for k, t in enumerate(TIMES):
            notch = (offset[k] * s * prior.at([t])[0],) if offset[k] > 0 else ()  # offset 0: no notch there
            loop = open_loop(lin.pitch_tf[k], schedule.vehicle.actuator, gains.at(t), CONFIG, notch, width[k])
            expected = []
            for f, zeta in sorted(zip(lin.slosh_frequency[k], lin.slosh_damping[k])):
                z = np.exp(2 * np.pi * f * CONFIG.dt * (-zeta + 1j * np.sqrt(1 - zeta**2)))
                line = np.log(_branch_end(loop, z)) / CONFIG.dt
                expected.append(abs(line.imag) / (2 * np.pi) / f)
            assert np.allclose(ratio.ratio[:, i, k], expected, rtol=1e-5)


def test_without_feedback_the_line_is_the_pole(design_model):
    """A case without the effect: with gains a millionth of the design's the closed loop is the open one."""
    schedule, gains, prior, notch = design_model
    weak = dataclasses.replace(gains, kp=gains.kp * 1e-6, ki=gains.ki * 1e-6, kd=gains.kd * 1e-6)
    ratio = line_ratio(schedule, weak, CONFIG, prior, notch, TIMES, (1.0,)).ratio
    zeta = np.sort(linearize(schedule, TIMES).slosh_damping, axis=1).T  # the open loop rings at its damped frequency
    assert np.allclose(ratio[:, 0], np.sqrt(1 - zeta**2), atol=1e-5)


def test_a_perturbed_schedule_flies_the_nominal_trajectory_with_the_changed_plant():
    """``perturbed`` changes the parameters only, by the dispersions' physics: the slosh scale multiplies every
    tank frequency, and two changes apply in order."""
    schedule = shared_schedule("default")
    t = np.linspace(0.0, 140.0, 8)
    truth = schedule.perturbed({"slosh_frequency": 1.3})
    ix = schedule.plant.index
    assert np.allclose(truth.params(t)[ix("omega_z")], 1.3 * schedule.params(t)[ix("omega_z")], rtol=1e-12)
    assert np.array_equal(truth.altitude(t), schedule.altitude(t))
    both = ({"slosh_frequency": 1.3}, {"slosh_frequency": 1 / 1.3})
    assert np.allclose(truth.perturbed(both[1]).params(t), true_params(schedule, t, both), rtol=0, atol=0)
    assert np.allclose(true_params(schedule, t, both), schedule.params(t), rtol=1e-12)
    assert truth.params(50.0).shape == (len(schedule.param_names),)
    assert np.array_equal(schedule.perturbed({}).params(t), schedule.params(t))
    # the poles follow the tanks: a frequency scale moves them by about that scale (the coupling with the rigid body
    # moves them 5-20 % off the tank frequencies, by amounts that change with the frequency)
    assert np.allclose(slosh_poles(truth, t) / slosh_poles(schedule, t), 1.3, rtol=0.05)
