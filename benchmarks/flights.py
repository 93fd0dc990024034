"""Closed-loop benchmarks: the adaptive-notch flight of ``scenarios/default.toml``.

The loop is :func:`slosh.sim.loop.step` (6-DOF + 2 slosh modes, TVC actuator,
rate filters, reference model, adaptive notches, PID, RK4), timed on

* the compiled path: a ``mapaccum`` over the whole flight called once through
  ``casadi.Function.buffer()`` (the same call as the plant-only limit), the
  :data:`slosh.sim.closed_loop.CHUNK`-step function of
  :func:`slosh.sim.closed_loop.compiled_flight` called once per chunk, through the
  buffer and as a plain call (what :func:`slosh.sim.closed_loop.run` does), and
  ``run`` itself, which also precomputes the per-step inputs;
* the NumPy path: the same ``step`` on NumPy, one Python call per step;
* batches of flights that differ in their gyro and navigation noise seeds,
  through ``map(B, 'thread', w)`` of the compiled chunk function, and through
  ``step`` on NumPy arrays with a trailing batch axis.
"""

import dataclasses
import os
import time
from types import SimpleNamespace

import casadi as ca
import numpy as np
from common import timed
from rk4 import BufferCall, flight_function, flight_point, python_rk4, trajectory_difference

from slosh.compiled import compiled

CASE = "adaptive"
#: Flights in the closed-loop batch and their length; 100 flights of 50 s x 5 repeats x (1 + 2 threads)
#: take about half a minute here (override: BENCH_FLIGHT_BATCH, BENCH_FLIGHT_BATCH_S).
FLIGHT_BATCH = int(os.environ.get("BENCH_FLIGHT_BATCH", "100"))
FLIGHT_BATCH_S = float(os.environ.get("BENCH_FLIGHT_BATCH_S", "50"))
#: Length of the flights of the batched NumPy path (it costs about 60 us per flight and step).
NUMPY_BATCH_S = float(os.environ.get("BENCH_NUMPY_BATCH_S", "5"))
#: Steps of the single-flight NumPy loop (about 1 ms each): its cost per step does not depend on the
#: length, and the whole 150 s five times would take 90 s of the 10-minute budget.
NUMPY_STEPS = int(os.environ.get("BENCH_NUMPY_STEPS", "3000"))


def setup():
    """Scenario (the default one, rigid), schedule, gains, loop, per-step inputs of the 150 s flight and the initial
    state."""
    from slosh.gnc.autopilot import LoopConfig
    from slosh.gnc.design import design
    from slosh.sim.inputs import flight_inputs, initial_state
    from slosh.sim.loop import make_loop, scenario_placement
    from slosh.sim.scenario import load_scenario
    from slosh.vehicle.schedule import Schedule

    t0 = time.perf_counter()
    # the rigid plant: the limit these flights are compared with is the rigid plant-only RK4 loop
    sc = dataclasses.replace(load_scenario("default"), bending=0)
    sched = Schedule(sc.vehicle)
    config = LoopConfig.from_mapping(sc.autopilot | {"dt": sc.dt}, sc.source)
    gains = design(sched, config)
    design_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    placement = scenario_placement(sched, sc, config, gains)
    placement_s = time.perf_counter() - t0
    loop = make_loop(CASE, sched, sc, config, gains, placement)
    t_end = sc.t_end or sched.t_end
    t0 = time.perf_counter()
    fi = flight_inputs(sched, sc, loop, gains, t_end)
    inputs_s = time.perf_counter() - t0
    x0 = initial_state(loop, sched, sc)
    return SimpleNamespace(sc=sc, sched=sched, config=config, gains=gains, placement=placement, loop=loop, fi=fi,
                           x0=x0, t_end=t_end, design_s=design_s, placement_s=placement_s, flight_inputs_s=inputs_s)


