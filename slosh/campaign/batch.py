"""Chunks of dispersed flights, flown together by one compiled CasADi function.

:func:`nominal` computes once what every run of a campaign shares (schedule,
gains of the nominal design, nominal per-step inputs, the nominal PID-alone
reference); it is a plain picklable object, computed on one Dask worker and
shipped to the others, so the set-up is paid once per campaign.

A run's inputs are the nominal ones with the dispersed plant-parameter rows
(:func:`slosh.campaign.dispersion.disperse_params`: the slosh frequencies follow
the dispersed specific force, the inertia a moved CG) and its own gyro and
navigation noise; the gains, the command and the reference model stay nominal
(the autopilot does not know the dispersion). Its true slosh frequency, for the
metrics, is the slosh pole of the dispersed pitch model, on the same 2 s grid as
:func:`slosh.sim.inputs.slosh_pole_frequency` (:func:`true_frequency`, one
batched eigenvalue call for the runs of a chunk).

:func:`fly` advances ``B`` runs at once through
:func:`slosh.sim.closed_loop.fly_chunks`, the chunk loop of
:func:`slosh.sim.closed_loop.run`, with the width-``B`` function of
:func:`slosh.sim.closed_loop.compiled_flight` (``mapaccum`` over
:data:`slosh.sim.closed_loop.CHUNK` steps, then ``map`` over the runs, compiled to
C, built once per process and width). Each run's column is computed by the same
step code as a width-1 call, so results do not depend on the batch a run is in.
Memory per task is bounded by the chunk: its runs' inputs, states and outputs,
held by the worker from chunk to chunk; the rows of the inputs that no run
changes are written once per campaign and worker, a run writes its parameter
and noise rows only.
"""

from dataclasses import dataclass
from functools import cache

import numpy as np

from slosh.campaign.dispersion import LIMITS, base_name, check_draws, disperse_params, draw, noise_rng
from slosh.gnc.autopilot import LoopConfig
from slosh.gnc.design import design
from slosh.gnc.linear import linearize, slosh_modes
from slosh.gnc.prior import BURNOUT_MARGIN_S
from slosh.gnc.stability import bending_band_margins
from slosh.plant import Plant
from slosh.sim import closed_loop as cl
from slosh.sim import inputs as inputs_mod
from slosh.sim import loop as loop_mod
from slosh.sim.bending_response import moment_at_max_q
from slosh.sim.metrics import db, slosh_band_rms
from slosh.sim.simulation import first_excitation, flight_metrics, flight_visibility, within_once_visible
from slosh.vehicle.schedule import Schedule

__all__ = ["Nominal", "METRICS", "BENDING_METRICS", "campaign_metrics", "nominal", "run_inputs", "run_params",
           "true_frequency", "fly", "metrics", "margin_times", "flown_margins", "run_chunk", "chunk_runs"]

#: Per-run metrics, in row order.
METRICS = ("max_slosh_m", "max_delta_deg", "max_delta_rate_deg_s", "delta_band_rms_db", "delta_band_reduction_db",
           "slosh_energy_db", "frequency_error_pct", "convergence_time_s", "within_10pct_after_20s",
           "within_5pct_after_20s", "within_3pct_after_20s", "first_visible_s", "visible_share", "within_5pct_once_visible",
           "gate_open_share", "t_end_s")

#: Per-run metrics of a campaign that flies bending modes, after :data:`METRICS`: the largest modal
#: deflection ``max_j |eta_j|`` (with the modes normalized to a largest deflection of 1, the largest
#: deflection anywhere along the vehicle, m) and the largest mode-displacement bending moment along the
#: beam near maximum dynamic pressure (:func:`slosh.sim.bending_response.moment_at_max_q`; NaN for a
#: lumped vehicle, which has no beam), and the bending notch's frequency over its designed schedule at the
#: flight's end (a tracking filter's learnt scale; 1 for a scheduled one, NaN with no bending notch), and
#: the first bending mode's smallest gain-stabilization margin (dB; negative: the loop gain at the mode is
#: above 0 dB) and smallest phase margin where its loop gain is above 0 dB (deg; inf if it never is) of the
#: frozen-time loop as flown at :func:`margin_times`: the run's plant (the scenario's ``[truth]``, then the
#: run's dispersions) with the slosh notch and the bending notch the run flew there
#: (:func:`slosh.gnc.stability.bending_band_margins`). A rigid campaign has none of these columns.
BENDING_METRICS = ("bending_deflection_max_m", "bending_moment_max_q_Nm", "bending_notch_scale_end",
                   "bending_margin_db_min", "bending_phase_margin_deg_min")


