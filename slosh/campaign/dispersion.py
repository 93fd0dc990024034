"""Monte Carlo campaign files: the scenario plus ``[dispersions]`` and ``[montecarlo]``.

A campaign file is a scenario file (:mod:`slosh.sim.scenario`) with two more
tables. ``[dispersions]`` declares one distribution per dispersed parameter::

    [dispersions]
    thrust = { distribution = "normal", sigma = 0.01, bounds = [0.97, 1.03] }
    cg = { distribution = "uniform", bounds = [-0.05, 0.05] }
    wind = { choices = [0.5, 1.0, 1.5] }

``normal`` takes ``sigma`` (>= 0), an optional ``mean`` (the nominal: 1 for a
scale, 0 for an offset) and optional ``bounds`` (truncation, drawn by inverse
CDF); ``uniform`` takes ``bounds``; ``choices`` is a non-empty list, each
equally likely. See :data:`PARAMETERS` for the names and what each value does
to a flight's inputs. ``[montecarlo]`` sets the flown case, the chunk size, the
default seed and the pass/fail limits (:data:`LIMITS`).

No run may fail for a reason the file already shows: every distribution is
checked, when the file is read, against the rule of its parameter over the
whole range it can draw (:data:`RULES`; a ``normal`` on a parameter with a rule
must have ``bounds``), and against the vehicle (damping below 1, a moved CG
leaving positive inertia and the gimbal aft of it, the wind within
:data:`slosh.vehicle.definition.MAX_WIND_SPEED`); once the nominal flight is
known, :func:`check_draws` checks the axial specific force of the extreme
thrust and masses. Each refusal is one line naming the dispersion.

Run ``i`` of seed ``s`` draws parameter ``name`` from
``numpy.random.default_rng([s, i, crc32(name)])``, so a run is reproducible on
its own and adding a dispersion does not change the draws of the others. The
sensor noise of run ``i`` comes from ``default_rng([s, i, crc32("noise")])``
unless ``noise_seed`` is dispersed.

Errors read ``file: field = value: rule`` (:class:`slosh.vehicle.definition.InputError`).
"""

import hashlib
import json
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.special import ndtr, ndtri

from slosh.errors import MISSING, InputError
from slosh.sim.loop import CASES
from slosh.sim.scenario import MAX_SEED, loads_scenario, read_scenario, vehicle_beside
from slosh.vehicle.definition import (
    MAX_LENGTH_M,
    MAX_WIND_ALTITUDE,
    MAX_WIND_SPEED,
    parse_toml,
    read_file,
    read_number,
    resolve,
)
from slosh.vehicle.perturbation import PARAMETERS, PER_BENDING_MODE, PER_MODE, base_name, disperse_params

__all__ = ["PARAMETERS", "PER_MODE", "PER_BENDING_MODE", "LIMITS", "RULES", "MAX_SCALE", "MAX_STATION_OFFSET_M",
           "MAX_SIGMA_OVER_WIDTH", "MAX_CHUNK", "Distribution", "Campaign", "base_name",
           "load_campaign", "loads_campaign", "draw", "noise_rng", "disperse_params", "check_draws"]

#: ``[montecarlo]`` limits: key -> (metric, sense, bounds of the limit itself). A run
#: passes when it did not fail and every limit set holds (a NaN metric fails its
#: limit). A limit on a magnitude, a share of time or an error must be > 0 (no
#: run could pass one <= 0); the reduction, a difference of dB, may have any sign.
#: Each has a ceiling past what any run can reach (a gimbal angle of 90 deg, the
#: gimbal rate bound of the vehicle files, 100 m of slosh, 400 dB, ten times the
#: frequency, the longest flight, 100 m of bending deflection, 1e12 N m): a limit above it holds for every
#: run. The bending limits need bending modes flown, the moment a beam (a physical vehicle).
LIMITS = {
    "max_delta_deg": ("max_delta_deg", "max", {"gt": 0, "le": 90}),
    "max_delta_rate_deg_s": ("max_delta_rate_deg_s", "max", {"gt": 0, "le": 1000}),
    "max_slosh_m": ("max_slosh_m", "max", {"gt": 0, "le": 100}),
    "min_reduction_db": ("delta_band_reduction_db", "min", {"ge": -400, "le": 400}),
    "max_frequency_error_pct": ("frequency_error_pct", "max", {"gt": 0, "le": 1000}),
    "max_convergence_s": ("convergence_time_s", "max", {"gt": 0, "le": 2000}),
    "max_bending_deflection_m": ("bending_deflection_max_m", "max", {"gt": 0, "le": 100}),
    "max_bending_moment_Nm": ("bending_moment_max_q_Nm", "max", {"gt": 0, "le": 1e12}),
}

