"""Simulation scenarios: a vehicle plus the pitch program, wind, noise and loop settings.

A scenario file (``scenarios/*.toml``) names a vehicle (a shipped name, or a
path: a relative one is looked up in the scenario file's folder) and may override its
``[pitch_program]`` and ``[wind]`` tables (same keys as in a vehicle file).
``[simulation]`` sets the step (the vehicle's gyro sample period, which it
must equal if given), the end time (inside the vehicle's span), the noise
seed and the bending modes the plant flies (``bending``, 0: rigid, the default); ``[autopilot]``
the loop of :mod:`slosh.gnc.autopilot`; ``[notch]`` the adaptive notch
of :mod:`slosh.gnc.notch` and the fixed one of :mod:`slosh.gnc.sections`.  Errors read ``file: field = value: rule``.
"""

import dataclasses
import os
import re
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from slosh.errors import InputError
from slosh.vehicle.definition import (
    TableReader,
    load,
    parse_toml,
    read_file,
    read_pitch_program,
    read_wind,
)

__all__ = ["Scenario", "NotchOptions", "load_scenario", "loads_scenario", "read_scenario", "resolve_scenario",
           "SCENARIO_DIR", "vehicle_beside", "MAX_SEED", "MAX_STEPS", "MAX_NAV_NOISE_DEG", "MAX_OFFSET",
           "flight_bytes", "flight_steps", "machine_memory"]

SCENARIO_DIR = resources.files("slosh") / "data" / "scenarios"

#: Largest seed (NumPy and Dask keep seeds in 64-bit integers).
MAX_SEED = 2**63 - 1

#: Largest number of loop steps of one flight.
MAX_STEPS = 1_000_000

#: Largest navigation attitude error, 1 sigma, deg: the noise enters the attitude error of every
#: step; at 1 deg, 100 times the shipped scenarios', it alone drives the gimbal to its rate limit
#: (docs/reliability.md).
MAX_NAV_NOISE_DEG = 1.0

#: Largest ``[notch] offset`` (applied notch frequency over the estimate), the placement's largest candidate.
MAX_OFFSET = 1.5


@dataclass(frozen=True)
class NotchOptions:
    """Notch overrides of a scenario (``[notch]``); ``None`` takes the vehicle's own value.

    ``f_min``, ``f_max`` and ``f_init`` of ``None`` come from the schedule's slosh
    poles (:mod:`slosh.gnc.prior`), ``offset`` from the placement design
    (:mod:`slosh.gnc.placement`) and ``fixed`` is the lift-off slosh frequency.
    Frequencies in Hz; see :func:`slosh.gnc.notch.notch_settings`.

    Attributes
    ----------
    rho : float
        Notch width parameter (every notch; the placed cases' where no placement
        is designed); ``None`` gives the notch's default :data:`slosh.gnc.sections.RHO`.
    lam : float
        Forgetting factor of the ``paper`` estimator; ``None`` gives
        :data:`slosh.gnc.notch.LAM`.
    f_min, f_max, f_init : float or None
        Band and initial estimate of the ``paper`` estimator, Hz.
    offset : float or None
        One notch shape for the whole flight of the placed cases (notch frequency
        over the estimate, 0: no filter) instead of the designed placement.
    fixed : float or None
        The fixed notch's frequency, Hz.
    """

    rho: float | None = None
    lam: float | None = None
    f_min: float | None = None
    f_max: float | None = None
    offset: float | None = None
    f_init: float | None = None
    fixed: float | None = None

    def __post_init__(self):
        # the defaults live with the notch and its sections; imported here, not at the command line's start-up
        from slosh.gnc.notch import LAM
        from slosh.gnc.sections import RHO

        object.__setattr__(self, "rho", RHO if self.rho is None else self.rho)
        object.__setattr__(self, "lam", LAM if self.lam is None else self.lam)


#: ``[truth]`` keys: name -> (low, high, why). Each also exists per mode (``slosh_frequency2``).
TRUTH = {
    "slosh_frequency": (0.5, 2.0, "a scale on the tank's SP-106 frequency: beyond a factor of 2 the tank is "
                                  "another tank"),
    "slosh_mass": (0.0, 3.0, "a scale on the slosh mass: up to three times the model's, never negative"),
    "slosh_damping": (0.0, 20.0, "a scale on the damping ratio: 20 times a bare tank's 0.005 is a baffled one"),
    "x_s": (-5.0, 5.0, "an offset of the slosh mass's station, m: within the tank's length"),
}

