"""Vehicle description files: loading and validation.

A vehicle is a TOML file in ``vehicles/`` (a name such as ``default``) or any
path. Two forms exist, told apart by the top-level key ``form``:

- ``"physical"``: structure, cylindrical propellant tanks, engine, aerodynamics;
  mass properties and slosh parameters are computed from them. An optional
  ``[bending]`` table gives the dry structure as a beam (stations, EI, mass per
  length, point masses) for the bending modes of :mod:`slosh.vehicle.bending`.
- ``"lumped"``: tables against flight time of the parameters of ``docs/conventions.md``, for
  engineers who already have mass-property tables; optional ``[[lumped.bending]]``
  tables give the bending modes' data against time.

Without either bending table the vehicle flies rigid.

Every field is checked for type, unit and range and unknown keys are rejected.
The first violation raises :class:`InputError`, whose one-line message names
the file, the field, the value and the rule, e.g.
``vehicles/x.toml: tanks[1].radius = -1.5: must be > 0``. Array indices are
zero-based. ``docs/vehicles.md`` lists every key.
"""

import dataclasses
import math
import os
import re
import stat
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from slosh.errors import MISSING, InputError
from slosh.vehicle.environment import G0

__all__ = [
    "VEHICLE_DIR",
    "MAX_FILE_BYTES",
    "MIN_FLIGHT_S",
    "MAX_FLIGHT_S",
    "MAX_THRUST_TO_WEIGHT",
    "MAX_TANK_MODES",
    "MAX_BENDING_MODES",
    "BENDING_MASS_TOLERANCE",
    "MAX_LENGTH_M",
    "MAX_DIAMETER_M",
    "MAX_MASS_KG",
    "MAX_INERTIA_KG_M2",
    "MAX_DENSITY",
    "MAX_THRUST_N",
    "MAX_S_REF_M2",
    "MAX_MACH",
    "MAX_C_A",
    "MAX_C_N_ALPHA",
    "MAX_GIMBAL_RATE_DEG_S",
    "MAX_POLE_STEP",
    "MAX_GYRO_NOISE_DENSITY",
    "MAX_GYRO_BIAS",
    "MAX_WIND_SPEED",
    "MAX_WIND_ALTITUDE",
    "read_file",
    "parse_toml",
    "MAX_KEY_DEPTH",
    "TableReader",
    "read_number",
    "read_pitch_program",
    "read_wind",
    "RigidItem",
    "Tank",
    "Engine",
    "Actuator",
    "Aero",
    "Sensors",
    "PitchProgram",
    "Gust",
    "Wind",
    "PointMass",
    "Bending",
    "LumpedMode",
    "LumpedBending",
    "Lumped",
    "Vehicle",
    "resolve",
    "load",
    "loads",
]

VEHICLE_DIR = resources.files("slosh") / "data" / "vehicles"

#: Largest vehicle, scenario or campaign file read, bytes; reading stops there.
MAX_FILE_BYTES = 1 << 20

#: Bounds of a vehicle's flight span (burn time, or the lumped table's span), s:
#: the nominal trajectory is flown over it at 0.1 s steps before anything else.
MIN_FLIGHT_S, MAX_FLIGHT_S = 1.0, 1000.0

#: Most slosh modes of one tank.
MAX_TANK_MODES = 100

#: Most elastic bending modes of a vehicle.
MAX_BENDING_MODES = 10

#: Largest relative difference accepted between the bending table's dry mass and the structure's.
BENDING_MASS_TOLERANCE = 0.01

#: Largest thrust-to-weight ratio at lift-off accepted.
MAX_THRUST_TO_WEIGHT = 100.0

# Physical bounds of the other numbers (docs/reliability.md gives the reason of each). Every one is
# an order of magnitude or more beyond the vehicles slosh models; their purpose is that a number no
# vehicle has (1e300, a typing slip) is refused when the file is read, instead of flying to a NaN.

#: Vehicle length and stations, m (about 5 times the longest launch vehicle built).
MAX_LENGTH_M = 500.0
#: Vehicle diameter, m.
MAX_DIAMETER_M = 50.0
#: Any one mass of the file (a structural item, a tank's propellant, a lumped mass), kg.
MAX_MASS_KG = 1e8
#: Any one inertia, kg m^2 (1e8 kg at 100 m radius of gyration).
MAX_INERTIA_KG_M2 = 1e12
#: Propellant density, kg/m^3 (denser than any liquid).
MAX_DENSITY = 25000.0
#: Thrust, N (a lumped table's at every time; a physical engine's is bounded by MAX_THRUST_TO_WEIGHT).
MAX_THRUST_N = 1e10
#: Aerodynamic reference area, m^2 (5 times the cross-section of a MAX_DIAMETER_M body).
MAX_S_REF_M2 = 10000.0
#: Largest Mach number of an aerodynamic table.
MAX_MACH = 50.0
#: Largest axial-force coefficient.
MAX_C_A = 10.0
#: Largest normal-force slope, 1/rad (slender-body theory gives 2).
MAX_C_N_ALPHA = 50.0
#: Largest gimbal rate limit, deg/s.
MAX_GIMBAL_RATE_DEG_S = 1000.0
#: Largest ``abs(s) dt`` of an actuator pole or a lumped slosh frequency at the loop step: RK4 is stable
#: for real and imaginary ``abs(s) dt`` up to about 2.8; 2 keeps a margin.
MAX_POLE_STEP = 2.0
#: Largest rate-gyro noise density, rad/s/sqrt(Hz) (200 times the shipped vehicles').
MAX_GYRO_NOISE_DENSITY = 0.01
#: Largest rate-gyro bias, rad/s (about 6 deg/s).
MAX_GYRO_BIAS = 0.1
#: Largest wind speed of a profile entry or a gust amplitude, m/s (beyond the strongest jet streams).
MAX_WIND_SPEED = 150.0
#: Highest altitude of a wind profile entry, a gust's start or its length, m (no air above it: the
#: atmosphere model ends at 81 km).
MAX_WIND_ALTITUDE = 100_000.0