#: The rule every value a dispersion can draw must keep, by parameter: the
#: physical floor of a scale (a mass, an inertia, a thrust or a frequency, a
#: bending mode's included, must stay > 0; a normal-force slope, a damping and
#: the mode slope at the gyro >= 0: a scale never reverses it), and no scale beyond
#: :data:`MAX_SCALE`; a station offset within :data:`MAX_STATION_OFFSET_M`.
#: Rules that need the vehicle are checked against it too: ``slosh_damping``
#: times every mode's damping must stay in [0, 1) (the vehicle file's rule), a
#: ``cg`` or ``x_g`` offset must keep the gimbal aft of the CG and, for ``cg``,
#: the inertia about the moved CG positive, ``wind`` times the strongest wind
#: within :data:`slosh.vehicle.definition.MAX_WIND_SPEED`, ``gust_start`` the
#: gust within 0 .. :data:`slosh.vehicle.definition.MAX_WIND_ALTITUDE`.
#: ``noise_seed`` has its own integer range. Since every parameter has a rule, a
#: ``normal`` distribution needs ``bounds``.
RULES = {
    "thrust": "gt", "mass": "gt", "inertia": "gt", "slosh_mass": "gt", "slosh_frequency": "gt",
    "slosh_damping": "ge", "C_N_alpha": "ge", "wind": "wind", "cg": "station", "x_g": "station", "x_cp": "station",
    "x_s": "station", "gust_start": "gust", "bending_frequency": "gt", "bending_mass": "gt", "gyro_slope": "ge",
}

#: Largest scale a dispersion may draw: more than a hundred times the nominal is another vehicle.
MAX_SCALE = 100.0

#: Largest station offset a dispersion may draw, m (the longest vehicle the vehicle files allow).
MAX_STATION_OFFSET_M = MAX_LENGTH_M

#: Largest ``sigma`` of a truncated normal over the width of its bounds: beyond it the draw is a
#: uniform one (and the inverse CDF loses its precision), so the file should say ``uniform``.
MAX_SIGMA_OVER_WIDTH = 1e6

#: Largest ``[montecarlo] chunk``: the runs of a chunk are flown as one batch, in memory at once.
MAX_CHUNK = 1024



@dataclass(frozen=True)
class Distribution:
    """The distribution of one dispersed parameter.

    Attributes
    ----------
    name : str
        A :data:`PARAMETERS` name, or a per-mode ``<name><i>``.
    kind : {"normal", "uniform", "choices"}
    mean, sigma : float
        ``normal`` only.
    bounds : tuple of float or None
        Truncation of ``normal``, range of ``uniform`` (inclusive integers for
        ``noise_seed``).
    choices : tuple or None
    """

    name: str
    kind: str
    mean: float = 0.0
    sigma: float = 0.0
    bounds: tuple | None = None
    choices: tuple | None = None

    @property
    def span(self):
        """The lowest and highest value the distribution can draw (infinite for a normal without bounds).

        Returns
        -------
        (float, float)
        """
        if self.kind == "choices":
            return float(min(self.choices)), float(max(self.choices))
        if self.kind == "uniform" or (self.bounds is not None and self.sigma > 0):
            return float(self.bounds[0]), float(self.bounds[1])
        if self.sigma == 0:
            return float(self.mean), float(self.mean)
        return -float("inf"), float("inf")

    def sample(self, rng):
        """One value of the distribution.

        Parameters
        ----------
        rng : numpy.random.Generator

        Returns
        -------
        float or int
            An int for ``noise_seed``.
        """
        integer = base_name(self.name) == "noise_seed"
        if self.kind == "choices":
            return self.choices[int(rng.integers(len(self.choices)))]
        if self.kind == "uniform":
            low, high = self.bounds
            return int(rng.integers(low, high + 1)) if integer else float(rng.uniform(low, high))
        if self.bounds is None or self.sigma == 0:
            return float(self.mean + self.sigma * rng.standard_normal())
        lo, hi = (ndtr((b - self.mean) / self.sigma) for b in self.bounds)
        value = self.mean + self.sigma * ndtri(lo + (hi - lo) * rng.uniform())
        return float(np.clip(value, *self.bounds))


