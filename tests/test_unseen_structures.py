"""Two structures the bending design was not made on, flown in the default scenario with the first mode.

``tests/vehicles/stubby_flex.toml`` is short, wide and stiff (first mode 6.4-11.6 Hz); ``soft_flex.toml`` is the
default stage with half its bending stiffness and the gyro further aft (2.1-4.1 Hz, three times the slosh
frequency). On both the designed bending notch must hold the mode: a gain margin of 6 dB and the mode's
structural damping, 0.005, as flown at every design point up to 5 s before burnout. On the stiff one the mode
must also cost the slosh nothing (0.5 dB of the adaptive case's slosh energy, the target of docs/results.md).
The soft one misses that target (docs/bending.md, "Two unseen structures"): the slosh placement does not see
the bending notch's lag.
"""

from functools import cache
from pathlib import Path

import pytest

from slosh.gnc.autopilot import LoopConfig
from slosh.gnc.design import design
from slosh.gnc.prior import BURNOUT_MARGIN_S
from slosh.gnc.stability import bending_margins
from slosh.plant import Plant
from slosh.sim import closed_loop as cl
from slosh.sim.metrics import energy_db, slosh_energy
from slosh.sim.scenario import loads_scenario, read_scenario
from slosh.vehicle.schedule import Schedule

VEHICLES = Path(__file__).parent / "vehicles"


@cache
def _fly(name, bending):
    """The adaptive case of the default scenario on a test vehicle, with ``bending`` modes flown."""
    text, label, _ = read_scenario("default")
    text = text.replace('vehicle = "default"', f'vehicle = "{VEHICLES / name}"').replace(
        "bending = 1 ", f"bending = {bending} ")
    scenario = loads_scenario(text, label, name)
    assert scenario.bending == bending
    schedule = Schedule(scenario.vehicle)
    config = LoopConfig.from_mapping(scenario.autopilot | {"dt": scenario.dt}, scenario.source)
    gains = design(schedule, config)
    flight = cl.run_cases(schedule, scenario, ["adaptive"], gains, config)["adaptive"]
    return schedule, config, gains, flight


@pytest.mark.parametrize("name", ["stubby_flex.toml", "soft_flex.toml"])
def test_the_bending_notch_holds_the_mode_of_a_structure_it_was_not_designed_on(name):
    """Gain margin and closed-loop damping of the first mode in the loop as flown (the flight's own slosh and bending
    notches), at every design point up to 5 s before burnout."""
    schedule, config, gains, flight = _fly(name, 1)
    assert not flight.divergence
    t = gains.t[gains.t <= schedule.trajectory.t[-1] - BURNOUT_MARGIN_S]
    n = flight.notches(t)
    m = bending_margins(schedule, gains, 1, config, t, notch=n["notch"], rho=n["rho"], imu=n["imu"])
    assert m.margin_db[:, 0].min() >= 6.0
    assert m.damping[:, 0].min() >= 0.005


def test_a_stiff_structure_costs_the_slosh_nothing():
    """A mode at 6-12 Hz leaves the adaptive case's slosh energy within 0.5 dB of the rigid plant's, each weighed
    with its own plant's slosh masses and frequencies."""
    energy = []
    for bending in (1, 0):
        schedule, _, _, flight = _fly("stubby_flex.toml", bending)
        p, state = schedule.params(flight.t), flight.part("x")
        rigid, flown = Plant(schedule.modes).index, flight.loop.plant.index
        energy.append(energy_db(slosh_energy(state[flown("e")], state[flown("de")], p[rigid("m_s")],
                                             p[rigid("omega_y")], p[rigid("omega_z")])))
    assert abs(energy[0] - energy[1]) <= 0.5
