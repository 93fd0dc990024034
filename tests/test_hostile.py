"""A sweep of hostile inputs: every field of the shipped vehicle, scenario and campaign files, the command line and
the Python front door, each given values no rule allows.

The cases are generated: for every number of a file, values of the wrong type (text, a boolean, an array, a table)
and values no physical rule can allow (NaN, infinities, 1e300, -1e300, an integer of 400 digits): each field gets
text, NaN and 1e300 and one of the other kinds in turn (so every kind meets dozens of fields); every array is emptied
or replaced and its last element made hostile; every table gets an unknown key, loses each required key and is
given as a number; every string is given as a number. Each case runs the command line in this
process (``slosh.cli.main``) and must end in exit status 2 with one line on stderr, ``FILE: FIELD = VALUE: RULE``,
naming the field, nothing on stdout, nothing written, before any flight (so each costs milliseconds). The few cases
that need a real process (exit codes, signals) are at the end, beside the accepted edge values that must fly.
"""

import contextlib
import io
import json
import math
import os
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import numpy as np
import pytest
from conftest import default_sigint

from slosh.cli import main
from slosh.errors import InputError
from slosh.sim.scenario import SCENARIO_DIR
from slosh.vehicle.definition import VEHICLE_DIR

BIG = 10**400
#: Values no number field of any file accepts: wrong types, non-finite, beyond every physical bound.
NUMBER = {"text": "x", "nan": math.nan, "1e300": 1e300, "bool": True, "array": [1.0], "table": {"a": 1.0},
          "inf": math.inf, "-inf": -math.inf, "-1e300": -1e300, "400 digits": BIG}
#: The same for integer fields.
INTEGER = {"text": "x", "float": 1.5, "2**63": 2**63, "bool": True, "array": [1], "negative": -1, "400 digits": BIG}
#: For whole arrays.
ARRAY = {"empty": [], "text": "x", "number": 1.0, "texts": ["a"], "nested": [[1.0]]}


# --- a TOML writer for the edited files (the standard library only reads TOML) -------------------------------------

def _scalar(value):
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, float):
        return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf") if math.isinf(value) else repr(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, list):
        return "[" + ", ".join(_scalar(v) for v in value) + "]"
    return "{ " + ", ".join(f"{json.dumps(k)} = {_scalar(v)}" for k, v in value.items()) + " }"


def dumps(data, prefix=""):
    """``data`` as TOML: a table's plain values first, then its tables, then its arrays of tables."""
    lines, tables = [], []
    for key, value in data.items():
        if isinstance(value, dict) or (isinstance(value, list) and value and all(isinstance(v, dict) for v in value)):
            tables.append((key, value))
        else:
            lines.append(f"{json.dumps(key)} = {_scalar(value)}")
    for key, value in tables:
        name = f"{prefix}{json.dumps(key)}"
        for item in value if isinstance(value, list) else [value]:
            lines += ["", f"[[{name}]]" if isinstance(value, list) else f"[{name}]", dumps(item, name + ".")]
    return "\n".join(lines)


def _load(path):
    return tomllib.loads(Path(str(path)).read_text())


DEFAULT = _load(VEHICLE_DIR / "default.toml")
TEXTBOOK = _load(VEHICLE_DIR / "textbook.toml")
SCENARIO = _load(SCENARIO_DIR / "default.toml")
CAMPAIGN = _load(SCENARIO_DIR / "montecarlo_small.toml")


def _edit(data, path, value):
    """A deep copy of ``data`` with ``path`` set to ``value`` (``DELETE`` removes it)."""
    out = json.loads(json.dumps(data))  # the shipped files hold no NaN
    node = out
    for key in path[:-1]:
        node = node[key]
    if value is DELETE:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return out


DELETE = object()


def _field(path):
    """The field name a message gives for ``path``: ``tanks[0].radius``, ``aero.C_A[2]``."""
    out = ""
    for key in path:
        out += f"[{key}]" if isinstance(key, int) else (f".{key}" if out else key)
    return out


def _numbers(data, path=()):
    """Every number of a parsed file, and every array of numbers, as paths."""
    scalars, arrays = [], []
    for key, value in (data.items() if isinstance(data, dict) else enumerate(data)):
        here = (*path, key)
        if isinstance(value, bool) or isinstance(value, str):
            continue
        if isinstance(value, (int, float)):
            scalars.append(here)
        elif isinstance(value, list) and value and all(isinstance(v, (int, float)) for v in value):
            arrays.append(here)
        elif isinstance(value, (dict, list)):
            s, a = _numbers(value, here)
            scalars += s
            arrays += a
    return scalars, arrays