@dataclass(frozen=True)
class RigidItem:
    """A rigid structural item: mass (kg), CG station (m), inertias about its CG (kg m^2).

    Attributes
    ----------
    name : str
    mass : float
        kg.
    x_cg : float
        Station of the item's CG, from the vehicle base, + forward, m.
    I_xx, I_yy, I_zz : float
        Principal inertias about the item's own CG, kg m^2.
    """

    name: str
    mass: float
    x_cg: float
    I_xx: float
    I_yy: float
    I_zz: float


@dataclass(frozen=True)
class Tank:
    """Upright cylindrical tank with a flat bottom at station ``bottom`` (m).

    Attributes
    ----------
    name : str
    radius : float
        Inner radius, m.
    bottom : float
        Station of the flat bottom, from the vehicle base, + forward, m.
    length : float
        Cylinder length, m.
    density : float
        Propellant density, kg/m^3.
    mass : float
        Propellant at lift-off, kg.
    damping : float
        Slosh damping ratio of every mode, in [0, 1).
    modes : int
        Number of SP-106 slosh modes, >= 1.
    """

    name: str
    radius: float
    bottom: float
    length: float
    density: float
    mass: float
    damping: float
    modes: int


@dataclass(frozen=True)
class Engine:
    """Constant thrust (N) and mass flow (kg/s), gimbal station (m).

    Attributes
    ----------
    thrust : float
        N.
    mass_flow : float
        kg/s (``thrust / (isp g0)`` when the file gives ``isp``).
    gimbal_station : float
        From the vehicle base, + forward, m.
    """

    thrust: float
    mass_flow: float
    gimbal_station: float


@dataclass(frozen=True)
class Actuator:
    """TVC actuator: limits in rad and rad/s, second-order natural frequency (rad/s) and damping.

    Attributes
    ----------
    gimbal_limit : float
        Gimbal angle limit, rad.
    rate_limit : float
        Gimbal rate limit, rad/s.
    natural_frequency : float
        rad/s.
    damping : float
        Damping ratio.
    """

    gimbal_limit: float
    rate_limit: float
    natural_frequency: float
    damping: float


@dataclass(frozen=True)
class Aero:
    """Reference area (m^2) and tables against Mach; ``x_cp`` is a station (m).

    Attributes
    ----------
    S_ref : float
        Reference area, m^2.
    mach : numpy.ndarray, shape (n_mach,)
        Mach numbers, strictly increasing.
    C_A : numpy.ndarray, shape (n_mach,)
        Axial-force coefficient.
    C_N_alpha : numpy.ndarray, shape (n_mach,)
        Normal-force slope, 1/rad.
    x_cp : numpy.ndarray, shape (n_mach,)
        Centre-of-pressure station from the vehicle base, + forward, m.
    """

    S_ref: float
    mach: np.ndarray
    C_A: np.ndarray
    C_N_alpha: np.ndarray
    x_cp: np.ndarray


@dataclass(frozen=True)
class Sensors:
    """Rate gyro: noise density (rad/s/sqrt(Hz)), bias (rad/s), sample period (s).

    Attributes
    ----------
    gyro_noise_density : float
        rad/s/sqrt(Hz).
    gyro_bias : float
        rad/s.
    sample_period : float
        s: the closed loop's step.
    """

    gyro_noise_density: float
    gyro_bias: float
    sample_period: float


@dataclass(frozen=True)
class PitchProgram:
    """Vertical rise, linear pitch kick, then a commanded-pitch table (s, rad).

    Attributes
    ----------
    vertical_rise : float
        Time held at 90 deg from lift-off, s.
    kick : float
        Pitch decrease of the kick, rad.
    kick_duration : float
        Duration of the linear kick, s.
    time : numpy.ndarray, shape (k,)
        Table times, strictly increasing, after ``vertical_rise + kick_duration``, s.
    pitch : numpy.ndarray, shape (k,)
        Commanded pitch ``theta`` at ``time``, rad.
    """

    vertical_rise: float
    kick: float
    kick_duration: float
    time: np.ndarray
    pitch: np.ndarray


@dataclass(frozen=True)
class Gust:
    """1-cosine gust along ``x_I``: amplitude (m/s), start altitude (m), length (m).

    Attributes
    ----------
    amplitude : float
        Peak wind speed along ``x_I``, signed, m/s.
    start : float
        Altitude where the gust begins, m.
    length : float
        Altitude span of the gust, m.
    """

    amplitude: float
    start: float
    length: float


@dataclass(frozen=True)
class Wind:
    """Wind velocity in I (m/s) against altitude (m), plus an optional gust.

    Attributes
    ----------
    altitude : numpy.ndarray, shape (k,)
        Strictly increasing, m.
    wind_x, wind_y : numpy.ndarray, shape (k,)
        Wind velocity along ``x_I`` and ``y_I``, m/s.
    gust : Gust or None
    """

    altitude: np.ndarray
    wind_x: np.ndarray
    wind_y: np.ndarray
    gust: Gust | None


@dataclass(frozen=True)
class PointMass:
    """A concentrated mass on the bending structure, such as the engine.

    Attributes
    ----------
    name : str
    mass : float
        kg.
    station : float
        From the vehicle base, + forward, m.
    """

    name: str
    mass: float
    station: float