#: ``[truth]`` keys of the bending modes, as :data:`TRUTH`; each also exists per bending mode
#: (``bending_frequency2``), and only with bending modes flown (``[simulation] bending``).
TRUTH_BENDING = {
    "bending_frequency": (0.5, 2.0, "a scale on the bending mode's frequency: beyond a factor of 2 the beam is "
                                    "another beam"),
    "bending_mass": (0.5, 2.0, "a scale on the modal mass: beyond a factor of 2 the beam is another beam"),
    "gyro_slope": (0.0, 3.0, "a scale on the mode slope at the rate gyro: 0 is a gyro at an antinode, never a "
                             "reversed slope"),
}


@dataclass(frozen=True)
class Scenario:
    """A validated scenario.

    Attributes
    ----------
    name, source : str
    vehicle : slosh.vehicle.definition.Vehicle
        With the scenario's pitch program and wind in place.
    dt, t_end : float
        Step and end time, s; ``t_end`` of ``None`` flies to burnout. ``dt`` is the
        vehicle's ``[sensors] sample_period`` (the loop reads the gyro once per
        step); a ``[simulation] dt`` must equal it.
    seed : int
        Seed of the gyro and navigation noise.
    nav_noise : float
        Standard deviation of the navigation attitude error, rad.
    autopilot : dict
        Raw ``[autopilot]`` table for ``slosh.gnc.autopilot.LoopConfig.from_mapping``.
    notch : NotchOptions
    flight_conditions : {"nominal", "flown"}
        Where density, wind and aerodynamic coefficients come from: the nominal
        trajectory, or the flown state (``Schedule.flown_conditions``).
    bending : int
        ``[simulation] bending``: elastic bending modes of the flown plant
        ``Plant(modes, bending)`` (``docs/bending.md``); 0, the default, flies
        the rigid plant. At most the vehicle's ``elastic_modes``.
    bending_filter : {"designed", "tracking", "fixed", "lowpass"}
        ``[simulation] bending_filter``, with bending flown: the autopilot's
        bending notch designed from the vehicle's modes along the flight
        (:mod:`slosh.gnc.bending_filter`), the same notch moved in flight onto
        the mode the gyro sees (a scale on the schedule, learnt as the slosh
        estimator learns its own; the default), that notch held at its
        design point nearest maximum dynamic pressure for the whole flight (to
        measure what the schedule is for), or the fixed rate-path low-pass alone
        (the autopilot before the flexible plant, to measure what the notch is
        for).
    truth : dict
        ``[truth]``: how the flown plant differs from the vehicle file the
        autopilot, the notch's prior and its placement are designed from,
        ``{name: value}`` in the vocabulary of :mod:`slosh.vehicle.perturbation`
        (:data:`TRUTH`, and :data:`TRUTH_BENDING` with bending modes flown);
        empty when the model is right.
    """

    name: str
    source: str
    vehicle: object
    dt: float
    t_end: float | None
    seed: int
    nav_noise: float
    autopilot: dict
    notch: NotchOptions
    flight_conditions: str = "nominal"
    truth: dict = dataclasses.field(default_factory=dict)
    bending: int = 0
    bending_filter: str = "tracking"


def load_scenario(scenario):
    """Load and validate a scenario by name (``scenarios/<name>.toml``) or path.

    Parameters
    ----------
    scenario : str or os.PathLike
        A bare name (letters, digits, ``-``, ``_``) or a path.

    Returns
    -------
    Scenario

    Raises
    ------
    slosh.errors.InputError
        One line naming the file, the field, the value and the rule.
    """
    path, _ = resolve_scenario(scenario)
    return loads_scenario(*read_scenario(scenario), folder=path.parent)


def read_scenario(scenario):
    """Text, display label and name of a scenario file given by name or path.

    Parameters
    ----------
    scenario : str or os.PathLike
        As for :func:`load_scenario`.

    Returns
    -------
    (str, str, str)
        The file's text, its label in messages and its stem.

    Raises
    ------
    slosh.errors.InputError
        If the file cannot be read, is not a regular file, is too large
        (:data:`slosh.vehicle.definition.MAX_FILE_BYTES`) or is not UTF-8.
    """
    path, label = resolve_scenario(scenario)
    return read_file(path, label), label, path.stem


def resolve_scenario(scenario):
    """Path and display label of a scenario name (``scenarios/<name>.toml``) or path.

    Parameters
    ----------
    scenario : str or os.PathLike

    Returns
    -------
    (pathlib.Path or importlib.resources.abc.Traversable, str)
        Where the file is, and its label in messages.
    """
    text = str(scenario)
    if re.fullmatch(r"[A-Za-z0-9_-]+", text):
        return SCENARIO_DIR / f"{text}.toml", f"scenarios/{text}.toml"
    return Path(text), text


def machine_memory():
    """Physical memory of this machine, bytes (8 GB if the system does not say).

    Returns
    -------
    float
    """
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        return 8e9


def flight_steps(scenario):
    """Loop steps of one flight of a scenario.

    Parameters
    ----------
    scenario : Scenario

    Returns
    -------
    int
    """
    t_start, t_stop = scenario.vehicle.span
    return int(round(((scenario.t_end or t_stop) - t_start) / scenario.dt))


