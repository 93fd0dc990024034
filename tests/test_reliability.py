"""Hostile paths and inputs: every refusal is exit 2, one line, no traceback, nothing touched, before the work.

Each row of :data:`REFUSED` builds its files in a fresh folder, runs the command
line in this process (``slosh.cli.main``) with that folder as the working
directory, and checks that

- the exit status is 2, stdout is empty and stderr is one line without a
  traceback, naming the expected field and rule;
- every file of the folder is unchanged (SHA-256 of the whole tree, before and
  after) and nothing was added;
- the refusal came before the work: the nominal trajectory is never flown
  (the ``no_flight`` fixture makes flying it fail the test), but for the
  campaign refusals that need the nominal flight (:data:`AFTER_THE_TRAJECTORY`).

Processes are spawned only where a real one matters: a FIFO as a vehicle file
and a write killed with ``SIGKILL``. The rest (write rule, Python API, the
compiled cache, what is accepted) are tests of their own below.
"""

import contextlib
import hashlib
import io
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from slosh.cli import main
from slosh.errors import InputError
from slosh.output import RESULTS, safe_name
from slosh.sim.scenario import SCENARIO_DIR
from slosh.vehicle.definition import MAX_FILE_BYTES, VEHICLE_DIR, load, loads

DEFAULT = (VEHICLE_DIR / "default.toml").read_text()
TEXTBOOK = (VEHICLE_DIR / "textbook.toml").read_text()
SMALL = (SCENARIO_DIR / "montecarlo_small.toml").read_text()
SCENARIO = (SCENARIO_DIR / "default.toml").read_text()


def _edit(text, old, new):
    assert old in text, old
    return text.replace(old, new, 1)


def _tree(folder):
    """Path -> SHA-256 of every file and folder under ``folder`` (symlinks by target)."""
    out = {}
    for path in sorted(Path(folder).rglob("*")):
        key = str(path.relative_to(folder))
        if path.is_symlink():
            out[key] = "-> " + os.readlink(path)
        elif path.is_dir():
            out[key] = "dir"
        elif path.is_file():
            out[key] = hashlib.sha256(path.read_bytes()).hexdigest()
        else:
            out[key] = "special"
    return out


def _run(argv):
    out, err = io.StringIO(), io.StringIO()
    start = time.perf_counter()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            status = main(argv)
        except SystemExit as exit_:
            status = exit_.code
    return status, out.getvalue(), err.getvalue(), time.perf_counter() - start


# --- builders: each writes its files into the folder and returns argv ---------------------------------------------

def vehicle(text, name="v.toml"):
    def build(d):
        (d / name).write_text(text)
        return ["vehicle", "show", name]
    return build


def vehicle_bytes(data):
    def build(d):
        (d / "v.toml").write_bytes(data)
        return ["vehicle", "show", "v.toml"]
    return build


def vehicle_link(target):
    def build(d):
        (d / "v.toml").symlink_to(target)
        return ["vehicle", "show", "v.toml"]
    return build


def scenario(text, vehicle_text=None, extra=(), name="s.toml"):
    """A scenario file (and its vehicle file, if given), run by ``sim``."""
    def build(d):
        body = text
        if vehicle_text is not None:
            (d / "veh.toml").write_text(vehicle_text)
            body = _edit(body, 'vehicle = "default"', f'vehicle = "{d / "veh.toml"}"')
        (d / name).write_text(body)
        return ["sim", "--scenario", name, *extra]
    return build


def sim_out(prepare, out):
    """``sim`` of the shipped default scenario into ``out``, after ``prepare(d)``."""
    def build(d):
        prepare(d)
        return ["sim", "--scenario", "default", "--out", out]
    return build


def nothing(d):
    pass


def sim_file(prepare):
    def build(d):
        prepare(d)
        return ["sim", "--scenario", "s.toml"]
    return build


def vehicle_to_dev_zero(d):
    (d / "veh.toml").symlink_to("/dev/zero")
    (d / "s.toml").write_text(_edit(SCENARIO, 'vehicle = "default"', f'vehicle = "{d / "veh.toml"}"'))


def thesis(d):
    (d / "v").mkdir()
    (d / "v" / "sub").mkdir()
    (d / "v" / "sub" / "notes.txt").write_text("mine")
    (d / "v" / "thesis.tex").write_text("\\documentclass{article}")