@dataclass(frozen=True)
class Campaign:
    """A validated campaign file.

    Attributes
    ----------
    scenario : slosh.sim.scenario.Scenario
    dispersions : tuple of Distribution
        In file order.
    case : str
        The case every run flies: ``pid``, ``fixed`` or ``adaptive``.
    chunk : int
        Runs per chunk (one batch, one Parquet file).
    seed : int
        Default campaign seed: ``[montecarlo] seed``, else the scenario's.
    limits : dict
        :data:`LIMITS` keys set in the file, with their values.
    text, label : str
        The file's text and its name in messages; workers reload from ``text``.
    digest : str
        SHA-256 of ``text`` and of the text of the vehicle file it names: a
        resumed campaign must have the same (with the seed and the code,
        :func:`slosh.campaign.montecarlo.campaign_digest`).
    """

    scenario: object
    dispersions: tuple
    case: str
    chunk: int
    seed: int
    limits: dict
    text: str
    label: str
    digest: str


def load_campaign(campaign):
    """Load and validate a campaign by name (``scenarios/<name>.toml``) or path.

    Parameters
    ----------
    campaign : str or os.PathLike

    Returns
    -------
    Campaign

    Raises
    ------
    slosh.errors.InputError
        One line, ``file: field = value: rule``.
    """
    return loads_campaign(*read_scenario(campaign))


def loads_campaign(text, label, name):
    """Validate a campaign file's text.

    Parameters
    ----------
    text : str
    label : str
        Named first in error messages.
    name : str
        The scenario name (the file's stem).

    Returns
    -------
    Campaign
    """
    data = parse_toml(text, label)
    scenario = loads_scenario(text, label, name)
    v = scenario.vehicle
    modes = sum(tank.modes for tank in v.tanks) if v.form == "physical" else len(v.lumped.modes)
    has_gust = v.wind is not None and v.wind.gust is not None
    dispersions = _dispersions(label, data.get("dispersions", {}), modes, scenario.bending, has_gust)
    # the flown-state lookup replaces these rows in every step, so their dispersions would be lost
    lost = [d.name for d in dispersions if base_name(d.name) in ("C_N_alpha", "x_cp", "wind", "gust_start")]
    if scenario.flight_conditions == "flown" and lost:
        raise InputError(label, "simulation.flight_conditions", "flown",
                         f"the flown-state flight condition would discard the dispersions of {', '.join(lost)}; "
                         'use "nominal"')
    case, chunk, seed, limits = _montecarlo(label, data.get("montecarlo", {}), scenario)
    _check_rules(label, dispersions, v)
    path, vehicle_label = resolve(vehicle_beside(data["vehicle"], Path(label).parent))
    vehicle_text = read_file(path, vehicle_label)
    inputs = hashlib.sha256(json.dumps([text, vehicle_text]).encode()).hexdigest()
    return Campaign(scenario=scenario, dispersions=dispersions, case=case, chunk=chunk, seed=seed, limits=limits,
                    text=text, label=label, digest=inputs)


