"""Vehicle loader: shipped vehicles, malformed files and a fuzz of the validation."""

import tomllib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from slosh.errors import InputError
from slosh.vehicle.definition import VEHICLE_DIR, Vehicle, load, loads

DEFAULT = (VEHICLE_DIR / "default.toml").read_text()
TEXTBOOK = (VEHICLE_DIR / "textbook.toml").read_text()
SOURCE = "vehicles/x.toml"
TEST_VEHICLES = Path(__file__).parent / "vehicles"


def _si(key, value):
    """A file's key and value as the loaded vehicle holds them: ``_deg`` and ``_deg_s`` keys lose the suffix, in rad."""
    for suffix in ("_deg_s", "_deg"):
        if key.endswith(suffix):
            return key.removesuffix(suffix), np.radians(value)
    return key, value


def _assert_loaded(table, loaded, where):
    """Every key of a TOML table is the loaded object's attribute of that name, tables and arrays of them too."""
    for key, value in table.items():
        name, value = _si(key, value)
        got = getattr(loaded, name)
        if isinstance(value, dict):
            _assert_loaded(value, got, f"{where}.{key}")
        elif isinstance(value, list) and value and isinstance(value[0], dict):
            assert len(got) == len(value), f"{where}.{key}"
            for i, (item, one) in enumerate(zip(value, got)):
                _assert_loaded(item, one, f"{where}.{key}[{i}]")
        elif isinstance(value, str):
            assert got == value, f"{where}.{key}"
        else:
            np.testing.assert_array_equal(got, value, err_msg=f"{where}.{key}")


@pytest.mark.parametrize("path", sorted(VEHICLE_DIR.glob("*.toml")) + sorted(TEST_VEHICLES.glob("*.toml")),
                         ids=lambda path: path.stem)
def test_every_value_of_a_vehicle_file_is_loaded_in_si_units(path):
    """Against the standard library's parse of the file: each key, under its own name (the [vehicle] table's on
    the vehicle itself), degrees in radians; nothing dropped, renamed or rescaled on the way."""
    raw = tomllib.loads(path.read_text())
    v = load(path)
    _assert_loaded(raw.pop("vehicle", {}), v, "vehicle")
    _assert_loaded(raw, v, path.name)


def test_name_and_path_give_the_same_vehicle():
    by_path = load(VEHICLE_DIR / "default.toml")
    by_name = load("default")
    assert by_path.tanks == by_name.tanks and by_path.name == "default"


def test_isp_gives_the_mass_flow(tmp_path):
    text = DEFAULT.replace("mass_flow = 600.0", "isp = 306.0", 1)
    v = loads(text, SOURCE)
    assert v.engine.mass_flow == pytest.approx(1.8e6 / (306.0 * 9.80665))


def test_error_message_is_one_line_file_field_value_rule():
    text = DEFAULT.replace("radius = 1.5\nbottom = 4.0", "radius = -1.5\nbottom = 4.0", 1)
    with pytest.raises(InputError) as error:
        loads(text, SOURCE)
    assert str(error.value) == "vehicles/x.toml: tanks[1].radius = -1.5: must be > 0"


def test_missing_file_is_a_vehicle_error(tmp_path):
    with pytest.raises(InputError, match="cannot be read"):
        load(tmp_path / "nothing.toml")


GUST = "\n[wind.gust]\namplitude = 10.0\nstart = 5000.0\nlength = 0.0\n"