@dataclass(frozen=True)
class Bending:
    """The dry structure of a physical vehicle as a beam, for its bending modes.

    Attributes
    ----------
    modes : int
        Elastic modes computed, lowest first.
    damping : float
        Structural damping ratio of every mode.
    gyro_station : float
        Station of the rate gyro, m.
    station : numpy.ndarray, shape (k,)
        Strictly increasing stations from the vehicle base, m; the beam spans the first to the last.
    EI : numpy.ndarray, shape (k,)
        Bending stiffness at the stations, N m^2, linear between them.
    mass_per_length : numpy.ndarray, shape (k,)
        Dry mass per length at the stations, kg/m, linear between them.
    point_masses : tuple of PointMass
    """

    modes: int
    damping: float
    gyro_station: float
    station: np.ndarray
    EI: np.ndarray
    mass_per_length: np.ndarray
    point_masses: tuple

    @property
    def dry_mass(self):
        """Distributed plus point masses, kg."""
        distributed = np.sum(np.diff(self.station) * (self.mass_per_length[1:] + self.mass_per_length[:-1]) / 2)
        return float(distributed) + sum(p.mass for p in self.point_masses)


@dataclass(frozen=True)
class LumpedMode:
    """Tables of one slosh mode against ``Lumped.time``.

    Attributes
    ----------
    m_s : numpy.ndarray, shape (n_t,)
        Slosh mass, kg.
    x_s : numpy.ndarray, shape (n_t,)
        Station relative to O, + forward, m.
    omega : numpy.ndarray, shape (n_t,)
        Natural frequency, rad/s (``omega_y = omega_z``).
    zeta : numpy.ndarray, shape (n_t,)
        Damping ratio (``zeta_y = zeta_z``).
    """

    m_s: np.ndarray
    x_s: np.ndarray
    omega: np.ndarray
    zeta: np.ndarray


@dataclass(frozen=True)
class LumpedBending:
    """Tables of one elastic bending mode against ``Lumped.time`` (the modal data of
    :class:`slosh.vehicle.bending.BendingModes`, in the file's own normalization).

    Attributes
    ----------
    omega : numpy.ndarray, shape (n_t,)
        Natural frequency, rad/s.
    zeta : numpy.ndarray, shape (n_t,)
        Structural damping ratio.
    modal_mass : numpy.ndarray, shape (n_t,)
        Generalized mass, kg.
    shape_gimbal, slope_gimbal : numpy.ndarray, shape (n_t,)
        Mode shape and slope (1/m) at the gimbal.
    shape_gyro, slope_gyro : numpy.ndarray, shape (n_t,)
        The same at the rate gyro.
    shape_slosh, slope_slosh : numpy.ndarray, shape (n_slosh, n_t)
        The same at each slosh mass, in the order of ``Lumped.modes``.
    """

    omega: np.ndarray
    zeta: np.ndarray
    modal_mass: np.ndarray
    shape_gimbal: np.ndarray
    slope_gimbal: np.ndarray
    shape_gyro: np.ndarray
    slope_gyro: np.ndarray
    shape_slosh: np.ndarray
    slope_slosh: np.ndarray


@dataclass(frozen=True)
class Lumped:
    """Tables of the parameters of ``docs/conventions.md`` against flight time (s).

    Attributes
    ----------
    time : numpy.ndarray, shape (n_t,)
        Flight time, strictly increasing, s.
    m : numpy.ndarray, shape (n_t,)
        Rigid-part mass (slosh masses excluded), kg.
    I_xx, I_yy, I_zz : numpy.ndarray, shape (n_t,)
        Rigid-part principal inertias about O, kg m^2.
    T : numpy.ndarray, shape (n_t,)
        Thrust, N.
    x_g : numpy.ndarray, shape (n_t,)
        Gimbal station relative to O, + forward (negative), m.
    modes : tuple of LumpedMode
        In file order.
    bending : tuple of LumpedBending
        Elastic modes, lowest first; empty: the vehicle flies rigid.
    """

    time: np.ndarray
    m: np.ndarray
    I_xx: np.ndarray
    I_yy: np.ndarray
    I_zz: np.ndarray
    T: np.ndarray
    x_g: np.ndarray
    modes: tuple
    bending: tuple = ()


@dataclass(frozen=True)
class Vehicle:
    """A validated vehicle. Form-specific sections of the other form are ``None``.

    Attributes
    ----------
    name : str
        Vehicle name (the file's stem).
    source : str
        File label used in error messages.
    form : str
        ``"physical"`` or ``"lumped"``.
    description : str
        Empty if the file has none.
    actuator : Actuator
    sensors : Sensors
    pitch_program : PitchProgram or None
        ``None``: vertical flight.
    wind : Wind or None
        ``None``: calm air.
    length, diameter : float or None
        Vehicle length and diameter, m (physical).
    structure : tuple of RigidItem
        Physical; empty for lumped.
    tanks : tuple of Tank
        Physical, in file order; empty for lumped.
    engine : Engine or None
        Physical.
    aero : Aero or None
        Physical.
    lumped : Lumped or None
        Lumped.
    bending : Bending or None
        Physical; ``None``: the vehicle flies rigid.
    """

    name: str
    source: str
    form: str
    description: str
    actuator: Actuator
    sensors: Sensors
    pitch_program: PitchProgram | None
    wind: Wind | None
    length: float | None = None
    diameter: float | None = None
    structure: tuple = ()
    tanks: tuple = ()
    engine: Engine | None = None
    aero: Aero | None = None
    lumped: Lumped | None = None
    bending: Bending | None = None

    @property
    def elastic_modes(self):
        """Number of elastic bending modes; 0: the vehicle flies rigid."""
        if self.form == "lumped":
            return len(self.lumped.bending)
        return 0 if self.bending is None else self.bending.modes

    @property
    def propellant(self):
        """Initial propellant mass, kg (0 for a lumped vehicle)."""
        return sum(tank.mass for tank in self.tanks)

    @property
    def burn_time(self):
        """Time at which the tanks are empty, s (physical form)."""
        return self.propellant / self.engine.mass_flow

    @property
    def span(self):
        """Flight span ``(t_start, t_end)``, s: lift-off to burnout, or the lumped table's span."""
        if self.form == "physical":
            return 0.0, self.burn_time
        return float(self.lumped.time[0]), float(self.lumped.time[-1])