def _fail(label, d, value, rule):
    """The refusal of dispersion ``d``: named by the key that sets its range."""
    key = "choices" if d.kind == "choices" else "bounds" if d.bounds is not None else "sigma"
    raise InputError(label, f"dispersions.{d.name}.{key}", value, rule)


def _shown(d):
    return list(d.choices) if d.kind == "choices" else list(d.bounds) if d.bounds is not None else d.sigma


def _combined(dispersions, base, mode):
    """The span of the factor (scale) or shift (offset) mode ``mode`` of parameter ``base`` gets: its own and the
    all-modes dispersion together."""
    spans = [d.span for d in dispersions if d.name in (base, f"{base}{mode}")]
    if PARAMETERS[base][0] == "scale":
        lo = hi = 1.0
        for a, b in spans:  # both ranges are >= 0 here: their product's range is the product of the ends
            lo, hi = lo * a, hi * b
        return lo, hi
    return sum(a for a, _ in spans), sum(b for _, b in spans)


def _check_rules(label, dispersions, vehicle):
    """Refuse a distribution that can draw a value its parameter's rule forbids (:data:`RULES`), before any run."""
    from slosh.vehicle.mass_properties import mass_properties

    for d in dispersions:
        base = base_name(d.name)
        rule = RULES.get(base)
        lo, hi = d.span
        if rule is None:
            continue
        if d.kind == "normal" and d.bounds is None and d.sigma > 0:
            raise InputError(label, f"dispersions.{d.name}.bounds", MISSING,
                             f"required: a normal distribution can draw any value, and {d.name} has a rule "
                             f"({_RULE_TEXT[rule]}); give bounds = [low, high]")
        if rule in ("gt", "ge") and not (lo > 0 if rule == "gt" else lo >= 0):
            _fail(label, d, _shown(d), f"can draw {lo:g}: {d.name} must stay {'>' if rule == 'gt' else '>='} 0")
        if rule in ("gt", "ge") and not hi <= MAX_SCALE:
            _fail(label, d, _shown(d), f"can draw {hi:g}: a scale must stay <= {MAX_SCALE:g}")
        if rule == "station" and not max(-lo, hi) <= MAX_STATION_OFFSET_M:
            _fail(label, d, _shown(d), f"can draw {max(-lo, hi):g} m: a station offset must stay within "
                                       f"+-{MAX_STATION_OFFSET_M:g} m")
    by_name = {d.name: d for d in dispersions}
    modes = sum(t.modes for t in vehicle.tanks) if vehicle.form == "physical" else len(vehicle.lumped.modes)
    if vehicle.form == "physical":
        zeta = [t.damping for t in vehicle.tanks for _ in range(t.modes)]
    else:
        zeta = [float(np.max(m.zeta)) for m in vehicle.lumped.modes]
    for i in range(1, modes + 1):
        hi = _combined(dispersions, "slosh_damping", i)[1] * zeta[i - 1]
        if not hi < 1:
            d = by_name.get(f"slosh_damping{i}", by_name.get("slosh_damping"))
            _fail(label, d, _shown(d), f"gives mode {i} a damping of {hi:.6g}: must stay < 1 (its damping "
                                       f"{zeta[i - 1]:g} times the dispersion)")
    if "wind" in by_name and vehicle.wind is not None:
        w = vehicle.wind
        strongest = float(np.max(np.hypot(w.wind_x, w.wind_y))) + (abs(w.gust.amplitude) if w.gust else 0.0)
        lo, hi = by_name["wind"].span
        worst = max(abs(lo), abs(hi)) * strongest
        if not worst <= MAX_WIND_SPEED:
            _fail(label, by_name["wind"], _shown(by_name["wind"]),
                  f"gives a wind of {worst:.6g} m/s: at most {MAX_WIND_SPEED:g} m/s (the wind rule of the scenario)")
    if "gust_start" in by_name:
        g, d = vehicle.wind.gust, by_name["gust_start"]
        lo, hi = d.span
        if not (g.start + lo >= 0 and g.start + hi <= MAX_WIND_ALTITUDE):
            _fail(label, d, _shown(d), f"moves the gust start ({g.start:g} m) to {g.start + lo:g} .. {g.start + hi:g} "
                                       f"m: must stay in 0 .. {MAX_WIND_ALTITUDE:g} m")
    if "cg" not in by_name and "x_g" not in by_name:
        return
    # the moved CG against the mass properties over the flight (the trajectory is not needed for these)
    if vehicle.form == "physical":
        t = np.linspace(0.0, vehicle.burn_time, 201)
        mp = mass_properties(vehicle, t)
        m, i_yy, i_zz, x_g = mp.m, mp.I_yy, mp.I_zz, vehicle.engine.gimbal_station - mp.x_cg
    else:
        tab = vehicle.lumped
        m, i_yy, i_zz, x_g = tab.m, tab.I_yy, tab.I_zz, tab.x_g
    cg_lo, cg_hi = by_name["cg"].span if "cg" in by_name else (0.0, 0.0)
    xg_lo, xg_hi = by_name["x_g"].span if "x_g" in by_name else (0.0, 0.0)
    forward = float(np.max(x_g)) + xg_hi - cg_lo
    if not forward < 0:
        d = by_name["x_g"] if xg_hi - cg_lo == xg_hi and "x_g" in by_name else by_name.get("cg", by_name.get("x_g"))
        _fail(label, d, _shown(d), f"can put the gimbal {forward:.6g} m forward of the CG: it must stay aft "
                                   f"(x_g < 0; x_g reaches {float(np.max(x_g)):.6g} m)")
    if "cg" in by_name:
        shift = max(abs(cg_lo), abs(cg_hi))
        scale_m = by_name["mass"].span[1] if "mass" in by_name else 1.0
        scale_i = by_name["inertia"].span[0] if "inertia" in by_name else 1.0
        left = float(np.min(scale_i * np.minimum(i_yy, i_zz) - scale_m * m * shift**2))
        if not left > 0:
            d = by_name["cg"]
            _fail(label, d, _shown(d), f"moves the CG by up to {shift:g} m: the inertia about it, I - m d^2, "
                                       f"reaches {left:.6g} kg m^2; it must stay > 0")