def _strings(data, path=()):
    """Every string of a parsed file, as paths."""
    out = []
    for key, value in (data.items() if isinstance(data, dict) else enumerate(data)):
        if isinstance(value, str):
            out.append((*path, key))
        elif isinstance(value, (dict, list)):
            out += _strings(value, (*path, key))
    return out


def _tables(data, path=()):
    """Every table of a parsed file (arrays of tables by item), as paths."""
    out = []
    for key, value in data.items():
        if isinstance(value, dict):
            out.append((*path, key))
            out += _tables(value, (*path, key))
        elif isinstance(value, list) and value and all(isinstance(v, dict) for v in value):
            for i, item in enumerate(value):
                out.append((*path, key, i))
                out += _tables(item, (*path, key, i))
    return out


def _get(data, path):
    for key in path:
        data = data[key]
    return data


INTEGER_FIELDS = {("tanks", 0, "modes"), ("simulation", "seed"), ("montecarlo", "chunk"), ("montecarlo", "seed"),
                  ("autopilot", "delay_steps")}


def _cases(name, data, command, skip=()):
    """(id, file text, argv builder, field the message must name) for every hostile edit of ``data``."""
    scalars, arrays = _numbers(data)
    out = []
    for n, path in enumerate(p for p in scalars if p[0] not in skip):
        values = INTEGER if path in INTEGER_FIELDS or (path[0] == "dispersions" and "noise_seed" in path) else NUMBER
        for tag in _pick(values, n, 3):
            out.append((f"{name}:{_field(path)}={tag}", _edit(data, path, values[tag]), command, _field(path)))
    for n, path in enumerate(p for p in arrays if p[0] not in skip):
        for tag in _pick(ARRAY, n, 2):
            out.append((f"{name}:{_field(path)}={tag}", _edit(data, path, ARRAY[tag]), command, _field(path)))
        element = (*path, len(_get(data, path)) - 1)
        for tag in _pick(NUMBER, n, 2):
            out.append((f"{name}:{_field(element)}={tag}", _edit(data, element, NUMBER[tag]), command,
                        _field(element)))
    for path in _strings(data):
        if path[0] not in skip:
            out.append((f"{name}:{_field(path)}=number", _edit(data, path, 1.0), command, _field(path)))
    for path in [()] + _tables(data):
        if path and path[0] in skip:
            continue
        table = _get(data, path)
        bogus = (*path, "bogus")
        out.append((f"{name}:{_field(bogus)}", _edit(data, bogus, 1.0), command, _field(bogus)))
        if path and not (path[0] == "dispersions" and len(path) == 2):
            out.append((f"{name}:{_field(path)}=number", _edit(data, path, 1.0), command, _field(path)))
        required = [key for key in table if not _optional(path, key)]
        for key in required:
            out.append((f"{name}:{_field((*path, key))}=missing", _edit(data, (*path, key), DELETE), command,
                        _field((*path, key))))
    return out


def _pick(values, n, first):
    """The first ``first`` kinds of ``values`` for every field, and one of the others in turn (field ``n``): every
    kind is tried on many fields, each field on ``first + 1`` kinds."""
    tags = list(values)
    return tags[:first] + [tags[first + n % (len(tags) - first)]]


def _optional(path, key):
    """Keys whose absence is valid (defaults): these are not 'missing' cases."""
    return (key in ("description", "pitch_program", "wind", "gust", "modes", "simulation", "autopilot", "notch",
                    "dispersions", "montecarlo", "mean", "bounds", "bending", "point_masses", "truth")
            or (path and path[0] in ("simulation", "autopilot", "notch", "montecarlo", "dispersions", "truth")))


def vehicle_show(d, text):
    (d / "v.toml").write_text(text)
    return ["vehicle", "show", "v.toml"], "v.toml"


def sim(d, text):
    (d / "s.toml").write_text(text)
    return ["sim", "--scenario", "s.toml", "--out", "out"], "s.toml"


def montecarlo(d, text):
    (d / "mc.toml").write_text(text)
    return ["montecarlo", "--scenario", "mc.toml", "--runs", "4", "--workers", "1", "--out", "out"], "mc.toml"


