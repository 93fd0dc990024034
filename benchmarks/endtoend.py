"""What users run, timed whole: ``make sim`` and the 1 000-run Monte Carlo campaigns, rigid and with bending.

Both run as child processes (``python -m slosh ...``), so the wall time holds
everything a user waits for: imports, schedule, gain design, the flights, the
analysis, the figures and the files (and for the campaign the Dask cluster, the
nominal set-up, the chunks, Parquet and the report). The compiled libraries
come from the warm disk cache; nothing else is cached between runs.

Where the campaign's wall time goes is measured in a second, shorter campaign
(:data:`STAGE_RUNS` runs, the same command through ``slosh.cli.main`` in a child
process that timestamps the stages from the client's side).

The chunk size of the campaign is tuned in-process: one chunk of ``B`` runs of
the same campaign through :func:`slosh.campaign.batch.run_chunk` on one thread,
for several ``B``; runs per second and the arrays a chunk holds (its memory
bound) are recorded per ``B``.
"""

import os
import resource
import subprocess
import sys
import tempfile
import time

import numpy as np

SIM_SCENARIO = "default"
MC_SCENARIO = "montecarlo_default"
#: The campaign with the first bending mode flown (its own target, issue 19's).
MC_BENDING_SCENARIO = "montecarlo_bending"
#: Runs of the campaign (1 000, the size the targets are set for) and its workers.
MC_RUNS = int(os.environ.get("BENCH_MC_RUNS", "1000"))
MC_WORKERS = 2
#: Chunk sizes tried; the campaign file's own is what the 1 000-run campaign uses.
CHUNKS = tuple(int(c) for c in os.environ.get("BENCH_MC_CHUNKS", "4,8,16,32").split(","))
SIM_REPEATS = int(os.environ.get("BENCH_SIM_REPEATS", "3"))
#: Runs of the campaign whose stages are timed.
STAGE_RUNS = int(os.environ.get("BENCH_MC_STAGE_RUNS", "200"))


def load():
    """The 1-minute load average."""
    return os.getloadavg()[0]


def _child(cmd):
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    load0 = load()
    t0 = time.perf_counter()
    done = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if done.returncode:
        raise RuntimeError(f"{' '.join(cmd)} failed: {done.stderr.strip().splitlines()[-1]}")
    peak = max(before, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)
    return wall, load0, peak / 1024


def make_sim(repeats=SIM_REPEATS):
    """Wall time of ``python -m slosh sim --scenario default``: one warm-up, then ``repeats`` timed runs."""
    with tempfile.TemporaryDirectory() as out:
        cmd = [sys.executable, "-m", "slosh", "sim", "--scenario", SIM_SCENARIO, "--out", os.path.join(out, "sim")]
        _child(cmd)  # warms the compiled cache (a no-op when it already is)
        walls, loads = [], []
        for _ in range(repeats):
            wall, load0, _ = _child(cmd)
            walls.append(wall)
            loads.append(load0)
    return {"median": float(np.median(walls)), "min": min(walls), "max": max(walls), "wall_s": walls,
            "load_1min_before": loads, "command": "python -m slosh sim --scenario default"}


def sim_stages():
    """Where the time of ``make sim`` goes: each stage timed in a child process, in order."""
    code = """
import json, pathlib, tempfile, time
t = {}
t0 = time.perf_counter()
from slosh.gnc.autopilot import LoopConfig
from slosh.gnc.design import design
from slosh.sim import closed_loop as cl
from slosh.sim import loop as loop_mod, figures, simulation
from slosh.sim.scenario import load_scenario
from slosh.vehicle.schedule import Schedule
t["imports"] = time.perf_counter() - t0
t0 = time.perf_counter(); sc = load_scenario("default"); schedule = Schedule(sc.vehicle)
t["scenario and schedule (nominal trajectory)"] = time.perf_counter() - t0
config = LoopConfig.from_mapping(sc.autopilot | {"dt": sc.dt}, sc.source)
t0 = time.perf_counter(); gains = design(schedule, config); t["gain design (with its margins)"] = time.perf_counter() - t0
t0 = time.perf_counter(); flights = cl.run_cases(schedule, sc, loop_mod.CASES, gains, config)
t["per-step inputs and the flights of every case"] = time.perf_counter() - t0
sim = simulation.Simulation(sc, schedule, config, gains, flights, "compiled")
t0 = time.perf_counter(); data, analysis = simulation.summary(sim); t["summary (analysis)"] = time.perf_counter() - t0
with tempfile.TemporaryDirectory() as d:
    t0 = time.perf_counter()
    simulation.write_timeseries(sim, pathlib.Path(d) / "timeseries.csv")
    t["timeseries.csv"] = time.perf_counter() - t0
    t0 = time.perf_counter(); figures.write_all(sim, analysis, pathlib.Path(d)); t["figures"] = time.perf_counter() - t0
print(json.dumps(t))
"""
    import json

    load0 = load()
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return {"stages_s": json.loads(done.stdout.strip().splitlines()[-1]), "load_1min_before": load0}