def a_file(d):
    (d / "existing").write_text("precious")


def stem_scenario(file_name, folder_name):
    """A scenario file whose stem is dots; ``results/<folder_name>`` holds the user's files."""
    def build(d):
        thesis(d)
        (d / "results").mkdir()
        (d / "v").rename(d / "results" / folder_name)
        (d / file_name).write_text(SCENARIO)
        return ["sim", "--scenario", file_name]
    return build


def sim_results(d):
    (d / "mc").mkdir()
    (d / "mc" / RESULTS.name).write_text(RESULTS.text)
    (d / "mc" / "summary.json").write_text("{}")


def mc_out(out, prepare):
    def build(d):
        prepare(d)
        (d / "mc.toml").write_text(SMALL)
        return ["montecarlo", "--scenario", "mc.toml", "--runs", "2", "--out", out]
    return build


def link_to(target, name):
    def build(d):
        (d / name).symlink_to(target)
    return build


def campaign(argv_extra, prepare=nothing, text=SMALL):
    def build(d):
        (d / "mc.toml").write_text(text)
        prepare(d)
        return ["montecarlo", "--scenario", "mc.toml", "--runs", "4", "--workers", "1", "--out", "mc", *argv_extra]
    return build


def _meta(d, seed=None):
    """A campaign folder as execute begins it (marker, manifest, campaign.json), for campaign ``mc.toml``."""
    from slosh.campaign.dispersion import load_campaign
    from slosh.campaign.folder import begin
    from slosh.campaign.montecarlo import campaign_digest

    c = load_campaign(d / "mc.toml")
    seed = c.seed if seed is None else seed
    begin(d / "mc", c, seed, campaign_digest(c, seed))
    return c


def _rows(c, runs, chunk, change):
    from slosh.campaign.batch import METRICS

    rows = []
    for i in runs:
        row = {"run": i, "seed": c.seed, "chunk": chunk, **{d.name: 1.0 for d in c.dispersions},
               **dict.fromkeys(METRICS, 0.5), "failed": False, "passed": True, "error": None}
        rows.append(row | change)
    return rows


def chunks(*specs, seed=None):
    """A campaign folder with chunk files this campaign wrote: ``(runs, chunk, row changes)``."""
    def prepare(d):
        from slosh.campaign.folder import write_chunk
        from slosh.campaign.montecarlo import campaign_digest

        c = _meta(d, seed)
        for runs, chunk, change in specs:
            write_chunk(d / "mc", chunk, _rows(c, runs, chunk, change), campaign_digest(c, c.seed))
    return prepare


def _chunk_name(d, chunk):
    from slosh.campaign.dispersion import load_campaign
    from slosh.campaign.montecarlo import campaign_digest

    c = load_campaign(d / "mc.toml")
    return f"chunk-{chunk:05d}-{campaign_digest(c, c.seed)[:16]}.parquet"


def own_file(name, data):
    """A campaign folder holding ``name`` written by the campaign's own writer (so in its manifest)."""
    def prepare(d):
        from slosh.campaign.folder import write_file

        _meta(d)
        target = name(d) if callable(name) else name
        write_file(d / "mc", target, lambda tmp: data(tmp) if callable(data) else tmp.write_bytes(data))
    return prepare


def foreign_schema(tmp):
    """A chunk carrying this campaign's digest with other columns."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    from slosh.campaign.dispersion import load_campaign
    from slosh.campaign.montecarlo import campaign_digest

    c = load_campaign(tmp.parent.parent / "mc.toml")
    table = pa.table({"run": [0, 1], "x": [1.0, 2.0]})
    pq.write_table(table.replace_schema_metadata({b"slosh.campaign_digest": campaign_digest(c, c.seed).encode()}), tmp)


def no_digest(tmp):
    """A chunk with this campaign's columns but no campaign digest in its metadata."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    from slosh.campaign.batch import METRICS
    from slosh.campaign.dispersion import load_campaign

    c = load_campaign(tmp.parent.parent / "mc.toml")
    names = ["run", "seed", "chunk", *(d.name for d in c.dispersions), *METRICS, "failed", "passed", "error"]
    pq.write_table(pa.table({n: [0] for n in names}), tmp)


def user_file_in_campaign(d):
    chunks((range(0, 4), 0, {}))(d)
    (d / "mc" / "notes.txt").write_text("my notes")