class TableReader:
    """Typed, range-checked access to one TOML table, naming fields for errors.

    Parameters
    ----------
    source : str
        File label for error messages.
    prefix : str
        Field name of the table, e.g. ``"tanks[1]"``; ``""`` for the top level.
    table : dict
        The parsed TOML table.
    required : sequence of str
        Keys that must be present.
    optional : sequence of str
        Keys that may be present; any other key is rejected.

    Raises
    ------
    InputError
        If ``table`` is not a table, has an unknown key or lacks a required one.
    """

    def __init__(self, source, prefix, table, required, optional=()):
        self.source, self.prefix = source, prefix
        if not isinstance(table, dict):
            raise InputError(source, prefix, table, "must be a table")
        for key in table:
            if key not in required and key not in optional:
                raise InputError(source, self.name(key), table[key], "unknown key")
        for key in required:
            if key not in table:
                raise InputError(source, self.name(key), MISSING, "required")
        self.table = table

    def name(self, key):
        """Field name of ``key`` for messages.

        Parameters
        ----------
        key : str
            Key in the table.

        Returns
        -------
        str
            ``"<prefix>.<key>"``, or ``key`` at the top level.
        """
        return f"{self.prefix}.{key}" if self.prefix else key

    def fail(self, key, rule):
        """Raise the :class:`InputError` of ``key`` breaking ``rule``.

        Parameters
        ----------
        key : str
            Key in the table.
        rule : str
            The rule broken, e.g. ``"must be > 0"``.

        Raises
        ------
        InputError
            Always, with the key's value (``<missing>`` if absent).
        """
        raise InputError(self.source, self.name(key), self.table.get(key, MISSING), rule)

    def has(self, key):
        """Whether the table has ``key``.

        Parameters
        ----------
        key : str
            Key in the table.

        Returns
        -------
        bool
        """
        return key in self.table

    def child(self, key, required, optional=()):
        """Reader of the sub-table ``key``.

        Parameters
        ----------
        key : str
            Key in the table.
        required, optional : sequence of str
            Keys of the sub-table, as for :class:`TableReader`.

        Returns
        -------
        TableReader
        """
        return TableReader(self.source, self.name(key), self.table[key], required, optional)

    def children(self, key, required, optional=()):
        """Readers of the array of tables ``key``.

        Parameters
        ----------
        key : str
            Key in the table.
        required, optional : sequence of str
            Keys of every item, as for :class:`TableReader`.

        Returns
        -------
        list of TableReader
            One per item, named ``"<key>[i]"``.

        Raises
        ------
        InputError
            If ``key`` is not a non-empty array of tables.
        """
        items = self.table[key]
        if not isinstance(items, list) or not items:
            self.fail(key, "must be a non-empty array of tables")
        return [TableReader(self.source, f"{self.name(key)}[{i}]", item, required, optional)
                for i, item in enumerate(items)]

    def string(self, key):
        """The string at ``key``.

        Parameters
        ----------
        key : str
            Key in the table.

        Returns
        -------
        str
        """
        value = self.table[key]
        if not isinstance(value, str):
            self.fail(key, "must be a string")
        return value

    def number(self, key, **bounds):
        """The finite number at ``key``, within ``bounds``.

        Parameters
        ----------
        key : str
            Key in the table.
        **bounds : float
            Limits by rule name, ``gt``, ``ge``, ``lt``, ``le`` (as :func:`read_number`).

        Returns
        -------
        float
        """
        return read_number(self.source, self.name(key), self.table[key], bounds)

    def integer(self, key, minimum, maximum=None):
        """The integer at ``key``, at least ``minimum`` and at most ``maximum``.

        Parameters
        ----------
        key : str
            Key in the table.
        minimum : int
        maximum : int, optional
            No upper bound if omitted.

        Returns
        -------
        int
        """
        value = self.table[key]
        if isinstance(value, bool) or not isinstance(value, int):
            self.fail(key, "must be an integer")
        if value < minimum:
            self.fail(key, f"must be >= {minimum}")
        if maximum is not None and value > maximum:
            self.fail(key, f"must be <= {maximum}")
        return value

    def array(self, key, length=None, increasing=False, **bounds):
        """The non-empty array of numbers at ``key``, each within ``bounds``.

        Parameters
        ----------
        key : str
            Key in the table.
        length : int, optional
            Required number of entries.
        increasing : bool
            Require strictly increasing entries.
        **bounds : float
            Limits by rule name, ``gt``, ``ge``, ``lt``, ``le`` (as :func:`read_number`).

        Returns
        -------
        numpy.ndarray, shape (length,)
            Read-only, float.
        """
        values = self.table[key]
        field = self.name(key)
        if not isinstance(values, list) or not values:
            self.fail(key, "must be a non-empty array of numbers")
        if length is not None and len(values) != length:
            self.fail(key, f"must have {length} entries, has {len(values)}")
        out = np.array([read_number(self.source, f"{field}[{i}]", v, bounds) for i, v in enumerate(values)])
        for i in range(1, len(out)):
            if increasing and not out[i] > out[i - 1]:
                raise InputError(self.source, f"{field}[{i}]", values[i], "must be strictly increasing")
        out.setflags(write=False)
        return out