SCENARIO_FULL = SCENARIO | {"simulation": SCENARIO["simulation"] | {"t_end": 100.0},
                            "autopilot": {"gyro_omega": 157.0, "gyro_zeta": 0.7, "bending_omega": 10.0,
                                          "bending_zeta": 0.6, "delay_steps": 1, "omega_c": 1.5, "zeta_c": 0.7,
                                          "integral_fraction": 0.2, "gm_min_db": 6.0, "pm_min_deg": 30.0},
                            "notch": {"rho": 0.98, "lam": 0.995, "f_min": 0.4, "f_max": 1.5, "offset": 0.7,
                                      "f_init": 0.7, "fixed": 0.7},
                            "truth": {"slosh_frequency": 1.2, "slosh_mass": 0.9, "slosh_damping": 2.0, "x_s": 0.1,
                                      "slosh_frequency2": 0.9}}

CASES = (_cases("default", DEFAULT, vehicle_show) + _cases("textbook", TEXTBOOK, vehicle_show)
         + _cases("scenario", SCENARIO_FULL, sim) + _cases("campaign", CAMPAIGN, montecarlo,
                                                            skip=("wind", "pitch_program", "autopilot")))


def _tree(folder):
    return sorted((str(p.relative_to(folder)), p.read_bytes() if p.is_file() else None) for p in folder.rglob("*"))


def _run(argv):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            status = main(argv)
        except SystemExit as exit_:
            status = exit_.code
    return status, out.getvalue(), err.getvalue()


@pytest.fixture
def folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    return tmp_path


def _one_line_refusal(status, out, err, label, field):
    assert status == 2, err
    assert out == "", out
    assert err.count("\n") == 1 and err.endswith("\n") and "Traceback" not in err, err
    assert err.startswith(f"{label}: {field}") or err.startswith(f"{label}: {field.split('[')[0]}"), err


@pytest.mark.parametrize("case, data, command, field", CASES, ids=[c[0] for c in CASES])
def test_a_hostile_file_is_one_line_before_any_work(folder, no_flight, case, data, command, field):
    argv, label = command(folder, dumps(data) + "\n")
    before = _tree(folder)
    status, out, err = _run(argv)
    _one_line_refusal(status, out, err, label, field)
    assert _tree(folder) == before


def test_the_writer_writes_the_shipped_files_unchanged(folder):
    for data in (DEFAULT, TEXTBOOK, SCENARIO_FULL, CAMPAIGN):
        assert tomllib.loads(dumps(data)) == data
    from slosh.campaign.dispersion import loads_campaign
    from slosh.sim.scenario import loads_scenario
    from slosh.vehicle.definition import loads

    assert loads(dumps(DEFAULT), "v.toml", "default").tanks == loads(Path(str(VEHICLE_DIR / "default.toml")).read_text(),
                                                                    "v.toml", "default").tanks
    loads_scenario(dumps(SCENARIO_FULL), "s.toml", "s")  # every field set, every one valid
    loads_campaign(dumps(CAMPAIGN), "mc.toml", "mc")


# --- the command line --------------------------------------------------------------------------------------------