def flight_bytes(vehicle, steps):
    """Memory the four cases of a flight hold at once, estimated from its array sizes.

    Parameters
    ----------
    vehicle : slosh.vehicle.definition.Vehicle
    steps : float
        Loop steps of one case.

    Returns
    -------
    float
        Bytes: per step, every case's loop state (about 64 + 30 per slosh mode
        doubles), outputs and true frequencies, plus one case's per-step inputs
        and reference matrices (about 150 doubles).
    """
    modes = sum(t.modes for t in vehicle.tanks) if vehicle.form == "physical" else len(vehicle.lumped.modes)
    return 8.0 * steps * (4 * (64 + 30 * modes) + 150)


def vehicle_beside(vehicle, folder):
    """A vehicle path written in a scenario file, read relative to ``folder`` (the file's); a shipped name as it is.

    Parameters
    ----------
    vehicle : str
        The file's ``vehicle`` value.
    folder : str or os.PathLike
        The scenario file's folder.

    Returns
    -------
    str
    """
    if re.fullmatch(r"[A-Za-z0-9_-]+", vehicle) or Path(vehicle).is_absolute():
        return vehicle
    return str(Path(folder) / vehicle) if str(folder) != "." else vehicle


def loads_scenario(text, label, name, folder=None):
    """Validate a scenario given as TOML text.

    The ``[dispersions]`` and ``[montecarlo]`` tables of a campaign file are
    allowed here and read by :mod:`slosh.campaign.dispersion`. The limits of
    ``docs/reliability.md`` (span, steps, memory, seed, the ``[autopilot]``
    rules) are checked here, before any work.

    Parameters
    ----------
    text : str
        The TOML document.
    label : str
        The file's name in messages.
    name : str
        The scenario's name (the file's stem).
    folder : str or os.PathLike, optional
        Where a relative ``vehicle`` path is looked up: the scenario file's
        folder. By default the folder of ``label``, the file's path as the user
        gave it.

    Returns
    -------
    Scenario

    Raises
    ------
    slosh.errors.InputError
        The first broken rule, in one line.
    """
    data = parse_toml(text, label)
    top = TableReader(label, "", data, ("vehicle",),
                  ("description", "simulation", "autopilot", "notch", "pitch_program", "wind",
                   "dispersions", "montecarlo", "truth"))
    if top.has("description"):
        top.string("description")
    vehicle = load(vehicle_beside(top.string("vehicle"), Path(label).parent if folder is None else folder))
    overrides = {}
    if top.has("pitch_program"):
        overrides["pitch_program"] = read_pitch_program(top)
    if top.has("wind"):
        overrides["wind"] = read_wind(top)
    vehicle = dataclasses.replace(vehicle, **overrides)

    sim = (top.child("simulation", (), ("dt", "t_end", "seed", "nav_noise_deg", "flight_conditions",
                                                "bending", "bending_filter"))
           if top.has("simulation") else None)
    get = lambda reader, key, default, **rule: reader.number(key, **rule) if reader and reader.has(key) else default  # noqa: E731
    period = vehicle.sensors.sample_period
    dt = get(sim, "dt", period, gt=0, le=0.05)
    if dt != period:  # one loop step per gyro sample
        sim.fail("dt", f"must equal the vehicle's sensors.sample_period = {period:g} s (the loop reads the gyro "
                       "once per step)")
    t_start, t_stop = vehicle.span
    t_end = get(sim, "t_end", None, gt=t_start + 10 * dt, le=t_stop)
    steps = ((t_end or t_stop) - t_start) / dt
    if steps > MAX_STEPS:
        field = "t_end" if t_end else "dt"
        raise InputError(label, f"simulation.{field}", t_end or dt,
                         f"gives {steps:.4g} steps: at most {MAX_STEPS} per flight")
    need, memory = flight_bytes(vehicle, steps), machine_memory()
    if need > memory / 2:
        field = "t_end" if t_end else "dt"
        raise InputError(label, f"simulation.{field}", t_end or dt,
                         f"the flight needs about {need / 1e9:.3g} GB: more than half this machine's "
                         f"{memory / 1e9:.3g} GB")
    seed = sim.integer("seed", 0) if sim and sim.has("seed") else 0
    if seed > MAX_SEED:
        sim.fail("seed", f"must be <= {MAX_SEED} (64-bit)")
    nav_noise = get(sim, "nav_noise_deg", 0.01, ge=0, le=MAX_NAV_NOISE_DEG) * 3.141592653589793 / 180
    conditions = sim.string("flight_conditions") if sim and sim.has("flight_conditions") else "nominal"
    if conditions not in ("nominal", "flown"):
        sim.fail("flight_conditions", 'must be "nominal" or "flown"')
    bending = _bending(sim, vehicle) if sim and sim.has("bending") else 0
    bending_filter = sim.string("bending_filter") if sim and sim.has("bending_filter") else "tracking"
    if bending_filter not in ("designed", "tracking", "fixed", "lowpass"):
        sim.fail("bending_filter", 'must be "designed", "tracking", "fixed" or "lowpass"')

    autopilot = data.get("autopilot", {})
    if not isinstance(autopilot, dict):
        raise InputError(label, "autopilot", autopilot, "must be a table")
    if "dt" in autopilot:  # the loop step is the gyro's sample period, set once
        raise InputError(label, "autopilot.dt", autopilot["dt"], "unknown key here: the loop step is "
                                                                 "[simulation] dt, the vehicle's sensors.sample_period")
    from slosh.gnc.autopilot import LoopConfig  # here: the command line's start-up need not import scipy.signal

    LoopConfig.from_mapping(autopilot | {"dt": dt}, label)  # checked now, not in a worker after the work began

    notch = NotchOptions()
    if top.has("notch"):
        keys = tuple(f.name for f in dataclasses.fields(NotchOptions))
        n = top.child("notch", (), keys)
        nyquist = 0.5 / dt
        values = {}
        for key in keys:
            if not n.has(key):
                continue
            if key == "rho":
                values[key] = n.number(key, gt=0, lt=1)
            elif key == "lam":
                values[key] = n.number(key, gt=0, le=1)
            elif key == "offset":
                values[key] = n.number(key, ge=0, le=MAX_OFFSET)
            else:
                values[key] = n.number(key, gt=0)
            if key in ("f_min", "f_max", "f_init", "fixed") and not values[key] < nyquist:
                n.fail(key, f"must be below Nyquist, {nyquist:g} Hz")
        notch = NotchOptions(**values)
        if notch.f_min is not None and notch.f_max is not None and not notch.f_min < notch.f_max:
            n.fail("f_max", f"must be > notch.f_min = {notch.f_min:g}")
        if notch.f_init is not None:
            lo, hi = notch.f_min, notch.f_max
            if (lo is not None and notch.f_init < lo) or (hi is not None and notch.f_init > hi):
                n.fail("f_init", f"must be inside the band [{lo if lo is not None else 'prior'}, "
                                 f"{hi if hi is not None else 'prior'}] Hz")
    truth = _truth(top, vehicle, bending) if top.has("truth") else {}
    return Scenario(name=name, source=label, vehicle=vehicle, dt=dt, t_end=t_end, seed=seed,
                    nav_noise=nav_noise, autopilot=autopilot, notch=notch, flight_conditions=conditions, truth=truth,
                    bending=bending, bending_filter=bending_filter)