_RULES = {"gt": (">", float.__gt__), "ge": (">=", float.__ge__), "lt": ("<", float.__lt__), "le": ("<=", float.__le__)}


def read_number(source, field, value, bounds):
    """A finite number within ``bounds`` (``{"gt": 0, ...}``), else :class:`InputError`.

    Parameters
    ----------
    source, field : str
        Names of the file and the field, for the message.
    value : object
        The value read from the file.
    bounds : dict
        Rule name (``gt``, ``ge``, ``lt``, ``le``) to limit.

    Returns
    -------
    float
    """
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(source, field, value, "must be a number")
    try:
        number = float(value)
    except OverflowError:
        raise InputError(source, field, value, "must be finite") from None
    if not math.isfinite(number):
        raise InputError(source, field, value, "must be finite")
    for rule, limit in bounds.items():
        symbol, test = _RULES[rule]
        if not test(number, float(limit)):
            raise InputError(source, field, value, f"must be {symbol} {limit:g}")
    return number


def resolve(vehicle):
    """Path and display label of a vehicle name or path.

    Parameters
    ----------
    vehicle : str or os.PathLike
        A bare name (letters, digits, ``-``, ``_``) means ``vehicles/<name>.toml``
        in the repository; anything else is a path.

    Returns
    -------
    (pathlib.Path, str)
    """
    text = str(vehicle)
    if re.fullmatch(r"[A-Za-z0-9_-]+", text):
        return VEHICLE_DIR / f"{text}.toml", f"vehicles/{text}.toml"
    return Path(text), text


def load(vehicle):
    """Load and validate a vehicle by name or path.

    Parameters
    ----------
    vehicle : str or os.PathLike

    Returns
    -------
    Vehicle

    Raises
    ------
    InputError
        If the file is missing, unreadable, not TOML or breaks a rule.
    """
    path, label = resolve(vehicle)
    return loads(read_file(path, label), source=label, name=path.stem)


def read_file(path, label):
    """The text of an input file, read with a size cap.

    Parameters
    ----------
    path : str or os.PathLike or importlib.resources.abc.Traversable
    label : str
        The file's name in messages.

    Returns
    -------
    str
        Decoded as UTF-8, a leading byte-order mark dropped.

    Raises
    ------
    slosh.errors.InputError
        If the file cannot be read, is not a regular file (a FIFO or a device is
        opened without blocking and never read), exceeds :data:`MAX_FILE_BYTES`
        (reading stops there) or is not UTF-8.
    """
    try:
        if isinstance(path, (str, os.PathLike)):
            # non-blocking open, then a check of what was opened: a FIFO cannot block, a device is never read
            fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
            if not stat.S_ISREG(os.fstat(fd).st_mode):
                os.close(fd)
                raise InputError(label, "file", str(path), "must be a regular file")
            with os.fdopen(fd, "rb") as handle:
                data = handle.read(MAX_FILE_BYTES + 1)
        else:  # a resource inside an installed package
            with path.open("rb") as handle:
                data = handle.read(MAX_FILE_BYTES + 1)
    except OSError as error:
        raise InputError(label, "file", str(path), f"cannot be read ({error.strerror})") from None
    if len(data) > MAX_FILE_BYTES:
        raise InputError(label, "file", str(path), f"must be at most {MAX_FILE_BYTES} bytes")
    return _decode(data, label)


#: Most segments of a dotted key (``a.b.c``): TOML parsers take time and memory quadratic in them.
MAX_KEY_DEPTH = 64

_QUOTED = re.compile(r'"(?:[^"\\\n]|\\.)*"|\'[^\'\n]*\'')
_NOT_KEY = re.compile(r"[^\w.\- \t]")


def parse_toml(text, source):
    """A TOML document as nested dicts, with the parser's failures as one line.

    Parameters
    ----------
    text : str
        The document; a leading byte-order mark is dropped.
    source : str
        The file's name in messages.

    Returns
    -------
    dict

    Raises
    ------
    slosh.errors.InputError
        If the text is not TOML, nests too deeply for the parser, or holds a
        dotted key of more than :data:`MAX_KEY_DEPTH` segments (refused before
        parsing).
    """
    text = text.removeprefix("\ufeff")
    for number, line in enumerate(text.splitlines(), start=1):
        # a run of key characters and dots, quoted parts as one character: a float has one dot
        if max(run.count(".") for run in _NOT_KEY.split(_QUOTED.sub("q", line))) >= MAX_KEY_DEPTH:
            raise InputError(source, "file", f"line {number}", f"a dotted key of more than {MAX_KEY_DEPTH} segments")
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise InputError(source, "file", "<unparsable>", f"invalid TOML: {error}") from None
    except RecursionError:
        raise InputError(source, "file", "<unparsable>", "nested too deeply") from None


def _decode(data, source):
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as error:
        raise InputError(source, "file", error.object[error.start : error.end], "must be UTF-8") from None
    return text.removeprefix("\ufeff")


def loads(text, source="<string>", name="vehicle"):
    """Validate a vehicle given as TOML text.

    Parameters
    ----------
    text : str or bytes
        TOML document; bytes must be UTF-8.
    source : str
        File label used in error messages.
    name : str
        Vehicle name.

    Returns
    -------
    Vehicle

    Raises
    ------
    InputError
    """
    data = parse_toml(_decode(text, source) if isinstance(text, bytes) else text, source)
    form = data.get("form", MISSING)
    if form == "physical":
        return _physical(source, name, data)
    if form == "lumped":
        return _lumped(source, name, data)
    raise InputError(source, "form", form, "must be 'physical' or 'lumped'")


