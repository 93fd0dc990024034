"""Model perturbations: how a change of a vehicle's parameters reaches the plant's parameter rows.

One vocabulary for every place where the flown plant differs from the vehicle
file the autopilot is designed from: a scenario's ``[truth]`` table
(:mod:`slosh.sim.scenario`) and a campaign's ``[dispersions]``
(:mod:`slosh.campaign.dispersion`). :data:`PARAMETERS` names them;
:func:`disperse_params` applies a set of values through the physics.
"""

import dataclasses
import re

import numpy as np

from slosh.vehicle.environment import wind_velocity

__all__ = ["PARAMETERS", "PER_MODE", "PER_BENDING_MODE", "base_name", "disperse_params"]

#: Dispersible parameters: name -> (kind, unit, what it does to the plant parameters).
#: A ``scale`` multiplies (nominal 1), an ``offset`` adds (nominal 0).
PARAMETERS = {
    "thrust": ("scale", "-", "T; the slosh frequencies follow the axial specific force"),
    "mass": ("scale", "-", "m, the rigid-part mass; the slosh frequencies follow the axial specific force"),
    "inertia": ("scale", "-", "I_xx, I_yy, I_zz"),
    "cg": ("offset", "m", "O moves forward: x_g, x_cp and every x_s<i> decrease by it, I_yy and I_zz by m d^2"),
    "x_g": ("offset", "m", "x_g, the gimbal station"),
    "x_cp": ("offset", "m", "x_cp, the centre of pressure"),
    "C_N_alpha": ("scale", "-", "C_N_alpha"),
    "x_s": ("offset", "m", "every x_s<i> (x_s<i>: mode i only)"),
    "slosh_mass": ("scale", "-", "every m_s<i> (slosh_mass<i>: mode i only)"),
    "slosh_frequency": ("scale", "-", "every omega_y<i>, omega_z<i> (slosh_frequency<i>: mode i only), on top of "
                        "the physics: SP-106 model uncertainty"),
    "slosh_damping": ("scale", "-", "every zeta_y<i>, zeta_z<i> (slosh_damping<i>: mode i only)"),
    "bending_frequency": ("scale", "-", "every omega_b<j> (bending_frequency<j>: bending mode j only)"),
    "bending_mass": ("scale", "-", "every M_b<j>, the modal mass (bending_mass<j>: bending mode j only)"),
    "gyro_slope": ("scale", "-", "every sigma_gyro<j>, the mode slope at the rate gyro (gyro_slope<j>: bending "
                   "mode j only)"),
    "wind": ("scale", "-", "wind_x, wind_y, wind_z, gust included"),
    "gust_start": ("offset", "m", "start altitude of the [wind.gust]"),
    "noise_seed": ("integer", "-", "seed of the gyro and navigation noise"),
}

#: Parameters that also exist per slosh mode, as ``<name><i>`` with ``i`` = 1 .. modes.
PER_MODE = ("x_s", "slosh_mass", "slosh_frequency", "slosh_damping")

#: Parameters of the bending modes, also per mode as ``<name><j>`` with ``j`` = 1 .. the bending modes flown.
PER_BENDING_MODE = ("bending_frequency", "bending_mass", "gyro_slope")

# Physical floor of each scale after the draw: a run whose draw breaks it fails with that error.
_POSITIVE = {"thrust", "mass", "inertia", "slosh_frequency", "bending_frequency", "bending_mass"}
_NON_NEGATIVE = {"slosh_mass", "slosh_damping", "C_N_alpha", "gyro_slope"}

# The plant rows each bending scale multiplies, by mode number.
_BENDING_ROWS = {"bending_frequency": "omega_b", "bending_mass": "M_b", "gyro_slope": "sigma_gyro"}


def base_name(name):
    """The :data:`PARAMETERS` name of ``name`` (a per-mode name loses its mode number).

    Parameters
    ----------
    name : str
        A ``[dispersions]`` key, e.g. ``slosh_mass2``.

    Returns
    -------
    str
    """
    match = re.fullmatch(r"([A-Za-z_]+?)(\d+)", name)
    return match.group(1) if match and match.group(1) in PER_MODE + PER_BENDING_MODE else name