def _bending(sim, vehicle):
    """``[simulation] bending``: an integer up to the vehicle's elastic modes, with a generated plant."""
    if not vehicle.elastic_modes:
        value = sim.integer("bending", 0)
        if value:
            sim.fail("bending", f"must be 0: vehicle {vehicle.name} has no bending structure, it flies rigid")
        return 0
    value = sim.integer("bending", 0, vehicle.elastic_modes)
    if value:
        from slosh.plant import Plant

        modes = sum(t.modes for t in vehicle.tanks) if vehicle.form == "physical" else len(vehicle.lumped.modes)
        try:
            Plant(modes, value)
        except InputError as error:  # no flexible model generated for this pair
            sim.fail("bending", error.rule)
    return value


def _truth(top, vehicle, bending):
    """The ``[truth]`` table, validated against :data:`TRUTH` and the vehicle's slosh mode count, and
    :data:`TRUTH_BENDING` and the bending modes flown."""
    modes = sum(t.modes for t in vehicle.tanks) if vehicle.form == "physical" else len(vehicle.lumped.modes)
    names = tuple(TRUTH) + tuple(f"{k}{i}" for k in TRUTH for i in range(1, modes + 1))
    if bending:
        names += tuple(TRUTH_BENDING) + tuple(f"{k}{j}" for k in TRUTH_BENDING for j in range(1, bending + 1))
    table = top.table["truth"]
    rigid = [k for k in table if re.sub(r"\d+$", "", k) in TRUTH_BENDING] if isinstance(table, dict) else []
    if rigid and not bending:
        top.child("truth", (), tuple(table)).fail(rigid[0], "the flight is rigid ([simulation] bending = 0): a bending "
                                                     "mode's truth needs bending modes flown")
    reader = top.child("truth", (), names)
    values = {}
    for name in names:
        if reader.has(name):
            low, high, _ = (TRUTH | TRUTH_BENDING)[re.sub(r"\d+$", "", name)]
            values[name] = reader.number(name, ge=low, le=high)
    return values
