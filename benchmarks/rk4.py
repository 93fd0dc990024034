"""Plant-only RK4 benchmarks: our compiled and VM CasADi loops, our NumPy, and the sympy peers.

Every implementation integrates the same initial value problem, fixed-step RK4
with the input and the parameters held constant, and the trajectories are
checked against the compiled one so that the work compared is the same.
"""

import importlib.util
import os
import tempfile
import time
from pathlib import Path

import casadi as ca
import numpy as np
from common import timed, typical_point

from slosh.compiled import compiled

STEPS = 15_000
H = 0.01


def rk4_step_function(rhs, name):
    """``step(x, c) -> (x_next, c)`` with ``c = [u; p]`` carried along unchanged.

    Carrying ``c`` as a second accumulator lets ``mapaccum`` and ``fold`` hold the
    input and parameters constant without repeating them once per step.
    """
    n_x, n_u, n_p = (rhs.size1_in(i) for i in range(3))
    x = ca.SX.sym("x", n_x)
    c = ca.SX.sym("c", n_u + n_p)
    u, p = c[:n_u], c[n_u:]
    k1 = rhs(x, u, p)
    k2 = rhs(x + H / 2 * k1, u, p)
    k3 = rhs(x + H / 2 * k2, u, p)
    k4 = rhs(x + H * k3, u, p)
    return ca.Function(name, [x, c], [x + H / 6 * (k1 + 2 * k2 + 2 * k3 + k4), c], ["x", "c"], ["x_next", "c_next"])


def flight_function(rhs, steps=STEPS):
    """``mapaccum``: ``(x0, c) -> (X, C)``, every state of every step (``n_x`` by ``steps``)."""
    step = rk4_step_function(rhs, f"rk4_{rhs.name()}")
    return step.mapaccum(f"flight_{rhs.name()}_{steps}", steps, [0, 1], [0, 1])


def final_state_function(rhs, steps=STEPS):
    """``fold``: ``(x0, c) -> x_final``, for batches of whole runs.

    The fold runs over ``z = [x; c]`` so that ``c`` is carried, not repeated
    ``steps`` times as ``fold`` would do with a second input.
    """
    step = rk4_step_function(rhs, f"rk4_{rhs.name()}")
    n_x, n_c = step.size1_in(0), step.size1_in(1)
    z = ca.SX.sym("z", n_x + n_c)
    step_z = ca.Function(f"rk4z_{rhs.name()}", [z], [ca.vertcat(*step(z[:n_x], z[n_x:]))])
    fold = step_z.fold(steps)
    x0, c = ca.MX.sym("x0", n_x), ca.MX.sym("c", n_c)
    return ca.Function(f"final_{rhs.name()}_{steps}", [x0, c], [fold(ca.vertcat(x0, c))[:n_x]], ["x0", "c"], ["x_final"])


class BufferCall:
    """Call a ``casadi.Function`` through its zero-copy buffer into preallocated NumPy arrays.

    A plain call converts the 17 x 15 000 output into a ``casadi.DM`` and then
    into NumPy, which costs more than the integration itself; the buffer writes
    straight into the arrays.
    """

    def __init__(self, function, *args):
        self.args = [np.ascontiguousarray(a, dtype=float) for a in args]
        self.res = [np.zeros((function.size2_out(i), function.size1_out(i))) for i in range(function.n_out())]
        self.buffer, self.evaluate = function.buffer()
        for i, a in enumerate(self.args):
            self.buffer.set_arg(i, memoryview(a))
        for i, r in enumerate(self.res):
            self.buffer.set_res(i, memoryview(r))

    def __call__(self):
        self.evaluate()
        return self.res[0]  # (steps, n_x), row k = state after step k + 1


def python_rk4(rhs, x0, steps=STEPS):
    """The reference Python loop: ``rhs(x) -> x_dot``; returns ``(steps, n_x)``."""
    out = np.empty((steps, x0.size))
    x = np.array(x0, dtype=float)
    for k in range(steps):
        k1 = rhs(x)
        k2 = rhs(x + H / 2 * k1)
        k3 = rhs(x + H / 2 * k2)
        k4 = rhs(x + H * k3)
        x = x + H / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        out[k] = x
    return out


def trajectory_difference(trajectory, reference):
    """Largest difference over the final state, per component scaled by its largest magnitude on the run."""
    scale = np.maximum(np.abs(reference).max(axis=0), 1e-300)
    return float(np.max(np.abs(trajectory[-1] - reference[-1]) / scale))


def flight_point(plant):
    """The benchmark's initial value problem: ``typical_point`` with an aerodynamically stable vehicle.

    ``x_cp = -4 m`` (centre of pressure aft of O, as with fins). With the
    ``typical_point`` value ``x_cp = +8 m`` the uncontrolled vehicle diverges at
    about 1/s and tumbles, and over 150 s rounding differences grow past any
    tolerance, so trajectories could not be compared. The operation count per
    step, hence the cost, is the same.
    """
    x, u, p = typical_point(plant)
    p = p.copy()
    p[list(plant.param_names).index("x_cp")] = -4.0
    return x, u, p