def chunk_at_our_name(d):
    _meta(d)
    (d / "mc" / _chunk_name(d, 0)).write_bytes(b"a file the campaign did not write")


def edited_record(d):
    _meta(d)
    path = d / "mc" / "campaign.json"
    path.write_text(path.read_text().replace('"chunk": 4', '"chunk": 5'))


def meta_text(text):
    """campaign.json of ``text`` in a folder without the campaign marker: a folder slosh did not make."""
    def prepare(d):
        (d / "mc").mkdir()
        (d / "mc" / "campaign.json").write_text(text)
    return prepare


def plot_over(prepare, target):
    def build(d):
        prepare(d)
        return ["vehicle", "show", "textbook", "--plot", target]
    return build


def derive(out, prepare):
    def build(d):
        prepare(d)
        return ["derive", "--out", out]
    return build


def derive_in(d):
    (d / "gen").mkdir()
    (d / "gen" / "manifest.json").write_text('{"name": "my own project"}')  # a manifest, not the generator's


def linearize(t, vehicle_name="textbook"):
    return lambda d: ["linearize", "--vehicle", vehicle_name, "--t", t]


BIG = "1" + "0" * 400
PHYS = DEFAULT
SC = SCENARIO

# (id, builder, field or text the message names, part of the rule)
REFUSED = [
    # output folders (issue items 1-3): refused before any flight
    ("out-foreign-folder", sim_out(thesis, "v"), "--out = 'v'", "non-empty folder slosh did not make"),
    ("out-dot", sim_out(thesis, "."), "--out = '.'", "non-empty folder"),
    ("out-existing-file", sim_out(a_file, "existing"), "--out = 'existing'", "existing file"),
    ("out-under-a-file", sim_out(a_file, "existing/sub"), "--out", "not a folder"),
    ("out-proc", sim_out(nothing, "/proc/x"), "--out = '/proc/x'", "no folder can be made"),
    ("out-dev-null", sim_out(nothing, "/dev/null"), "--out = '/dev/null'", "existing file"),
    ("out-root", sim_out(nothing, "/"), "--out = '/'", "root"),
    ("out-symlink", sim_out(link_to(".", "link"), "link"), "--out = 'link'", "existing file"),
    ("out-stem-dotdotdot", stem_scenario("...toml", "__"), "'results/__'", "non-empty folder"),
    ("out-stem-dotdot", stem_scenario("..toml", "_"), "'results/_'", "non-empty folder"),
    ("mc-out-file", mc_out("existing", a_file), "--out = 'existing'", "existing file"),
    ("mc-out-under-file", mc_out("existing/x", a_file), "--out", "not a folder"),
    ("mc-out-foreign", mc_out("v", thesis), "--out = 'v'", "non-empty folder"),
    ("mc-out-sim-results", mc_out("mc", sim_results), "--out = 'mc'", "no .slosh-campaign"),
    ("derive-out-foreign", derive("v", thesis), "--out = 'v'", "non-empty folder"),
    ("derive-out-other-manifest", derive("gen", derive_in), "--out = 'gen'", "no .slosh-generated"),
    ("derive-out-file", derive("existing", a_file), "--out = 'existing'", "existing file"),
    # input files (item 5): size cap, never opened unless regular
    ("vehicle-dev-zero", vehicle_link("/dev/zero"), "file = ", "regular file"),
    ("vehicle-folder", lambda d: ["vehicle", "show", str(d)], "file = ", "regular file"),
    ("vehicle-too-big", vehicle("# " + "x" * MAX_FILE_BYTES + "\n" + DEFAULT), "file = ", f"{MAX_FILE_BYTES} bytes"),
    ("vehicle-missing", lambda d: ["vehicle", "show", "nothing.toml"], "file = ", "cannot be read"),
    ("vehicle-not-utf8", vehicle_bytes(DEFAULT.encode("utf-16")), "file = ", "UTF-8"),
    ("vehicle-bom-then-junk", vehicle_bytes(b"\xef\xbb\xbf" + b"form = = 1"), "file = ", "invalid TOML"),
    ("vehicle-nested-arrays", vehicle("a = " + "[" * 100_000 + "]" * 100_000), "file = ", "nested too deeply"),
    ("vehicle-nested-tables", vehicle("a = " + "{b=" * 50_000 + "1" + "}" * 50_000), "file = ", "nested too deeply"),
    ("vehicle-dotted-key", vehicle("a." * 100_000 + "b = 1"), "file = 'line 1'", "more than 64 segments"),
    ("vehicle-dotted-inline", vehicle(DEFAULT + "\nx = { " + "1 ." * 100_000 + "b = 2 }\n"),
     f"file = 'line {DEFAULT.count(chr(10)) + 2}'", "more than 64 segments"),
    ("scenario-dotted-header", scenario("[" + '"s".' * 100_000 + "t]\n" + SC), "file = 'line 1'", "64 segments"),
    ("scenario-dev-zero", sim_file(link_to("/dev/zero", "s.toml")), "file = ", "regular file"),
    ("scenario-vehicle-dev-zero", sim_file(vehicle_to_dev_zero), "veh.toml: file = ", "regular file"),
    ("campaign-too-big", campaign([], text=SMALL + "#" * MAX_FILE_BYTES), "file = ", "bytes"),
    # burn time, span, steps, memory (item 5, 7)
    ("mass-flow-1", vehicle(_edit(PHYS, "mass_flow = 600.0", "mass_flow = 1.0")), "engine.mass_flow = 1.0",
     "burn time of 90000 s"),
    ("mass-flow-1e-9", vehicle(_edit(PHYS, "mass_flow = 600.0", "mass_flow = 1e-9")), "engine.mass_flow", "burn time"),
    ("mass-flow-1e12", vehicle(_edit(PHYS, "mass_flow = 600.0", "mass_flow = 1e12")), "engine.mass_flow", "burn time"),
    ("isp-tiny", vehicle(_edit(PHYS, "mass_flow = 600.0", "isp = 1e-6")), "engine.isp", "burn time"),
    ("isp-huge", vehicle(_edit(PHYS, "mass_flow = 600.0", "isp = 1e9")), "engine.isp", "burn time"),
    ("lumped-span-1e12", vehicle(_edit(TEXTBOOK, "time = [0.0, 100.0]", "time = [0.0, 1e12]")), "lumped.time[1]",
     "must be <= 2000"),
    ("lumped-span-long", vehicle(_edit(TEXTBOOK, "time = [0.0, 100.0]", "time = [0.0, 1500.0]")), "lumped.time",
     "must span"),
    ("lumped-span-tiny", vehicle(_edit(TEXTBOOK, "time = [0.0, 100.0]", "time = [0.0, 1e-6]")), "lumped.time",
     "must span"),
    ("t-end-1e12", scenario(_edit(SC, "dt = 0.01 ", "t_end = 1e12\ndt = 0.01 ")), "simulation.t_end = 1000000000000.0",
     "<= 150"),
    ("t-end-before-start", scenario(_edit(SC, "dt = 0.01 ", "t_end = 0.05\ndt = 0.01 ")), "simulation.t_end", "> 0.1"),
    ("steps", scenario(SC.replace("dt = 0.01 ", "dt = 1e-5 "),
                       _edit(PHYS, "sample_period = 0.01", "sample_period = 1e-5")), "simulation.dt = 1e-05",
     "at most 1000000"),
    # physical consistency (item 7)
    ("thrust-1e308", vehicle(_edit(PHYS, "thrust = 1.8e6", "thrust = 1e308")), "engine.thrust = 1e+308",
     "100 times the lift-off weight"),
    ("thrust-inf", vehicle(_edit(PHYS, "thrust = 1.8e6", "thrust = inf")), "engine.thrust = inf", "finite"),
    ("lumped-thrust-1e308", vehicle(_edit(TEXTBOOK, "T    = [9.0e5, 9.0e5]", "T    = [1e308, 9.0e5]")),
     "lumped.T[0]", "must be <= 1e+10"),
    ("lumped-thrust-to-weight", vehicle(_edit(TEXTBOOK, "T    = [9.0e5, 9.0e5]", "T    = [1e9, 9.0e5]")),
     "lumped.T[0]", "100 times"),
    ("gimbal-forward", vehicle(_edit(PHYS, "gimbal_station = 0.5", "gimbal_station = 44.0")),
     "engine.gimbal_station = 44.0", "aft of the rigid-part CG"),
    ("gimbal-mid", vehicle(_edit(PHYS, "gimbal_station = 0.5", "gimbal_station = 20.0")),
     "engine.gimbal_station = 20.0", "aft of the rigid-part CG"),
    ("s-ref-1e9", vehicle(_edit(PHYS, "S_ref = 7.07", "S_ref = 1e9")), "aero.S_ref = 1000000000.0", "<= 10000"),
    ("kick-1e-6", vehicle(_edit(PHYS, "kick_duration = 4.0", "kick_duration = 1e-6")), "nominal flight = ",
     "pitch program"),
    ("dt-not-sample-period", scenario(SC.replace("dt = 0.01 ", "dt = 0.005 ")), "simulation.dt = 0.005",
     "sensors.sample_period = 0.01"),
    ("sample-period-slow", vehicle(_edit(PHYS, "sample_period = 0.01", "sample_period = 0.1")),
     "sensors.sample_period = 0.1", "<= 0.05"),
    ("radius-1e-300", vehicle(_edit(PHYS, "radius = 1.5         # m", "radius = 1e-300")), "tanks[0].mass = 63000.0",
     "capacity"),
    # huge integers and seeds (items 9, 10)
    ("thrust-400-digits", vehicle(_edit(PHYS, "thrust = 1.8e6", f"thrust = {BIG}")), "engine.thrust", "finite"),
    ("modes-400-digits", vehicle(_edit(PHYS, 'name = "LOX"', f'name = "LOX"\nmodes = {BIG}')), "tanks[0].modes = ",
     "<= 100"),
    ("seed-2**63", scenario(_edit(SC, "seed = 1 ", f"seed = {2**63} ")), "simulation.seed", "64-bit"),
    ("seed-400-digits", scenario(_edit(SC, "seed = 1 ", f"seed = {BIG} ")), "simulation.seed", "64-bit"),
    ("mc-seed-2**63", campaign(["--seed", str(2**63)]), "--seed = 9223372036854775808", "integer in 0 .."),
    ("mc-seed-400-digits", campaign(["--seed", BIG]), "--seed = ", "integer in 0 .."),
    ("mc-seed-negative", campaign(["--seed", "-1"]), "--seed = -1", "integer in 0 .."),
    ("mc-file-seed-2**63", campaign([], text=_edit(SMALL, "[montecarlo]", f"[montecarlo]\nseed = {2**63}")),
     "montecarlo.seed", "in 0 .."),
    ("mc-noise-seed-2**63", campaign([], text=_edit(SMALL, "bounds = [0, 1000000]", f"bounds = [0, {2**63}]")),
     "dispersions.noise_seed.bounds[1]", "integer in 0 .."),
    ("mc-noise-seed-choice", campaign([], text=_edit(SMALL, "distribution = \"uniform\", bounds = [0, 1000000]",
                                                     f"choices = [1, {BIG}]")),
     "dispersions.noise_seed.choices[1]", "integer in 0 .."),
    ("mc-chunk-huge", campaign([], text=_edit(SMALL, "chunk = 4", "chunk = 1000000")),
     "montecarlo.chunk", "in 1 .. 1024"),
    ("mc-memory", campaign(["--workers", "256"], text=_edit(SMALL, "chunk = 4", "chunk = 1024")), "--workers = 256",
     "lower --workers or [montecarlo] chunk"),
    ("mc-runs-1e15", campaign(["--runs", "1000000000000000"]), "--runs = 1000000000000000", "1 .. 1000000"),
    ("mc-runs-zero", campaign(["--runs", "0"]), "--runs = 0", "1 .. "),
    ("mc-runs-400-digits", campaign(["--runs", BIG]), "--runs = ", "1 .. "),
    ("mc-workers-zero", campaign(["--workers", "0"]), "--workers = 0", "1 .. "),
    ("replay-run-negative", lambda d: ["sim", "--scenario", "montecarlo_small", "--mc-run", "-1"], "--mc-run = -1",
     "in 0 .."),
    ("replay-run-400-digits", lambda d: ["sim", "--scenario", "montecarlo_small", "--mc-run", BIG], "--mc-run",
     "in 0 .."),
    ("replay-seed-2**63", lambda d: ["sim", "--scenario", "montecarlo_small", "--mc-run", "1", "--mc-seed",
                                     str(2**63)], "--mc-seed", "in 0 .."),
    # resume: the folder by the write rule, the record, this campaign's chunk files checked before any flight
    ("resume-record-without-marker", campaign(["--resume"], meta_text('{"digest": ')), "--out = 'mc'",
     "no .slosh-campaign; it holds campaign.json"),
    ("resume-record-edited", campaign(["--resume"], edited_record), "--out = 'mc'",
     "holds campaign.json, which slosh did not write"),
    ("resume-user-file", campaign(["--resume"], user_file_in_campaign), "--out = 'mc'",
     "holds notes.txt, which slosh did not write"),
    ("rerun-without-resume", campaign([], chunks()), "--out = 'mc'", "pass --resume"),
    ("resume-other-seed", campaign(["--resume"], chunks(seed=5)), "campaign.json: digest = ", "not the same campaign"),
    ("resume-foreign-file-at-our-name", campaign(["--resume"], chunk_at_our_name), ".parquet: file = 'chunk-00000-",
     "the campaign did not write it here: move it away"),
    ("resume-chunk-repeats-runs", campaign(["--resume"], chunks((range(0, 4), 0, {}), (range(0, 4), 1, {}))),
     ".parquet: run = 0", "must lie in chunk 1's runs 4 .. 7"),
    ("resume-chunk-run-twice", campaign(["--resume"], chunks(([0, 1, 1], 0, {}))), ".parquet: run = 1",
     "appears twice"),
    ("resume-chunk-wrong-number", campaign(["--resume"], chunks((range(0, 4), 0, {"chunk": 3}))), ".parquet: chunk",
     "must be 0"),
    ("resume-chunk-wrong-seed", campaign(["--resume"], chunks((range(0, 4), 0, {"seed": 99}))),
     ".parquet: seed = [99]", "delete"),
    ("resume-chunk-foreign-schema", campaign(["--resume"], own_file(lambda d: _chunk_name(d, 0), foreign_schema)),
     ".parquet: columns", "schema"),
    ("resume-chunk-without-digest", campaign(["--resume"], own_file(lambda d: _chunk_name(d, 0), no_digest)),
     ".parquet: campaign digest = None", "delete"),
    ("resume-chunk-damaged", campaign(["--resume"], own_file(lambda d: _chunk_name(d, 0), b"PAR1 not really")),
     ".parquet: file", "delete it"),
    # linearize options
    ("linearize-t-inf", linearize("1e400"), "--t = inf", "finite"),
    ("linearize-t-nan", linearize("nan"), "--t = nan", "finite"),
    ("linearize-t-outside", linearize("-1"), "t = -1", "span"),
    ("show-plot-proc", lambda d: ["vehicle", "show", "textbook", "--plot", "/proc/x/y.png"], "/proc/x/y.png",
     "existing folder"),
    ("show-plot-over-thesis", plot_over(thesis, "v/thesis.tex"), "--plot = 'v/thesis.tex'",
     "an existing file slosh did not write"),
    ("show-plot-folder", plot_over(thesis, "v"), "--plot = 'v'", "not a folder"),
    ("linearize-plot-over-file", lambda d: (a_file(d), ["linearize", "--t", "10", "--plot", "existing"])[1],
     "--plot = 'existing'", "an existing file slosh did not write"),
    # the [autopilot] table is checked when the file is read, not in a worker after the campaign began
    ("autopilot-400-digits", campaign([], text=_edit(SMALL, "bending_omega = 10.0", f"bending_omega = {BIG}")),
     "autopilot.bending_omega", "finite number"),
    ("autopilot-unknown-key", scenario(_edit(SC, "[autopilot]", "[autopilot]\ngain = 2.0")), "autopilot.gain",
     "unknown key"),
]