_COMMON = ("actuator", "sensors")
_OPTIONAL = ("description", "pitch_program", "wind")


def _common(top):
    actuator = top.child("actuator", ("gimbal_limit_deg", "rate_limit_deg_s", "natural_frequency", "damping"))
    sensors = top.child("sensors", ("gyro_noise_density", "gyro_bias", "sample_period"))
    period = sensors.number("sample_period", gt=0, le=0.05)
    omega, zeta = actuator.number("natural_frequency", gt=0), actuator.number("damping", gt=0, le=10)
    # the actuator is integrated with the plant by RK4 at the loop step: its fastest pole must be resolved
    fastest = omega * (zeta + math.sqrt(zeta * zeta - 1) if zeta > 1 else 1.0)
    if not fastest * period <= MAX_POLE_STEP:
        actuator.fail("natural_frequency", f"gives an actuator pole at {fastest:.6g} rad/s: at most "
                                           f"{MAX_POLE_STEP:g} / sensors.sample_period = {MAX_POLE_STEP / period:.6g} "
                                           "rad/s (RK4 at the loop step)")
    return dict(
        description=top.string("description") if top.has("description") else "",
        actuator=Actuator(
            gimbal_limit=math.radians(actuator.number("gimbal_limit_deg", gt=0, lt=90)),
            rate_limit=math.radians(actuator.number("rate_limit_deg_s", gt=0, le=MAX_GIMBAL_RATE_DEG_S)),
            natural_frequency=omega,
            damping=zeta,
        ),
        sensors=Sensors(
            gyro_noise_density=sensors.number("gyro_noise_density", ge=0, le=MAX_GYRO_NOISE_DENSITY),
            gyro_bias=sensors.number("gyro_bias", ge=-MAX_GYRO_BIAS, le=MAX_GYRO_BIAS),
            sample_period=period,
        ),
        pitch_program=read_pitch_program(top) if top.has("pitch_program") else None,
        wind=read_wind(top) if top.has("wind") else None,
    )


def read_pitch_program(top):
    """The ``[pitch_program]`` table of a vehicle or scenario file.

    Parameters
    ----------
    top : TableReader
        The file's top-level table.

    Returns
    -------
    PitchProgram
    """
    prog = top.child("pitch_program", ("vertical_rise", "kick_deg", "kick_duration", "time", "pitch_deg"))
    rise = prog.number("vertical_rise", ge=0, le=MAX_FLIGHT_S)
    duration = prog.number("kick_duration", gt=0, le=MAX_FLIGHT_S)
    time = prog.array("time", increasing=True, gt=rise + duration, le=2 * MAX_FLIGHT_S)
    return PitchProgram(
        vertical_rise=rise,
        kick=math.radians(prog.number("kick_deg", ge=0, lt=90)),
        kick_duration=duration,
        time=time,
        pitch=np.radians(prog.array("pitch_deg", length=len(time), ge=-90, le=90)),
    )


def read_wind(top):
    """The ``[wind]`` table of a vehicle or scenario file, with its optional gust.

    Parameters
    ----------
    top : TableReader
        The file's top-level table.

    Returns
    -------
    Wind
    """
    wind = top.child("wind", ("altitude", "wind_x", "wind_y"), ("gust",))
    altitude = wind.array("altitude", increasing=True, ge=-MAX_WIND_ALTITUDE, le=MAX_WIND_ALTITUDE)
    speed = dict(ge=-MAX_WIND_SPEED, le=MAX_WIND_SPEED)
    gust = None
    if wind.has("gust"):
        g = wind.child("gust", ("amplitude", "start", "length"))
        gust = Gust(amplitude=g.number("amplitude", **speed), start=g.number("start", ge=0, le=MAX_WIND_ALTITUDE),
                    length=g.number("length", gt=0, le=MAX_WIND_ALTITUDE))
    return Wind(
        altitude=altitude,
        wind_x=wind.array("wind_x", length=len(altitude), **speed),
        wind_y=wind.array("wind_y", length=len(altitude), **speed),
        gust=gust,
    )


