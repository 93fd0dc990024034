"""Atmosphere, gravity and wind against published values and closed forms."""

import numpy as np
import pytest
from ambiance import Atmosphere

from slosh.vehicle.definition import Gust, Wind
from slosh.vehicle.environment import G0, R_E, air, density, gravity, speed_of_sound, wind_velocity


def test_standard_atmosphere_published_values():
    # US Standard Atmosphere 1976 tables in geometric altitude: sea level and 11 km.
    assert density(0.0) == pytest.approx(1.2250, rel=1e-4)
    assert speed_of_sound(0.0) == pytest.approx(340.294, rel=1e-5)
    assert density(11000.0) == pytest.approx(0.36480, rel=1e-4)
    assert speed_of_sound(11000.0) == pytest.approx(295.154, rel=1e-5)


def test_table_matches_ambiance():
    h = np.random.default_rng(1).uniform(-5000, 81000, 500)
    rho, sound = air(h)
    atmosphere = Atmosphere(h)
    np.testing.assert_allclose(rho, atmosphere.density, rtol=1e-6)
    np.testing.assert_allclose(sound, atmosphere.speed_of_sound, rtol=1e-7)


def test_above_the_model_the_edge_value_is_held():
    assert density(120e3) == pytest.approx(density(81020.0)) and density(120e3) < 2e-5


def test_gravity_inverse_square():
    assert gravity(0.0) == G0
    assert gravity(R_E) == pytest.approx(G0 / 4)


def test_wind_profile_and_one_minus_cosine_gust():
    profile = Wind(np.array([0.0, 1000.0]), np.array([0.0, 10.0]), np.array([2.0, 2.0]), None)
    np.testing.assert_allclose(wind_velocity(profile, [500.0, 5000.0]), [[5, 10], [2, 2], [0, 0]])
    gusty = Wind(profile.altitude, profile.wind_x, profile.wind_y, Gust(amplitude=8.0, start=2000.0, length=400.0))
    h = np.array([1999.0, 2000.0, 2100.0, 2200.0, 2400.0, 2401.0])
    gust = wind_velocity(gusty, h)[0] - 10.0
    np.testing.assert_allclose(gust, [0, 0, 4, 8, 0, 0], atol=1e-12)
    assert np.all(wind_velocity(None, h) == 0)