def campaign_metrics(campaign):
    """The metric columns of a campaign's rows.

    Parameters
    ----------
    campaign : slosh.campaign.dispersion.Campaign

    Returns
    -------
    tuple of str
        :data:`METRICS`, then :data:`BENDING_METRICS` if the campaign flies bending modes.
    """
    return METRICS + (BENDING_METRICS if campaign.scenario.bending else ())


@dataclass(frozen=True)
class _Structure:
    """What :func:`slosh.sim.bending_response.moment_at_max_q` reads of a schedule (which does not pickle)."""

    vehicle: object
    trajectory: object


@dataclass(frozen=True)
class Nominal:
    """What every run of a campaign shares.

    Attributes
    ----------
    campaign : slosh.campaign.dispersion.Campaign
    loop : slosh.sim.loop.Loop
        The loop of the campaign's case.
    param_names : tuple of str
        The flown plant's, ``Plant(modes, loop.bending).param_names``: the rigid
        rows first, then the bending modes'.
    modes : int
    t : ndarray, shape ``(N,)``
    inputs : ndarray, shape ``(N, n_in)``
        Nominal per-step inputs, step-major (``Loop.input_layout`` along the rows of
        each step).
    params : ndarray, shape ``(n_p, N)``
        The nominal plant-parameter rows of ``inputs``, contiguous (what a run
        disperses, and the scheduled masses and frequencies of the slosh energy).
    x0 : ndarray, shape ``(n_s,)``
        Initial loop state.
    altitude, accel : ndarray, shape ``(N,)``
        Nominal altitude (wind rows of a dispersed gust) and axial specific force
        (slosh frequencies of a dispersed thrust or mass) at ``t``.
    grid, grid_params, grid_altitude, grid_speed, grid_accel : ndarray
        The true-frequency grid: times ``(G,)``, nominal parameters ``(n_p, G)``,
        altitude, speed and specific force ``(G,)``.
    reference_db : float
        Slosh-band RMS of the nominal PID-alone ``delta_cmd_p``, dB.
    first_excitation_s : float
        When the nominal PID-alone slosh first exceeds
        :data:`slosh.sim.simulation.EXCITATION_M`: the start of the estimator's
        convergence clock.
    estimation : slosh.sim.closed_loop.Estimation or None
        The adaptive loop's estimation, built once: each batch restarts it
        (:meth:`slosh.sim.closed_loop.Estimation.batch`). None for a case that
        does not adapt.
    tracking : slosh.sim.closed_loop.BendingTracking or None
        A tracking bending filter's estimation, built once and restarted by
        each batch (:meth:`slosh.sim.closed_loop.BendingTracking.batch`); None
        otherwise.
    structure : object or None
        The vehicle and its nominal trajectory, for the bending moment at
        maximum dynamic pressure; None for a rigid campaign.
    gains : slosh.gnc.design.GainSchedule
    config : slosh.gnc.autopilot.LoopConfig
    """

    campaign: object
    loop: object
    param_names: tuple
    modes: int
    t: np.ndarray
    inputs: np.ndarray
    params: np.ndarray
    x0: np.ndarray
    altitude: np.ndarray
    accel: np.ndarray
    grid: np.ndarray
    grid_params: np.ndarray
    grid_altitude: np.ndarray
    grid_speed: np.ndarray
    grid_accel: np.ndarray
    reference_db: float
    first_excitation_s: float
    estimation: object
    tracking: object
    structure: object
    gains: object
    config: object


