"""Monte Carlo campaigns: reproducibility, workers, resume after a kill, failed runs, bad files.

The campaigns fly ``scenarios/montecarlo_small.toml`` (or a copy with extra
dispersions): the first 20 s of the default vehicle, the adaptive case only.
Processes that compute the nominal flight run with one BLAS thread (as Dask's
workers do): a threaded ``scipy.linalg.expm`` is very slow on a loaded machine.
"""

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import default_sigint

from slosh.campaign.batch import METRICS
from slosh.campaign.dispersion import load_campaign
from slosh.campaign.folder import read_rows
from slosh.campaign.montecarlo import execute
from slosh.cli import main as cli
from slosh.errors import InputError
from slosh.sim.scenario import SCENARIO_DIR

SMALL = Path(str(SCENARIO_DIR / "montecarlo_small.toml"))
ENV = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1", MKL_NUM_THREADS="1")
RUNS = 8


def _same(a, b):
    assert a.keys() == b.keys()
    for key in a:
        if a[key].dtype.kind == "f":
            np.testing.assert_array_equal(a[key], b[key], err_msg=key)
        else:
            assert list(a[key]) == list(b[key]), key


@pytest.fixture(scope="module")
def campaigns(tmp_path_factory, nominal_once):
    campaign = load_campaign(SMALL)
    out = {}
    for workers in (1, 2):
        folder = tmp_path_factory.mktemp(f"mc{workers}")
        execute(campaign, RUNS, folder, seed=11, workers=workers, progress=False)
        out[workers] = read_rows(folder)
        out[f"folder{workers}"] = folder
    return out


def test_one_and_two_workers_identical(campaigns):
    assert list(campaigns[1]["run"]) == list(range(RUNS))
    assert not campaigns[1]["failed"].any()
    _same(campaigns[1], campaigns[2])


def test_the_campaign_record_is_strict_json(campaigns):
    from slosh.campaign.montecarlo import campaign_digest

    def refuse(constant):
        raise ValueError(f"not strict JSON: {constant}")

    record = json.loads((campaigns["folder1"] / "campaign.json").read_text(), parse_constant=refuse)
    assert record["digest"] == campaign_digest(load_campaign(SMALL), 11) and record["seed"] == 11


