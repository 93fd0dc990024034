"""SP-106 cylinder slosh analog against published values, limits and conservation."""

import numpy as np
import pytest
from scipy.special import jvp

from slosh.vehicle.sp106 import bessel_roots, cylinder_slosh

R, RHO, A = 1.5, 1141.0, 15.0


def test_roots_are_the_published_zeros_of_j1_prime():
    xi = bessel_roots(3)
    np.testing.assert_allclose(xi, [1.8412, 5.3314, 8.5363], atol=5e-5)
    np.testing.assert_allclose(jvp(1, xi), 0, atol=1e-12)


@pytest.mark.parametrize("h_over_d", [0.25, 0.5, 1.0, 2.0])
def test_first_mode_against_the_published_diameter_form(h_over_d):
    """The handbook constants of the flat-bottomed upright cylinder of diameter d (Abramson, SP-106, ch. 6;
    Dodge 2000, ch. 3): ``m_1 / m_liquid = d / (4.4 h) tanh(3.68 h / d)`` and the frequency parameter
    ``omega_1^2 d / a = 3.68 tanh(3.68 h / d)``, printed to three figures (2 xi_1 = 3.6825)."""
    d = 2 * R
    h = h_over_d * d
    s = cylinder_slosh(R, h, RHO, A, 1)
    m_liquid = RHO * np.pi * R**2 * h
    assert s.mass[0] / m_liquid == pytest.approx(d / (4.4 * h) * np.tanh(3.68 * h / d), rel=5e-4)
    assert s.omega[0] ** 2 * d / A == pytest.approx(3.68 * np.tanh(3.68 * h / d), rel=1.5e-3)


@pytest.mark.parametrize("h_over_d", [0.5, 1.0, 2.0, 4.0])
def test_slosh_mass_station_against_the_published_convective_height(h_over_d):
    """The station against the seismic-code convective height of a circular tank *including base pressure*
    (Housner's model as printed in ACI 350.3-06, sec. 9.3): ``h'_c / h = 1 - (cosh x - 2.01) / (x sinh x)``,
    ``x = 3.68 h / d``. That height carries the whole moment of the mode on the tank; this plant carries
    part of it itself, the weight shift ``m_1 a e_1`` of the displaced mass, whose arm per unit spring
    force is ``a / omega_1^2 = d / (3.68 tanh x)``. So the spring must sit that much lower. The
    published 2.01 (2 in the potential-flow solution) limits the agreement at shallow fills."""
    d = 2 * R
    h = h_over_d * d
    x = 3.68 * h / d
    s = cylinder_slosh(R, h, RHO, A, 1)
    published = h * (1 - (np.cosh(x) - 2.01) / (x * np.sinh(x))) - d / (3.68 * np.tanh(x))
    assert s.height[0] == pytest.approx(published, abs=2e-3 * h)


@pytest.mark.parametrize("h", [0.05, 0.5, 1.5, 4.0, 7.8, 30.0])
def test_static_tilt_moves_the_centre_of_mass_as_hydrostatics_does(h):
    """A steady lateral specific force a_y tilts the free surface by a_y / a, moving the liquid's centre
    of mass sideways by (a_y / a) R^2 / (4 h) (the centroid of the tilted column). In the analog the
    springs stretch by a_y / omega_n^2, so the masses and frequencies together must give
    sum m_n a / omega_n^2 = m_liquid R^2 / (4 h); the series needs many modes."""
    s = cylinder_slosh(R, h, RHO, A, 400)
    m_liquid = RHO * np.pi * R**2 * h
    assert (s.mass / s.omega**2).sum() * A == pytest.approx(m_liquid * R**2 / (4 * h), rel=1e-8)
    assert s.fixed_mass > 0


def test_deep_tank_limit():
    h = 60 * R
    s = cylinder_slosh(R, h, RHO, A, 1)
    xi = 1.8412
    assert s.omega[0] == pytest.approx(np.sqrt(xi * A / R), rel=1e-5)
    # Slosh mass tends to a constant set by the radius alone.
    assert s.mass[0] == pytest.approx(RHO * np.pi * R**3 * 2 / (xi * (xi**2 - 1)), rel=1e-4)
    # Slosh mass 2R/xi below the surface; fixed mass R/(xi (xi^2-1)) below mid-height.
    assert h - s.height[0] == pytest.approx(2 * R / xi, rel=1e-4)
    lever = R / (xi * (xi**2 - 1))
    assert h / 2 - s.fixed_height == pytest.approx(lever, rel=0.05)


def test_shallow_tank_limit():
    h = 1e-4 * R
    s = cylinder_slosh(R, h, RHO, A, 400)
    xi = bessel_roots(400)
    m_liquid = RHO * np.pi * R**2 * h
    # Shallow-water waves: omega = xi sqrt(a h) / R, mass fraction 2 / (xi^2 - 1).
    np.testing.assert_allclose(s.omega[:3], xi[:3] * np.sqrt(A * h) / R, rtol=1e-5)
    np.testing.assert_allclose(s.mass[:3] / m_liquid, 2 / (xi[:3] ** 2 - 1), rtol=1e-5)
    # sum 2 / (xi_n^2 - 1) = 1: the whole of a shallow layer sloshes.
    assert s.mass.sum() / m_liquid == pytest.approx(1, abs=2e-3)
    # l_n = h/2 - (2R/xi) tanh(xi h / 2R) -> -h/2: the slosh masses sit on the bottom.
    np.testing.assert_allclose(s.height[:3], 0, atol=1e-5 * h)


def test_hand_checked_lox_tank_at_lift_off():
    # 63 t of LOX in R = 1.5 m: h = 63000 / (1141 pi 2.25) = 7.811 m, xi h / R = 9.59,
    # so tanh = 1: omega^2 = 1.8412 * 15 / 1.5 = 18.412, omega = 4.2909 rad/s (0.6829 Hz);
    # m_1 = 1141 pi 1.5^3 * 2 / (1.8412 * 2.3900) = 24195.8 / 4.4005 = 5498.5 kg.
    h = 63000 / (1141 * np.pi * 2.25)
    s = cylinder_slosh(R, h, RHO, A, 1)
    assert s.omega[0] == pytest.approx(4.2909, abs=2e-4)
    assert s.omega[0] / (2 * np.pi) == pytest.approx(0.6829, abs=1e-4)
    assert s.mass[0] == pytest.approx(5498.5, abs=1.0)


def test_empty_tank_has_no_slosh():
    s = cylinder_slosh(R, np.array([0.0, 1.0]), RHO, A, 2)
    assert np.all(s.mass[:, 0] == 0) and np.all(s.omega[:, 0] == 0) and s.fixed_mass[0] == 0
    assert np.all(np.isfinite(s.fixed_height))
