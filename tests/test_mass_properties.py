"""Mass properties of the default vehicle: conservation, CG and inertia."""

import numpy as np
import pytest

from slosh.vehicle.definition import load
from slosh.vehicle.mass_properties import fill_height, mass_properties, propellant_mass

V = load("default")
DRY = 22000.0 + 8000.0


def test_mass_conservation():
    t = np.linspace(0, V.burn_time, 301)
    mp = mass_properties(V, t)
    assert mp.total_mass[0] == pytest.approx(DRY + 63000 + 27000)
    assert mp.total_mass[-1] == pytest.approx(DRY)
    np.testing.assert_allclose(np.gradient(mp.total_mass, t), -V.engine.mass_flow, rtol=1e-9)
    # Tanks empty together: the mixture ratio of the flow is that of the loads.
    prop = propellant_mass(V, t)
    np.testing.assert_allclose(-np.gradient(prop[0], t) / -np.gradient(prop[1], t), 63 / 27)


def test_slosh_masses_are_excluded_from_the_rigid_part():
    mp = mass_properties(V, np.array([0.0, 60.0, 120.0]))
    np.testing.assert_allclose(mp.m + mp.slosh_mass.sum(axis=0), mp.total_mass)
    assert np.all(mp.slosh_mass > 0) and np.all(mp.m < mp.total_mass)


@pytest.mark.parametrize("t", [0.0, 50.0, 100.0, 140.0, 149.9])
def test_centre_of_mass_of_everything_is_the_liquids_and_the_structures(t):
    mp = mass_properties(V, t)
    # Independent: each liquid is a uniform column whose centre is at half its height.
    stations = [(i.mass, i.x_cg) for i in V.structure]
    for tank, m in zip(V.tanks, propellant_mass(V, t)):
        stations.append((m, tank.bottom + fill_height(tank, m) / 2))
    expected = sum(m * x for m, x in stations) / sum(m for m, _ in stations)
    total = mp.m * mp.x_cg + (mp.slosh_mass * mp.slosh_station).sum()
    assert total / mp.total_mass == pytest.approx(expected, rel=1e-12)


def test_burnout_inertia_is_the_dry_structure_about_its_cg():
    mp = mass_properties(V, V.burn_time)
    # Hand value: CG (22000*33 + 8000*10) / 30000 = 26.8667 m;
    # I_yy = 276000 + 22000*6.1333^2 + 531000 + 8000*16.8667^2.
    x = (22000 * 33 + 8000 * 10) / 30000
    assert mp.x_cg == pytest.approx(26.86667, abs=1e-5)
    assert mp.I_yy == pytest.approx(276000 + 22000 * (33 - x) ** 2 + 531000 + 8000 * (10 - x) ** 2)
    assert mp.I_xx == pytest.approx(24750 + 18000)


@pytest.mark.parametrize("t", [0.0, 60.0, 140.0])
def test_liquid_adds_no_roll_inertia_but_pitch_inertia(t):
    """Roll: an irrotational liquid in a smooth tank of revolution is not spun, so I_xx is the structure's.

    Pitch: the fixed liquid counts as a solid cylinder at its SP-106 station,
    written here from its mass and station about the rigid-part CG.
    """
    mp = mass_properties(V, t)
    assert mp.I_xx == pytest.approx(24750 + 18000, rel=1e-15)
    from slosh.vehicle.mass_properties import tank_slosh

    items = [(b.mass, b.x_cg, b.I_yy) for b in V.structure]
    for tank, analog, m in zip(V.tanks, tank_slosh(V, t, 0.0), propellant_mass(V, t)):
        h, m0 = fill_height(tank, m), float(analog.fixed_mass)
        items.append((m0, tank.bottom + float(analog.fixed_height), m0 * (tank.radius**2 / 4 + h**2 / 12)))
    x_cg = sum(m * x for m, x, _ in items) / sum(m for m, _, _ in items)
    assert mp.x_cg == pytest.approx(x_cg, rel=1e-14)
    assert mp.I_yy == pytest.approx(sum(i + m * (x - x_cg) ** 2 for m, x, i in items), rel=1e-14)