LONG = "x" * 300
ARGS = [
    (["vehicle", "show", "textbook", "--plot", ""], "command line: --plot = ''"),
    (["vehicle", "show", "textbook", "--plot", LONG + ".png"], "command line: --plot = "),
    (["vehicle", "show", "textbook", "--plot", "no/such/folder/p.png"], "command line: --plot = "),
    (["vehicle", "show", ""], ": file = "),
    (["vehicle", "show", "nothing"], "vehicles/nothing.toml: file = "),
    (["vehicle", "show", "/"], "/: file = "),
    (["vehicle", "list"], "command line: argument action"),
    (["vehicle"], "command line: the following arguments are required"),
    ([], "command line: the following arguments are required"),
    (["fly"], "command line: argument command"),
    (["linearize"], "command line: the following arguments are required: --t"),
    (["linearize", "--t", "abc"], "command line: argument --t: invalid float value"),
    (["linearize", "--t", "nan"], "command line: --t = nan"),
    (["linearize", "--t", "inf"], "command line: --t = inf"),
    (["linearize", "--t=-inf"], "command line: --t = -inf"),
    (["linearize", "--t", "1e400"], "command line: --t = inf"),
    (["linearize", "--t", "-1", "--vehicle", "textbook"], "linearize: t = -1.0"),
    (["linearize", "--t", "1e300", "--vehicle", "textbook"], "linearize: t = 1e+300"),
    (["linearize", "--t", "10", "--vehicle", "textbook", "--plot", ""], "command line: --plot = ''"),
    (["linearize", "--t", "10", "--bogus"], "command line: unrecognized arguments: --bogus"),
    (["sim", "--out", ""], "command line: --out = ''"),
    (["sim", "--out", LONG], "command line: --out = "),
    (["sim", "--out", "a/" + LONG + "/b"], "command line: --out = "),
    (["sim", "--out", "/"], "command line: --out = '/'"),
    (["sim", "--out", "/proc/x"], "command line: --out = '/proc/x'"),
    (["sim", "--backend", "gpu"], "command line: argument --backend"),
    (["sim", "--scenario", ""], ": file = "),
    (["sim", "--scenario", "nothing"], "scenarios/nothing.toml: file = "),
    (["sim", "--scenario", "textbook", "--mc-run", "x"], "command line: argument --mc-run"),
    (["sim", "--scenario", "montecarlo_small", "--mc-run", "-1"], "command line: --mc-run = -1"),
    (["sim", "--scenario", "montecarlo_small", "--mc-run", "1000000"], "command line: --mc-run = 1000000"),
    (["sim", "--scenario", "montecarlo_small", "--mc-run", "1", "--mc-seed", "-5"], "command line: --mc-seed = -5"),
    (["sim", "--scenario", "montecarlo_small", "--mc-run", "1", "--mc-seed", str(2**64)], "command line: --mc-seed"),
]
for option, bad in (("--runs", ["0", "-1", "1000001", "1.5", "x", str(BIG)]), ("--workers", ["0", "257", "x", "-3"]),
                    ("--seed", ["-1", str(2**63), "x", "0.5"]),
                    ("--scheduler", ["not an address", "tcp://host", "tcp://:1", "tcp://a:0", "tcp://a:70000",
                                     "http://a:1", "inproc://x", "", "tcp://a b:1"]),
                    ("--out", ["", LONG, "/", "/proc/x/y"])):
    for value in bad:
        argv = ["montecarlo", "--scenario", "montecarlo_small", "--runs", "4", option, value]
        if option == "--runs":
            argv = ["montecarlo", "--scenario", "montecarlo_small", "--runs", value]
        expected = "command line: argument " + option if value in ("x", "1.5", "0.5") else f"command line: {option} = "
        ARGS.append((argv, expected))
ARGS += [
    (["montecarlo"], "command line: the following arguments are required"),
    (["montecarlo", "--scenario", "montecarlo_small"], "command line: the following arguments are required: --runs"),
    (["montecarlo", "--scenario", "montecarlo_small", "--runs", "4", "--resume", "--out", "nothing-here"], None),
]


@pytest.mark.parametrize("argv, start", ARGS, ids=[" ".join(a)[:80] for a, _ in ARGS])
def test_a_hostile_command_line_is_one_line_before_any_work(folder, no_flight, argv, start):
    if start is None:  # --resume of a folder that does not exist: a campaign to start, refused here by --runs 0
        argv = [*argv[:4], "0", *argv[5:]]
        start = "command line: --runs = 0"
    status, out, err = _run(argv)
    assert status == 2 and out == "", err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert err.startswith(start), err
    assert list(folder.iterdir()) == []


# --- the Python front door ----------------------------------------------------------------------------------------

