"""Chunks of dispersed flights, flown together by one compiled CasADi function.

:func:`nominal` computes once what every run of a campaign shares (schedule,
gains of the nominal design, nominal per-step inputs, the nominal PID-alone
reference); it is a plain picklable object, shipped to the Dask workers.

A run's inputs are the nominal ones with the dispersed plant-parameter rows
(:func:`slosh.campaign.dispersion.disperse_params`) and its own gyro and navigation
noise; the gains, the command and the reference model stay nominal (the
autopilot does not know the dispersion). Its true slosh frequency, for the
metrics, is the slosh pole of the dispersed pitch model, on the same 2 s grid
as :func:`slosh.sim.closed_loop.slosh_pole_frequency`.

:func:`fly` advances ``B`` runs at once: the one-step loop function of
:func:`slosh.sim.closed_loop.step`, ``mapaccum`` over :data:`slosh.sim.closed_loop.CHUNK`
steps, then ``map`` over the ``B`` runs, compiled to C by
:func:`slosh.compiled.compiled` (cached on disk per width). Each run's column is
computed by the same step code as a width-1 call, so results do not depend on
the batch a run is in.
"""

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from slosh.sim import closed_loop as cl
from slosh.gnc.autopilot import LoopConfig
from slosh.gnc.design import design
from slosh.campaign.dispersion import LIMITS, base_name, disperse_params, draw, noise_rng
from slosh.gnc.linear import slosh_modes
from slosh.sim.metrics import db, energy_db, estimator_accuracy, slosh_band_rms, slosh_energy, within
from slosh.plant import Plant
from slosh.vehicle.schedule import Schedule
from slosh.sim.simulation import EXCITATION_M, WITHIN_AFTER_S

__all__ = ["Nominal", "METRICS", "nominal", "run_inputs", "fly", "metrics", "run_chunk", "chunk_runs"]

#: Per-run metrics, in row order.
METRICS = ("max_slosh_m", "max_delta_deg", "max_delta_rate_deg_s", "delta_band_rms_db", "delta_band_reduction_db",
           "slosh_energy_db", "frequency_error_pct", "convergence_time_s", "within_10pct_after_20s", "t_end_s")



@dataclass(frozen=True)
class Nominal:
    """What every run of a campaign shares.

    Attributes
    ----------
    campaign : slosh.campaign.dispersion.Campaign
    loop : slosh.sim.closed_loop.Loop
        The loop of the campaign's case.
    param_names : tuple of str
    modes : int
    t : ndarray, shape ``(N,)``
    inputs : ndarray, shape ``(n_in, N)``
        Nominal per-step inputs (``Loop.input_layout``).
    x0 : ndarray
        Initial loop state.
    altitude : ndarray, shape ``(N,)``
        Nominal altitude at ``t`` (wind rows of a dispersed gust).
    grid, grid_params, grid_altitude, grid_speed : ndarray
        The true-frequency grid: times, nominal parameters ``(n_p, G)``,
        altitude and speed.
    reference_db : float
        Slosh-band RMS of the nominal PID-alone ``delta_cmd_p``, dB.
    first_excitation_s : float
        When the nominal PID-alone slosh first exceeds
        :data:`slosh.sim.simulation.EXCITATION_M`: the start of the estimator's
        convergence clock.
    """

    campaign: object
    loop: object
    param_names: tuple
    modes: int
    t: np.ndarray
    inputs: np.ndarray
    x0: np.ndarray
    altitude: np.ndarray
    grid: np.ndarray
    grid_params: np.ndarray
    grid_altitude: np.ndarray
    grid_speed: np.ndarray
    reference_db: float
    first_excitation_s: float


def nominal(campaign):
    """Design the nominal gains and compute the shared inputs and the PID-alone reference.

    Parameters
    ----------
    campaign : slosh.campaign.dispersion.Campaign

    Returns
    -------
    Nominal
    """
    scenario = campaign.scenario
    config = LoopConfig.from_mapping(scenario.autopilot | {"dt": scenario.dt}, scenario.source)
    schedule = Schedule(scenario.vehicle)
    gains = design(schedule, config)
    t_end = scenario.t_end or schedule.t_end
    loop = cl.make_loop(campaign.case, schedule, scenario, config, gains)
    fi = cl.flight_inputs(schedule, scenario, loop, gains, t_end)
    pid = cl.run(schedule, scenario, "pid", gains, config, t_end=t_end)
    band = db(slosh_band_rms(pid.t, pid.output("delta_cmd_p"), pid.slosh_frequency))
    e = np.abs(pid.part("x")[13:13 + 2 * schedule.modes]).max(axis=0)
    first = float(pid.t[np.argmax(e > EXCITATION_M)]) if (e > EXCITATION_M).any() else float(pid.t[0])
    grid = np.linspace(fi.t[0], fi.t[-1], max(2, int((fi.t[-1] - fi.t[0]) / cl.FREQUENCY_GRID_S) + 1))
    return Nominal(campaign=campaign, loop=loop, param_names=tuple(schedule.param_names), modes=schedule.modes,
                   t=fi.t, inputs=fi.inputs, x0=cl.initial_state(loop, schedule, scenario),
                   altitude=schedule.altitude(fi.t), grid=grid, grid_params=schedule.params(grid),
                   grid_altitude=schedule.altitude(grid), grid_speed=schedule.speed(grid), reference_db=band,
                   first_excitation_s=first)