def disperse_params(p, param_names, values, wind=None, altitude=None, accel=None):
    """Plant parameter rows with the dispersions applied through the physics.

    Each dispersion first changes the parameters it names (:data:`PARAMETERS`);
    then what depends on them is rebuilt, vectorized over the columns:

    - the slosh frequencies follow the axial specific force ``a = (T - D) / M``
      (SP-106: ``omega^2`` is proportional to ``a``), with the axial aerodynamic
      force ``D`` of the nominal flight and the dispersed thrust ``T`` and total
      mass ``M = m + sum(m_s)``: +5 % thrust gives about +2.5 % frequency;
    - a ``cg`` offset ``d`` moves O, and the pitch and yaw inertias about it
      follow by the parallel-axis theorem, ``I - m d^2`` (the rigid part's
      second moment about the nominal station is what is known);
    - ``slosh_frequency`` then scales the frequencies on top: an independent
      model-uncertainty term of the SP-106 analog, not a physical input.

    The bending scales (``bending_frequency``, ``bending_mass``, ``gyro_slope``)
    multiply the rows of the bending modes ``p`` has (``omega_b<j>``, ``M_b<j>``,
    ``sigma_gyro<j>``, ``Plant(modes, bending).param_names``) and nothing else;
    on the rows of a rigid plant they change nothing (the files refuse them on
    a rigid flight).

    Parameters
    ----------
    p : ndarray, shape ``(n_p, N)``
        Nominal parameters in ``param_names`` order (not changed).
    param_names : sequence of str
    values : dict
        From :func:`draw`.
    wind : slosh.vehicle.definition.Wind, optional
    altitude : ndarray, shape ``(N,)``, optional
        The nominal wind profile and the altitude of each column: the wind rows
        are recomputed from them when ``gust_start`` is dispersed.
    accel : ndarray, shape ``(N,)``, optional
        Nominal axial specific force of each column, m/s^2
        (:meth:`slosh.vehicle.schedule.Schedule.accel`); without it the
        frequencies do not follow thrust and mass.

    Returns
    -------
    ndarray, shape ``(n_p, N)``

    Raises
    ------
    ValueError
        If a drawn scale breaks its physical floor, or the dispersed thrust no
        longer exceeds the axial aerodynamic force (a run failure, not a file
        error).
    """
    for name, value in values.items():
        base = base_name(name)
        if (base in _POSITIVE and not value > 0) or (base in _NON_NEGATIVE and not value >= 0):
            raise ValueError(f"dispersed {name} = {value:.6g}: must be {'>' if base in _POSITIVE else '>='} 0")
    nominal = p
    p = p.copy()
    row = {n: k for k, n in enumerate(param_names)}
    modes = sum(1 for n in param_names if n.startswith("m_s"))
    bending = sum(1 for n in param_names if n.startswith("omega_b"))

    def rows(*names):
        return [row[n] for n in names]

    per_mode = {"x_s": ("x_s",), "slosh_mass": ("m_s",), "slosh_frequency": ("omega_y", "omega_z"),
                "slosh_damping": ("zeta_y", "zeta_z")}
    if "gust_start" in values:
        gust = dataclasses.replace(wind.gust, start=wind.gust.start + values["gust_start"])
        p[rows("wind_x", "wind_y", "wind_z")] = wind_velocity(dataclasses.replace(wind, gust=gust), altitude)
    uncertainty = []
    for name, value in values.items():
        base = base_name(name)
        if base == "slosh_frequency":
            uncertainty.append((name, value))
        elif base in _BENDING_ROWS:
            which = [int(name[len(base):])] if base != name else range(1, bending + 1)
            p[[row[f"{_BENDING_ROWS[base]}{j}"] for j in which if f"{_BENDING_ROWS[base]}{j}" in row]] *= value
        elif base in per_mode:
            which = [int(name[len(base):])] if base != name else range(1, modes + 1)
            targets = rows(*(f"{stem}{i}" for stem in per_mode[base] for i in which))
            if base == "x_s":
                p[targets] += value
            else:
                p[targets] *= value
        elif base == "thrust":
            p[row["T"]] *= value
        elif base == "mass":
            p[row["m"]] *= value
        elif base == "inertia":
            p[rows("I_xx", "I_yy", "I_zz")] *= value
        elif base in ("x_g", "x_cp"):
            p[row[base]] += value
        elif base == "C_N_alpha":
            p[row["C_N_alpha"]] *= value
        elif base == "wind":
            p[rows("wind_x", "wind_y", "wind_z")] *= value
    if "cg" in values:
        d = values["cg"]
        p[rows("x_g", "x_cp", *(f"x_s{i}" for i in range(1, modes + 1)))] -= d
        p[rows("I_yy", "I_zz")] -= p[row["m"]] * d**2
        if not np.all(p[rows("I_yy", "I_zz")] > 0):
            raise ValueError(f"dispersed cg = {d:.6g} m: the inertia about the moved CG is not positive")
    if accel is not None:
        slosh = rows(*(f"m_s{i}" for i in range(1, modes + 1)))
        total0 = nominal[row["m"]] + nominal[slosh].sum(axis=0)
        drag = nominal[row["T"]] - accel * total0
        a = (p[row["T"]] - drag) / (p[row["m"]] + p[slosh].sum(axis=0))
        if not np.all(a > 0):
            raise ValueError("dispersed thrust and mass: the axial specific force is not positive "
                             f"(min {float(np.min(a)):.4g} m/s^2)")
        ratio = np.sqrt(np.where(accel > 0, a / np.where(accel > 0, accel, 1.0), 1.0))
        p[rows(*(f"omega_{axis}{i}" for axis in "yz" for i in range(1, modes + 1)))] *= ratio
    for name, value in uncertainty:
        which = [int(name[len("slosh_frequency"):])] if name != "slosh_frequency" else range(1, modes + 1)
        p[rows(*(f"omega_{axis}{i}" for axis in "yz" for i in which))] *= value
    return p