def nominal(campaign):
    """Design the nominal gains and compute the shared inputs and the PID-alone reference.

    Parameters
    ----------
    campaign : slosh.campaign.dispersion.Campaign

    Returns
    -------
    Nominal

    Raises
    ------
    slosh.errors.InputError
        If the thrust and mass dispersions can leave no positive axial specific
        force (:func:`slosh.campaign.dispersion.check_draws`).
    """
    scenario = campaign.scenario
    config = LoopConfig.from_mapping(scenario.autopilot | {"dt": scenario.dt}, scenario.source)
    schedule = Schedule(scenario.vehicle)
    check_draws(campaign, schedule)  # before anything is flown: the one dispersion rule that needs the flight
    gains = design(schedule, config)
    t_end = scenario.t_end or schedule.t_end
    # the slosh notch's placement designed once, for the case, the bending notch and the PID-alone reference
    placed = campaign.case in loop_mod.PLACED or scenario.bending
    placement = loop_mod.scenario_placement(schedule, scenario, config, gains) if placed else None
    loop = loop_mod.make_loop(campaign.case, schedule, scenario, config, gains, placement)
    pid = cl.run_cases(schedule, scenario, ["pid"], gains, config, t_end=t_end, placement=placement)["pid"]
    fi = inputs_mod.flight_inputs(schedule, scenario, loop, gains, t_end)
    band = db(slosh_band_rms(pid.t, pid.output("delta_cmd_p"), pid.slosh_frequency))
    first = first_excitation(pid, schedule.modes)
    grid = inputs_mod.time_grid(fi.t, inputs_mod.FREQUENCY_GRID_S)
    structure = _Structure(schedule.vehicle, schedule.trajectory) if loop.bending else None
    names = tuple(_plant(schedule.modes, loop.bending).param_names)
    return Nominal(campaign=campaign, loop=loop, param_names=names, modes=schedule.modes,
                   t=fi.t, inputs=np.ascontiguousarray(fi.inputs.T), params=fi.inputs[_rows(loop, "p")].copy(),
                   x0=inputs_mod.initial_state(loop, schedule, scenario),
                   altitude=schedule.altitude(fi.t), accel=schedule.accel(fi.t), grid=grid,
                   grid_params=inputs_mod.true_params(schedule, grid, scenario.truth), grid_altitude=schedule.altitude(grid),
                   grid_speed=schedule.axial_air_speed(grid), grid_accel=schedule.accel(grid), reference_db=band,
                   first_excitation_s=first, estimation=cl.estimation([loop], fi.t),
                   tracking=cl.bending_tracking([loop], fi.t), structure=structure, gains=gains, config=config)


@cache
def _plant(modes, bending):
    return Plant(modes, bending)


def _rows(loop, name):
    """The rows of one part of the per-step inputs, as a slice (the parts are contiguous)."""
    rows = loop.input_rows(name)
    return slice(int(rows[0]), int(rows[-1]) + 1)


def true_frequency(nom, grid_params):
    """True slosh frequency of runs: the slosh poles of their dispersed pitch models, interpolated in time.

    One eigenvalue call for all the runs' grid points (each matrix is solved on
    its own, so a run's frequencies do not depend on the others).

    Parameters
    ----------
    nom : Nominal
    grid_params : sequence of ndarray, each ``(n_p, G)``
        Dispersed parameters of each of ``B`` runs on ``nom.grid`` (:func:`run_inputs`).

    Returns
    -------
    ndarray, shape ``(B, modes, N)``
        Hz, at ``nom.t``.
    """
    count, points = len(grid_params), nom.grid.size
    freq, _ = slosh_modes(np.concatenate(grid_params, axis=1), np.tile(nom.grid_speed, count), nom.modes)
    return inputs_mod.interpolate_rows(nom.t, nom.grid, freq.reshape(count, points, nom.modes).transpose(0, 2, 1))


