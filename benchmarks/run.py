"""``make bench``: time the project and write BENCHMARKS.md and benchmarks/results.json.

Every figure is the median over repeated runs in this one invocation, with the
spread (min-max), so ratios are measured side by side on the same machine.
"""

import json
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import casadi as ca
import numpy as np

from slosh.plant import Plant

ROOT = Path(__file__).resolve().parent.parent
REPEATS = 5


def timed(fn, repeats=REPEATS):
    """Median and spread of ``fn()`` wall times, in seconds."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return {"median": float(np.median(times)), "min": float(min(times)), "max": float(max(times))}


def derive_times():
    """``python -m slosh.derive N`` wall time, process start included, and op counts."""
    rows = {}
    with tempfile.TemporaryDirectory() as tmp:
        for n in (1, 2, 3, 4):
            out = Path(tmp) / f"g{n}"
            cmd = [sys.executable, "-m", "slosh.derive", "--out", str(out), str(n)]
            stats = timed(lambda: subprocess.run(cmd, check=True, capture_output=True))
            manifest = json.loads((out / "manifest.json").read_text())
            stats["ops"] = manifest["files"][f"plant_{n}.py"]["ops"]
            rows[n] = stats
    return rows


def typical_point(plant):
    """A flight-like state and parameter set."""
    values = dict(m=6.0e4, I_xx=5e4, I_yy=5e6, I_zz=5e6, T=1.8e6, x_g=-12.0, S_ref=7.07, C_A=0.3,
                  C_N_alpha=2.5, x_cp=8.0, rho=0.4, wind_x=10.0, wind_y=0.0, wind_z=0.0, g0=9.80665, R_e=6.371e6)
    for i in range(1, plant.modes + 1):
        values.update({f"m_s{i}": 4000.0, f"x_s{i}": 3.0, f"omega_y{i}": 5.0, f"omega_z{i}": 5.0,
                       f"zeta_y{i}": 0.005, f"zeta_z{i}": 0.005})
    x = np.zeros(len(plant.state_names))
    x[2], x[3], x[5], x[7], x[9], x[11] = -8000.0, np.cos(0.5), np.sin(0.5), 400.0, 5.0, -0.02
    x[13:13 + 2 * plant.modes] = 0.01
    return x, np.array([0.01, 0.0]), plant.params(**values)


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
    return {
        "python": platform.python_version(),
        "platform": platform.platform(),
        "processor": platform.processor() or platform.machine(),
        "numpy": np.__version__,
        "casadi": ca.__version__,
        "sympy": __import__("sympy").__version__,
    }


def report(results):
    lines = [
        "# Benchmarks",
        "",
        "Written by `make bench` (`python benchmarks/run.py`); medians over "
        f"{REPEATS} repeats in one run, spread as min-max.",
        "",
        "## Machine",
        "",
    ]
    lines += [f"- {k}: {v}" for k, v in results["machine"].items()]
    lines += [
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
        "Target: 1 mode in <= 15 s.",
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
    lines.append("")
    return "\n".join(lines)


def main():
    results = {"machine": machine()}
    print("timing make derive for 1-4 modes ...", flush=True)
    results["derive"] = derive_times()
    print("timing rhs evaluations ...", flush=True)
    results["rhs"] = rhs_times()
    (ROOT / "benchmarks" / "results.json").write_text(json.dumps(results, indent=2) + "\n")
    (ROOT / "BENCHMARKS.md").write_text(report(results))
    print(report(results))


if __name__ == "__main__":
    main()
