"""Flight environment: US Standard Atmosphere 1976, gravity and wind.

Density and speed of sound come from the maintained ``ambiance`` package
(US Standard Atmosphere 1976, valid from -5 004 m to 81 020 m). Outside that
band the value at the nearest edge is held: above 81 km the density is below
2e-5 kg/m^3 and the dynamic pressure of a launcher is negligible. A scalar
``ambiance`` call costs about a millisecond, too slow inside a trajectory
loop, so ``ambiance`` is evaluated once on a 5 m altitude grid and
interpolated (log-linearly for density, which is exact within an isothermal
layer); the interpolation error is below 1e-7 relative.
Gravity follows ``docs/conventions.md``: ``g = g0 (R_e / (R_e + h))**2``.
"""

import numpy as np
from ambiance import CONST, Atmosphere

__all__ = ["G0", "R_E", "air", "density", "speed_of_sound", "gravity", "wind_velocity"]

G0 = 9.80665
R_E = 6_371_000.0
_GRID = np.linspace(CONST.h_min, CONST.h_max, int((CONST.h_max - CONST.h_min) / 5) + 1)
_ATMOSPHERE = Atmosphere(_GRID)
_LOG_DENSITY = np.log(_ATMOSPHERE.density)
_SOUND = _ATMOSPHERE.speed_of_sound


def air(altitude):
    """Air density (kg/m^3) and speed of sound (m/s) at geometric altitude (m).

    Each has the shape of ``altitude``; values beyond the table's band are
    those at its nearest edge.

    Parameters
    ----------
    altitude : float or array_like
        Geometric altitude ``h``, m.

    Returns
    -------
    density : numpy.ndarray, shape of ``altitude``
        kg/m^3.
    speed_of_sound : numpy.ndarray, shape of ``altitude``
        m/s.
    """
    h = np.asarray(altitude, float)
    return np.exp(np.interp(h, _GRID, _LOG_DENSITY)), np.interp(h, _GRID, _SOUND)


def density(altitude):
    """Air density, kg/m^3, at geometric altitude ``altitude`` (m); same shape.

    Parameters
    ----------
    altitude : float or array_like
        Geometric altitude ``h``, m.

    Returns
    -------
    numpy.ndarray, shape of ``altitude``
        Density, kg/m^3.
    """
    return air(altitude)[0]


def speed_of_sound(altitude):
    """Speed of sound, m/s, at geometric altitude ``altitude`` (m); same shape.

    Parameters
    ----------
    altitude : float or array_like
        Geometric altitude ``h``, m.

    Returns
    -------
    numpy.ndarray, shape of ``altitude``
        Speed of sound, m/s.
    """
    return air(altitude)[1]


def gravity(altitude):
    """Gravitational acceleration magnitude, m/s^2, at altitude (m).

    Parameters
    ----------
    altitude : float or array_like
        Altitude ``h``, m.

    Returns
    -------
    numpy.ndarray, shape of ``altitude``
        ``G0 (R_E / (R_E + h))**2``, m/s^2.
    """
    return G0 * (R_E / (R_E + np.asarray(altitude, float))) ** 2


def wind_velocity(wind, altitude):
    """Wind velocity in I, m/s, at altitude (m).

    The profile is interpolated linearly in altitude and held beyond its ends.
    The optional 1-cosine gust adds, along ``x_I``,
    ``amplitude / 2 (1 - cos(2 pi (h - start) / length))`` for
    ``start <= h <= start + length``. ``wind_z`` (vertical) is zero.

    Parameters
    ----------
    wind : slosh.vehicle.definition.Wind or None
        ``None`` means calm air.
    altitude : float or array_like

    Returns
    -------
    numpy.ndarray
        Shape ``(3,) + shape(altitude)``.
    """
    h = np.asarray(altitude, float)
    if wind is None:
        return np.zeros((3,) + h.shape)
    wx = np.interp(h, wind.altitude, wind.wind_x)
    wy = np.interp(h, wind.altitude, wind.wind_y)
    if wind.gust is not None:
        g = wind.gust
        s = (h - g.start) / g.length
        wx = wx + np.where((s >= 0) & (s <= 1), g.amplitude / 2 * (1 - np.cos(2 * np.pi * s)), 0.0)
    return np.stack([wx, wy, np.zeros_like(h)])
