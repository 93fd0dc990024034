"""Spring-mass slosh analog of an upright cylindrical tank with a flat bottom.

Formulas of NASA SP-106 (Abramson, *The Dynamic Behavior of Liquids in Moving
Containers*, 1966, ch. 6) for a liquid of fill height ``h`` in a tank of radius
``R`` under the axial specific force ``a`` (thrust minus drag, over mass; not net
of gravity). Mode ``n`` uses the ``n``-th root ``xi_n`` of ``J1'(xi) = 0``
(1.8412, 5.3314, 8.5363, ...):

- frequency ``omega_n**2 = (xi_n a / R) tanh(xi_n h / R)``;
- slosh mass ``m_n = m_liquid 2 R tanh(xi_n h / R) / (xi_n (xi_n**2 - 1) h)``;
- slosh-mass height above the liquid's centre of mass
  ``l_n = h/2 - (2 R / xi_n) tanh(xi_n h / (2 R))``, the form of Dodge's update
  of SP-106 (F. T. Dodge, *The New "Dynamic Behavior of Liquids in Moving
  Containers"*, Southwest Research Institute, 2000). It belongs to a model whose
  slosh masses feel the axial specific force themselves, so the moment
  ``m_n a e_n`` of a displaced mass is carried by the vehicle equations, as it
  is in this project's plant (every mass feels gravity and the thrust-induced
  acceleration acts on the point masses through the equations of motion);
  Equivalently, the station is the convective height including base pressure
  of Housner's circular-tank model (as printed in ACI 350.3-06, sec. 9.3),
  lowered by the arm ``a / omega_n**2`` of that weight shift;
- the fixed (non-sloshing) mass ``m_0 = m_liquid - sum m_n`` sits where the
  liquid's centre of mass is preserved: ``m_0 l_0 + sum m_n l_n = 0``.

Heights returned here are measured up from the tank bottom.
"""

from dataclasses import dataclass

import numpy as np
from scipy.special import jnp_zeros

__all__ = ["bessel_roots", "SloshAnalog", "cylinder_slosh"]


def bessel_roots(modes):
    """First ``modes`` roots ``xi_n`` of ``J1'(xi) = 0``.

    Parameters
    ----------
    modes : int
        Number of roots, at least 1.

    Returns
    -------
    numpy.ndarray
        Shape ``(modes,)``, increasing (1.8412, 5.3314, 8.5363, ...).
    """
    return jnp_zeros(1, modes)


@dataclass(frozen=True)
class SloshAnalog:
    """Spring-mass analog of one tank's liquid.

    Mode arrays have shape ``(modes,) + shape(h)``; the others ``shape(h)``.

    Attributes
    ----------
    omega : numpy.ndarray
        Slosh natural frequencies, rad/s.
    mass : numpy.ndarray
        Slosh masses, kg.
    height : numpy.ndarray
        Slosh-mass heights above the tank bottom, m.
    fixed_mass : numpy.ndarray
        Non-sloshing liquid mass, kg.
    fixed_height : numpy.ndarray
        Height of the fixed mass above the tank bottom, m.
    """

    omega: np.ndarray
    mass: np.ndarray
    height: np.ndarray
    fixed_mass: np.ndarray
    fixed_height: np.ndarray


def cylinder_slosh(radius, height, density, accel, modes=1):
    """SP-106 spring-mass analog of the liquid in a flat-bottomed cylinder.

    Parameters
    ----------
    radius : float
        Tank radius ``R``, m (> 0).
    height : float or array_like
        Fill height ``h``, m (>= 0). At ``h = 0`` every mass is zero.
    density : float
        Liquid density, kg/m^3.
    accel : float or array_like
        Axial specific force ``a``, m/s^2 (>= 0), broadcast against ``height``.
    modes : int
        Number of slosh modes, the lowest first.

    Returns
    -------
    SloshAnalog
    """
    h, a = np.broadcast_arrays(np.asarray(height, float), np.asarray(accel, float))
    xi = bessel_roots(modes).reshape((modes,) + (1,) * h.ndim)
    R = radius
    m_liquid = density * np.pi * R**2 * h
    # m_n written without 1/h so that an empty tank gives m_n = 0, not 0/0.
    mass = density * np.pi * R**3 * 2 * np.tanh(xi * h / R) / (xi * (xi**2 - 1))
    omega = np.sqrt(xi * a / R * np.tanh(xi * h / R))
    lever = h / 2 - 2 * R / xi * np.tanh(xi * h / (2 * R))
    fixed_mass = m_liquid - mass.sum(axis=0)
    moment = (mass * lever).sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        fixed_lever = np.where(fixed_mass > 0, -moment / fixed_mass, 0.0)
    return SloshAnalog(
        omega=omega,
        mass=mass,
        height=h / 2 + lever,
        fixed_mass=fixed_mass,
        fixed_height=h / 2 + fixed_lever,
    )