# (base text, text to replace, replacement, field named, part of the rule)
MALFORMED = [
    (DEFAULT, 'form = "physical"', 'form = "solid"', "form", "'physical' or 'lumped'"),
    (DEFAULT, 'form = "physical"', "", "form", "must be"),
    (DEFAULT, "length = 45.0", "length = = 45.0", "file", "invalid TOML"),
    (DEFAULT, "length = 45.0", "length = -45.0", "vehicle.length", "> 0"),
    (DEFAULT, "diameter = 3.0", 'diameter = "3 m"', "vehicle.diameter", "a number"),
    (DEFAULT, "mass = 22000.0", "mass = 0.0", "structure[0].mass", "> 0"),
    (DEFAULT, "mass = 22000.0", "mass = 1" + "0" * 400, "structure[0].mass", "finite"),
    (DEFAULT, "x_cg = 33.0", "x_cg = 50.0", "structure[0].x_cg", "<= 45"),
    (DEFAULT, "I_yy = 531000.0", "I_yy = -5.0", "structure[1].I_yy", "> 0"),
    (DEFAULT, 'name = "upper stage + payload"', "name = 3", "structure[0].name", "a string"),
    (DEFAULT, "radius = 1.5\nbottom = 4.0", "radius = -1.5\nbottom = 4.0", "tanks[1].radius", "> 0"),
    (DEFAULT, "radius = 1.5         # m", "radius = 2.0", "tanks[0].radius", "<= 1.5"),
    (DEFAULT, "mass = 63000.0", "mass = 70000.0", "tanks[0].mass", "capacity density * pi * radius^2 * length = 68"),
    (DEFAULT, "damping = 0.005      #", "damping = 1.0 #", "tanks[0].damping", "< 1"),
    (DEFAULT, "damping = 0.005\n\n[engine]", "damping = -0.1\n\n[engine]", "tanks[1].damping", ">= 0"),
    (DEFAULT, 'name = "LOX"', 'name = "LOX"\nmodes = 0', "tanks[0].modes", ">= 1"),
    (DEFAULT, 'name = "LOX"', 'name = "LOX"\nmodes = 1.5', "tanks[0].modes", "an integer"),
    (DEFAULT, 'name = "LOX"', 'name = "LOX"\ncolour = "white"', "tanks[0].colour", "unknown key"),
    (DEFAULT, "bottom = 15.0", "bottom = 40.0", "tanks[0].length", "<= 5"),
    (DEFAULT, "bottom = 4.0", "bottom = 12.0", "tanks[1].bottom", "overlap tanks[0]"),
    (DEFAULT, "density = 820.0", "density = 0", "tanks[1].density", "> 0"),
    (DEFAULT, "thrust = 1.8e6", 'thrust = "1.8e6"', "engine.thrust", "a number"),
    (DEFAULT, "thrust = 1.8e6", "thrust = true", "engine.thrust", "a number"),
    (DEFAULT, "thrust = 1.8e6", "thrust = 1.0e6", "engine.thrust", "lift-off weight"),
    (DEFAULT, "mass_flow = 600.0", "mass_flow = 600.0\nisp = 300.0", "engine.mass_flow", "exactly one"),
    (DEFAULT, "mass_flow = 600.0", "", "engine.mass_flow", "exactly one"),
    (DEFAULT, "gimbal_station = 0.5", "gimbal_station = -0.5", "engine.gimbal_station", ">= 0"),
    (DEFAULT, "gimbal_limit_deg = 6.0", "gimbal_limit_deg = 95.0", "actuator.gimbal_limit_deg", "< 90"),
    (DEFAULT, "rate_limit_deg_s = 20.0", "rate_limit_deg_s = 0", "actuator.rate_limit_deg_s", "> 0"),
    (DEFAULT, "natural_frequency = 30.0", "", "actuator.natural_frequency", "required"),
    (DEFAULT, "S_ref = 7.07", "S_ref = inf", "aero.S_ref", "finite"),
    (DEFAULT, "[0.0,  0.6,  0.9,  1.0", "[0.0,  0.9,  0.9,  1.0", "aero.mach[2]", "strictly increasing"),
    (DEFAULT, "[0.28, 0.27, ", "[0.28, ", "aero.C_A", "10 entries"),
    (DEFAULT, "[26.5, 26.4,", "[nan, 26.4,", "aero.x_cp[0]", "finite"),
    (DEFAULT, "[2.3,  2.35,", "[2.3,  -2.35,", "aero.C_N_alpha[1]", ">= 0"),
    (DEFAULT, "sample_period = 0.01", "sample_period = 0.0", "sensors.sample_period", "> 0"),
    (DEFAULT, "[sensors]", "[sensorz]", "sensorz", "unknown key"),
    (DEFAULT, "time      = [30.0", "time      = [10.0", "pitch_program.time[0]", "> 12"),
    (DEFAULT, "[75.0, 55.5,", "[100.0, 55.5,", "pitch_program.pitch_deg[0]", "<= 90"),
    (DEFAULT, "[0.0, 2000.0, 8000.0", "[0.0, 9000.0, 8000.0", "wind.altitude[2]", "strictly increasing"),
    (DEFAULT + GUST, "x", "x", "wind.gust.length", "> 0"),
    (DEFAULT, 'description = "generic two-tank first stage, 120 t class, LOX/RP-1"', "description = 3", "description",
     "a string"),
    (TEXTBOOK, "time = [0.0, 100.0]", "time = [0.0, 0.0]", "lumped.time[1]", "strictly increasing"),
    (TEXTBOOK, "time = [0.0, 100.0]", "time = [0.0]", "lumped.time", "at least 2"),
    (TEXTBOOK, "m    = [15000.0, 15000.0]", "m    = [15000.0]", "lumped.m", "2 entries"),
    (TEXTBOOK, "[-6.0, -6.0]", "[-6.0, 6.0]", "lumped.x_g[1]", "< 0"),
    (TEXTBOOK, "[0.005, 0.005]", "[0.005, 1.0]", "lumped.modes[0].zeta[1]", "< 1"),
    (TEXTBOOK, "omega = [2.0, 2.0]", "omega = [-2.0, 2.0]", "lumped.modes[0].omega[0]", "> 0"),
    (TEXTBOOK, "x_g  = [-6.0", "x_cp = [0.0, 0.0]\nx_g  = [-6.0", "lumped.x_cp", "unknown key"),
    (TEXTBOOK, "T    = [9.0e5, 9.0e5]", "T    = [1.0e5, 9.0e5]", "lumped.T[0]", "lift-off weight"),
    (TEXTBOOK, "I_yy = [9.0e5, 9.0e5]", "I_yy = 9.0e5", "lumped.I_yy", "non-empty array"),
    (TEXTBOOK, "[[lumped.modes]]", "[lumped.modes]", "lumped.modes", "non-empty array of tables"),
]