def _api_cases(schedule):
    from slosh import Plant, linearize, pitch_tf, simulate, trim

    def shared(name):
        return schedule

    plant = Plant(1)
    x, u, p = np.zeros(len(plant.state_names)), np.zeros(2), np.ones(len(plant.param_names))
    pitch = {n: 1.0 for n in plant.pitch_param_names}
    cases = []
    for tag, t in {"complex": 60 + 0j, "text": "60", "nan": math.nan, "inf": math.inf, "list of text": ["a"],
                   "2-D": [[1.0]], "bool": True, "none": None, "outside": 1e6, "negative": -1.0, "empty": [],
                   "dict": {"t": 1}}.items():
        cases.append((f"linearize t {tag}", lambda t=t: linearize(shared("textbook"), t), "linearize: t"))
        cases.append((f"Schedule.params t {tag}", lambda t=t: shared("textbook").params(t), "Schedule.params: t"))
        if tag not in ("2-D", "list of text", "empty"):
            cases.append((f"trim t {tag}", lambda t=t: trim(shared("textbook"), t), "trim: t"))
    for tag, value in {"nan": math.nan, "inf": math.inf, "text": "1", "complex": 1j, "none": None}.items():
        cases.append((f"pitch_tf param {tag}", lambda v=value: pitch_tf(pitch | {"m": v}, 100.0), "pitch_tf: params['m']"))
        cases.append((f"pitch_tf u0 {tag}", lambda v=value: pitch_tf(pitch, v), "pitch_tf: u0"))
    cases += [
        ("pitch_tf not a mapping", lambda: pitch_tf([1.0, 2.0], 100.0), "pitch_tf: params"),
        ("pitch_tf unknown name", lambda: pitch_tf(pitch | {"mass": 1.0}, 100.0), "pitch_tf: params"),
        ("pitch_tf unknown keyword", lambda: pitch_tf(pitch, 100.0, mode=1), "pitch_tf: mode"),
        ("pitch_tf modes 0", lambda: pitch_tf(pitch, 100.0, modes=0), "Plant: modes"),
        ("linearize unknown keyword", lambda: linearize("textbook", t=10.0, bogus=1), "linearize: bogus"),
        ("linearize missing t", lambda: linearize("textbook"), "linearize: t = <missing>"),
        ("linearize too many", lambda: linearize("textbook", 1.0, 2.0), "linearize: arguments"),
        ("linearize vehicle number", lambda: linearize(5.5, 10.0), "linearize: vehicle"),
        ("linearize vehicle none", lambda: linearize(None, 10.0), "linearize: vehicle"),
        ("trim unknown keyword", lambda: trim("textbook", 10.0, tol=1), "trim: tol"),
        ("trim vehicle list", lambda: trim([1], 10.0), "trim: vehicle"),
        ("simulate a name", lambda: simulate("default"), "simulate: scenario = 'default'"),
        ("simulate none", lambda: simulate(None), "simulate: scenario"),
        ("simulate unknown keyword", lambda: simulate(None, speed=2), "simulate: speed"),
        ("simulate backend", lambda: simulate(_scenario(), backend="gpu"), "simulate: backend"),
        ("simulate progress", lambda: simulate(_scenario(), progress=3), "simulate: progress"),
        ("Schedule.params keyword", lambda: shared("textbook").params(time=1.0), "Schedule.params: time"),
        ("Schedule.params missing", lambda: shared("textbook").params(), "Schedule.params: t = <missing>"),
        ("Plant.rhs keyword", lambda: plant.rhs(x, u, p, bogus=1), "Plant.rhs: bogus"),
        ("Plant.rhs missing", lambda: plant.rhs(x, u), "Plant.rhs: p = <missing>"),
        ("Plant.rhs text", lambda: plant.rhs("x", u, p), "Plant.rhs: x"),
        ("Plant.rhs complex", lambda: plant.rhs(x + 0j, u, p), "Plant.rhs: x"),
        ("Plant.rhs none", lambda: plant.rhs(x, None, p), "Plant.rhs: u"),
        ("Plant.mass_matrix keyword", lambda: plant.mass_matrix(x, p, q=1), "Plant.mass_matrix: q"),
        ("Plant.forcing missing", lambda: plant.forcing(x), "Plant.forcing: u = <missing>"),
    ]
    return cases


def _scenario():
    from slosh.sim.scenario import load_scenario

    return load_scenario("textbook")


def test_the_python_front_door_raises_one_error_type(textbook_schedule):
    failures = []
    cases = _api_cases(textbook_schedule)
    assert len(cases) >= 60
    for name, call, start in cases:
        try:
            call()
        except InputError as error:
            text = str(error)
            if "\n" in text or not text.startswith(start):
                failures.append(f"{name}: {text!r}")
        except Exception as error:  # noqa: BLE001 - the point: nothing but InputError
            failures.append(f"{name}: {type(error).__name__}: {error}")
        else:
            failures.append(f"{name}: accepted")
    assert not failures, "\n".join(failures)


def test_the_front_door_still_answers_valid_calls(textbook_schedule):
    from slosh import linearize

    schedule = textbook_schedule
    np.testing.assert_array_equal(schedule.params(np.float32(10.0)), schedule.params(10))
    assert schedule.params([0.0, 100.0]).shape == (len(schedule.param_names), 2)
    assert linearize(schedule, np.int64(10)).t == 10.0


