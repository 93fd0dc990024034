"""``make bench``: time the project and write BENCHMARKS.md and benchmarks/results.json.

Every figure is the median over repeated runs in this one invocation, with the
spread (min-max), so ratios are measured side by side on the same machine.
"""

import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import casadi as ca
import numpy as np

from common import REPEATS, typical_point
from common import timed as timed_with_result
from slosh.plant import Plant

ROOT = Path(__file__).resolve().parent.parent
#: Whole plant-only runs in the thread-parallel batch. 1 000 runs x 15 000 steps
#: x 5 repeats x (1 + 2 threads) take about 5 minutes here, half of the budget of
#: ``make bench``, so the default is 200 (override: BENCH_BATCH_RUNS).
BATCH_RUNS = int(os.environ.get("BENCH_BATCH_RUNS", "200"))


def timed(fn, repeats=REPEATS):
    """Median and spread of ``fn()`` wall times, in seconds."""
    return timed_with_result(fn, repeats)[0]


def manifest_ops(manifest, n):
    """Op counts of the ``n``-mode model from ``manifest.json`` (both layouts the generator has used)."""
    if "models" in manifest:
        return manifest["models"][str(n)]["ops"]
    return manifest["files"][f"plant_{n}.py"]["ops"]


def derive_times(tmp):
    """``python -m slosh.derive N`` wall time, process start included, and op counts.

    The plants are generated into ``tmp/g<N>``, where the 4-mode one is reused.
    """
    rows = {}
    for n in (1, 2, 3, 4):
        out = Path(tmp) / f"g{n}"
        cmd = [sys.executable, "-m", "slosh.derive", "--out", str(out), str(n)]
        stats = timed(lambda: subprocess.run(cmd, check=True, capture_output=True))
        manifest = json.loads((out / "manifest.json").read_text())
        stats["ops"] = manifest_ops(manifest, n)
        rows[n] = stats
    return rows


def rhs_times():
    """One rhs evaluation per backend, single and per column of a 1000-column batch."""
    rows = {}
    for n in (1, 2, 3):
        plant = Plant(modes=n)
        x, u, p = typical_point(plant)
        loops = 2000
        batch = 1000
        X, U, P = (np.repeat(a[:, None], batch, axis=1) for a in (x, u, p))
        mapped = plant.casadi_rhs.map(batch)
        rows[n] = {
            "numpy_single_us": timed(lambda: [plant.rhs(x, u, p) for _ in range(loops)])["median"] / loops * 1e6,
            "numpy_batch_per_column_us": timed(lambda: plant.rhs(X, U, P))["median"] / batch * 1e6,
            "casadi_vm_call_us": timed(lambda: [plant.casadi_rhs(x, u, p) for _ in range(loops)])["median"]
            / loops * 1e6,
            "casadi_vm_map_per_column_us": timed(lambda: mapped(X, U, P))["median"] / batch * 1e6,
            "casadi_instructions": plant.casadi_rhs.n_instructions(),
        }
    return rows