@pytest.fixture(scope="module", autouse=True)
def warm():
    """Import what the command line imports on first use, so that the time bound measures the case alone."""
    from slosh.campaign import batch  # noqa: F401
    from slosh.sim.scenario import load_scenario

    load_scenario("default")


@pytest.fixture
def folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    return tmp_path


def _derive_main(argv):
    from slosh.derive.__main__ import main as derive_main

    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        status = derive_main([*argv, "1"])
    return status, "", err.getvalue(), 0.0


#: Refusals that need the nominal flight: a pitch kick of 1e-6 s is refused by what it does to the flight.
#: Checked before anything is written, after the trajectory.
AFTER_THE_TRAJECTORY = {"kick-1e-6"}


@pytest.mark.parametrize("case, build, names, rule", REFUSED, ids=[row[0] for row in REFUSED])
def test_refused(folder, case, build, names, rule, request):
    if case not in AFTER_THE_TRAJECTORY:
        request.getfixturevalue("no_flight")
    argv = build(folder)
    before = _tree(folder)
    if argv[0] == "derive":
        status, out, err, _ = _derive_main(argv[1:])
    else:
        status, out, err, _ = _run(argv)
    assert status == 2, err
    assert out == ""
    assert err.count("\n") == 1 and err.endswith("\n") and "Traceback" not in err, err
    assert names in err and rule in err, err
    assert _tree(folder) == before, "a refusal changed files"