def run_inputs(nom, seed, i, out=None):
    """Dispersed values, per-step inputs and dispersed parameter grid of run ``i``.

    Parameters
    ----------
    nom : Nominal
    seed : int
        Campaign seed.
    i : int
        Run index.
    out : ndarray, shape ``(N, n_in)``, optional
        A slice of a chunk's array that holds ``nom.inputs`` in the rows no run
        changes: only the parameter and noise rows are written. A copy of
        ``nom.inputs`` if omitted.

    Returns
    -------
    values : dict
        From :func:`slosh.campaign.dispersion.draw`.
    inputs : ndarray, shape ``(N, n_in)``
        Step-major, as ``nom.inputs``.
    grid_params : ndarray, shape ``(n_p, G)``
        The dispersed parameters on ``nom.grid``, for :func:`true_frequency`.

    Raises
    ------
    ValueError
        If the draw is not physical (see :func:`slosh.campaign.dispersion.disperse_params`).
    """
    scenario = nom.campaign.scenario
    values = draw(nom.campaign, seed, i)
    wind = scenario.vehicle.wind
    params = disperse_params(nom.params, nom.param_names, values, wind, nom.altitude, nom.accel)
    rigid = nom.param_names[:nom.grid_params.shape[0]]  # the frequency grid holds the rigid rows only
    grid_params = disperse_params(nom.grid_params, rigid, values, wind, nom.grid_altitude, nom.grid_accel)
    inputs = np.array(nom.inputs) if out is None else out
    inputs[:, _rows(nom.loop, "p")] = params.T
    rng = noise_rng(values, seed, i)
    sensors, n = scenario.vehicle.sensors, nom.t.size
    inputs[:, _rows(nom.loop, "gyro")] = (rng.normal(scale=sensors.gyro_noise_density / np.sqrt(scenario.dt),
                                                     size=(2, n)) + sensors.gyro_bias).T
    inputs[:, _rows(nom.loop, "nav")] = rng.normal(scale=scenario.nav_noise, size=(2, n)).T
    return values, inputs, grid_params


def run_params(nom, seed, i):
    """The flown plant parameters of run ``i``: what weighs its slosh energy in :func:`metrics`.

    Parameters
    ----------
    nom : Nominal
    seed, i : int
        Campaign seed and run index.

    Returns
    -------
    ndarray, shape ``(n_p, N)``
    """
    return disperse_params(nom.params, nom.param_names, draw(nom.campaign, seed, i), nom.campaign.scenario.vehicle.wind,
                           nom.altitude, nom.accel)


def fly(nom, inputs, slosh_frequency, width=None, out=None):
    """Fly a batch of runs together.

    Parameters
    ----------
    nom : Nominal
    inputs : ndarray, shape ``(width, N, n_in)``, or a list of ``B`` arrays ``(N, n_in)``
        Step-major per-step inputs of each run (:func:`run_inputs`); in an array of
        the full width, the columns after the ``B`` runs are flown and dropped.
    slosh_frequency : sequence of ndarray, each ``(modes, N)``
        True slosh frequency of each of the ``B`` runs (:func:`true_frequency`).
    width : int, optional
        Width of the compiled function, at least ``B``; the extra columns fly
        copies of the first run and are dropped. One width per campaign means one
        compiled library however the chunks are filled.
    out : tuple of ndarray, optional
        ``(states, outputs)`` to fly into, as :func:`slosh.sim.closed_loop.fly_chunks`;
        the flights returned are views of them.

    Returns
    -------
    list of slosh.sim.closed_loop.Flight
        Cut at the first envelope violation, as :func:`slosh.sim.closed_loop.run`.
    """
    count = len(slosh_frequency)
    width = width or count
    if isinstance(inputs, np.ndarray) and inputs.shape[0] == width:
        stacked = inputs
    else:
        stacked = np.empty((width,) + inputs[0].shape)
        stacked[:count] = inputs[:count]
        stacked[count:] = inputs[0]
    if nom.loop.case == "informed":  # the prior of each run's true plant: its lowest slosh pole
        row = int(nom.loop.input_rows("f_prior")[0])
        for b, f in enumerate(slosh_frequency):
            stacked[b, :, row] = f.min(axis=0)
    plant = _plant(nom.modes, nom.loop.bending)
    fn = cl.compiled_flight(loop_mod.step_code(nom.loop), plant, width)
    tracking = None if nom.tracking is None else nom.tracking.batch(width)
    states, outputs = cl.fly_chunks(fn, np.repeat(nom.x0[None, :], width, axis=0), stacked, out=out,
                                    estimator=None if nom.estimation is None else nom.estimation.batch(width),
                                    tracking=tracking)
    notch = None if tracking is None else tracking.notch(nom.t.size)
    fi = [inputs_mod.FlightInputs(t=nom.t, inputs=None, slosh_frequency=f) for f in slosh_frequency]
    return [cl.finish(nom.loop, plant, fi[b], states[b].T, outputs[b].T, None if notch is None else notch[b])
            for b in range(count)]