def _physical(source, name, data):
    top = TableReader(source, "", data, ("form", "vehicle", "structure", "tanks", "engine", "aero") + _COMMON,
                      _OPTIONAL + ("bending",))
    body = top.child("vehicle", ("length", "diameter"))
    length = body.number("length", gt=0, le=MAX_LENGTH_M)
    diameter = body.number("diameter", gt=0, le=MAX_DIAMETER_M)

    structure = []
    for item in top.children("structure", ("name", "mass", "x_cg", "I_xx", "I_yy", "I_zz")):
        structure.append(
            RigidItem(
                name=item.string("name"),
                mass=item.number("mass", gt=0, le=MAX_MASS_KG),
                x_cg=item.number("x_cg", ge=0, le=length),
                **{key: item.number(key, gt=0, le=MAX_INERTIA_KG_M2) for key in ("I_xx", "I_yy", "I_zz")},
            )
        )

    tanks = []
    keys = ("name", "radius", "bottom", "length", "density", "mass", "damping")
    for tank in top.children("tanks", keys, ("modes",)):
        radius = tank.number("radius", gt=0, le=diameter / 2)
        bottom = tank.number("bottom", ge=0, lt=length)
        tank_length = tank.number("length", gt=0, le=length - bottom)
        density = tank.number("density", gt=0, le=MAX_DENSITY)
        capacity = density * math.pi * radius**2 * tank_length
        mass = tank.number("mass", gt=0, le=MAX_MASS_KG)
        if not mass <= capacity:
            tank.fail("mass", f"must fit the tank: at most its capacity density * pi * radius^2 * length "
                              f"= {capacity:.6g} kg")
        new = Tank(
            name=tank.string("name"),
            radius=radius,
            bottom=bottom,
            length=tank_length,
            density=density,
            mass=mass,
            damping=tank.number("damping", ge=0, lt=1),
            modes=tank.integer("modes", 1, MAX_TANK_MODES) if tank.has("modes") else 1,
        )
        for i, other in enumerate(tanks):
            if new.bottom < other.bottom + other.length and other.bottom < new.bottom + new.length:
                tank.fail("bottom", f"must not overlap tanks[{i}]")
        tanks.append(new)

    engine = top.child("engine", ("thrust", "gimbal_station"), ("mass_flow", "isp"))
    thrust = engine.number("thrust", gt=0)
    if engine.has("mass_flow") == engine.has("isp"):
        engine.fail("mass_flow", "give exactly one of mass_flow (kg/s) and isp (s)")
    if engine.has("mass_flow"):
        mass_flow = engine.number("mass_flow", gt=0)
    else:
        mass_flow = thrust / (engine.number("isp", gt=0) * G0)
    weight = G0 * (sum(i.mass for i in structure) + sum(t.mass for t in tanks))
    _check_thrust(source, "engine.thrust", engine.table["thrust"], weight)
    burn = sum(t.mass for t in tanks) / mass_flow
    if not MIN_FLIGHT_S <= burn <= MAX_FLIGHT_S:
        engine.fail("mass_flow" if engine.has("mass_flow") else "isp",
                    f"gives a burn time of {burn:.6g} s: must give {MIN_FLIGHT_S:g} .. {MAX_FLIGHT_S:g} s")

    aero = top.child("aero", ("S_ref", "mach", "C_A", "C_N_alpha", "x_cp"))
    mach = aero.array("mach", increasing=True, ge=0, le=MAX_MACH)
    n = len(mach)
    vehicle = Vehicle(
        name=name,
        source=source,
        form="physical",
        length=length,
        diameter=diameter,
        structure=tuple(structure),
        tanks=tuple(tanks),
        engine=Engine(thrust=thrust, mass_flow=mass_flow, gimbal_station=engine.number("gimbal_station", ge=0,
                                                                                     le=length)),
        aero=Aero(
            S_ref=aero.number("S_ref", gt=0, le=MAX_S_REF_M2),
            mach=mach,
            C_A=aero.array("C_A", length=n, ge=0, le=MAX_C_A),
            C_N_alpha=aero.array("C_N_alpha", length=n, ge=0, le=MAX_C_N_ALPHA),
            x_cp=aero.array("x_cp", length=n, ge=0, le=length),
        ),
        **_common(top),
    )
    _check_gimbal_aft(engine, vehicle)
    if top.has("bending"):
        vehicle = dataclasses.replace(vehicle, bending=_bending(top, vehicle))
    return vehicle


def _bending(top, vehicle):
    """The ``[bending]`` table of a physical vehicle: its dry structure as a beam."""
    b = top.child("bending", ("modes", "damping", "gyro_station", "station", "EI", "mass_per_length"),
                  ("point_masses",))
    modes = b.integer("modes", 1, MAX_BENDING_MODES)
    damping = b.number("damping", ge=0, lt=1)
    station = b.array("station", increasing=True, ge=0, le=vehicle.length)
    n = len(station)
    if n < 2:
        b.fail("station", "must have at least 2 entries")
    aft, fore = station[0], station[-1]
    # the beam carries the thrust at the gimbal and the liquid of every tank
    carried = [(vehicle.engine.gimbal_station, "the gimbal")]
    for i, tank in enumerate(vehicle.tanks):
        carried += [(tank.bottom, f"the bottom of tanks[{i}]"), (tank.bottom + tank.length, f"the top of tanks[{i}]")]
    low, high = min(carried), max(carried)
    if aft > low[0]:
        raise InputError(vehicle.source, "bending.station[0]", b.table["station"][0],
                         f"must be <= {low[0]:g}: the structure must reach {low[1]}")
    if fore < high[0]:
        raise InputError(vehicle.source, f"bending.station[{n - 1}]", b.table["station"][-1],
                         f"must be >= {high[0]:g}: the structure must reach {high[1]}")

    def on_structure(reader, key):
        x = reader.number(key)
        if not aft <= x <= fore:
            reader.fail(key, f"must lie on the structure, stations {aft:g} .. {fore:g} m")
        return x

    points = ()
    if b.has("point_masses"):
        points = tuple(PointMass(name=p.string("name"), mass=p.number("mass", gt=0, le=MAX_MASS_KG),
                                 station=on_structure(p, "station"))
                       for p in b.children("point_masses", ("name", "mass", "station")))
    bending = Bending(
        modes=modes,
        damping=damping,
        gyro_station=on_structure(b, "gyro_station"),
        station=station,
        EI=b.array("EI", length=n, gt=0),
        mass_per_length=b.array("mass_per_length", length=n, gt=0),
        point_masses=points,
    )
    structure = sum(item.mass for item in vehicle.structure)
    if not abs(bending.dry_mass - structure) <= BENDING_MASS_TOLERANCE * structure:
        b.fail("mass_per_length", f"gives a dry mass (with the point masses) of {bending.dry_mass:.6g} kg: must "
                                  f"equal the structure's {structure:.6g} kg to {BENDING_MASS_TOLERANCE:.0%}")
    return bending