def test_memory_bound(folder, monkeypatch):
    from slosh.sim import scenario as sc

    monkeypatch.setattr(sc, "machine_memory", lambda: 1e8)  # a 100 MB machine: the default flight needs about 80 MB
    (folder / "s.toml").write_text(SCENARIO)
    status, out, err, _ = _run(["sim", "--scenario", "s.toml"])
    assert status == 2 and err.count("\n") == 1
    assert "simulation.dt = 0.01: the flight needs about 0.0" in err and "half this machine's 0.1 GB" in err
    assert not (folder / "results").exists()


def test_fifo_vehicle_is_refused_within_seconds(tmp_path):
    fifo = tmp_path / "v.toml"
    os.mkfifo(fifo)
    start = time.perf_counter()
    run = subprocess.run([sys.executable, "-m", "slosh", "vehicle", "show", str(fifo)], capture_output=True,
                         text=True, timeout=60)
    assert run.returncode == 2 and run.stdout == ""
    assert run.stderr.startswith(f"{fifo}: file = ") and run.stderr.endswith(": must be a regular file\n")
    assert run.stderr.count("\n") == 1
    assert time.perf_counter() - start < 30


# --- what is accepted ------------------------------------------------------------------------------------------------

def test_byte_order_mark_is_read_as_utf8(folder):
    with_bom = loads(b"\xef\xbb\xbf" + DEFAULT.encode(), "v.toml", "default")
    assert with_bom.tanks == load("default").tanks
    text = SCENARIO.replace("dt = 0.01 ", "t_end = 1e12\ndt = 0.01 ")
    (folder / "s.toml").write_bytes(b"\xef\xbb\xbf" + text.encode())
    status, _, err, _ = _run(["sim", "--scenario", "s.toml"])  # past the BOM: the file's own first error
    assert status == 2 and "simulation.t_end" in err