def margin_times(nom):
    """The frozen-time points of a run's bending margin: every other design point of the gains, up to 5 s
    before burnout (:data:`slosh.gnc.prior.BURNOUT_MARGIN_S`), as the summary's bending margins stop.

    Every other point halves the cost per run; the mode's frequency rises about 5 % between two of them on
    the default vehicle (3.0 to 5.9 Hz over the flight), so a row can miss a smallest margin that lies
    between them. The summary's margins as flown use every design point.

    Parameters
    ----------
    nom : Nominal

    Returns
    -------
    ndarray, shape ``(P,)``
        s.
    """
    t = nom.gains.t
    return t[t <= nom.structure.trajectory.t[-1] - BURNOUT_MARGIN_S][::2]


_base = {}  # the worker's schedule of the campaign's vehicle: a Schedule does not pickle, so each process flies one


def _flown(nom, values):
    """The schedule of a run's flown plant: the scenario's ``[truth]``, then the run's dispersions."""
    vehicle = nom.structure.vehicle
    if _base.get("vehicle") is not vehicle:
        _base.clear()
        _base.update(vehicle=vehicle, schedule=Schedule(vehicle))
    run = {k: v for k, v in (values or {}).items() if base_name(k) != "noise_seed"}
    return inputs_mod.flown_schedule(_base["schedule"], (nom.campaign.scenario.truth, run))


def flown_margins(nom, flight, values=None):
    """A run's first bending mode's smallest gain-stabilization and phase margins, as flown (:data:`BENDING_METRICS`).

    Parameters
    ----------
    nom : Nominal
        Of a campaign that flies bending modes.
    flight : slosh.sim.closed_loop.Flight
    values : dict, optional
        The run's dispersed values (:func:`slosh.campaign.dispersion.draw`); default none (the nominal plant).

    Returns
    -------
    margin_db : float
        NaN if the flight ended before the first point.
    pm_deg : float
        Over the points where the mode's loop gain is above 0 dB; inf if there is none, NaN as ``margin_db``.
    """
    times = margin_times(nom)
    times = times[times <= flight.t[-1]]
    if not times.size:
        return float("nan"), float("nan")
    schedule = _flown(nom, values)
    lin = linearize(schedule, times, bending=nom.loop.bending)
    n = flight.notches(times)
    margin, pm = bending_band_margins(lin, schedule.vehicle.actuator, nom.gains, nom.config, n["notch"], n["rho"],
                                      imu=n["imu"])
    return float(np.min(margin[:, 0])), float(np.min(pm[:, 0]))


def metrics(nom, flight, params=None, values=None):
    """Summary metrics of one run.

    Parameters
    ----------
    nom : Nominal
    flight : slosh.sim.closed_loop.Flight
    params : ndarray, shape ``(n_p, N)``, optional
        The run's flown plant parameters (its dispersed slosh masses and
        frequencies weigh its slosh energy); default the campaign's nominal.
    values : dict, optional
        The run's dispersed values, for the flown plant of its bending margin
        (:func:`flown_margins`); default none.

    Returns
    -------
    dict
        :func:`campaign_metrics` keys, from :func:`slosh.sim.simulation.flight_metrics`
        plus the reduction against the nominal PID alone and, with bending
        flown, :data:`BENDING_METRICS`. The band RMS needs one 8 s window
        (:data:`slosh.sim.metrics.WINDOW_S`), the frequency metrics the adaptive
        case; otherwise they are NaN.
    """
    m = flight_metrics(flight, nom.modes, nom.first_excitation_s, nom.params if params is None else params)
    m["delta_band_reduction_db"] = nom.reference_db - m["delta_band_rms_db"]
    visible = flight_visibility(flight)
    m["first_visible_s"], m["visible_share"] = visible["first_s"], visible["share"]
    m["within_5pct_once_visible"] = within_once_visible(flight, visible, 0.05) if flight.case != "pid" else np.nan
    if nom.structure is not None:
        m["bending_deflection_max_m"] = float(np.abs(flight.part("x")[flight.loop.plant.index("eta")]).max())
        moment = moment_at_max_q(nom.structure, flight)
        m["bending_moment_max_q_Nm"] = np.nan if moment is None else moment["moment_Nm"]
        flt = flight.loop.bending_filter
        m["bending_notch_scale_end"] = (np.nan if flt is None
                                        else float(flight.bending_notch[-1] / flt.at(flight.t[-1:])[0][0]))
        m["bending_margin_db_min"], m["bending_phase_margin_deg_min"] = flown_margins(nom, flight, values)
    return {key: m[key] for key in campaign_metrics(nom.campaign)}


