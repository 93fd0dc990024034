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


@pytest.mark.parametrize("h", [0.05, 0.5, 1.5, 4.0, 7.8, 30.0])
@pytest.mark.parametrize("modes", [1, 3])
def test_partition_sums_to_liquid_mass_and_keeps_its_centre(h, modes):
    s = cylinder_slosh(R, h, RHO, A, modes)
    m_liquid = RHO * np.pi * R**2 * h
    assert np.all(s.mass > 0) and s.fixed_mass > 0
    assert s.fixed_mass + s.mass.sum() == pytest.approx(m_liquid, rel=1e-12)
    # Slosh-mass heights from Dodge's formula, written out independently here.
    xi = np.array([1.8412, 5.3314, 8.5363])[:modes]
    expected = h / 2 + h / 2 - 2 * R / xi * np.tanh(xi * h / (2 * R))
    np.testing.assert_allclose(s.height, expected, rtol=1e-4, atol=1e-9)
    centre = (s.fixed_mass * s.fixed_height + (s.mass * s.height).sum()) / m_liquid
    assert centre == pytest.approx(h / 2, rel=1e-12)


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