OP_NAMES = {getattr(ca, n): n[3:].lower() for n in dir(ca) if n.startswith("OP_")}
EXPENSIVE = ("sin", "cos", "tan", "acos", "asin", "atan", "atan2", "exp", "log", "sqrt", "pow", "constpow",
             "div", "fmin", "fmax", "if_else_zero")


def op_histogram(function):
    """Counts of the SX instructions of ``function`` by operation, the notable ones only."""
    counts = {}
    for k in range(function.n_instructions()):
        name = OP_NAMES.get(function.instruction_id(k), str(function.instruction_id(k)))
        counts[name] = counts.get(name, 0) + 1
    return {"total": function.n_instructions(), **{k: counts[k] for k in EXPENSIVE if k in counts},
            "add_sub_mul": sum(counts.get(k, 0) for k in ("add", "sub", "mul", "neg", "sq", "twice"))}


class ChunkLoop:
    """The flight as :data:`slosh.sim.closed_loop.CHUNK`-step calls from Python, through the buffer."""

    def __init__(self, fn, x0, inputs, chunk):
        self.x0, self.inputs, self.chunk = np.array(x0, dtype=float), inputs, chunk
        # the buffer's own state array: BufferCall keeps a contiguous argument itself, not a copy
        self.call = BufferCall(fn, np.zeros(x0.size), np.zeros((chunk, inputs.shape[0])))

    def __call__(self):
        state, arg = self.call.args
        state[:] = self.x0
        for k in range(0, self.inputs.shape[1], self.chunk):
            arg[:] = self.inputs[:, k:k + self.chunk].T
            self.call()
            state[:] = self.call.res[0][-1]
        return state.copy()


def plain_chunk_loop(fn, x0, inputs, chunk):
    """The flight as :func:`slosh.sim.closed_loop.run` calls it: plain calls, outputs through ``casadi.DM``."""
    state = x0
    for k in range(0, inputs.shape[1], chunk):
        xs, _ = fn(state, inputs[:, k:k + chunk])
        state = np.asarray(xs)[:, -1]
    return state


def numpy_loop(loop, plant, x0, inputs):
    """The NumPy path of ``run``: one ``step`` call per sample."""
    from slosh.sim.loop import numpy_ops, step

    ops = numpy_ops(plant)
    state = x0
    for k in range(inputs.shape[1]):
        state, _ = step(loop, state, inputs[:, k], ops)
    return state


def pydy_peer(modes, repeats, tmp):
    """The PyDy cython plant-only RK4 loop (``benchmarks/peer_kane.py``) with ``modes`` slosh modes.

    Checked against the compiled plant-only ``mapaccum`` of the same problem.
    """
    from peer_kane import kane_model, kane_order, plant_order

    from slosh.plant import Plant

    plant = Plant(modes=modes)
    x0, u, p = flight_point(plant)
    reference = BufferCall(compiled(flight_function(plant.casadi_rhs)), x0, np.concatenate([u, p]))().copy()
    t0 = time.perf_counter()
    kane = kane_model(modes)
    build_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    folder = os.path.join(tmp, f"pydy{modes}")
    os.mkdir(folder)
    rhs = kane.pydy_rhs("cython", tmp_dir=folder)
    generate_s = time.perf_counter() - t0
    to_kane, to_plant = kane_order(modes), plant_order(modes)
    stats, traj = timed(lambda: python_rk4(lambda x: rhs(x, 0.0, u, p).copy(), x0[to_kane]), repeats)
    steps = traj.shape[0]
    return dict(stats, per_step_us=stats["median"] / steps * 1e6, modes=modes, kane_build_s=build_s,
                generate_s=generate_s, check=trajectory_difference(traj[:, to_plant], reference))


