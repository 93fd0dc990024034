"""A Monte Carlo campaign timed with 1 and 2 Dask workers (issue 7's measure).

Runs ``python -m slosh montecarlo`` as a child process, so the wall time holds
everything a user waits for (cluster start, nominal set-up, compilation from a
warm cache, chunks, report). The peak resident set is the largest of the
process tree's members (``RUSAGE_CHILDREN`` after each run).
"""

import os
import resource
import subprocess
import sys
import tempfile
import time

SCENARIO = "montecarlo_default"


def campaign(runs, workers):
    """Wall time, runs per second and peak memory of one campaign."""
    with tempfile.TemporaryDirectory() as out:
        cmd = [sys.executable, "-m", "slosh", "montecarlo", "--scenario", SCENARIO, "--runs", str(runs),
               "--workers", str(workers), "--out", os.path.join(out, "mc")]
        before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
        t0 = time.perf_counter()
        done = subprocess.run(cmd, capture_output=True, text=True)
        wall = time.perf_counter() - t0
        if done.returncode:
            raise RuntimeError(f"{' '.join(cmd)} failed: {done.stderr.strip().splitlines()[-1]}")
        peak = max(before, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)
    return {"runs": runs, "workers": workers, "wall_s": wall, "runs_per_s": runs / wall,
            "peak_rss_mb": peak / 1024, "command": "python " + " ".join(cmd[1:8])}


def run_all(runs):
    """The campaign on 1 then 2 workers, with the parallel efficiency."""
    one, two = campaign(runs, 1), campaign(runs, 2)
    speedup = two["runs_per_s"] / one["runs_per_s"]
    return {"montecarlo": {"1_worker": one, "2_workers": two, "speedup_2_workers": speedup,
                           "parallel_efficiency": speedup / 2}}