@lru_cache(maxsize=None)
def _plant(modes):
    return Plant(modes)


def _true_frequency(nom, grid_params):
    """Slosh-pole frequency of each mode of the pitch model with ``grid_params``, Hz, on ``nom.t``."""
    freq, _ = slosh_modes(grid_params, nom.grid_speed, nom.modes)
    return np.array([np.interp(nom.t, nom.grid, freq[:, i]) for i in range(nom.modes)])


def run_inputs(nom, seed, i):
    """Dispersed values, per-step inputs and true slosh frequency of run ``i``.

    Returns
    -------
    values : dict
        From :func:`slosh.campaign.dispersion.draw`.
    inputs : ndarray, shape ``(n_in, N)``
    slosh_frequency : ndarray, shape ``(modes, N)``

    Raises
    ------
    ValueError
        If the draw is not physical (see :func:`slosh.campaign.dispersion.disperse_params`).
    """
    scenario = nom.campaign.scenario
    values = draw(nom.campaign, seed, i)
    wind = scenario.vehicle.wind
    n_p = len(nom.param_names)
    inputs = nom.inputs.copy()
    inputs[:n_p] = disperse_params(nom.inputs[:n_p], nom.param_names, values, wind, nom.altitude)
    grid_params = disperse_params(nom.grid_params, nom.param_names, values, wind, nom.grid_altitude)
    rng = noise_rng(values, seed, i)
    sensors, n = scenario.vehicle.sensors, nom.t.size
    inputs[nom.loop.input_rows("gyro")] = (rng.normal(scale=sensors.gyro_noise_density / np.sqrt(scenario.dt),
                                                  size=(2, n)) + sensors.gyro_bias)
    inputs[nom.loop.input_rows("nav")] = rng.normal(scale=scenario.nav_noise, size=(2, n))
    return values, inputs, _true_frequency(nom, grid_params)


@lru_cache(maxsize=None)
def _batch_function(loop, modes, width):
    from slosh.compiled import compiled

    one = cl.step_function(loop, cl.casadi_ops(_plant(modes)), f"mc_{loop.case}_step")
    return compiled(one.mapaccum(f"mc_{loop.case}_chunk", cl.CHUNK).map(width, "serial"))


def fly(nom, inputs, slosh_frequency, width=None):
    """Fly a batch of runs together.

    Parameters
    ----------
    nom : Nominal
    inputs : list of ndarray, each ``(n_in, N)``
    slosh_frequency : list of ndarray, each ``(modes, N)``
    width : int, optional
        Width of the compiled function, at least ``len(inputs)``; the extra
        columns fly copies of the first run and are dropped. One width per
        campaign means one compiled library however the chunks are filled.

    Returns
    -------
    list of slosh.sim.closed_loop.Flight
        Cut at the first envelope violation, as :func:`slosh.sim.closed_loop.run`.
    """
    count, n, step = len(inputs), nom.t.size, cl.CHUNK
    width = width or count
    fn = _batch_function(nom.loop, nom.modes, width)
    pad = (-n) % step
    inputs = list(inputs) + [inputs[0]] * (width - count)
    stacked = np.stack([np.hstack([u, np.repeat(u[:, -1:], pad, axis=1)]) for u in inputs], axis=1)
    state = np.repeat(nom.x0[:, None], width, axis=1)
    states = np.full((state.shape[0], width, n), np.nan)
    outputs = np.full((len(cl.Loop.OUTPUTS), width, n), np.nan)
    for k in range(0, n, step):
        xs, outs = fn(state, stacked[:, :, k:k + step].reshape(stacked.shape[0], width * step))
        xs = np.asarray(xs).reshape(-1, width, step)
        outs = np.asarray(outs).reshape(-1, width, step)
        m = min(step, n - k)
        states[:, :, k] = state
        states[:, :, k + 1:k + m] = xs[:, :, :m - 1]
        outputs[:, :, k:k + m] = outs[:, :, :m]
        state = xs[:, :, m - 1]
        if not np.isfinite(state).all(axis=0).any():
            break
    flights = []
    plant = _plant(nom.modes)
    for b in range(count):
        s = states[:, b]
        hit = cl.envelope(s, nom.loop, plant, nom.t)
        end = n if hit is None else hit[0] + 1
        flights.append(cl.Flight(case=nom.loop.case, t=nom.t[:end], states=s[:, :end], outputs=outputs[:, b, :end],
                                 slosh_frequency=slosh_frequency[b][:, :end], loop=nom.loop,
                                 divergence=None if hit is None else hit[1]))
    return flights