def noise_inputs(s, seeds, steps):
    """Per-step inputs of the first ``steps`` steps for each seed: the nominal ones with that seed's noise.

    Returns ``(nominal (n_in, steps), noise (B, steps, 4))``; ``noise[b]`` holds the
    gyro and navigation rows, drawn as :func:`slosh.sim.inputs.flight_inputs` draws them.
    """
    sens, dt = s.sc.vehicle.sensors, s.sc.dt
    noise = np.empty((len(seeds), steps, 4))
    for b, seed in enumerate(seeds):
        rng = np.random.default_rng(seed)
        n = s.fi.t.size  # drawn over the whole flight so that seed 1 reproduces the scenario's inputs
        gyro = rng.normal(scale=sens.gyro_noise_density / np.sqrt(dt), size=(2, n)) + sens.gyro_bias
        nav = rng.normal(scale=s.sc.nav_noise, size=(2, n))
        noise[b] = np.vstack([gyro, nav])[:, :steps].T
    return np.ascontiguousarray(s.fi.inputs[:, :steps]), noise


class MappedFlights:
    """``B`` flights through ``chunk_fn.map(B, 'thread', workers)``, one call per chunk, via the buffer.

    The chunk inputs of all flights are assembled in Python before each call
    (the nominal inputs broadcast, each flight's noise rows written over them);
    that serial part is timed separately in ``assembly_s``.
    """

    def __init__(self, chunk_fn, chunk, x0, nominal, noise, noise_rows, workers):
        self.chunk, self.nominal, self.noise, self.rows = chunk, nominal, noise, noise_rows
        self.B = noise.shape[0]
        self.x0 = x0
        n_in = nominal.shape[0]
        self.call = BufferCall(chunk_fn.map(self.B, "thread", workers), np.zeros((self.B, x0.size)),
                               np.zeros((self.B * chunk, n_in)))
        self.arg3 = self.call.args[1].reshape(self.B, chunk, n_in)
        self.assembly_s = 0.0

    def __call__(self):
        state = self.call.args[0]
        state[:] = self.x0
        self.assembly_s = 0.0
        for k in range(0, self.nominal.shape[1], self.chunk):
            t0 = time.perf_counter()
            self.arg3[:] = self.nominal[:, k:k + self.chunk].T
            self.arg3[:, :, self.rows] = self.noise[:, k:k + self.chunk]
            self.assembly_s += time.perf_counter() - t0
            self.call()
            state[:] = self.call.res[0].reshape(self.B, self.chunk, -1)[:, -1]
        return state.copy()


def flight_batch(s, chunk_fn, chunk, repeats, flights=FLIGHT_BATCH, seconds=FLIGHT_BATCH_S, workers=(1, 2)):
    """Throughput of ``flights`` closed-loop flights of ``seconds`` through the thread map, 1 and 2 threads.

    As the plant-only batch: the thread counts alternate within each repeat,
    CPU time over wall time and the load average are recorded per repeat.
    """
    steps = int(round(seconds / s.sc.dt / chunk)) * chunk
    seeds = [s.sc.seed + b for b in range(flights)]
    nominal, noise = noise_inputs(s, seeds, steps)
    rows = np.r_[s.loop.input_rows("gyro"), s.loop.input_rows("nav")]
    calls = {w: MappedFlights(chunk_fn, chunk, s.x0, nominal, noise, rows, w) for w in workers}
    loads, finals = [], {}
    wall, cpu, assembly = ({w: [] for w in workers} for _ in range(3))
    for _ in range(repeats):
        for w in workers:
            c0, t0 = time.process_time(), time.perf_counter()
            finals[w] = calls[w]()
            wall[w].append(time.perf_counter() - t0)
            cpu[w].append(time.process_time() - c0)
            assembly[w].append(calls[w].assembly_s)
        loads.append(os.getloadavg()[0])
    out = {}
    for w in workers:
        med = float(np.median(wall[w]))
        out[str(w)] = {"median": med, "min": min(wall[w]), "max": max(wall[w]), "runs_per_s": flights / med,
                       "cpu_per_wall": float(np.median(np.array(cpu[w]) / np.array(wall[w]))),
                       "assembly_s_median": float(np.median(assembly[w])), "wall_s": wall[w], "cpu_s": cpu[w]}
    # the scenario's own seed is flight 0: it must equal the single flight of the same length
    single = ChunkLoop(chunk_fn, s.x0, s.fi.inputs[:, :steps], chunk)()
    paired = np.array(wall[workers[0]]) / np.array(wall[workers[-1]])
    return {"flights": flights, "first_seed": s.sc.seed, "flight_s": steps * s.sc.dt, "steps": steps, "repeats": repeats,
            "workers": out, "paired_speedups": paired.tolist(), "paired_speedup_median": float(np.median(paired)),
            "best_of_repeats": min(wall[workers[0]]) / min(wall[workers[-1]]),
            "load_1min_per_repeat": loads,
            "threads_agree_bitwise": bool(all(np.array_equal(finals[w], finals[workers[0]]) for w in workers)),
            "flight_0_equals_single_flight": bool(np.array_equal(finals[workers[0]][0], single)),
            "flights_differ": bool(not np.array_equal(finals[workers[0]][0], finals[workers[0]][-1]))}