_RULE_TEXT = {"gt": "it must stay in (0, 100]", "ge": "it must stay in [0, 100]", "wind": "the wind it gives is bounded",
              "station": "a station offset is bounded", "gust": "the gust must stay in the air"}


def check_draws(campaign, schedule):
    """Refuse thrust and mass dispersions whose extremes leave no positive axial specific force.

    The one rule that needs the nominal flight: a run's ``a = (T - D) / M``
    (:func:`disperse_params`) with the lowest thrust and the highest masses the
    file can draw, against the nominal axial aerodynamic force ``D``, must stay
    > 0 over the flight. Called by :func:`slosh.campaign.batch.nominal`, before any
    run.

    Parameters
    ----------
    campaign : Campaign
    schedule : slosh.vehicle.schedule.Schedule
        The campaign vehicle's schedule.

    Returns
    -------
    None

    Raises
    ------
    slosh.errors.InputError
        Naming the thrust dispersion (or the mass one, if thrust is not dispersed).
    """
    by_name = {d.name: d for d in campaign.dispersions}
    if not {"thrust", "mass", "slosh_mass"} & set(by_name) and not any(n.startswith("slosh_mass") for n in by_name):
        return
    t = np.linspace(schedule.t_start, campaign.scenario.t_end or schedule.t_end, 401)
    p, accel = schedule.params(t), schedule.accel(t)
    row = {n: k for k, n in enumerate(schedule.param_names)}
    slosh = np.array([p[row[f"m_s{i}"]] * _combined(campaign.dispersions, "slosh_mass", i)[1]
                      for i in range(1, schedule.modes + 1)])
    nominal_total = p[row["m"]] + sum(p[row[f"m_s{i}"]] for i in range(1, schedule.modes + 1))
    drag = p[row["T"]] - accel * nominal_total
    thrust = (by_name["thrust"].span[0] if "thrust" in by_name else 1.0) * p[row["T"]]
    mass = (by_name["mass"].span[1] if "mass" in by_name else 1.0) * p[row["m"]]
    a = (thrust - drag) / (mass + slosh.sum(axis=0))
    if not np.all(a > 0):
        d = by_name.get("thrust") or by_name.get("mass") or next(v for k, v in by_name.items()
                                                                  if k.startswith("slosh_mass"))
        k = int(np.argmin(a))
        _fail(campaign.label, d, _shown(d), f"the lowest thrust and highest masses it allows leave an axial "
                                            f"specific force of {a[k]:.4g} m/s^2 at t = {t[k]:g} s: it must stay > 0")