def test_sample_period_is_the_loop_step(folder):
    from slosh.sim.scenario import loads_scenario

    (folder / "x.toml").write_text(DEFAULT.replace("sample_period = 0.01", "sample_period = 0.005"))
    text = _edit(SCENARIO, "dt = 0.01 ", "").replace('vehicle = "default"', 'vehicle = "x.toml"')
    assert loads_scenario(text, "s.toml", "s").dt == 0.005  # a 200 Hz gyro: the loop steps at 5 ms
    assert loads_scenario(SCENARIO, "s.toml", "s").dt == 0.01


def test_derived_names_are_safe():
    for stem in ("..", ".", "...", "", "a/b", "../../etc", "x\0y", "C:\\z", ".hidden"):
        name = safe_name(stem)
        assert name not in (".", "..") and "/" not in name and "\\" not in name and not name.startswith(".")
        assert Path(name).name == name
    assert safe_name("default") == "default" and safe_name("montecarlo_small-2") == "montecarlo_small-2"


def test_linearize_reports_empty_tanks_at_burnout(folder):
    def modes(vehicle, t):
        status, out, _, _ = _run(["linearize", "--vehicle", vehicle, "--t", str(t), "--json"])
        assert status == 0
        return json.loads(out)["slosh_modes"]

    burnout = modes("default", 150.0)
    assert [m["empty"] for m in burnout] == [True, True] and all(m["frequency_hz"] is None for m in burnout)
    assert all(not m["empty"] and m["frequency_hz"] > 0 for m in modes("default", 149.9))
    assert [m["empty"] for m in modes("textbook", 100.0)] == [False]  # lumped tables give the slosh mass itself