def numpy_batch(s, repeats, flights=FLIGHT_BATCH, seconds=NUMPY_BATCH_S):
    """``step`` on NumPy arrays with a trailing batch axis of ``flights`` flights of ``seconds``."""
    from slosh.sim.loop import numpy_ops, step

    steps = int(round(seconds / s.sc.dt))
    seeds = [s.sc.seed + b for b in range(flights)]
    nominal, noise = noise_inputs(s, seeds, steps)
    rows = np.r_[s.loop.input_rows("gyro"), s.loop.input_rows("nav")]
    inputs = np.repeat(nominal[:, :, None], flights, axis=2)
    inputs[rows] = noise.transpose(2, 1, 0)
    ops = numpy_ops(s.sched.plant)
    X0 = np.repeat(s.x0[:, None], flights, axis=1)

    def flight():
        state = X0
        for k in range(steps):
            state, _ = step(s.loop, state, inputs[:, k], ops)
        return state

    stats, final = timed(flight, repeats)
    single = numpy_loop(s.loop, s.sched.plant, s.x0, inputs[:, :, -1])
    return dict(stats, flights=flights, flight_s=steps * s.sc.dt, steps=steps,
                runs_per_s=flights / stats["median"],
                per_flight_step_us=stats["median"] / steps / flights * 1e6,
                last_flight_equals_single_flight=bool(np.array_equal(final[:, -1], single)),
                broadcasts=True)