def _dispersions(label, table, modes, bending, has_gust):
    if not isinstance(table, dict):
        raise InputError(label, "dispersions", table, "must be a table")
    out = []
    for name, spec in table.items():
        field = f"dispersions.{name}"
        base = base_name(name)
        if base not in PARAMETERS:
            raise InputError(label, field, spec, "unknown parameter; known: " + ", ".join(PARAMETERS)
                               + f" and per mode {', '.join(p + '<i>' for p in PER_MODE + PER_BENDING_MODE)}")
        if base in PER_BENDING_MODE and not bending:
            raise InputError(label, field, spec, "the flight is rigid ([simulation] bending = 0): a bending "
                                                 "dispersion needs bending modes flown")
        if base in PER_BENDING_MODE:  # numbered by the bending modes flown, the others by the slosh modes
            count, what = bending, f"the flight has {bending} bending mode(s) ([simulation] bending)"
        else:
            count, what = modes, f"the vehicle has {modes} slosh mode(s)"
        if base != name and not 1 <= int(name[len(base):]) <= count:
            raise InputError(label, field, spec, f"unknown parameter: {what}")
        if base == "gust_start" and not has_gust:
            raise InputError(label, field, spec, "the scenario's wind has no [wind.gust]")
        out.append(_distribution(label, name, spec))
    return tuple(out)


def _distribution(label, name, spec):
    field = f"dispersions.{name}"
    if not isinstance(spec, dict):
        raise InputError(label, field, spec, "must be a table with distribution = 'normal' or 'uniform', "
                                               "or with choices")
    integer = base_name(name) == "noise_seed"
    kind = spec.get("distribution", "choices" if "choices" in spec else None)
    allowed = {"normal": ("distribution", "sigma", "mean", "bounds"), "uniform": ("distribution", "bounds"),
               "choices": ("distribution", "choices")}
    if kind not in allowed or (integer and kind == "normal"):
        kinds = "'uniform' or choices" if integer else "'normal', 'uniform' or choices"
        raise InputError(label, f"{field}.distribution", spec.get("distribution"), f"must be {kinds}")
    for key in spec:
        if key not in allowed[kind]:
            raise InputError(label, f"{field}.{key}", spec[key], f"unknown key for {kind}")
    if kind == "choices":
        choices = spec["choices"]
        if not isinstance(choices, list) or not choices:
            raise InputError(label, f"{field}.choices", choices, "must be a non-empty array of numbers")
        values = tuple(_value(label, f"{field}.choices[{k}]", c, integer) for k, c in enumerate(choices))
        return Distribution(name, kind, choices=values)
    bounds = None
    if "bounds" in spec or kind == "uniform":
        raw = spec.get("bounds")
        if not isinstance(raw, list) or len(raw) != 2:
            raise InputError(label, f"{field}.bounds", raw, "must be [low, high]")
        bounds = tuple(_value(label, f"{field}.bounds[{k}]", b, integer) for k, b in enumerate(raw))
        if not bounds[0] < bounds[1]:
            raise InputError(label, f"{field}.bounds", raw, "must have low < high")
    if kind == "uniform":
        return Distribution(name, kind, bounds=bounds)
    if "sigma" not in spec:
        raise InputError(label, f"{field}.sigma", None, "required for a normal distribution")
    sigma = read_number(label, f"{field}.sigma", spec["sigma"], {"ge": 0})
    nominal = 1.0 if PARAMETERS[base_name(name)][0] == "scale" else 0.0
    mean = read_number(label, f"{field}.mean", spec["mean"], {}) if "mean" in spec else nominal
    if bounds is not None:
        if sigma > MAX_SIGMA_OVER_WIDTH * (bounds[1] - bounds[0]):
            raise InputError(label, f"{field}.sigma", spec["sigma"], f"is more than {MAX_SIGMA_OVER_WIDTH:g} times the "
                                                                     "width of the bounds: that is a uniform "
                                                                     "distribution, say so")
        lo, hi = (ndtr((b - mean) / sigma) if sigma > 0 else float(b >= mean) for b in bounds)
        if not hi - lo > 1e-12 and not (sigma == 0 and bounds[0] <= mean <= bounds[1]):
            raise InputError(label, f"{field}.bounds", list(bounds), f"must overlap the distribution "
                                                                     f"(mean {mean:g}, sigma {sigma:g})")
    return Distribution(name, kind, mean=mean, sigma=sigma, bounds=bounds)