@pytest.mark.parametrize("base, old, new, field, rule", MALFORMED, ids=[case[3] for case in MALFORMED])
def test_malformed_file_names_the_field(base, old, new, field, rule):
    assert old in base
    with pytest.raises(InputError) as error:
        loads(base.replace(old, new, 1), SOURCE)
    message = str(error.value)
    assert error.value.field == field
    assert rule in error.value.rule
    assert message.startswith(f"{SOURCE}: {field} = ") and "\n" not in message


def test_at_least_thirty_malformed_cases():
    assert len({case[3] for case in MALFORMED}) >= 30


def test_invalid_utf8_is_a_vehicle_error():
    with pytest.raises(InputError) as error:
        loads(DEFAULT.encode() + b"\xff\xfe", SOURCE)
    assert error.value.field == "file"


def _survives(text):
    try:
        result = loads(text, SOURCE)
    except InputError as error:
        assert "\n" not in str(error)
    else:
        assert isinstance(result, Vehicle)


TOML_VALUES = st.one_of(
    st.integers(min_value=-(10**30), max_value=10**30).map(str),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),  # nan, inf, -inf are TOML
    st.text(max_size=8).map(lambda s: '"' + s.replace("\\", "").replace('"', "") + '"'),
    st.booleans().map(lambda b: "true" if b else "false"),
    st.lists(st.floats(-1e3, 1e3), max_size=12).map(lambda xs: "[" + ", ".join(map(repr, xs)) + "]"),
    st.just("{ a = 1 }"),
    st.just("1979-05-27"),
    st.just("[[1, 2], [3]]"),
)
LINES = [DEFAULT.splitlines(), TEXTBOOK.splitlines()]
FUZZ = settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@FUZZ
@given(st.text(max_size=200))
def test_fuzz_random_text(text):
    _survives(text)


@FUZZ
@given(st.sampled_from([0, 1]), st.data())
def test_fuzz_one_value_replaced(which, data):
    lines = list(LINES[which])
    assignments = [i for i, line in enumerate(lines) if "=" in line and not line.startswith("#")]
    i = data.draw(st.sampled_from(assignments))
    value = data.draw(TOML_VALUES)
    lines[i] = lines[i].split("=", 1)[0] + "= " + value
    _survives("\n".join(lines))


@FUZZ
@given(st.sampled_from([0, 1]), st.sets(st.integers(0, 80), max_size=4))
def test_fuzz_lines_dropped(which, dropped):
    _survives("\n".join(line for i, line in enumerate(LINES[which]) if i not in dropped))