def run_all(repeats, plant_limit_2_modes, tmp):
    """Every closed-loop section; ``plant_limit_2_modes`` is the compiled 2-mode plant-only row of this run."""
    from slosh.sim.closed_loop import CHUNK, compiled_flight, run
    from slosh.sim.loop import casadi_ops, step_function

    print("  closed loop: design and per-step inputs ...", flush=True)
    s = setup()
    loop, plant, inputs, x0 = s.loop, s.sched.plant, s.fi.inputs, s.x0
    steps = inputs.shape[1]
    assert s.sched.modes == 2, "the limit compared with is the 2-mode plant"
    rows = {}

    print("  closed loop: compiled ...", flush=True)
    one = step_function(loop, casadi_ops(plant), f"bench_cl_{CASE}")
    t0 = time.perf_counter()
    whole = compiled(one.mapaccum(f"bench_cl_{CASE}_{steps}", steps))
    whole_build_s = time.perf_counter() - t0
    stats, traj = timed(BufferCall(whole, x0, inputs.T), repeats)
    reference = traj.copy()
    rows["compiled_whole_mapaccum"] = dict(
        stats, label=f"compiled, one mapaccum over {steps} steps, buffer call (as the limit)")

    t0 = time.perf_counter()
    chunk_fn = compiled_flight(loop, plant)
    chunk_build_s = time.perf_counter() - t0
    stats, final = timed(ChunkLoop(chunk_fn, x0, inputs, CHUNK), repeats)
    rows["compiled_chunks_buffer"] = dict(
        stats, label=f"compiled `compiled_flight` ({CHUNK} steps), {steps // CHUNK} buffer calls from Python",
        check=trajectory_difference(final[None], reference))
    stats, final = timed(lambda: plain_chunk_loop(chunk_fn, x0, inputs, CHUNK), repeats)
    rows["compiled_chunks_plain"] = dict(
        stats, label=f"compiled `compiled_flight`, {steps // CHUNK} plain calls (outputs via casadi.DM)",
        check=trajectory_difference(final[None], reference))

    print("  closed loop: slosh.sim.closed_loop.run(..., backend='compiled') ...", flush=True)
    stats, flight = timed(lambda: run(s.sched, s.sc, CASE, s.gains, s.config, backend="compiled",
                                      placement=s.placement), repeats)
    rows["run_compiled"] = dict(
        stats, label="`run(..., backend='compiled')`: per-step inputs + `fly_chunks` (buffer) + envelope check",
        check=trajectory_difference(flight.states[:, -1][None], reference[-2:-1]) if flight.divergence is None
        else float("nan"), divergence=None if flight.divergence is None else str(flight.divergence))

    from slosh.sim.loop import scenario_placement

    stats, _ = timed(lambda: scenario_placement(s.sched, s.sc, s.config, s.gains), repeats)
    rows["design_placement"] = dict(stats, label="`scenario_placement` alone, once per scenario like the gains (not "
                                    "in `run`): the adaptive notch's shape scheduled over the flight for damping, and "
                                    "the closed-loop lines its estimator expects", no_check=True)

    print(f"  closed loop: NumPy, first {NUMPY_STEPS} steps ...", flush=True)
    stats, final = timed(lambda: numpy_loop(loop, plant, x0, inputs[:, :NUMPY_STEPS]), repeats)
    rows["numpy_step_loop"] = dict(stats, label=f"NumPy `step`, one Python call per step (the loop of "
                                   f"`run(..., backend='numpy')`), first {NUMPY_STEPS} steps, scaled to {steps}",
                                   check=trajectory_difference(final[None], reference[NUMPY_STEPS - 1:NUMPY_STEPS]))
    scale = steps / NUMPY_STEPS
    rows["numpy_step_loop"].update({k: rows["numpy_step_loop"][k] * scale for k in ("median", "min", "max")})
    for r in rows.values():
        r["per_step_us"] = r["median"] / steps * 1e6

    print("  closed loop: profile ...", flush=True)
    from rk4 import rk4_step_function

    no_plant_ops = SimpleNamespace(**vars(casadi_ops(plant)))
    no_plant_ops.rhs = lambda x, u, p: ca.SX.zeros(x.shape[0])
    no_plant = step_function(loop, no_plant_ops, f"bench_cl_{CASE}_no_plant")
    no_plant_stats, _ = timed(BufferCall(compiled(no_plant.mapaccum(f"bench_cl_{CASE}_no_plant_{steps}", steps)),
                                         x0, inputs.T), repeats)
    plant_step = rk4_step_function(plant.casadi_rhs, "bench_plant_rk4")
    profile = {
        "closed_loop_step": op_histogram(one),
        "closed_loop_step_without_plant": op_histogram(no_plant),
        "plant_rk4_step": op_histogram(plant_step),
        "plant_rhs": op_histogram(plant.casadi_rhs),
        "plant_rhs_x4": 4 * plant.casadi_rhs.n_instructions(),
        "without_plant_mapaccum": dict(no_plant_stats, per_step_us=no_plant_stats["median"] / steps * 1e6),
    }

    print("  closed loop: PyDy cython peer, 2 modes ...", flush=True)
    peer2 = pydy_peer(2, repeats, tmp)

    print(f"  closed loop: batch of {FLIGHT_BATCH} flights of {FLIGHT_BATCH_S:g} s, 1 and 2 threads ...",
          flush=True)
    load_before = os.getloadavg()[0]
    cpu0 = time.process_time()
    batch = flight_batch(s, chunk_fn, CHUNK, repeats)
    batch["cpu_s_total"] = time.process_time() - cpu0
    batch["load_1min_before"] = load_before
    print(f"  closed loop: NumPy batch of {FLIGHT_BATCH} flights of {NUMPY_BATCH_S:g} s ...", flush=True)
    batch_np = numpy_batch(s, repeats)

    limit = plant_limit_2_modes["median"]
    ours = rows["compiled_whole_mapaccum"]
    return {
        "closed_loop": rows,
        "closed_loop_setup": {
            "scenario": "default", "case": CASE, "steps": steps, "dt": s.sc.dt, "flight_s": steps * s.sc.dt,
            "modes": s.sched.modes, "states": int(x0.size), "inputs_per_step": int(inputs.shape[0]),
            "design_s": s.design_s, "placement_s": s.placement_s, "flight_inputs_s": s.flight_inputs_s,
            "whole_mapaccum_build_s": whole_build_s, "chunk_function_build_or_load_s": chunk_build_s,
            "plant_limit_2_modes_s": limit, "plant_limit_2_modes_per_step_us": limit / steps * 1e6,
        },
        "closed_loop_profile": profile,
        "pydy_cython_2_modes": peer2,
        "flight_batch": batch,
        "flight_batch_numpy": batch_np,
        "closed_loop_over_limit": ours["median"] / limit,
        "closed_loop_chunks_over_limit": rows["compiled_chunks_buffer"]["median"] / limit,
        "closed_loop_run_loop_over_limit": rows["compiled_chunks_plain"]["median"] / limit,
        "run_over_kernel": rows["run_compiled"]["median"] / ours["median"],
        "speedup_vs_pydy_cython": peer2["per_step_us"] / ours["per_step_us"],
        "flight_batch_runs_per_s_1_worker": batch["workers"]["1"]["runs_per_s"],
        "flight_batch_runs_per_s_2_workers": batch["workers"]["2"]["runs_per_s"],
        "parallel_speedup_2_workers": batch["workers"]["2"]["runs_per_s"] / batch["workers"]["1"]["runs_per_s"],
    }


