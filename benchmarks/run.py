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
from endtoend import MC_SCENARIO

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
    try:
        blas = np.show_config(mode="dicts")["Build Dependencies"]["blas"]
        blas = f"{blas['name']} {blas['version']}"
    except (KeyError, TypeError):
        blas = "unknown"
    threads = os.environ.get("OPENBLAS_NUM_THREADS")
    blas += f", OPENBLAS_NUM_THREADS={threads}" if threads else ", OPENBLAS_NUM_THREADS unset (one thread per CPU)"
    cc_version = subprocess.run([cc, "--version"], capture_output=True, text=True).stdout.splitlines()[0] if cc else None
    return {
        "cpu": cpu,
        "cpus": os.cpu_count(),
        "platform": platform.platform(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "numpy_blas": blas,
        "scipy": version("scipy"),
        "control": version("control"),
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
    ("closed_loop_over_limit", "<= 1.5", "compiled closed loop, 150 s / compiled plant-only RK4 over the same "
     "15 000 steps, 2 modes"),
    ("speedup_vs_pydy_cython", ">= 20", "per step: PyDy cython plant-only RK4 loop / our compiled closed loop"),
    ("parallel_speedup_2_workers", ">= 1.6", "closed-loop flights per second, 2 threads / 1 thread"),
    ("make derive, 1 mode", "<= 15 s", "wall time of `python -m slosh.derive --out DIR 1`"),
    ("1 000 pitch TF queries", "<= 50 ms", "`pitch_coefficients` over 1 000 flight times, vectorized"),
    ("make sim", "<= 10 s", "`python -m slosh sim --scenario default` (the first bending mode flown), compiled cache "
     "warm, all cases, analysis and figures, median wall time"),
    ("run_over_kernel", "<= 2", "`run(..., 'compiled')` per 150 s flight / the compiled whole-flight kernel"),
    ("Monte Carlo 1 000 x 150 s", "<= 60 s", "`python -m slosh montecarlo --scenario montecarlo_default "
     "--runs 1000 --workers 2`, set-up included"),
    ("campaign_over_batch", ">= 0.7", "campaign flight-seconds per second / compiled batch (2 threads) "
     "flight-seconds per second, same run"),
    ("Monte Carlo 1 000 x 150 s with one bending mode", "<= 75 s", "`python -m slosh montecarlo --scenario "
     "montecarlo_bending --runs 1000 --workers 2`, set-up and the per-run bending margins included"),
]


def status(ok):
    return "met" if ok else "MISSED"


def fmt_check(r):
    if r.get("no_check"):
        return "-"
    return "reference" if "check" not in r else f"{r['check']:.1e} ({'ok' if r['check'] <= 1e-6 else 'MISMATCH'})"


def summarize(results):
    """Add the derived batch figures to ``results`` (from the recorded wall times)."""
    batch = results["plant_batch"]
    w1, w2 = batch["workers"]["1"], batch["workers"]["2"]
    results["parallel_speedup_2_workers_plant_paired_median"] = batch["paired_speedup_median"]
    results["parallel_speedup_2_workers_plant_best_of_repeats"] = w1["min"] / w2["min"]
    results["speedup_vs_pydy_cython_1_mode_peer"] = (results["plant_rk4"]["pydy_cython_python_loop"]["per_step_us"]
                                                     / results["closed_loop"]["compiled_whole_mapaccum"]["per_step_us"])
    mc, fb = results["end_to_end"]["campaign"], results["flight_batch"]
    flight_s = results["end_to_end"]["chunks"]["flight_s"]
    results["campaign_over_batch"] = (mc["runs_per_s"] * flight_s) / (fb["workers"]["2"]["runs_per_s"] * fb["flight_s"])
    return results


def parallel_status(speedup, cpu_per_wall, paired, best, repeats, what):
    """Met or missed, and when missed whether the threads were starved of CPU."""
    if speedup >= 1.6:
        return f"{what} met"
    if cpu_per_wall < 1.6:
        return (f"{what} MISSED on median throughputs in this run: the 2 threads got {cpu_per_wall:.2f} CPUs "
                f"(median), the rest went to other processes; repeat-by-repeat ratio {paired:.2f}, "
                f"best of {repeats} repeats {best:.2f}")
    return f"{what} MISSED with {cpu_per_wall:.2f} CPUs busy: the threads were not starved; profile the map"


def closed_loop_lines(results):
    """The closed-loop sections of BENCHMARKS.md."""
    rows, setup, prof = results["closed_loop"], results["closed_loop_setup"], results["closed_loop_profile"]
    limit = setup["plant_limit_2_modes_s"]
    peer1, peer2 = results["plant_rk4"]["pydy_cython_python_loop"], results["pydy_cython_2_modes"]
    steps = setup["steps"]
    lines = [
        f"## Closed loop: {setup['flight_s']:.0f} s of `scenarios/default.toml`, case `{setup['case']}`, "
        f"{steps} steps of {setup['dt']} s",
        "",
        f"The whole loop of `slosh.sim.loop.step`: the 6-DOF plant with {setup['modes']} slosh modes and the "
        "second-order TVC actuator under RK4, gyro and bending rate filters, the online reference model, the "
        f"two adaptive notches, attitude error and PID; {setup['states']} loop states and {setup['inputs_per_step']} "
        "precomputed inputs per step. The per-step inputs (`flight_inputs`) of the 150 s flight are computed once "
        f"before the loop timings ({setup['flight_inputs_s']:.1f} s; `design` of the gain schedule "
        f"{setup['design_s']:.1f} s and `scenario_placement` of the notch's shape and lines {setup['placement_s']:.1f} s, both "
        "once per scenario and passed to `run`). The limit is the compiled plant-only 2-mode RK4 `mapaccum` over the same "
        f"{steps} steps from the section below, measured in this run: {limit:.3f} s "
        f"({setup['plant_limit_2_modes_per_step_us']:.2f} us per step).",
        "",
        "Check: the final loop state against the whole-flight `mapaccum`, each state scaled by its largest "
        "magnitude over the flight; `ok` is <= 1e-6.",
        "",
        "| implementation | median s | min-max s | per step us | x the limit | check |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for r in rows.values():
        lines.append(f"| {r['label']} | {r['median']:.3f} | {r['min']:.3f}-{r['max']:.3f} | "
                     f"{r['per_step_us']:.2f} | {r['median'] / limit:.2f} | {fmt_check(r)} |")
    ours = rows["compiled_whole_mapaccum"]
    chunks, plain = rows["compiled_chunks_buffer"], rows["compiled_chunks_plain"]
    cl, no_plant = prof["closed_loop_step"], prof["closed_loop_step_without_plant"]
    lines += [
        "",
        f"- `closed_loop_over_limit` = whole-flight mapaccum / plant-only limit = "
        f"**{results['closed_loop_over_limit']:.2f}**; the 150 chunk calls through the buffer "
        f"(`closed_loop_chunks_over_limit`): {results['closed_loop_chunks_over_limit']:.2f}; the loop of `run`, "
        f"plain calls (`closed_loop_run_loop_over_limit`): {results['closed_loop_run_loop_over_limit']:.2f}.",
        f"- `speedup_vs_pydy_cython` = PyDy cython plant-only RK4 loop with the same 2 slosh modes "
        f"({peer2['per_step_us']:.1f} us per step, check {fmt_check(peer2)}; model built in "
        f"{peer2['kane_build_s']:.1f} s, cython generated and compiled in {peer2['generate_s']:.1f} s) / our "
        f"compiled closed loop ({ours['per_step_us']:.2f} us per step) = **{results['speedup_vs_pydy_cython']:.1f}**; "
        f"against the 1-mode peer of the plant section ({peer1['per_step_us']:.1f} us per step): "
        f"{results['speedup_vs_pydy_cython_1_mode_peer']:.1f}.",
        f"- Compiled C: the whole-flight `mapaccum` built and compiled (or loaded from the cache) in "
        f"{setup['whole_mapaccum_build_s']:.1f} s, the {100}-step `compiled_flight` in "
        f"{setup['chunk_function_build_or_load_s']:.1f} s.",
        f"- `run(..., backend='numpy')` was not timed whole: it is `flight_inputs` plus the NumPy loop above, "
        f"about {(setup['flight_inputs_s'] + rows['numpy_step_loop']['median']):.0f} s (timed over its first "
        "steps and scaled: the cost per step does not depend on the length).",
        "",
        "### Where the time goes",
        "",
        "CasADi SX instruction counts (`n_instructions()`, by operation):",
        "",
        "| function | instructions | add/sub/mul | div | sqrt | sin+cos | acos | fmin+fmax | if_else_zero |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for name, label in (("closed_loop_step", "closed-loop step"),
                        ("closed_loop_step_without_plant", "closed-loop step, plant rhs replaced by 0"),
                        ("plant_rk4_step", "plant-only RK4 step, 2 modes"), ("plant_rhs", "plant rhs, 2 modes")):
        h = prof[name]
        lines.append(f"| {label} | {h['total']} | {h['add_sub_mul']} | {h.get('div', 0)} | {h.get('sqrt', 0)} | "
                     f"{h.get('sin', 0) + h.get('cos', 0)} | {h.get('acos', 0)} | "
                     f"{h.get('fmin', 0) + h.get('fmax', 0)} | {h.get('if_else_zero', 0)} |")
    wp = prof["without_plant_mapaccum"]
    lines += [
        "",
        f"The step is {cl['total']} instructions against {prof['plant_rhs_x4']} for four plant rhs evaluations "
        f"({cl['total'] / prof['plant_rhs_x4']:.2f} x) and {prof['plant_rk4_step']['total']} for the plant-only "
        f"RK4 step: the autopilot, filters, reference model, notches and actuator add {no_plant['total']} "
        f"instructions, and compiled alone (the plant rhs replaced by zeros, the same whole-flight `mapaccum`) "
        f"they cost {wp['per_step_us']:.2f} us per step ({wp['min'] / steps * 1e6:.2f}-"
        f"{wp['max'] / steps * 1e6:.2f}). The rest is the plant, as in the limit; the compiled closed loop is "
        f"bound by the plant's arithmetic. Outside the compiled code: plain calls would convert the "
        f"{setup['states']} x 100 states and 7 x 100 outputs of each chunk to `casadi.DM` and NumPy, "
        f"{(plain['median'] - chunks['median']) / steps * 1e6:.1f} us per step, more than the loop itself; `run` "
        "calls through `Function.buffer()` instead (`closed_loop.fly_chunks`). The per-step inputs "
        f"(`flight_inputs`, {setup['flight_inputs_s']:.2f} s in the setup) take the reference model's ZOH "
        "matrices (`expm`) every 0.5 s and interpolate them per step; `run` costs "
        f"{results['run_over_kernel']:.2f} x the whole-flight kernel.",
        "",
    ]
    fb, nb = results["flight_batch"], results["flight_batch_numpy"]
    w1, w2 = fb["workers"]["1"], fb["workers"]["2"]
    lines += [
        f"## Closed-loop batch: {fb['flights']} flights of {fb['flight_s']:.0f} s through "
        f"`map({fb['flights']}, 'thread', w)`",
        "",
        f"The compiled {100}-step `compiled_flight` function mapped over {fb['flights']} flights, one buffer call "
        f"per chunk from Python ({fb['steps'] // 100} calls); flight `b` has the scenario's inputs with gyro "
        f"and navigation noise drawn from seed {fb['first_seed']} + `b`. The first {fb['flight_s']:.0f} s of the flight rather "
        f"than 150 s keep `make bench` within its 10-minute budget (`BENCH_FLIGHT_BATCH_S=150 make bench`; "
        f"`BENCH_FLIGHT_BATCH` sets the count). Results of 1 and 2 threads agree bitwise: "
        f"{fb['threads_agree_bitwise']}; flight 0 equals the single flight bitwise: "
        f"{fb['flight_0_equals_single_flight']}. The Python assembly of each chunk's inputs for all flights "
        f"(serial) took {w1['assembly_s_median']:.3f} s of each 1-thread repeat.",
        "",
        "| threads | median s | min-max s | flights/s | CPU/wall |",
        "| --- | --- | --- | --- | --- |",
        f"| 1 | {w1['median']:.2f} | {w1['min']:.2f}-{w1['max']:.2f} | {w1['runs_per_s']:.1f} | "
        f"{w1['cpu_per_wall']:.2f} |",
        f"| 2 | {w2['median']:.2f} | {w2['min']:.2f}-{w2['max']:.2f} | {w2['runs_per_s']:.1f} | "
        f"{w2['cpu_per_wall']:.2f} |",
        "",
        f"`parallel_speedup_2_workers` = **{results['parallel_speedup_2_workers']:.2f}**, the ratio of the median "
        f"throughputs. Repeat-by-repeat ratios: " + ", ".join(f"{v:.2f}" for v in fb["paired_speedups"])
        + f" (median {fb['paired_speedup_median']:.2f}); fastest over fastest repeat: {fb['best_of_repeats']:.2f}. "
        f"1-minute load average before the batch {fb['load_1min_before']:.2f}, after each repeat: "
        + ", ".join(f"{v:.1f}" for v in fb["load_1min_per_repeat"])
        + f"; CPU time of the whole batch section {fb['cpu_s_total']:.1f} s over "
        f"{sum(w1['wall_s']) + sum(w2['wall_s']):.1f} s of timed wall time.",
        "",
        f"Batched NumPy: `step` broadcasts over a trailing batch axis (every part does; the last flight of the "
        f"batch equals its single-flight NumPy run bitwise: {nb['last_flight_equals_single_flight']}). "
        f"{nb['flights']} flights of {nb['flight_s']:.0f} s ({nb['steps']} steps) take {nb['median']:.2f} s "
        f"({nb['min']:.2f}-{nb['max']:.2f}), {nb['per_flight_step_us']:.1f} us per flight and step, against "
        f"{w1['median'] / fb['flights'] / fb['steps'] * 1e6:.2f} us compiled on 1 thread; one thread only.",
        "",
    ]
    pq, lin = results["pitch_queries"], results["linearize"]
    lines += [
        "## Linear models",
        "",
        "| what | median ms | min-max ms |",
        "| --- | --- | --- |",
    ]
    for label, r in ((f"`Schedule('default').params(t)` and `.speed(t)` at {pq['queries']} times",
                      pq["schedule_params_and_speed"]),
                     (f"`pitch_coefficients(p, u0, {pq['modes']})` over the {pq['queries']} columns "
                      f"({'closed form' if pq['closed_form'] else 'numeric: eigenvalues of E^-1 A'})",
                      pq["pitch_coefficients"]),
                     (f"{pq['queries']} `control.TransferFunction` objects from those coefficients "
                      "(`control.tf` each)", pq["transfer_function_objects"]),
                     (f"`linearize(Schedule('default'), {lin['t']})`, functions built", lin)):
        lines.append(f"| {label} | {r['median'] * 1e3:.1f} | {r['min'] * 1e3:.1f}-{r['max'] * 1e3:.1f} |")
    lines += ["", f"The first `linearize` call on a fresh `Schedule` takes {lin['first_call_fresh_schedule_s']:.2f} s.",
              ""]
    return lines


def report(results):
    rk4 = results["plant_rk4"]
    setup = results["plant_rk4_setup"]
    batch = results["plant_batch"]
    limit = rk4["casadi_compiled_mapaccum"]["median"]
    derive_1 = results["derive"][1]["median"]
    par = results["parallel_speedup_2_workers_plant"]
    spd = results["speedup_plant_vs_pydy_cython"]
    over = results["closed_loop_over_limit"]
    cl_spd = results["speedup_vs_pydy_cython"]
    cl_spd_1 = results["speedup_vs_pydy_cython_1_mode_peer"]
    cl_par = results["parallel_speedup_2_workers"]
    fb = results["flight_batch"]
    tf_ms = results["pitch_queries"]["pitch_coefficients"]["median"] * 1e3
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
    lines += ["- 1-minute load average at the start / before the plant batch / before the closed-loop "
              "batch / at the end: "
              + " / ".join("n/a" if v is None else f"{v:.2f}" for v in results["load"].values())]
    lines += [
        "",
        "## Targets",
        "",
        "| target | goal | measured | status |",
        "| --- | --- | --- | --- |",
        f"| `closed_loop_over_limit` ({TARGETS[0][2]}) | {TARGETS[0][1]} | {over:.2f} | {status(over <= 1.5)} |",
        f"| `speedup_vs_pydy_cython` ({TARGETS[1][2]}) | {TARGETS[1][1]} | {cl_spd:.1f} (1-mode peer: "
        f"{cl_spd_1:.1f}; plant alone against plant alone, 1 mode: {spd:.1f}) | {status(cl_spd >= 20)} |",
        f"| `parallel_speedup_2_workers` ({TARGETS[2][2]}) | {TARGETS[2][1]} | {cl_par:.2f} "
        f"(plant-only batch: {par:.2f}) | "
        + parallel_status(cl_par, fb["workers"]["2"]["cpu_per_wall"], fb["paired_speedup_median"],
                          fb["best_of_repeats"], fb["repeats"], "closed loop")
        + "; " + parallel_status(par, batch["workers"]["2"]["cpu_per_wall"], batch["paired_speedup_median"],
                                 results["parallel_speedup_2_workers_plant_best_of_repeats"],
                                 len(batch["paired_speedups"]), "plant-only") + " |",
        f"| {TARGETS[3][0]} ({TARGETS[3][2]}) | {TARGETS[3][1]} | {derive_1:.2f} s | {status(derive_1 <= 15)} |",
        f"| {TARGETS[4][0]} ({TARGETS[4][2]}) | {TARGETS[4][1]} | {tf_ms:.1f} ms | {status(tf_ms <= 50)} |",
        *end_to_end_targets(results),
        "",
        *closed_loop_lines(results),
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
        "## Compiled RK4 step against the number of modes",
        "",
        "The 4-mode plant is generated into a temporary folder (`python -m slosh.derive --out DIR 4`). The "
        "flexible rows are the 2-mode plant with 1 and 2 bending modes (`Plant(2, k)`, the default vehicle's "
        "first mode near max q; their input also carries the gimbal accelerations). The step's cost per state "
        "is the last column: a bending mode costs more than a slosh mode, since it couples to every slosh mass "
        "and to the thrust.",
        "",
        "| modes | states | CasADi rhs instructions | per step us (median) | min-max us | us per state |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for n, r in results["rk4_step_scaling"].items():
        steps = setup["steps"]
        lines.append(f"| {n} | {r['states']} | {r['rhs_instructions']} | {r['per_step_us']:.2f} | "
                     f"{r['min'] / steps * 1e6:.2f}-{r['max'] / steps * 1e6:.2f} | "
                     f"{r['per_step_us'] / r['states']:.3f} |")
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


def end_to_end_targets(results):
    """The target rows of the end-to-end speed: what users run against the compiled kernel."""
    e = results["end_to_end"]
    sim, mc, bending = e["make_sim"], e["campaign"], e["campaign_bending"]
    rk = results["run_over_kernel"]
    ratio = results["campaign_over_batch"]
    return [
        f"| {TARGETS[5][0]} ({TARGETS[5][2]}) | {TARGETS[5][1]} | {sim['median']:.1f} s (load "
        f"{np.median(sim['load_1min_before']):.1f}) | {status(sim['median'] <= 10)} |",
        f"| `{TARGETS[6][0]}` ({TARGETS[6][2]}) | {TARGETS[6][1]} | {rk:.2f} | {status(rk <= 2)} |",
        f"| {TARGETS[7][0]} ({TARGETS[7][2]}) | {TARGETS[7][1]} | {mc['wall_s']:.1f} s (load "
        f"{mc['load_1min_before']:.1f}) | {status(mc['wall_s'] <= 60)} |",
        f"| `{TARGETS[8][0]}` ({TARGETS[8][2]}) | {TARGETS[8][1]} | {ratio:.2f} | {status(ratio >= 0.7)} |",
        f"| {TARGETS[9][0]} ({TARGETS[9][2]}) | {TARGETS[9][1]} | {bending['wall_s']:.1f} s (load "
        f"{bending['load_1min_before']:.1f}) | {status(bending['wall_s'] <= 75)} |",
    ]


def _missed_lines(results):
    """Where the end-to-end targets are missed in this run, from the measured stages; empty if none is."""
    e = results["end_to_end"]
    sim, mc, fb = e["make_sim"], e["campaign"], results["flight_batch"]
    missed = []
    if sim["median"] > 10:
        stages = sorted(e["sim_stages"]["stages_s"].items(), key=lambda kv: -kv[1])[:3]
        missed.append("- `make sim`: the largest stages below are " + ", ".join(f"{k} {v:.2f} s" for k, v in stages)
                      + f" (load {np.median(sim['load_1min_before']):.1f}).")
    if results["run_over_kernel"] > 2:
        missed.append(f"- `run_over_kernel`: {results['run_over_kernel']:.2f}; the per-step inputs and the envelope "
                      "check outside the kernel.")
    if mc["wall_s"] > 60 or results["campaign_over_batch"] < 0.7:
        missed.append(f"- the campaign: it ran at a load of {mc['load_1min_before']:.1f}-{mc['load_1min_after']:.1f} "
                      f"on 2 cores, the compiled batch it is compared with at {fb['load_1min_before']:.1f}. The chunk "
                      "table below gives the per-run cost on one thread, set-up excluded.")
    bending = e["campaign_bending"]
    if bending["wall_s"] > 75:
        missed.append(f"- the campaign with bending: {bending['wall_s']:.1f} s at a load of "
                      f"{bending['load_1min_before']:.1f}-{bending['load_1min_after']:.1f}.")
    if not missed:
        return ["Every end-to-end target is met in this run.", ""]
    return ["Where the targets are missed in this run:", "", *missed, ""]


def end_to_end_lines(results):
    """The sections of what users run: ``make sim``, the campaign and its chunk size, the test suite."""
    e = results["end_to_end"]
    sim, mc, ch, bending = e["make_sim"], e["campaign"], e["chunks"], e["campaign_bending"]
    fb = results["flight_batch"]
    batch_fs = fb["workers"]["2"]["runs_per_s"] * fb["flight_s"]
    lines = [
        "",
        "## What users run",
        "",
        "Child processes, so the wall time is what a user waits for; the compiled C libraries come from the "
        "warm disk cache, nothing else is cached (a warm run designs, flies and analyses everything). The "
        "machine is shared by other developers' work: the 1-minute load average is recorded beside each "
        "figure, and absolute times on a quiet machine are shorter; the ratios are measured side by side.",
        "",
        f"- `{sim['command']}`: median **{sim['median']:.1f} s** of {len(sim['wall_s'])} runs after one warm-up "
        f"(min-max {sim['min']:.1f}-{sim['max']:.1f} s; load before each: "
        + ", ".join(f"{v:.1f}" for v in sim["load_1min_before"]) + ").",
        f"- `{mc['command']}`: **{mc['wall_s']:.1f} s**, {mc['runs_per_s']:.1f} runs/s, Dask cluster, nominal "
        f"set-up, chunks, Parquet and report included; load {mc['load_1min_before']:.1f} before, "
        f"{mc['load_1min_after']:.1f} after; peak resident set of a process {mc['peak_rss_mb']:.0f} MB.",
        f"- `{bending['command']}` (the first bending mode flown, the per-run bending margins computed): "
        f"**{bending['wall_s']:.1f} s**, {bending['runs_per_s']:.1f} runs/s; load {bending['load_1min_before']:.1f} "
        f"before, {bending['load_1min_after']:.1f} after; peak resident set of a process "
        f"{bending['peak_rss_mb']:.0f} MB.",
        f"- `campaign_over_batch` = campaign {mc['runs_per_s'] * ch['flight_s']:.0f} flight-seconds per second / the "
        f"compiled batch's {batch_fs:.0f} (2 threads, {fb['flights']} flights of {fb['flight_s']:.0f} s, same run) "
        f"= **{results['campaign_over_batch']:.2f}**.",
        "",
        *_missed_lines(results),
        "### Where the time of `make sim` goes",
        "",
        f"Each stage timed in one child process (load {e['sim_stages']['load_1min_before']:.1f} before it):",
        "",
        "| stage | s |",
        "| --- | --- |",
        *(f"| {name} | {v:.2f} |" for name, v in e["sim_stages"]["stages_s"].items()),
        f"| total | {sum(e['sim_stages']['stages_s'].values()):.2f} |",
        "",
        f"### Chunk size (one chunk of B runs of `{MC_SCENARIO}` on one thread, in-process)",
        "",
        f"The nominal set-up (schedule, design, the nominal PID-alone flight, the shared inputs) took "
        f"{ch['nominal_setup_s']:.1f} s, once per campaign. A chunk holds its runs' inputs, states and outputs "
        "(`arrays`): the memory of a worker is bounded by the chunk size. The campaign file's chunk is "
        f"{ch['file_chunk']}.",
        "",
        "| B | wall s | runs/s | arrays MB | first chunk s (library built or loaded) |",
        "| --- | --- | --- | --- | --- |",
    ]
    for size, r in ch["sizes"].items():
        lines.append(f"| {size} | {r['wall_s']:.2f} | {r['runs_per_s']:.1f} | {r['chunk_arrays_mb']:.0f} | "
                     f"{r['first_chunk_s']:.1f} |")
    durations = ROOT / "benchmarks" / "test_durations.txt"
    if durations.exists():
        lines += ["", "## Test suite", "", "`make test-durations` (pytest `--durations=10`, its own output; "
                  "the load average at its start on the first line):", "", "```",
                  *durations.read_text().strip().splitlines(), "```"]
    return lines


def estimator_lines(results):
    """The section of BENCHMARKS.md on the estimator against the Cramer-Rao bound."""
    rows = results.get("estimator_crb")
    if not rows:
        return []
    lines = ["", "## The slosh estimator against the Cramer-Rao bound (`benchmarks/estimator_crb.py`)", "",
             "A line at 1.15 times a 1 Hz pole in white noise, 200 flights; RMS frequency error of the estimate over "
             "30-40 s against the bound for one sinusoid in white noise on the estimator's 20 s of 0.1 s block means "
             "(target <= 3 at the strength of the flights, 300).", "",
             "| line strength | RMS error (Hz) | bound (Hz) | ratio | |", "| ---: | ---: | ---: | ---: | --- |"]
    for r in rows:
        verdict = "" if r["strength"] < 50 else ("met" if r["ratio"] <= 3 else "missed")
        lines.append(f"| {r['strength']:.0f} | {r['rms_hz']:.5f} | {r['bound_hz']:.5f} | {r['ratio']:.2f} | {verdict} |")
    lines.append("")
    lines.append("At strength 14, the acquisition threshold's neighbourhood, part of the flights have not acquired the "
                 "line by 30 s: the error there is detection, not estimation.")
    return lines


def main():
    import endtoend
    import estimator_crb
    import flights
    import rk4

    if sys.argv[1:] == ["--report"]:  # BENCHMARKS.md again from results.json (e.g. after make test-durations)
        results = json.loads((ROOT / "benchmarks" / "results.json").read_text())
        results["derive"] = {int(k): v for k, v in results["derive"].items()}
        (ROOT / "BENCHMARKS.md").write_text(report(results) + "\n".join(end_to_end_lines(results) + estimator_lines(results))
                                            + "\n")
        return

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
        print("timing the closed loop ...", flush=True)
        results.update(flights.run_all(REPEATS, results["rk4_step_scaling"][2], tmp))
        results["load"]["before_flight_batch"] = results["flight_batch"]["load_1min_before"]
        print("timing the linear models ...", flush=True)
        results["pitch_queries"] = flights.pitch_queries(REPEATS)
        results["linearize"] = flights.linearize_time(REPEATS)
    print("the estimator against the Cramer-Rao bound ...", flush=True)
    results["estimator_crb"] = [dict(zip(("strength", "rms_hz", "bound_hz", "ratio"), row))
                                for row in estimator_crb.main()]
    print("timing make sim ...", flush=True)
    results["end_to_end"] = {"make_sim": endtoend.make_sim(), "sim_stages": endtoend.sim_stages()}
    print("timing the campaign's chunk sizes ...", flush=True)
    results["end_to_end"]["chunks"] = endtoend.chunk_sizes()
    print(f"timing the {endtoend.MC_RUNS}-run Monte Carlo campaign on {endtoend.MC_WORKERS} workers ...", flush=True)
    results["end_to_end"]["campaign"] = endtoend.campaign()
    print(f"timing the {endtoend.MC_RUNS}-run campaign with one bending mode ...", flush=True)
    results["end_to_end"]["campaign_bending"] = endtoend.campaign(scenario=endtoend.MC_BENDING_SCENARIO)
    results["load"]["end"] = load()
    results["total_s"] = time.perf_counter() - t_start
    summarize(results)
    (ROOT / "benchmarks" / "results.json").write_text(json.dumps(results, indent=2) + "\n")
    text = report(results) + "\n".join(end_to_end_lines(results) + estimator_lines(results)) + "\n"
    (ROOT / "BENCHMARKS.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