def metrics(nom, flight):
    """Summary metrics of one run.

    Parameters
    ----------
    nom : Nominal
    flight : slosh.sim.closed_loop.Flight

    Returns
    -------
    dict
        :data:`METRICS` keys. The band RMS needs one 8 s window
        (:data:`slosh.sim.metrics.WINDOW_S`), the frequency metrics the adaptive
        case; otherwise they are NaN.
    """
    t = flight.t
    act = flight.part("act")
    e = flight.part("x")[13:13 + 2 * nom.modes]
    with np.errstate(divide="ignore", invalid="ignore"):
        band = db(slosh_band_rms(t, flight.output("delta_cmd_p"), flight.slosh_frequency)) if t.size > 1 else np.nan
    conv = err = share = float("nan")
    if flight.case in cl.ADAPTIVE and t.size > 1:
        conv, err = estimator_accuracy(t, flight.output("f_est"), flight.slosh_frequency, nom.first_excitation_s)
        late = t >= t[0] + WITHIN_AFTER_S
        if late.any():
            share = float(np.mean(within(flight.output("f_est")[late], flight.slosh_frequency[:, late], 0.10)))
    # the scheduled (nominal) slosh masses and frequencies, as in summary.json
    p = nom.inputs[nom.loop.input_rows("p")][:, :t.size]
    rows = lambda key: p[[nom.param_names.index(f"{key}{i}") for i in range(1, nom.modes + 1)]]  # noqa: E731
    x = flight.part("x")
    energy = energy_db(slosh_energy(e, x[13 + 2 * nom.modes:13 + 4 * nom.modes], rows("m_s"), rows("omega_y"),
                                    rows("omega_z")))
    return {"max_slosh_m": float(np.abs(e).max()), "max_delta_deg": float(np.degrees(np.abs(act[[0, 2]]).max())),
            "max_delta_rate_deg_s": float(np.degrees(np.abs(act[[1, 3]]).max())), "delta_band_rms_db": band,
            "delta_band_reduction_db": nom.reference_db - band, "slosh_energy_db": energy, "frequency_error_pct": err,
            "convergence_time_s": conv, "within_10pct_after_20s": share, "t_end_s": float(t[-1])}


def _passed(values, limits):
    for key, limit in limits.items():
        metric, sense = LIMITS[key]
        value = values[metric]
        if not (value <= limit if sense == "max" else value >= limit):
            return False
    return True


def chunk_runs(chunk, size, runs):
    """Run indices of chunk number ``chunk``: ``[chunk * size, (chunk + 1) * size)`` below ``runs``."""
    return range(chunk * size, min(runs, (chunk + 1) * size))


def _row(i, seed, chunk, nom, values, result, error):
    row = {"run": i, "seed": seed, "chunk": chunk}
    for d in nom.campaign.dispersions:
        value = values.get(d.name)
        integer = base_name(d.name) == "noise_seed"
        row[d.name] = (-1 if value is None else int(value)) if integer else (np.nan if value is None else float(value))
    row.update(result or dict.fromkeys(METRICS, np.nan))
    row["failed"] = error is not None
    row["passed"] = error is None and _passed(row, nom.campaign.limits)
    row["error"] = error
    return row


def run_chunk(nom, seed, chunk, runs):
    """Fly chunk number ``chunk`` of a campaign of ``runs`` runs (the Dask task).

    A run whose inputs cannot be made (a non-physical draw) or whose flight
    diverges is a row with ``failed`` set and the reason in ``error``; the
    others of the chunk are flown as usual.

    Returns
    -------
    list of dict
        One row per run, in run order: ``run``, ``seed``, ``chunk``, the
        dispersed values (named as in ``[dispersions]``), :data:`METRICS`,
        ``failed``, ``passed``, ``error``.
    """
    indices = chunk_runs(chunk, nom.campaign.chunk, runs)
    rows, ready = {}, []
    for i in indices:
        values = {}
        try:
            values, inputs, freq = run_inputs(nom, seed, i)
            ready.append((i, values, inputs, freq))
        except Exception as error:  # recorded in the run's row: one bad run is not the end of the campaign
            rows[i] = _row(i, seed, chunk, nom, values or draw(nom.campaign, seed, i), None,
                           f"{type(error).__name__}: {error}")
    if ready:
        flights = fly(nom, [r[2] for r in ready], [r[3] for r in ready], width=nom.campaign.chunk)
        for (i, values, _, _), flight in zip(ready, flights):
            error = str(flight.divergence) if flight.divergence else None
            rows[i] = _row(i, seed, chunk, nom, values, metrics(nom, flight), error)
    return [rows[i] for i in indices]