def pitch_queries(repeats, n=1000):
    """1 000 flight-time ``q/delta_p`` queries: coefficients vectorized, then ``control.TransferFunction`` each."""
    import control

    from slosh.gnc.linear import pitch_coefficients
    from slosh.vehicle.schedule import Schedule

    sched = Schedule("default")
    t = np.linspace(sched.t_start, sched.t_end, n)
    params_stats, (p, u0) = timed(lambda: (sched.params(t), sched.speed(t)), repeats)
    coeff_stats, (num, den) = timed(lambda: pitch_coefficients(p, u0, sched.modes), repeats)
    tf_stats, tfs = timed(lambda: [control.tf(num[:, i], den[:, i]) for i in range(n)], repeats)
    return {"queries": n, "modes": sched.modes, "closed_form": sched.plant.pitch_tf_closed_form is not None,
            "schedule_params_and_speed": params_stats, "pitch_coefficients": coeff_stats,
            "transfer_function_objects": tf_stats, "objects": len(tfs)}


def linearize_time(repeats, t=60.0):
    """One full :func:`slosh.gnc.linear.linearize` call of the default schedule at ``t``."""
    from slosh.gnc.linear import linearize
    from slosh.vehicle.schedule import Schedule

    sched = Schedule("default")
    linearize(sched, t)  # first call builds the CasADi functions
    stats, _ = timed(lambda: linearize(sched, t), repeats)
    t0 = time.perf_counter()
    linearize(Schedule("default"), t)
    return dict(stats, t=t, first_call_fresh_schedule_s=time.perf_counter() - t0)