def _check_thrust(source, field, thrust, weight):
    if thrust <= weight:
        raise InputError(source, field, thrust, f"must exceed the lift-off weight {weight:.6g} N")
    if thrust > MAX_THRUST_TO_WEIGHT * weight:
        raise InputError(source, field, thrust, f"must be at most {MAX_THRUST_TO_WEIGHT:g} times the lift-off "
                                                f"weight {weight:.6g} N")


def _check_gimbal_aft(engine, vehicle):
    """The gimbal must lie aft of O, the rigid-part CG, over the whole burn (``x_g < 0``, as the lumped form)."""
    from slosh.vehicle.mass_properties import mass_properties

    x_cg = mass_properties(vehicle, np.linspace(0.0, vehicle.burn_time, 101)).x_cg
    if not vehicle.engine.gimbal_station < x_cg.min():
        engine.fail("gimbal_station", f"must lie aft of the rigid-part CG, which reaches station {x_cg.min():.6g} m")


def _common_period(top):
    """The loop step of the file (``sensors.sample_period``), read ahead of the other sensor fields."""
    return top.child("sensors", ("gyro_noise_density", "gyro_bias", "sample_period")).number(
        "sample_period", gt=0, le=0.05)


def _lumped(source, name, data):
    top = TableReader(source, "", data, ("form", "lumped") + _COMMON, _OPTIONAL)
    tables = top.child("lumped", ("time", "m", "I_xx", "I_yy", "I_zz", "T", "x_g", "modes"), ("bending",))
    time = tables.array("time", increasing=True, ge=0, le=2 * MAX_FLIGHT_S)
    n = len(time)
    if n < 2:
        tables.fail("time", "must have at least 2 entries")
    if not MIN_FLIGHT_S <= time[-1] - time[0] <= MAX_FLIGHT_S:
        tables.fail("time", f"spans {time[-1] - time[0]:.6g} s: must span {MIN_FLIGHT_S:g} .. {MAX_FLIGHT_S:g} s")
    # a slosh mode is integrated with the plant by RK4 at the loop step, as the actuator is
    period = _common_period(top)
    modes = tuple(
        LumpedMode(
            m_s=mode.array("m_s", length=n, gt=0, le=MAX_MASS_KG),
            x_s=mode.array("x_s", length=n, ge=-MAX_LENGTH_M, le=MAX_LENGTH_M),
            omega=mode.array("omega", length=n, gt=0, le=MAX_POLE_STEP / period),
            zeta=mode.array("zeta", length=n, ge=0, lt=1),
        )
        for mode in tables.children("modes", ("m_s", "x_s", "omega", "zeta"))
    )
    m = tables.array("m", length=n, gt=0, le=MAX_MASS_KG)
    thrust = tables.array("T", length=n, gt=0, le=MAX_THRUST_N)
    weight = G0 * (m[0] + sum(mode.m_s[0] for mode in modes))
    _check_thrust(source, "lumped.T[0]", data["lumped"]["T"][0], weight)
    return Vehicle(
        name=name,
        source=source,
        form="lumped",
        lumped=Lumped(
            time=time,
            m=m,
            I_xx=tables.array("I_xx", length=n, gt=0, le=MAX_INERTIA_KG_M2),
            I_yy=tables.array("I_yy", length=n, gt=0, le=MAX_INERTIA_KG_M2),
            I_zz=tables.array("I_zz", length=n, gt=0, le=MAX_INERTIA_KG_M2),
            T=thrust,
            x_g=tables.array("x_g", length=n, lt=0, ge=-MAX_LENGTH_M),
            modes=modes,
            bending=_lumped_bending(tables, n, len(modes)) if tables.has("bending") else (),
        ),
        **_common(top),
    )


def _lumped_bending(tables, n, slosh_modes):
    """The ``[[lumped.bending]]`` tables: one elastic mode each, against ``lumped.time``."""
    keys = ("omega", "zeta", "modal_mass", "shape_gimbal", "slope_gimbal", "shape_gyro", "slope_gyro",
            "shape_slosh", "slope_slosh")
    modes = tables.children("bending", keys)
    if len(modes) > MAX_BENDING_MODES:
        tables.fail("bending", f"must have at most {MAX_BENDING_MODES} modes")
    return tuple(
        LumpedBending(
            omega=mode.array("omega", length=n, gt=0),
            zeta=mode.array("zeta", length=n, ge=0, lt=1),
            modal_mass=mode.array("modal_mass", length=n, gt=0),
            **{key: mode.array(key, length=n) for key in ("shape_gimbal", "slope_gimbal", "shape_gyro", "slope_gyro")},
            shape_slosh=_rows(mode, "shape_slosh", slosh_modes, n),
            slope_slosh=_rows(mode, "slope_slosh", slosh_modes, n),
        )
        for mode in modes
    )


def _rows(reader, key, rows, length):
    """The array at ``key`` of ``rows`` arrays of ``length`` numbers (one per slosh mode, one entry per time)."""
    values, field = reader.table[key], reader.name(key)
    if not isinstance(values, list) or len(values) != rows:
        reader.fail(key, f"must be an array of {rows} array(s), one per slosh mode")
    for i, row in enumerate(values):
        if not isinstance(row, list) or len(row) != length:
            raise InputError(reader.source, f"{field}[{i}]", row, f"must be an array of {length} numbers, one per time")
    out = np.array([[read_number(reader.source, f"{field}[{i}][{j}]", v, {}) for j, v in enumerate(row)]
                    for i, row in enumerate(values)])
    out.setflags(write=False)
    return out