def _value(label, field, value, integer):
    if integer:
        if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value < MAX_SEED:
            raise InputError(label, field, value, f"must be an integer in 0 .. {MAX_SEED - 1}")
        return value
    return read_number(label, field, value, {})


def _montecarlo(label, table, scenario):
    if not isinstance(table, dict):
        raise InputError(label, "montecarlo", table, "must be a table")
    known = ("case", "chunk", "seed") + tuple(LIMITS)
    for key in table:
        if key not in known:
            raise InputError(label, f"montecarlo.{key}", table[key], "unknown key; known: " + ", ".join(known))
    case = table.get("case", "adaptive")
    if case not in CASES[1:]:
        raise InputError(label, "montecarlo.case", case, "must be one of " + ", ".join(CASES[1:]))
    ints = {}
    for key, default, low, high in (("chunk", 16, 1, MAX_CHUNK), ("seed", scenario.seed, 0, MAX_SEED)):
        value = table.get(key, default)
        if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
            raise InputError(label, f"montecarlo.{key}", value, f"must be an integer in {low} .. {high}")
        ints[key] = value
    limits = {key: read_number(label, f"montecarlo.{key}", table[key], LIMITS[key][2]) for key in LIMITS if key in table}
    # a limit on a metric the campaign cannot have: no run could pass it
    if not scenario.bending and (key := next((k for k in limits if k.startswith("max_bending")), None)):
        raise InputError(label, f"montecarlo.{key}", table[key], "the flight is rigid ([simulation] bending = 0): "
                                                                 "no bending to limit")
    if "max_bending_moment_Nm" in limits and scenario.vehicle.form != "physical":
        raise InputError(label, "montecarlo.max_bending_moment_Nm", table["max_bending_moment_Nm"],
                         "a lumped vehicle has no beam to carry a bending moment")
    return case, ints["chunk"], ints["seed"], limits


def _stream(seed, i, name):
    return np.random.default_rng([seed, i, zlib.crc32(name.encode())])


def draw(campaign, seed, i):
    """The dispersed values of one run.

    Parameters
    ----------
    campaign : Campaign
    seed : int
        Campaign seed.
    i : int
        Run index.

    Returns
    -------
    dict
        ``{name: value}`` in file order; each from its own stream
        ``default_rng([seed, i, crc32(name)])``.
    """
    return {d.name: d.sample(_stream(seed, i, d.name)) for d in campaign.dispersions}


def noise_rng(values, seed, i):
    """Generator of one run's sensor noise.

    Parameters
    ----------
    values : dict
        The run's draw (:func:`draw`).
    seed, i : int
        Campaign seed and run index.

    Returns
    -------
    numpy.random.Generator
        From ``noise_seed`` if dispersed, else the run's own ``"noise"`` stream.
    """
    if "noise_seed" in values:
        return np.random.default_rng(values["noise_seed"])
    return _stream(seed, i, "noise")