def _passed(values, limits):
    for key, limit in limits.items():
        metric, sense, _ = LIMITS[key]
        value = values[metric]
        if not (value <= limit if sense == "max" else value >= limit):
            return False
    return True


def chunk_runs(chunk, size, runs):
    """Run indices of chunk number ``chunk``.

    Parameters
    ----------
    chunk, size, runs : int
        Chunk number, runs per chunk, runs in the campaign.

    Returns
    -------
    range
        ``[chunk * size, (chunk + 1) * size)`` below ``runs``.
    """
    return range(chunk * size, min(runs, (chunk + 1) * size))


def _row(i, seed, chunk, nom, values, result, error):
    row = {"run": i, "seed": seed, "chunk": chunk}
    for d in nom.campaign.dispersions:
        value = values.get(d.name)
        integer = base_name(d.name) == "noise_seed"
        row[d.name] = (-1 if value is None else int(value)) if integer else (np.nan if value is None else float(value))
    row.update(result or dict.fromkeys(campaign_metrics(nom.campaign), np.nan))
    row["failed"] = error is not None
    row["passed"] = error is None and _passed(row, nom.campaign.limits)
    row["error"] = error
    return row


_held = {}  # the worker's chunk arrays and the nominal their inputs were filled from


def _chunk_arrays(nom, width):
    """A worker's inputs, states and outputs of one chunk, reused by its next chunks (no page faults).

    The inputs hold ``nom.inputs`` in every run's slot: a run then writes only
    the rows it changes (:func:`run_inputs`).
    """
    shape = (width, nom.t.size, nom.inputs.shape[1], nom.x0.size)
    if _held.get("shape") != shape:
        _held.clear()
        _held.update(shape=shape, arrays=(np.empty(shape[:3]), np.empty(shape[:2] + shape[3:]),
                                          np.empty(shape[:2] + (len(loop_mod.Loop.OUTPUTS),))))
    if _held.get("nominal") is not nom:
        _held["arrays"][0][:] = nom.inputs
        _held["nominal"] = nom
    return _held["arrays"]


def run_chunk(nom, seed, chunk, runs):
    """Fly chunk number ``chunk`` of a campaign of ``runs`` runs (the Dask task).

    The chunk's inputs are built in one ``(width, N, n_in)`` array (the
    campaign's chunk size, reused from the worker's previous chunk), flown as one
    batch, then measured run by run: a worker holds one chunk's arrays. A run
    whose inputs cannot be made (a non-physical draw) or whose flight diverges is
    a row with ``failed`` set and the reason in ``error``; the others of the
    chunk are flown as usual.

    Parameters
    ----------
    nom : Nominal
    seed : int
        Campaign seed.
    chunk : int
        Chunk number.
    runs : int
        Runs in the campaign.

    Returns
    -------
    list of dict
        One row per run, in run order: ``run``, ``seed``, ``chunk``, the
        dispersed values (named as in ``[dispersions]``), :func:`campaign_metrics`,
        ``failed``, ``passed``, ``error``.
    """
    indices = chunk_runs(chunk, nom.campaign.chunk, runs)
    width = nom.campaign.chunk
    inputs, states, outputs = _chunk_arrays(nom, width)
    rows, ready = {}, []
    for i in indices:
        values = {}
        try:
            values, _, grid_params = run_inputs(nom, seed, i, out=inputs[len(ready)])
            ready.append((i, values, grid_params))
        except Exception as error:  # recorded in the run's row: one bad run is not the end of the campaign
            rows[i] = _row(i, seed, chunk, nom, values or draw(nom.campaign, seed, i), None,
                           f"{type(error).__name__}: {error}")
    if ready:
        inputs[len(ready):] = inputs[0]
        flights = fly(nom, inputs, true_frequency(nom, [r[2] for r in ready]), width=width, out=(states, outputs))
        for b, ((i, values, _), flight) in enumerate(zip(ready, flights)):
            error = str(flight.divergence) if flight.divergence else None
            # the run's own slosh masses and frequencies weigh its slosh energy
            rows[i] = _row(i, seed, chunk, nom, values, metrics(nom, flight, inputs[b, :, _rows(nom.loop, "p")].T,
                                                                values), error)
    return [rows[i] for i in indices]