# --- Python API ------------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("modes", [0, -1, 1.0, "1", True, None, np.float64(1.0)])
def test_plant_rejects_modes(modes):
    from slosh.plant import Plant

    with pytest.raises(InputError) as error:
        Plant(modes)
    assert str(error.value).startswith("Plant: modes = ") and "\n" not in str(error.value)


def test_plant_accepts_numpy_integers_and_checks_shapes():
    from slosh.plant import Plant

    plant = Plant(np.int64(1))
    n_x, n_p = len(plant.state_names), len(plant.param_names)
    x, u, p = np.zeros(n_x), np.zeros(2), np.ones(n_p)
    batch = plant.rhs(np.zeros((n_x, 3)), np.zeros((2, 3)), np.ones((n_p, 3)))
    np.testing.assert_array_equal(batch[:, 1], plant.rhs(x, u, p))
    bad = [((np.zeros(n_x - 1), u, p), "x.shape = (16,)"), ((x, u, np.ones(n_p + 1)), "p.shape = (23,)"),
           ((x, np.zeros(3), p), "u.shape"), ((x[:, None, None], u, p), "x.shape"),
           ((np.zeros((n_x, 3)), u, np.ones((n_p, 2))), "batch = [2, 3]"), ((x, u, "p"), "p = 'p'")]
    for args, text in bad:
        with pytest.raises(InputError, match=r"^Plant\.rhs: ") as error:
            plant.rhs(*args)
        assert text in str(error.value)
    with pytest.raises(InputError, match="Plant.mass_matrix: p.shape"):
        plant.mass_matrix(x, np.ones(n_p + 6))
    with pytest.raises(InputError, match="Plant.forcing: x.shape"):
        plant.forcing(np.zeros(3), u, p)
    with pytest.raises(InputError, match=r"Plant.pitch_state_space: p.shape = \(21,\)"):
        plant.pitch_state_space(np.ones(n_p - 1), 100.0)