def plant_rk4(plant, repeats, tmp):
    """Time every implementation of the 1-mode plant RK4 loop; check the trajectories."""
    from peer_kane import kane_model, kane_order, plant_order

    n = plant.modes
    x0, u, p = flight_point(plant)
    c = np.concatenate([u, p])
    rows = {}

    vm = flight_function(plant.casadi_rhs)
    native = compiled(vm)
    stats, reference = timed(BufferCall(native, x0, c), repeats)
    reference = reference.copy()
    rows["casadi_compiled_mapaccum"] = dict(stats, label="CasADi mapaccum, compiled C (the limit)")

    stats, traj = timed(lambda: np.array(native(x0, c)[0]).T, repeats)
    rows["casadi_compiled_mapaccum_plain_call"] = dict(
        stats, label="CasADi mapaccum, compiled C, plain call (output via casadi.DM)",
        check=trajectory_difference(traj, reference))

    stats, traj = timed(BufferCall(vm, x0, c), repeats)
    rows["casadi_vm_mapaccum"] = dict(stats, label="CasADi mapaccum, VM", check=trajectory_difference(traj, reference))

    stats, traj = timed(lambda: python_rk4(lambda x: plant.rhs(x, u, p), x0), repeats)
    rows["numpy_python_loop"] = dict(stats, label="slosh NumPy module, Python RK4 loop",
                                     check=trajectory_difference(traj, reference))

    t0 = time.perf_counter()
    kane = kane_model(n)
    build_s = time.perf_counter() - t0
    assert [str(s) for s in kane.constants] == list(plant.param_names)
    to_kane, to_plant = kane_order(n), plant_order(n)
    t0 = time.perf_counter()
    (Path(tmp) / "pydy").mkdir()
    pydy_rhs = kane.pydy_rhs("cython", tmp_dir=str(Path(tmp) / "pydy"))
    pydy_gen_s = time.perf_counter() - t0
    stats, traj = timed(lambda: python_rk4(lambda x: pydy_rhs(x, 0.0, u, p).copy(), x0[to_kane]), repeats)
    rows["pydy_cython_python_loop"] = dict(
        stats, label="peer: sympy.physics.mechanics KanesMethod, PyDy cython ODE function, Python RK4 loop",
        note="PyDy returns one reused output array, so the loop copies it (about 1 us per call)",
        check=trajectory_difference(traj[:, to_plant], reference), generate_s=pydy_gen_s)

    t0 = time.perf_counter()
    lam_rhs = kane.lambdified()
    lam_s = time.perf_counter() - t0
    stats, traj = timed(lambda: python_rk4(lambda x: lam_rhs(x, u, p), x0[to_kane]), repeats)
    rows["sympy_lambdify_python_loop"] = dict(
        stats, label="peer: sympy.lambdify(cse=True) NumPy of the same Kane model, Python RK4 loop",
        check=trajectory_difference(traj[:, to_plant], reference), generate_s=lam_s)

    for r in rows.values():
        r["per_step_us"] = r["median"] / STEPS * 1e6
    zero = np.zeros_like(x0)
    overhead, _ = timed(lambda: python_rk4(lambda x: zero, x0), repeats)
    info = {
        "steps": STEPS, "h": H, "modes": n, "repeats": repeats,
        "x0": dict(zip(plant.state_names, map(float, x0))),
        "u": dict(zip(plant.input_names, map(float, u))),
        "p": dict(zip(plant.param_names, map(float, p))),
        "final_state": dict(zip(plant.state_names, map(float, reference[-1]))),
        "python_loop_overhead_per_step_us": overhead["median"] / STEPS * 1e6,
        "kane_build_s": build_s, "kane_ops": kane.count_ops(),
        "casadi_rhs_instructions": plant.casadi_rhs.n_instructions(),
        "casadi_step_instructions": rk4_step_function(plant.casadi_rhs, "s").n_instructions(),
        "check": "max over states of |x_final - x_final(compiled)| / max_t |x(compiled)|",
    }
    return rows, info


def load_generated(folder, n):
    """A plant-like view of ``plant_<n>.py`` and ``casadi_plant_<n>.py`` generated into ``folder``."""

    def load(stem):
        spec = importlib.util.spec_from_file_location(f"_bench_{stem}", Path(folder) / f"{stem}.py")
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        return module

    numpy_module, casadi_module = load(f"plant_{n}"), load(f"casadi_plant_{n}")

    class Generated:
        modes = n
        bending = 0
        state_names = numpy_module.STATE_NAMES
        input_names = numpy_module.INPUT_NAMES
        param_names = numpy_module.PARAM_NAMES
        casadi_rhs = casadi_module.functions()["rhs"]

        @staticmethod
        def params(**values):
            return np.array([values[k] for k in numpy_module.PARAM_NAMES], dtype=float)

    return Generated