def campaign(runs=MC_RUNS, workers=MC_WORKERS, scenario=MC_SCENARIO):
    """Wall time, throughput and peak memory of one whole campaign.

    The resident sets are sampled every 0.2 s over the campaign's processes (the
    client and its workers): a child's ``ru_maxrss`` would also count the pages of
    this process it was forked from.
    """
    import psutil

    with tempfile.TemporaryDirectory() as out:
        cmd = [sys.executable, "-m", "slosh", "montecarlo", "--scenario", scenario, "--runs", str(runs),
               "--workers", str(workers), "--out", os.path.join(out, "mc")]
        load0 = load()
        t0 = time.perf_counter()
        errors = open(os.path.join(out, "stderr.txt"), "w+")  # the progress bar would fill a pipe
        proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=errors, text=True)
        peak = peak_total = 0
        while proc.poll() is None:
            try:
                tree = psutil.Process(proc.pid)
                sizes = [p.memory_info().rss for p in [tree, *tree.children(recursive=True)]]
            except psutil.Error:  # a process ended between the listing and the reading
                sizes = [0]
            peak, peak_total = max(peak, *sizes), max(peak_total, sum(sizes))
            time.sleep(0.2)
        wall = time.perf_counter() - t0
        errors.seek(0)
        message = errors.read().strip().splitlines()
        errors.close()
        if proc.returncode:
            raise RuntimeError(f"{' '.join(cmd)} failed: {message[-1] if message else proc.returncode}")
    return {"runs": runs, "workers": workers, "wall_s": wall, "runs_per_s": runs / wall, "peak_rss_mb": peak / 2**20,
            "peak_rss_total_mb": peak_total / 2**20, "load_1min_before": load0, "load_1min_after": load(),
            "command": f"python -m slosh montecarlo --scenario {scenario} --runs {runs} --workers {workers}"}


def campaign_stages(runs=STAGE_RUNS, workers=MC_WORKERS):
    """Where the wall time of a campaign goes, seen from the client, in one child process."""
    code = """
import json, sys, tempfile, time
t0 = time.perf_counter()
stamps = {}
from slosh.campaign import batch, montecarlo
def timed(module, name):
    inner = getattr(module, name)
    def wrapper(*args, **kwargs):
        stamps.setdefault(name + " start", time.perf_counter() - t0)
        result = inner(*args, **kwargs)
        stamps[name + " end"] = time.perf_counter() - t0
        return result
    setattr(module, name, wrapper)
for module, name in ((montecarlo, "execute"), (batch, "nominal"), (montecarlo, "_connect"), (montecarlo, "_write_chunk"),
                     (montecarlo, "report"), (montecarlo, "_close")):
    timed(module, name)
from slosh.cli import main
with tempfile.TemporaryDirectory() as out:
    main(["montecarlo", "--scenario", sys.argv[1], "--runs", sys.argv[2], "--workers", sys.argv[3], "--out", out + "/mc"])
stamps["main end"] = time.perf_counter() - t0
print(json.dumps(stamps))
"""
    import json

    load0 = load()
    t0 = time.perf_counter()
    done = subprocess.run([sys.executable, "-c", code, MC_SCENARIO, str(runs), str(workers)], capture_output=True,
                          text=True, check=True)
    wall = time.perf_counter() - t0
    s = json.loads(done.stdout.strip().splitlines()[-1])
    stages = {
        "start-up, imports, campaign file": s["execute start"],
        "nominal set-up in the client (schedule, gains, placement, PID-alone flight)": s["nominal end"] - s["nominal start"],
        "cluster start and worker imports (alongside the nominal set-up)": s["_connect end"] - s["_connect start"],
        "nominal to the workers, first chunk flown (library loaded)": s["_write_chunk start"] - max(s["nominal end"],
                                                                                                     s["_connect end"]),
        "the other chunks": s["_write_chunk end"] - s["_write_chunk start"],
        "report (summary, figures) while the cluster shuts down": s["report end"] - s["report start"],
        "cluster shut-down (alongside the report)": s["_close end"] - s["_close start"],
        "interpreter exit": wall - s["main end"],
    }
    return {"runs": runs, "workers": workers, "wall_s": wall, "stages_s": stages, "load_1min_before": load0,
            "load_1min_after": load()}


def chunk_sizes(sizes=CHUNKS):
    """Runs per second of one chunk of ``B`` runs on one thread, set-up excluded, for each ``B``."""
    import dataclasses

    from slosh.campaign import batch
    from slosh.campaign.dispersion import load_campaign

    base = load_campaign(MC_SCENARIO)
    t0 = time.perf_counter()
    nom = batch.nominal(base)
    setup_s = time.perf_counter() - t0
    rows = {}
    for size in sizes:
        nom_b = dataclasses.replace(nom, campaign=dataclasses.replace(base, chunk=size))
        t0 = time.perf_counter()
        batch.run_chunk(nom_b, base.seed, 0, size)  # builds or loads the width-B library
        first = time.perf_counter() - t0
        t0 = time.perf_counter()
        batch.run_chunk(nom_b, base.seed, 1, 2 * size)
        wall = time.perf_counter() - t0
        n_s, n_in, steps = nom.x0.size, nom.inputs.shape[1], nom.t.size
        arrays_mb = size * steps * (n_s + n_in + 7) * 8 / 2**20
        rows[str(size)] = {"runs": size, "wall_s": wall, "runs_per_s": size / wall, "first_chunk_s": first,
                           "chunk_arrays_mb": arrays_mb, "load_1min_after": load()}
    return {"nominal_setup_s": setup_s, "file_chunk": base.chunk, "flight_s": float(nom.t.size * base.scenario.dt),
            "sizes": rows}


if __name__ == "__main__":
    import json

    print(json.dumps({"chunks": chunk_sizes(), "campaign": campaign(), "campaign_stages": campaign_stages(),
                      "campaign_bending": campaign(scenario=MC_BENDING_SCENARIO)}, indent=2))