def test_linearize_rejects_a_2d_time():
    from slosh.gnc.linear import linearize

    with pytest.raises(InputError, match=r"^linearize: t.shape = \(1, 2\): must be a scalar or 1-D$"):
        linearize("textbook", np.array([[10.0, 20.0]]))


def test_integer_arguments_accept_numpy_and_refuse_the_rest():
    from slosh.campaign.montecarlo import replay
    from slosh.errors import bounded_integer

    assert bounded_integer("f", "n", np.int32(4), 1, 10) == 4
    assert type(bounded_integer("f", "n", np.uint8(4), 1, 9)) is int
    for value in (2**63, -1, 1.5, "3", True, np.float64(2)):
        with pytest.raises(InputError):
            bounded_integer("f", "n", value, 0, 2**63 - 1)
    with pytest.raises(InputError, match="^replay: i = -1: "):
        replay("montecarlo_small", None, -1)


def test_loop_config_takes_numpy_numbers():
    from slosh.gnc.autopilot import LoopConfig

    config = LoopConfig(dt=np.float32(0.01), delay_steps=np.int64(2), omega_c=np.int32(1))
    assert config.delay_steps == 2 and config.omega_c == 1
    for bad in (dict(delay_steps=2.0), dict(delay_steps=np.int64(11)), dict(omega_c=10**400), dict(dt=np.bool_(True))):
        with pytest.raises(InputError, match="^LoopConfig: autopilot."):
            LoopConfig(**bad)


# --- the compiled cache ----------------------------------------------------------------------------------------------

def test_a_damaged_library_is_compiled_again(tmp_path, monkeypatch):
    import casadi as ca

    import slosh.compiled as sc

    if sc.find_compiler() is None:
        pytest.skip("no C compiler")
    monkeypatch.setenv("SLOSH_CACHE", str(tmp_path))
    x = ca.SX.sym("x")
    f = ca.Function("double_it", [x], [2 * x])
    assert float(sc.compiled(f)(3.0)) == 6.0
    (library,) = tmp_path.glob("*.so")
    library.write_bytes(library.read_bytes()[:100])  # truncated by a full disk, say
    before = sc.stats["compiles"]
    assert float(sc.compiled(f)(4.0)) == 8.0
    assert sc.stats["compiles"] == before + 1
    (again,) = tmp_path.glob("*.so")
    assert again.name == library.name and again.stat().st_size > 100


def test_the_table_covers_the_issue():
    ids = {row[0] for row in REFUSED}
    assert len(ids) == len(REFUSED) >= 70