def test_run_alone_equals_run_in_campaign(campaigns):
    # a fresh process: its nominal is computed once, for the measures, and replay flies on that same one
    code = ("import json, sys; from slosh.campaign import batch; from slosh.campaign.montecarlo import replay;"
            "from slosh.campaign.batch import metrics, run_params;"
            "from slosh.campaign.dispersion import load_campaign;"
            f"nom = batch.nominal(load_campaign({str(SMALL)!r})); compute = batch.nominal;"
            "batch.nominal = lambda c: nom if c.digest == nom.campaign.digest else compute(c);"
            f"f = replay({str(SMALL)!r}, 11, 5);"
            "print(json.dumps(metrics(nom, f, run_params(nom, 11, 5))))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=ENV, check=True)
    alone = json.loads(done.stdout)
    for key in METRICS:
        inside = float(campaigns[1][key][5])
        assert (np.isnan(alone[key]) and np.isnan(inside)) or alone[key] == inside, key


def _failing_campaign(tmp_path):
    """The small campaign in chunks of 2, where some runs diverge."""
    text = SMALL.read_text().replace("chunk = 4", "chunk = 2")
    # inertia x 0.02 multiplies the loop gain by 50: that run diverges (a draw the file's rules allow)
    old = 'inertia = { distribution = "normal", sigma = 0.05, bounds = [0.85, 1.15] }'
    assert old in text
    text = text.replace(old, "inertia = { choices = [1.0, 1.0, 0.02] }")
    path = tmp_path / "mc_case.toml"
    path.write_text(text)
    return path


@pytest.mark.long
def test_dask_cancel_race_is_recognized_and_nothing_else():
    """Ctrl-C in Dask's sync() before its coroutine has made its future: the real callback's NameError record
    (the loop is held busy, so the interrupt lands before the coroutine's first step) is the one cancel_race drops.
    A distributed that no longer logs it fails here: cancel_race is then to be removed."""
    import logging
    import threading

    from distributed.utils import LoopRunner, sync

    from slosh.campaign.montecarlo import cancel_race

    records = []
    handler = logging.Handler()
    handler.emit = records.append
    tornado = logging.getLogger("tornado.application")
    tornado.addHandler(handler)
    # a campaign earlier in this process has put its filter on the logger, which would drop the record
    filters, tornado.filters[:] = tornado.filters[:], []
    runner = LoopRunner(asynchronous=False)
    runner.start()
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    released = threading.Event()
    try:
        runner.loop.add_callback(released.wait, 30)  # the loop is busy until sync() has been interrupted

        async def nothing():
            return None

        # a real SIGINT to the main thread: it wakes the wait in sync(), which interrupt_main() does not
        main = threading.main_thread().ident
        threading.Timer(0.1, signal.pthread_kill, (main, signal.SIGINT)).start()
        with pytest.raises(KeyboardInterrupt):
            sync(runner.loop, nothing)
        released.set()
        deadline = time.monotonic() + 10
        while not records and time.monotonic() < deadline:
            time.sleep(0.05)
    finally:
        released.set()
        signal.signal(signal.SIGINT, previous)
        runner.stop()
        tornado.removeHandler(handler)
        tornado.filters[:] = filters
    assert len(records) == 1 and isinstance(records[0].exc_info[1], NameError)  # the race, as distributed has it
    assert cancel_race(records[0])
    try:
        raise NameError("a NameError of other code")
    except NameError:
        other = logging.LogRecord("tornado.application", logging.ERROR, __file__, 1, "x", None, sys.exc_info())
    assert not cancel_race(other)
    assert not cancel_race(logging.LogRecord("tornado.application", logging.ERROR, __file__, 1, "x", None, None))


def test_ctrl_c_then_resume_with_failed_runs(tmp_path):
    """Ctrl-C (SIGINT to the whole process group, workers included) after the first chunk file: one line, exit 130,
    no temporary file; --resume then flies every run exactly once."""
    scenario = _failing_campaign(tmp_path)
    # thirty chunks, so the interrupt lands with chunks still to fly: with fifteen, a loaded run once flew the
    # other fourteen (about 1.4 s) before the interrupt stopped it
    runs, out = 60, tmp_path / "out"
    command = [sys.executable, "-c", "import sys; from slosh.cli import main; sys.exit(main())",
               "montecarlo", "--scenario", str(scenario), "--runs", str(runs), "--workers", "1", "--out", str(out), "--seed", "3"]
    proc = subprocess.Popen(command, env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            start_new_session=True, preexec_fn=default_sigint)
    try:
        deadline = time.monotonic() + 120
        while not list(out.glob("chunk-*.parquet")):
            assert proc.poll() is None and time.monotonic() < deadline, "no chunk file before the process ended"
            time.sleep(0.02)
        os.killpg(proc.pid, signal.SIGINT)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode == 130 and "Traceback" not in err, err
    assert err.splitlines()[-1] == ("python -m slosh montecarlo: interrupted; the chunk files finished so far are "
                                    "kept; --resume continues the campaign")
    assert not [p.name for p in out.iterdir() if ".tmp" in p.name]
    before = read_rows(out)["run"]
    assert 0 < before.size < runs
    # the resumed campaign in this process (the interrupted one above is the program and its exit status)
    assert cli(command[3:] + ["--resume"]) == 0
    rows = read_rows(out)
    assert sorted(rows["run"]) == list(range(runs))
    failed = rows["failed"]
    assert failed.any() and not failed.all()
    for k in np.flatnonzero(failed):
        assert rows["error"][k]
        assert not rows["passed"][k]
    diverged = rows["inertia"] < 0.5
    assert diverged.any() and all("diverged" in e for e in rows["error"][diverged])
    fine = ~diverged
    assert not failed[fine].any()
    np.testing.assert_allclose(rows["t_end_s"][fine], 19.99)
    assert "--mc-run" in (out / "summary.md").read_text()
    assert (out / "histograms.png").stat().st_size > 0 and (out / "scatter.png").stat().st_size > 0


@pytest.mark.parametrize("line, field, rule", [
    ('bogus = { distribution = "normal", sigma = 1.0 }', "dispersions.bogus", "unknown parameter"),
    ('slosh_mass7 = { distribution = "normal", sigma = 1.0 }', "dispersions.slosh_mass7", "unknown parameter"),
    ('thrust = { distribution = "normal", sigma = -0.1 }', "dispersions.thrust.sigma = -0.1", "must be >= 0"),
    ('cg = { distribution = "uniform", bounds = [0.1, -0.1] }', "dispersions.cg.bounds = [0.1, -0.1]",
     "must have low < high"),
    # the draws a run could not fly with, refused before the first run
    ('mass = { distribution = "uniform", bounds = [-1, 0.5] }', "dispersions.mass.bounds = [-1.0, 0.5]",
     "can draw -1: mass must stay > 0"),
    ('mass = { distribution = "normal", sigma = 1e6 }', "dispersions.mass.bounds = <missing>",
     "a normal distribution can draw any value"),
    ('slosh_frequency = { distribution = "normal", sigma = 0.5 }', "dispersions.slosh_frequency.bounds",
     "give bounds"),
    ('slosh_frequency = { distribution = "normal", sigma = 0.5, bounds = [-0.5, 2.0] }',
     "dispersions.slosh_frequency.bounds = [-0.5, 2.0]", "must stay > 0"),
    ('slosh_damping = { distribution = "uniform", bounds = [0.5, 1e6] }', "dispersions.slosh_damping.bounds",
     "can draw 1e+06: a scale must stay <= 100"),
    ('cg = { distribution = "uniform", bounds = [-40.0, 40.0] }', "dispersions.cg.bounds = [-40.0, 40.0]",
     "gimbal"),
    ('wind = { choices = [1.0, 1e5] }', "dispersions.wind.choices", "at most 150 m/s"),
    ('gust_start = { distribution = "uniform", bounds = [-1000.0, 0.0] }', "dispersions.gust_start.bounds",
     "must stay in 0 .. 100000 m"),
    ('C_N_alpha = { distribution = "normal", sigma = 0.05 }', "dispersions.C_N_alpha.bounds", "give bounds"),
])
def test_bad_dispersion_is_one_line_exit_2(tmp_path, capsys, line, field, rule):
    text = SMALL.read_text()
    head, tail = text.split("[dispersions]\n")
    path = tmp_path / "bad.toml"
    path.write_text(head + "[dispersions]\n" + line + "\n")
    out = tmp_path / "out"
    assert cli(["montecarlo", "--scenario", str(path), "--runs", "4", "--out", str(out)]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    message = captured.err.strip()
    assert "\n" not in message
    assert message.startswith(f"{path}: {field}") and rule in message
    assert not out.exists()


def test_a_damping_the_vehicle_cannot_have_is_refused(tmp_path, capsys):
    """Tanks damped at 0.05: a slosh_damping2 scale of 30 gives mode 2 a damping of 1.5."""
    from slosh.vehicle.definition import VEHICLE_DIR

    vehicle = tmp_path / "damped.toml"
    vehicle.write_text((VEHICLE_DIR / "default.toml").read_text().replace("damping = 0.005", "damping = 0.05"))
    head = SMALL.read_text().split("[dispersions]\n")[0].replace('vehicle = "default"', f'vehicle = "{vehicle}"')
    path = tmp_path / "mc.toml"
    path.write_text(head + "[dispersions]\nslosh_damping2 = { choices = [1.0, 30.0] }\n")
    assert cli(["montecarlo", "--scenario", str(path), "--runs", "4", "--out", str(tmp_path / "out")]) == 2
    assert capsys.readouterr().err == (f"{path}: dispersions.slosh_damping2.choices = [1.0, 30.0]: gives mode 2 a "
                                       "damping of 1.5: must stay < 1 (its damping 0.05 times the dispersion)\n")
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("line, field", [("max_slosh_m = 0.5", "max_slosh_m = -0.5"),
                                         ("max_delta_deg = 3.0", "max_delta_deg = 0.0")])
def test_a_limit_no_run_can_pass_is_refused(tmp_path, capsys, line, field):
    path = tmp_path / "bad.toml"
    path.write_text(SMALL.read_text().replace(line, field))
    assert cli(["montecarlo", "--scenario", str(path), "--runs", "4", "--out", str(tmp_path / "out")]) == 2
    assert capsys.readouterr().err == f"{path}: montecarlo.{field}: must be > 0\n"
    assert not (tmp_path / "out").exists()


def test_the_axial_force_rule_needs_the_nominal_flight(default_schedule):
    """A thrust scale low enough to leave no axial specific force near max q, refused before any run."""
    from slosh.campaign.dispersion import check_draws, loads_campaign

    text = SMALL.read_text().replace("thrust = { distribution = \"normal\", sigma = 0.01, bounds = [0.97, 1.03] }",
                                     "thrust = { choices = [1.0, 0.05] }")
    campaign = loads_campaign(text.replace("t_end = 20.0\n", ""), "mc.toml", "mc")  # the whole flight
    with pytest.raises(InputError, match=r"^mc.toml: dispersions.thrust.choices = \[1.0, 0.05\]: the lowest thrust "
                                         r"and highest masses it allows leave an axial specific force of -"):
        check_draws(campaign, default_schedule)
    check_draws(load_campaign(SMALL), default_schedule)  # the shipped dispersions pass


def test_resume_refuses_another_campaign(tmp_path, capsys):
    from slosh.campaign.folder import begin
    from slosh.campaign.montecarlo import campaign_digest

    campaign, out = load_campaign(SMALL), tmp_path / "out"
    begin(out, campaign, 5, campaign_digest(campaign, 5))  # seed 5: another campaign
    assert cli(["montecarlo", "--scenario", str(SMALL), "--runs", "4", "--out", str(out), "--resume"]) == 2
    assert "campaign.json: digest = " in capsys.readouterr().err
    assert cli(["montecarlo", "--scenario", str(SMALL), "--runs", "4", "--out", str(out)]) == 2
    assert "--resume" in capsys.readouterr().err


def test_a_foreign_chunk_is_named_ignored_and_never_counted(campaigns, tmp_path, capsys):
    """Another campaign's chunk copied into an interrupted one: the resumed rows are the uninterrupted run's.

    Campaign C differs only in the thrust sigma. Its chunk 1 is written by the
    campaign's chunk writer with C's digest; its rows are the uninterrupted
    campaign's with C's thrust draws (what C would change), so that counting it
    would show in the rows.
    """
    import pyarrow.parquet as pq

    from slosh.campaign.dispersion import draw, loads_campaign
    from slosh.campaign.folder import MARKER, write_chunk
    from slosh.campaign.montecarlo import campaign_digest
    from slosh.output import start

    a = tmp_path / "a"
    shutil.copytree(campaigns["folder1"], a)
    (ours,) = a.glob("chunk-00001-*.parquet")
    ours.unlink()  # as a campaign interrupted after its first chunk leaves it
    text = SMALL.read_text().replace("sigma = 0.01, bounds = [0.97, 1.03]", "sigma = 0.02, bounds = [0.97, 1.03]")
    other = loads_campaign(text, "c.toml", "c")
    rows = [{key: values[k].item() if hasattr(values[k], "item") else values[k] for key, values in campaigns[1].items()}
            | {"thrust": draw(other, 11, k)["thrust"]} for k in range(4, 8)]
    assert all(r["thrust"] != campaigns[1]["thrust"][r["run"]] for r in rows)
    c = tmp_path / "c"
    start(c, MARKER)
    write_chunk(c, 1, rows, campaign_digest(other, 11))
    (theirs,) = c.glob("chunk-00001-*.parquet")
    assert theirs.name != ours.name
    assert pq.read_schema(theirs).metadata[b"slosh.campaign_digest"] != pq.read_schema(
        next(a.glob("chunk-00000-*.parquet"))).metadata[b"slosh.campaign_digest"]
    shutil.copy(theirs, a)
    capsys.readouterr()
    result = execute(load_campaign(SMALL), RUNS, a, seed=11, workers=1, resume=True, progress=False)
    assert result["flown"] == 4 and result["runs"] == RUNS and result["ignored"] == [theirs.name]
    assert capsys.readouterr().err == (f"{a}: ignoring 1 chunk file(s) that this campaign did not write (never "
                                       f"counted): {theirs.name}\n")
    _same(read_rows(a), campaigns[1])
    assert (a / theirs.name).read_bytes() == theirs.read_bytes()  # never touched


def test_an_unreachable_scheduler_is_one_line_within_ten_seconds(tmp_path, capsys):
    start = time.monotonic()
    assert cli(["montecarlo", "--scenario", str(SMALL), "--runs", "4", "--out", str(tmp_path / "out"),
                "--scheduler", "tcp://127.0.0.1:1"]) == 2
    assert time.monotonic() - start < 10
    assert capsys.readouterr().err == ("command line: --scheduler = 'tcp://127.0.0.1:1': no Dask scheduler answered "
                                       "there within 5 s (OSError)\n")
    assert not (tmp_path / "out").exists()


def test_chunk_arrays_refilled_for_another_nominal(nominal_once):
    """A worker's chunk arrays keep the nominal rows between chunks; another campaign's nominal replaces them."""
    import dataclasses

    from threadpoolctl import threadpool_limits

    from slosh.campaign import batch

    with threadpool_limits(1):
        nom = batch.nominal(load_campaign(SMALL))
    first = batch.run_chunk(nom, 11, 1, RUNS)
    inputs = nom.inputs.copy()
    inputs[:, nom.loop.input_rows("gains")] *= 1.5  # same loop, other nominal rows
    other = batch.run_chunk(dataclasses.replace(nom, inputs=inputs), 11, 1, RUNS)
    again = batch.run_chunk(nom, 11, 1, RUNS)
    assert [r["max_delta_deg"] for r in other] != [r["max_delta_deg"] for r in first]
    _same(*({key: np.array([r[key] for r in rows]) for key in first[0]} for rows in (first, again)))
