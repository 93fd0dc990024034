"""Mass properties of a physical vehicle against flight time.

Propellant is drawn from all tanks in proportion to their lift-off loads, so
every tank empties at burnout ``t_b = sum(tank.mass) / mass_flow`` (for the
``default`` vehicle this is the mixture ratio 63 : 27 = 2.33). Each tank's
liquid is split by the SP-106 analog (:mod:`slosh.vehicle.sp106`) into slosh masses,
which are *not* part of the rigid part, and a fixed mass, which is. In pitch
and yaw the fixed mass is treated as a solid cylinder of the tank radius and
the fill height, centred at the SP-106 fixed-mass station. In roll it adds
nothing: an inviscid liquid started from rest stays irrotational, and in a
smooth tank of revolution spinning about its axis the wall moves tangentially,
so the liquid at rest satisfies the boundary condition and is not carried
round. This is the circular limit of the classical result for liquid filling a
rotating elliptic cylinder of semi-axes ``a``, ``b``, whose effective inertia is
``((a^2 - b^2) / (a^2 + b^2))^2`` times that of the frozen liquid (H. Lamb,
*Hydrodynamics*, 6th ed., 1932, ch. IV; A. G. Greenhill, "Hydromechanics",
*Encyclopaedia Britannica*, 11th ed., 1911). Viscosity drags only a Stokes
layer of thickness ``sqrt(2 nu / Omega)`` along: for LOX (``nu`` about
2e-7 m^2/s) at 1 rad/s that is 0.6 mm in a 1.5 m tank, under 0.1 % of the
solid value, and it is left out.

The rigid part (structure plus fixed liquid) defines the body origin O, its
centre of mass. O moves along the body as propellant drains. The treatment is
frozen-time: at each time ``t`` the parameters are evaluated about O(t), and
the plant, which assumes O fixed in the body, is used with parameters held over
one step; the rates of change of mass, CG and inertia (jet damping, CG-motion
terms) are neglected.

Stations are measured from the vehicle base, + forward. Slosh modes are ordered
tanks in file order, then modes within a tank, lowest first.
"""

from dataclasses import dataclass

import numpy as np

from slosh.vehicle.sp106 import cylinder_slosh

__all__ = ["MassProperties", "propellant_mass", "fill_height", "tank_slosh", "mass_properties"]


@dataclass(frozen=True)
class MassProperties:
    """Mass properties at the times ``t``; mode arrays have a leading mode axis.

    Attributes
    ----------
    m : numpy.ndarray
        Rigid-part mass, kg.
    x_cg : numpy.ndarray
        Station of O, the rigid-part CG, m.
    I_xx, I_yy, I_zz : numpy.ndarray
        Rigid-part principal inertia about O, kg m^2.
    total_mass : numpy.ndarray
        Rigid part plus slosh masses, kg.
    slosh_mass : numpy.ndarray
        Slosh masses, kg, shape ``(modes,) + shape(t)``.
    slosh_station : numpy.ndarray
        Slosh-mass stations, m, same shape.
    """

    m: np.ndarray
    x_cg: np.ndarray
    I_xx: np.ndarray
    I_yy: np.ndarray
    I_zz: np.ndarray
    total_mass: np.ndarray
    slosh_mass: np.ndarray
    slosh_station: np.ndarray


def propellant_mass(vehicle, t):
    """Propellant in each tank, kg, shape ``(tanks,) + shape(t)``.

    Full before ``t = 0``, empty after burnout.

    Parameters
    ----------
    vehicle : slosh.vehicle.definition.Vehicle
        Physical form.
    t : float or array_like
        Flight time, s.

    Returns
    -------
    numpy.ndarray, shape ``(tanks,) + shape(t)``
        Propellant mass, kg, tanks in file order.
    """
    left = np.clip(1 - np.asarray(t, float) / vehicle.burn_time, 0, 1)
    return np.array([tank.mass * left for tank in vehicle.tanks])


def fill_height(tank, mass):
    """Fill height, m, of ``mass`` kg of propellant in ``tank``.

    Parameters
    ----------
    tank : slosh.vehicle.definition.Tank
    mass : float or array_like
        Propellant mass, kg.

    Returns
    -------
    numpy.ndarray, shape of ``mass``
        Liquid height above the tank bottom, m.
    """
    return np.asarray(mass, float) / (tank.density * np.pi * tank.radius**2)


def tank_slosh(vehicle, t, accel):
    """SP-106 analog of every tank at the times ``t``.

    Parameters
    ----------
    vehicle : slosh.vehicle.definition.Vehicle
        Physical form.
    t : float or array_like
        Flight time, s.
    accel : float or array_like
        Axial specific force, m/s^2, broadcast against ``t``.

    Returns
    -------
    list of slosh.vehicle.sp106.SloshAnalog
        One per tank, in file order, heights above each tank's bottom.
    """
    return [
        cylinder_slosh(tank.radius, fill_height(tank, m), tank.density, accel, tank.modes)
        for tank, m in zip(vehicle.tanks, propellant_mass(vehicle, t))
    ]


def mass_properties(vehicle, t):
    """Rigid-part mass, CG and inertia about O, and the slosh masses.

    Parameters
    ----------
    vehicle : slosh.vehicle.definition.Vehicle
        Physical form.
    t : float or array_like
        Flight time, s.

    Returns
    -------
    MassProperties
    """
    t = np.asarray(t, float)
    # Slosh masses and stations do not depend on the specific force.
    analogs = tank_slosh(vehicle, t, 0.0)
    # Rigid bodies as rows of (mass, station, I_xx, transverse inertia about own CG).
    bodies = [(np.full(t.shape, b.mass), np.full(t.shape, b.x_cg), b.I_xx, b.I_yy, b.I_zz) for b in vehicle.structure]
    for tank, analog, prop in zip(vehicle.tanks, analogs, propellant_mass(vehicle, t)):
        h = fill_height(tank, prop)
        m0 = analog.fixed_mass
        transverse = m0 * (tank.radius**2 / 4 + h**2 / 12)
        # no roll inertia: the irrotational liquid is not spun by a smooth axisymmetric tank
        bodies.append((m0, tank.bottom + analog.fixed_height, np.zeros(t.shape), transverse, transverse))
    m = sum(b[0] for b in bodies)
    x_cg = sum(b[0] * b[1] for b in bodies) / m
    I_xx = sum(b[2] for b in bodies) + np.zeros(t.shape)
    I_yy = sum(b[3] + b[0] * (b[1] - x_cg) ** 2 for b in bodies)
    I_zz = sum(b[4] + b[0] * (b[1] - x_cg) ** 2 for b in bodies)
    slosh_mass = np.concatenate([a.mass for a in analogs])
    slosh_station = np.concatenate([tank.bottom + a.height for tank, a in zip(vehicle.tanks, analogs)])
    return MassProperties(
        m=m,
        x_cg=x_cg,
        I_xx=I_xx,
        I_yy=I_yy,
        I_zz=I_zz,
        total_mass=m + slosh_mass.sum(axis=0),
        slosh_mass=slosh_mass,
        slosh_station=slosh_station,
    )