# --- real processes: exit codes and signals -------------------------------------------------------------------------

def _python(*args, **kwargs):
    return subprocess.run([sys.executable, "-m", "slosh", *args], capture_output=True, text=True, timeout=120,
                          **kwargs)


def test_a_fresh_process_exits_2_with_one_line(tmp_path):
    (tmp_path / "v.toml").write_text(dumps(_edit(DEFAULT, ("sensors", "gyro_noise_density"), 1e300)))
    run = _python("vehicle", "show", str(tmp_path / "v.toml"))
    assert (run.returncode, run.stdout) == (2, "")
    assert run.stderr == f"{tmp_path / 'v.toml'}: sensors.gyro_noise_density = 1e+300: must be <= 0.01\n"
    run = _python("montecarlo", "--scenario", "montecarlo_small", "--runs", "4", "--scheduler", "not an address",
                  "--out", str(tmp_path / "out"))
    assert (run.returncode, run.stdout) == (2, "") and run.stderr.startswith("command line: --scheduler = ")
    assert not (tmp_path / "out").exists()


def test_ctrl_c_is_one_line_exit_130_and_leaves_nothing(tmp_path):
    (tmp_path / "s.toml").write_text('vehicle = "textbook"\n[simulation]\nt_end = 99.0\n')
    # the NumPy path flies the seven cases of 99 s for minutes: a signal after the start-up lands in the work
    proc = subprocess.Popen([sys.executable, "-m", "slosh", "sim", "--scenario", "s.toml", "--out", "out",
                             "--backend", "numpy"], cwd=tmp_path, stderr=subprocess.PIPE, stdout=subprocess.PIPE,
                            text=True, start_new_session=True, preexec_fn=default_sigint)
    try:
        time.sleep(8.0)
        assert proc.poll() is None, "the process ended before the signal"
        os.killpg(proc.pid, signal.SIGINT)  # as Ctrl-C does: the whole foreground group
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130 and out == ""
    assert "Traceback" not in err and "KeyboardInterrupt" not in err, err
    assert err.splitlines()[-1] == "python -m slosh sim: interrupted; nothing was written"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.toml"]


# --- accepted edge values fly ---------------------------------------------------------------------------------------

@pytest.mark.parametrize("t_end", [0.11, 3.0])
def test_any_span_the_bounds_accept_flies(folder, t_end):
    """The shortest flight the bounds allow (10 steps and one) and one shorter than a 4 s window; strict JSON."""
    from slosh.sim.scenario import loads_scenario
    from slosh.sim.simulation import simulate, write

    scenario = loads_scenario(f'vehicle = "textbook"\n[simulation]\nt_end = {t_end}\n', "s.toml", "s")
    data = write(simulate(scenario), folder / "out", figures=False)
    assert data["span_s"] == [0.0, pytest.approx(t_end - 0.01)]  # the last step starts one step before t_end

    def refuse(constant):
        raise ValueError(f"not strict JSON: {constant}")

    strict = json.loads((folder / "out" / "summary.json").read_text(), parse_constant=refuse)
    assert strict["frequency_error_pct_median"] is None or math.isfinite(strict["frequency_error_pct_median"])
    assert strict["estimate"]["adaptive"]["within_10pct_after_20s"] is None  # shorter than 20 s


def test_json_output_is_strict(folder):
    def refuse(constant):
        raise ValueError(f"not strict JSON: {constant}")

    status, out, err = _run(["linearize", "--vehicle", "textbook", "--t", "10", "--json"])
    assert status == 0, err
    json.loads(out, parse_constant=refuse)
    from slosh.output import json_text

    text = json_text({"a": math.nan, "b": [np.float64(math.inf), np.float32(1.5)], "c": (np.int64(2), None)})
    assert json.loads(text, parse_constant=refuse) == {"a": None, "b": [None, 1.5], "c": [2, None]}


def test_the_sweep_is_broad():
    assert len(CASES) + len(ARGS) >= 400
    fields = {c[3].split("[")[0] for c in CASES}
    assert {"sensors.gyro_noise_density", "simulation.nav_noise_deg", "wind.gust.amplitude", "wind.wind_x",
            "dispersions.thrust.sigma", "montecarlo.max_slosh_m", "notch.rho", "truth.slosh_frequency",
            "lumped.modes"} <= fields
