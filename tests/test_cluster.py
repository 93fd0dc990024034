"""A campaign on a real Dask cluster: ``dask scheduler`` and two ``dask worker`` programs on this machine.

The cluster listens on 127.0.0.1 only, on ports the system picks; every
program runs in its own process group, is killed at the end whatever happens,
and every wait is bounded. The campaign is the command line's ``montecarlo
--scheduler`` (called in this process; ``tests/test_montecarlo.py`` runs the
command as a program); one worker is killed (its nanny with it) as soon as the
first chunk file is written. The reference is ``montecarlo`` on its embedded
``LocalCluster``. Both share one nominal set-up (``nominal_once``), as a
campaign's workers do: what is compared is how the chunks are flown.
"""

import json
import os
import signal
import subprocess
import sysconfig
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from slosh.campaign.folder import read_rows
from slosh.cli import main as cli
from slosh.sim.scenario import SCENARIO_DIR

BIN = Path(sysconfig.get_path("scripts"))
# eight chunks: with fewer, a campaign whose runs fly fast can be done before the first chunk file is seen
RUNS, CHUNK, SEED = 16, 2, 11
# as Dask's nanny does for its workers; the client's nominal set-up runs with one BLAS thread too
ENV = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1", MKL_NUM_THREADS="1")


def _wait(condition, timeout, what):
    end = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > end:
            raise TimeoutError(f"no {what} after {timeout} s")
        time.sleep(0.05)


@pytest.fixture
def cluster(tmp_path):
    """The scheduler's address, and a function that kills worker ``k`` (0 or 1) with its nanny."""
    programs = []

    def start(*argv):
        log = open(tmp_path / f"{argv[0]}-{len(programs)}.log", "w")
        programs.append(subprocess.Popen([BIN / "dask", *argv], cwd=tmp_path, env=ENV, stdout=log,
                                         stderr=subprocess.STDOUT, start_new_session=True))
        log.close()
        return programs[-1]

    def kill(program):
        if program.poll() is None:
            os.killpg(program.pid, signal.SIGKILL)
        program.wait(timeout=30)

    file = tmp_path / "scheduler.json"
    try:
        start("scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard", "--scheduler-file",
              str(file), "--idle-timeout", "300s")
        _wait(lambda: file.exists() and file.stat().st_size > 0, 60, "scheduler file")
        address = json.loads(file.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        workers = [start("worker", address, "--host", "127.0.0.1", "--nworkers", "1", "--nthreads", "1",
                         "--no-dashboard", "--death-timeout", "60", "--local-directory", str(tmp_path / f"w{k}"))
                   for k in range(2)]
        yield address, lambda k: kill(workers[k])
    finally:
        for program in reversed(programs):
            kill(program)


@pytest.mark.long
def test_external_cluster_equals_local_cluster_and_survives_a_lost_worker(cluster, tmp_path, capsys, nominal_once):
    address, kill_worker = cluster
    text = (SCENARIO_DIR / "montecarlo_small.toml").read_text()
    campaign_file = tmp_path / "small.toml"
    campaign_file.write_text(text.replace("chunk = 4", f"chunk = {CHUNK}"))  # eight chunks: a kill lands mid-way

    out, local = tmp_path / "external", tmp_path / "local"
    command = ["montecarlo", "--scenario", str(campaign_file), "--runs", str(RUNS), "--seed", str(SEED)]
    done_before = []

    def kill_at_the_first_chunk():
        try:
            _wait(lambda: any(out.glob("chunk-*.parquet")), 240, "first chunk file")
        finally:  # a campaign that never writes a chunk fails below on done_before
            done_before.append(len(list(out.glob("chunk-*.parquet"))))
            kill_worker(0)

    killer = threading.Thread(target=kill_at_the_first_chunk, daemon=True)
    killer.start()
    assert cli(command + ["--scheduler", address, "--out", str(out)]) == 0
    killer.join(timeout=60)
    stdout = capsys.readouterr().out
    assert done_before and done_before[0] < RUNS // CHUNK  # the worker was lost with chunks still to fly
    assert stdout.startswith(f"wrote {out}/: {RUNS} runs ({RUNS} flown now), 0 failed")

    external = read_rows(out)
    assert list(external["run"]) == list(range(RUNS))  # every run exactly once
    assert len(list(out.glob("chunk-*.parquet"))) == RUNS // CHUNK

    # the reference, on the embedded LocalCluster of one worker
    assert cli(command + ["--workers", "1", "--out", str(local)]) == 0
    reference = read_rows(local)
    assert external.keys() == reference.keys()
    for key, values in reference.items():
        if values.dtype.kind == "f":
            np.testing.assert_array_equal(external[key], values, err_msg=key)  # bit for bit, NaN where NaN
        else:
            assert list(external[key]) == list(values), key