def scaling(plants, repeats):
    """Cost of one compiled RK4 step against the number of slosh (and bending) modes."""
    rows = {}
    for n, plant in plants.items():
        x0, u, p = flight_point(plant)
        t0 = time.perf_counter()
        native = compiled(flight_function(plant.casadi_rhs))
        compile_s = time.perf_counter() - t0
        stats, _ = timed(BufferCall(native, x0, np.concatenate([u, p])), repeats)
        rows[n] = dict(stats, per_step_us=stats["median"] / STEPS * 1e6, states=len(plant.state_names),
                       rhs_instructions=plant.casadi_rhs.n_instructions(), compile_or_load_s=compile_s)
    return rows


def batch(plant, runs, repeats, workers=(1, 2)):
    """Throughput of ``runs`` whole plant-only RK4 runs through ``map(runs, 'thread', w)``.

    The thread counts alternate within each repeat, so that load from other
    processes falls on both alike; each repeat also records the process CPU time
    over the wall time (2.0 = both threads ran all the time) and the load average.
    """
    x0, u, p = flight_point(plant)
    X0 = np.repeat(x0[:, None], runs, axis=1)
    X0[plant.state_names.index("w")] += np.linspace(-2.0, 2.0, runs)  # a spread of angles of attack
    c = np.concatenate([u, p])
    C = np.repeat(c[:, None], runs, axis=1)
    final = compiled(final_state_function(plant.casadi_rhs))
    calls = {w: BufferCall(final.map(runs, "thread", w), X0.T, C.T) for w in workers}
    wall = {w: [] for w in workers}
    cpu = {w: [] for w in workers}
    loads = []
    for _ in range(repeats):
        for w in workers:
            c0, t0 = time.process_time(), time.perf_counter()
            calls[w]()
            wall[w].append(time.perf_counter() - t0)
            cpu[w].append(time.process_time() - c0)
        loads.append(os.getloadavg()[0])
    rows = {}
    for w in workers:
        med = float(np.median(wall[w]))
        rows[w] = {"median": med, "min": min(wall[w]), "max": max(wall[w]), "runs_per_s": runs / med,
                   "cpu_per_wall": float(np.median(np.array(cpu[w]) / np.array(wall[w]))), "wall_s": wall[w]}
    paired = np.array(wall[workers[0]]) / np.array(wall[workers[-1]])
    single = np.array(final(X0[:, -1], c)).ravel()
    outputs = [calls[w].res[0] for w in workers]
    return rows, {"runs": runs, "steps": STEPS, "h": H, "repeats": repeats,
                  "paired_speedup_median": float(np.median(paired)), "paired_speedups": paired.tolist(),
                  "load_1min_per_repeat": loads,
                  "threads_agree_bitwise": bool(all(np.array_equal(o, outputs[0]) for o in outputs)),
                  "last_run_equals_single_call": bool(np.array_equal(outputs[0][-1], single))}


def run_all(repeats, batch_runs, generated_dir, on_batch=None):
    """Every RK4 section; ``generated_dir`` holds ``plant_4.py`` / ``casadi_plant_4.py``."""
    from slosh.plant import Plant

    results = {}
    with tempfile.TemporaryDirectory() as tmp:
        print("  plant RK4 loops, 1 mode ...", flush=True)
        results["plant_rk4"], results["plant_rk4_setup"] = plant_rk4(Plant(modes=1), repeats, tmp)
    plants = {n: Plant(modes=n) for n in (1, 2, 3)}
    plants[4] = load_generated(generated_dir, 4)
    plants.update({f"2 + {k} bending": Plant(modes=2, bending=k) for k in (1, 2)})
    print("  RK4 step against modes 1-4 and 2 with 1-2 bending modes ...", flush=True)
    results["rk4_step_scaling"] = scaling(plants, repeats)
    print(f"  batch of {batch_runs} runs, 1 and 2 threads ...", flush=True)
    if on_batch:
        on_batch()
    rows, info = batch(plants[1], batch_runs, repeats)
    results["plant_batch"] = dict(info, workers={str(w): r for w, r in rows.items()})
    results["plant_batch_runs_per_s_1_worker"] = rows[1]["runs_per_s"]
    results["plant_batch_runs_per_s_2_workers"] = rows[2]["runs_per_s"]
    results["parallel_speedup_2_workers_plant"] = rows[2]["runs_per_s"] / rows[1]["runs_per_s"]
    rk4 = results["plant_rk4"]
    results["speedup_plant_vs_pydy_cython"] = (rk4["pydy_cython_python_loop"]["median"]
                                               / rk4["casadi_compiled_mapaccum"]["median"])
    return results