def machine():
    """Machine, interpreter and library versions, and the C compiler of :mod:`slosh.compiled`."""
    from importlib.metadata import version

    from slosh.compiled import FLAGS, find_compiler

    cpu = platform.processor() or platform.machine()
    try:
        cpu = next(line.split(":", 1)[1].strip() for line in Path("/proc/cpuinfo").read_text().splitlines()
                   if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    cc = find_compiler()
    cc_version = subprocess.run([cc, "--version"], capture_output=True, text=True).stdout.splitlines()[0] if cc else None
    return {
        "cpu": cpu,
        "cpus": os.cpu_count(),
        "platform": platform.platform(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "casadi": ca.__version__,
        "sympy": version("sympy"),
        "pydy": version("pydy"),
        "cython": version("cython"),
        "c_compiler": f"{cc_version} ({cc} {' '.join(FLAGS)})" if cc else "none (CasADi VM fallback)",
    }


def load():
    """The 1-minute load average: other work on the machine skews the 2-thread figure."""
    try:
        return os.getloadavg()[0]
    except OSError:
        return None


TARGETS = [
    ("speedup_vs_pydy_cython", ">= 20", "closed loop per step, PyDy cython peer / ours compiled"),
    ("parallel_speedup_2_workers", ">= 1.6", "batch throughput, 2 threads / 1 thread"),
    ("make derive, 1 mode", "<= 15 s", "wall time of `python -m slosh.derive --out DIR 1`"),
]


def fmt_check(r):
    return "reference" if "check" not in r else f"{r['check']:.1e} ({'ok' if r['check'] <= 1e-6 else 'MISMATCH'})"


def summarize(results):
    """Add the derived batch figures to ``results`` (from the recorded wall times)."""
    batch = results["plant_batch"]
    w1, w2 = batch["workers"]["1"], batch["workers"]["2"]
    results["parallel_speedup_2_workers_plant_paired_median"] = batch["paired_speedup_median"]
    results["parallel_speedup_2_workers_plant_best_of_repeats"] = w1["min"] / w2["min"]
    return results


def parallel_status(results):
    """Met or missed, and when missed whether the threads were starved of CPU."""
    par = results["parallel_speedup_2_workers_plant"]
    if par >= 1.6:
        return "plant-only met"
    cpus = results["plant_batch"]["workers"]["2"]["cpu_per_wall"]
    paired = results["parallel_speedup_2_workers_plant_paired_median"]
    best = results["parallel_speedup_2_workers_plant_best_of_repeats"]
    if cpus < 1.6:
        return (f"plant-only MISSED on median throughputs in this run: the 2 threads got {cpus:.2f} CPUs "
                f"(median), the rest went to other processes; repeat-by-repeat ratio {paired:.2f}, "
                f"best of {len(results['plant_batch']['paired_speedups'])} repeats {best:.2f} (see the batch section)")
    return f"plant-only MISSED with {cpus:.2f} CPUs busy: the threads were not starved; profile the map"


def report(results):
    rk4 = results["plant_rk4"]
    setup = results["plant_rk4_setup"]
    batch = results["plant_batch"]
    limit = rk4["casadi_compiled_mapaccum"]["median"]
    derive_1 = results["derive"][1]["median"]
    par = results["parallel_speedup_2_workers_plant"]
    spd = results["speedup_plant_vs_pydy_cython"]
    lines = [
        "# Benchmarks",
        "",
        f"Written by `make bench` (`.venv/bin/python benchmarks/run.py`) on {results['date']}, "
        f"in {results['total_s'] / 60:.1f} min; "
        f"every figure is the median of {REPEATS} repeats in that one run, with the spread as min-max. "
        "The machine's figures are in `benchmarks/results.json`.",
        "",
        "## Machine",
        "",
    ]
    lines += [f"- {k}: {v}" for k, v in results["machine"].items()]
    lines += [f"- 1-minute load average at the start / before the batch / at the end: "
              + " / ".join("n/a" if v is None else f"{v:.2f}" for v in results["load"].values())]
    lines += [
        "",
        "## Targets",
        "",
        "| target | goal | measured | status |",
        "| --- | --- | --- | --- |",
        f"| `speedup_vs_pydy_cython` ({TARGETS[0][2]}) | {TARGETS[0][1]} | no closed loop yet; plant alone: "
        f"{spd:.1f} (`speedup_plant_vs_pydy_cython`) | not measured yet (plant-only proxy "
        f"{'meets' if spd >= 20 else 'misses'} it) |",
        f"| `parallel_speedup_2_workers` ({TARGETS[1][2]}) | {TARGETS[1][1]} | plant-only batch: {par:.2f} "
        f"(`parallel_speedup_2_workers_plant`) | {parallel_status(results)}; closed loop not yet |",
        f"| {TARGETS[2][0]} ({TARGETS[2][2]}) | {TARGETS[2][1]} | {derive_1:.2f} s | "
        f"{'met' if derive_1 <= 15 else 'MISSED'} |",
        "",
        f"## Plant alone: RK4, {setup['steps']} steps of {setup['h']} s, {setup['modes']} mode",
        "",
        "The same initial value problem for every implementation: `flight_point` in `benchmarks/rk4.py`, "
        f"8 km up at {setup['x0']['u']:.0f} m/s and {setup['x0']['w']:.0f} m/s of `w`, pitched 57 deg up, "
        f"thrust {setup['p']['T'] / 1e6:.1f} MN with `delta_p` = {setup['u']['delta_p']}, gravity, "
        f"aerodynamics with {setup['p']['wind_x']:.0f} m/s of wind, the input and parameters held constant; "
        f"150 s later the vehicle is at {-setup['final_state']['z_I'] / 1e3:.0f} km and "
        f"{setup['final_state']['u']:.0f} m/s. The centre of pressure is aft of O (`x_cp` = "
        f"{setup['p']['x_cp']} m): with it forward the uncontrolled vehicle tumbles within seconds and the "
        "trajectories of different (correct) implementations part after rounding, so they could not be "
        "compared. The code is branch-free, so the cost per step does not depend on the values.",
        "",
        "Check: the largest difference in the final state from the compiled run, each state scaled by its "
        "largest magnitude over the run; `ok` is <= 1e-6.",
        "",
        "| implementation | median s | min-max s | per step us | x the limit | check |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for r in rk4.values():
        lines.append(f"| {r['label']} | {r['median']:.3f} | {r['min']:.3f}-{r['max']:.3f} | "
                     f"{r['per_step_us']:.2f} | {r['median'] / limit:.1f} | {fmt_check(r)} |")
    ops = setup["kane_ops"]
    lines += [
        "",
        f"`speedup_plant_vs_pydy_cython` = PyDy cython loop / compiled mapaccum = **{spd:.1f}**.",
        "",
        "- The limit is the compiled `mapaccum` called through `casadi.Function.buffer()`, straight into "
        "NumPy arrays; the plain call adds the conversion of the 17 x 15 000 output to `casadi.DM` and NumPy.",
        "- Compiled with `slosh.compiled.compiled` (CasADi C code generator, the system C compiler, "
        "cached by a hash of the C).",
        "- The Python loops are one shared RK4 loop (`python_rk4`) around each `rhs`; the loop alone, with an "
        f"rhs that returns a constant array, costs {setup['python_loop_overhead_per_step_us']:.1f} us per step, "
        "the rest is four rhs calls.",
        f"- Peers: the same model written with `sympy.physics.mechanics.KanesMethod` "
        f"(`benchmarks/peer_kane.py`, body rates as generalized speeds, quaternion coordinates; built in "
        f"{setup['kane_build_s']:.1f} s; count_ops mass matrix {ops['mass_matrix']}, forcing {ops['forcing']}, "
        f"kinematics {ops['coordinate_derivatives']}), through PyDy's `generate_ode_function(..., generator="
        f"'cython')` (generated and compiled in {rk4['pydy_cython_python_loop']['generate_s']:.1f} s) and through "
        "`sympy.lambdify(..., cse=True)` NumPy of that Kane model's M, F and kinematics, with "
        "`numpy.linalg.solve`.",
        f"- Ours: CasADi rhs {setup['casadi_rhs_instructions']} instructions, one RK4 step "
        f"{setup['casadi_step_instructions']}.",
        "",
        "## Compiled RK4 step against the number of slosh modes",
        "",
        "The 4-mode plant is generated into a temporary folder (`python -m slosh.derive --out DIR 4`).",
        "",
        "| modes | states | CasADi rhs instructions | per step us (median) | min-max us |",
        "| --- | --- | --- | --- | --- |",
    ]
    for n, r in results["rk4_step_scaling"].items():
        steps = setup["steps"]
        lines.append(f"| {n} | {r['states']} | {r['rhs_instructions']} | {r['per_step_us']:.2f} | "
                     f"{r['min'] / steps * 1e6:.2f}-{r['max'] / steps * 1e6:.2f} |")
    w1, w2 = batch["workers"]["1"], batch["workers"]["2"]
    lines += [
        "",
        f"## Batch: {batch['runs']} whole plant-only runs through `map({batch['runs']}, 'thread', w)`",
        "",
        f"Each run is the compiled RK4 `fold` over {batch['steps']} steps (final state only), initial `w` spread "
        f"over +-2 m/s. {batch['runs']} runs rather than 1 000 keep `make bench` within its 10-minute budget on "
        "this machine (`BENCH_BATCH_RUNS=1000 make bench` for the full batch). Results of 1 and 2 threads "
        f"agree bitwise: {batch['threads_agree_bitwise']}.",
        "",
        "The two thread counts alternate within each repeat; CPU/wall is the process CPU time over the "
        "wall time (2.0 = both threads busy all the time; less = the threads waited for the CPUs, which "
        "other processes on this shared machine were using).",
        "",
        "| threads | median s | min-max s | runs/s | CPU/wall |",
        "| --- | --- | --- | --- | --- |",
        f"| 1 | {w1['median']:.2f} | {w1['min']:.2f}-{w1['max']:.2f} | {w1['runs_per_s']:.1f} | "
        f"{w1['cpu_per_wall']:.2f} |",
        f"| 2 | {w2['median']:.2f} | {w2['min']:.2f}-{w2['max']:.2f} | {w2['runs_per_s']:.1f} | "
        f"{w2['cpu_per_wall']:.2f} |",
        "",
        f"`parallel_speedup_2_workers_plant` = **{par:.2f}**, the ratio of the median throughputs. "
        f"Median of the repeat-by-repeat ratios (`_paired_median`): {batch['paired_speedup_median']:.2f} "
        "(" + ", ".join(f"{v:.2f}" for v in batch["paired_speedups"]) + "); fastest 1-thread over fastest "
        f"2-thread repeat (`_best_of_repeats`): {results['parallel_speedup_2_workers_plant_best_of_repeats']:.2f}. "
        "1-minute load average after each repeat: "
        + ", ".join(f"{v:.1f}" for v in batch["load_1min_per_repeat"]) + ".",
        "",
        "## `make derive` (one mode count per process, all emitters)",
        "",
        "| modes | wall s (median) | min-max s | ops mass_matrix | ops forcing | ops dynamics |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for n, r in results["derive"].items():
        ops = r["ops"]
        lines.append(f"| {n} | {r['median']:.2f} | {r['min']:.2f}-{r['max']:.2f} | {ops['mass_matrix']} | "
                     f"{ops['forcing']} | {ops['dynamics']} |")
    lines += [
        "",
        "## One rhs evaluation (microseconds)",
        "",
        "| modes | NumPy single | NumPy batch, per column | CasADi VM call | CasADi VM map, per column | CasADi instructions |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for n, r in results["rhs"].items():
        lines.append(f"| {n} | {r['numpy_single_us']:.1f} | {r['numpy_batch_per_column_us']:.2f} | "
                     f"{r['casadi_vm_call_us']:.1f} | {r['casadi_vm_map_per_column_us']:.2f} | "
                     f"{r['casadi_instructions']} |")
    lines += ["", *results.get("notes", []), ""]
    return "\n".join(lines)


def main():
    import rk4

    t_start = time.perf_counter()
    results = {"machine": machine(), "date": time.strftime("%Y-%m-%d %H:%M %Z"), "load": {"start": load()}}
    with tempfile.TemporaryDirectory() as tmp:
        print("timing make derive for 1-4 modes ...", flush=True)
        results["derive"] = derive_times(tmp)
        print("timing rhs evaluations ...", flush=True)
        results["rhs"] = rhs_times()
        print("timing plant RK4 loops ...", flush=True)
        results.update(rk4.run_all(REPEATS, BATCH_RUNS, Path(tmp) / "g4", on_batch=lambda: results["load"]
                                   .__setitem__("before_batch", load())))
    results["load"]["end"] = load()
    results["total_s"] = time.perf_counter() - t_start
    summarize(results)
    (ROOT / "benchmarks" / "results.json").write_text(json.dumps(results, indent=2) + "\n")
    (ROOT / "BENCHMARKS.md").write_text(report(results))
    print(report(results))


if __name__ == "__main__":
    main()
