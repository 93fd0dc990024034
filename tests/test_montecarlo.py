"""Monte Carlo campaigns: reproducibility, workers, resume after a kill, failed runs, bad files.

The campaigns fly ``scenarios/montecarlo_small.toml`` (or a copy with extra
dispersions): the first 20 s of the default vehicle, the adaptive case only.
Processes that compute the nominal flight run with one BLAS thread (as Dask's
workers do): a threaded ``scipy.linalg.expm`` is very slow on a loaded machine.
"""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from slosh.campaign.batch import METRICS
from slosh.campaign.dispersion import load_campaign
from slosh.campaign.montecarlo import execute, read_rows
from slosh.cli import main as cli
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
def campaigns(tmp_path_factory):
    campaign = load_campaign(SMALL)
    out = {}
    for workers in (1, 2):
        folder = tmp_path_factory.mktemp(f"mc{workers}")
        execute(campaign, RUNS, folder, seed=11, workers=workers, progress=False)
        out[workers] = read_rows(folder)
    return out


def test_one_and_two_workers_identical(campaigns):
    assert list(campaigns[1]["run"]) == list(range(RUNS))
    assert not campaigns[1]["failed"].any()
    _same(campaigns[1], campaigns[2])


def test_run_alone_equals_run_in_campaign(campaigns):
    code = ("import json, sys; from slosh.campaign.montecarlo import replay; from slosh.campaign.batch import metrics, nominal;"
            "from slosh.campaign.dispersion import load_campaign;"
            f"f = replay({str(SMALL)!r}, 11, 5); nom = nominal(load_campaign({str(SMALL)!r}));"
            "print(json.dumps(metrics(nom, f)))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=ENV, check=True)
    alone = json.loads(done.stdout)
    for key in METRICS:
        inside = float(campaigns[1][key][5])
        assert (np.isnan(alone[key]) and np.isnan(inside)) or alone[key] == inside, key


def _failing_campaign(tmp_path):
    """The small campaign in chunks of 2, where some runs diverge and some cannot be flown."""
    text = SMALL.read_text().replace("chunk = 4", "chunk = 2")
    # inertia x 0.02 multiplies the loop gain by 50: that run diverges; a negative mass cannot be flown
    text = text.replace('inertia = { distribution = "normal", sigma = 0.05, bounds = [0.85, 1.15] }',
                        "inertia = { choices = [1.0, 1.0, 0.02] }")
    text = text.replace('mass = { distribution = "normal", sigma = 0.01 }',
                        "mass = { choices = [1.0, 1.0, 1.0, -1.0] }")
    path = tmp_path / "mc_case.toml"
    path.write_text(text)
    return path


def test_kill_then_resume_with_failed_runs(tmp_path):
    scenario = _failing_campaign(tmp_path)
    runs, out = 30, tmp_path / "out"
    command = [sys.executable, "-c", "import sys; from slosh.cli import main; sys.exit(main())",
               "montecarlo", "--scenario", str(scenario), "--runs", str(runs), "--workers", "1", "--out", str(out), "--seed", "3"]
    proc = subprocess.Popen(command, env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        while not list(out.glob("chunk-*.parquet")):
            assert proc.poll() is None and time.monotonic() < deadline, "no chunk file before the process ended"
            time.sleep(0.02)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    before = read_rows(out)["run"]
    assert 0 < before.size < runs
    done = subprocess.run(command + ["--resume"], env=ENV, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    rows = read_rows(out)
    assert sorted(rows["run"]) == list(range(runs))
    failed = rows["failed"]
    assert failed.any() and not failed.all()
    for k in np.flatnonzero(failed):
        assert rows["error"][k]
        assert not rows["passed"][k]
    negative = rows["mass"] < 0
    assert all("must be > 0" in e for e in rows["error"][negative])
    diverged = (rows["inertia"] < 0.5) & ~negative
    assert all("diverged" in e for e in rows["error"][diverged])
    fine = ~diverged & ~negative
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


def test_resume_refuses_another_campaign(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / "campaign.json").write_text(json.dumps({"digest": "other", "seed": 1, "chunk": 4}))
    assert cli(["montecarlo", "--scenario", str(SMALL), "--runs", "4", "--out", str(out), "--resume"]) == 2
    assert "not the same campaign" in capsys.readouterr().err
    assert cli(["montecarlo", "--scenario", str(SMALL), "--runs", "4", "--out", str(out)]) == 2
    assert "--resume" in capsys.readouterr().err


def test_chunk_arrays_refilled_for_another_nominal():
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
