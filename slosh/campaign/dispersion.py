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

Run ``i`` of seed ``s`` draws parameter ``name`` from
``numpy.random.default_rng([s, i, crc32(name)])``, so a run is reproducible on
its own and adding a dispersion does not change the draws of the others. The
sensor noise of run ``i`` comes from ``default_rng([s, i, crc32("noise")])``
unless ``noise_seed`` is dispersed.

Errors read ``file: field = value: rule`` (:class:`slosh.vehicle.definition.InputError`).
"""

import hashlib
import zlib
from dataclasses import dataclass

import numpy as np
from scipy.special import ndtr, ndtri

from slosh.errors import InputError
from slosh.sim.closed_loop import CASES
from slosh.sim.scenario import MAX_SEED, loads_scenario, read_scenario
from slosh.vehicle.definition import parse_toml, read_number
from slosh.vehicle.perturbation import PARAMETERS, PER_MODE, base_name, disperse_params

__all__ = ["PARAMETERS", "PER_MODE", "LIMITS", "MAX_CHUNK", "Distribution", "Campaign", "base_name", "load_campaign",
           "loads_campaign", "draw", "noise_rng", "disperse_params"]

#: ``[montecarlo]`` limits: key -> (metric, sense). A run passes when it did not
#: fail and every limit set holds (a NaN metric fails its limit).
LIMITS = {
    "max_delta_deg": ("max_delta_deg", "max"),
    "max_delta_rate_deg_s": ("max_delta_rate_deg_s", "max"),
    "max_slosh_m": ("max_slosh_m", "max"),
    "min_reduction_db": ("delta_band_reduction_db", "min"),
    "max_frequency_error_pct": ("frequency_error_pct", "max"),
    "max_convergence_s": ("convergence_time_s", "max"),
}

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
        SHA-256 of ``text``: a resumed campaign must have the same.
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
    dispersions = _dispersions(label, data.get("dispersions", {}), modes, has_gust)
    # the flown-state lookup replaces these rows in every step, so their dispersions would be lost
    lost = [d.name for d in dispersions if base_name(d.name) in ("C_N_alpha", "x_cp", "wind", "gust_start")]
    if scenario.flight_conditions == "flown" and lost:
        raise InputError(label, "simulation.flight_conditions", "flown",
                         f"the flown-state flight condition would discard the dispersions of {', '.join(lost)}; "
                         'use "nominal"')
    case, chunk, seed, limits = _montecarlo(label, data.get("montecarlo", {}), scenario.seed)
    return Campaign(scenario=scenario, dispersions=dispersions, case=case, chunk=chunk, seed=seed, limits=limits,
                    text=text, label=label, digest=hashlib.sha256(text.encode()).hexdigest())


def _dispersions(label, table, modes, has_gust):
    if not isinstance(table, dict):
        raise InputError(label, "dispersions", table, "must be a table")
    out = []
    for name, spec in table.items():
        field = f"dispersions.{name}"
        base = base_name(name)
        if base not in PARAMETERS:
            raise InputError(label, field, spec, "unknown parameter; known: " + ", ".join(PARAMETERS)
                               + f" and per mode {', '.join(p + '<i>' for p in PER_MODE)}")
        if base != name and not 1 <= int(name[len(base):]) <= modes:
            raise InputError(label, field, spec, f"unknown parameter: the vehicle has {modes} slosh mode(s)")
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


def _montecarlo(label, table, default_seed):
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
    for key, default, low, high in (("chunk", 16, 1, MAX_CHUNK), ("seed", default_seed, 0, MAX_SEED)):
        value = table.get(key, default)
        if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
            raise InputError(label, f"montecarlo.{key}", value, f"must be an integer in {low} .. {high}")
        ints[key] = value
    limits = {key: read_number(label, f"montecarlo.{key}", table[key], {}) for key in LIMITS if key in table}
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
