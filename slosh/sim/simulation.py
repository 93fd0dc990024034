"""``make sim``: fly the five cases of a scenario and measure them.

The cases (:data:`slosh.sim.loop.CASES`) share the schedule, the gains and
the noise seed, so their differences are the slosh and the notch alone.
:func:`summary` computes the ``summary.json`` contract; :func:`write` writes a
results folder by the write rule of :mod:`slosh.output`.
"""

from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from slosh.errors import InputError, front_door
from slosh.gnc.autopilot import LoopConfig
from slosh.gnc.design import design
from slosh.gnc.linear import linearize
from slosh.gnc.notch import gate_open
from slosh.gnc.placement import lightest_as_flown
from slosh.gnc.prior import BURNOUT_MARGIN_S, slosh_prior
from slosh.gnc.stability import flexible_margins, rigid_margins, slosh_dampings
from slosh.output import json_text, write_folder
from slosh.plant import Plant
from slosh.sim.bending_response import deflection_measures, moment_at_max_q
from slosh.sim.closed_loop import run_cases
from slosh.sim.inputs import flown_schedule, true_params
from slosh.sim.loop import CASES, PLACED, Loop
from slosh.sim.metrics import (
    QUASI_STATIC_S,
    db,
    energy_db,
    energy_parts,
    estimator_accuracy,
    slosh_band_rms,
    slosh_energy,
    visibility,
    within,
)
from slosh.sim.scenario import Scenario
from slosh.vehicle.schedule import Schedule

__all__ = ["Simulation", "simulate", "flight_metrics", "flight_visibility", "within_once_visible",
           "first_excitation", "summary", "write", "timeseries",
           "write_timeseries"]

EXCITATION_M = 1e-3  # slosh displacement that counts as the first excitation
SEGMENTS = 5  # flight segments of the energy reductions
WITHIN_AFTER_S = 20.0  # the estimate's shares within 3 % and 10 % of a true pole are counted from here
ESTIMATED = ("paper",) + PLACED  # the cases with a frequency estimate (the placed cases' is their prior)


@dataclass
class Simulation:
    """A scenario flown in every case, with what the analysis needs.

    Attributes
    ----------
    scenario : slosh.sim.scenario.Scenario
    schedule : slosh.vehicle.schedule.Schedule
    config : slosh.gnc.autopilot.LoopConfig
    gains : slosh.gnc.design.GainSchedule
    flights : dict of str to slosh.sim.closed_loop.Flight
        One per case of :data:`slosh.sim.loop.CASES`.
    backend : str
        ``"compiled"`` or ``"numpy"``.
    """

    scenario: object
    schedule: Schedule
    config: LoopConfig
    gains: object
    flights: dict
    backend: str


@front_door
def simulate(scenario, backend="compiled", progress=None, rng=None):
    """Design the gains and fly every case.

    Parameters
    ----------
    scenario : slosh.sim.scenario.Scenario
    backend : {"compiled", "numpy"}
    progress : callable, optional
        ``progress(case, fraction)``.
    rng : numpy.random.Generator, optional
        Of the sensor noise; default the scenario's seed (a campaign replay
        gives its run's).

    Returns
    -------
    Simulation
        The schedule, loop settings and gains (designed once), and ``flights``:
        ``{case: slosh.sim.closed_loop.Flight}`` for every case of
        :data:`slosh.sim.loop.CASES`, flown on the shared per-step inputs.

    Raises
    ------
    slosh.errors.InputError
        If an argument is of the wrong type (a scenario name instead of
        ``slosh.load_scenario(name)``, say) or an unknown backend.
    """
    if not isinstance(scenario, Scenario):
        raise InputError("simulate", "scenario", scenario, "must be a Scenario: slosh.load_scenario(NAME or FILE)")
    if backend not in ("compiled", "numpy"):
        raise InputError("simulate", "backend", backend, 'must be "compiled" or "numpy"')
    if progress is not None and not callable(progress):
        raise InputError("simulate", "progress", progress, "must be callable as progress(case, fraction), or None")
    config = LoopConfig.from_mapping(scenario.autopilot | {"dt": scenario.dt}, scenario.source)
    schedule = Schedule(scenario.vehicle)
    gains = design(schedule, config)
    flights = run_cases(schedule, scenario, CASES, gains, config, backend=backend, progress=progress, rng=rng)
    return Simulation(scenario, schedule, config, gains, flights, backend)


def flight_metrics(flight, modes, first_excitation_s=None, params=None):
    """The per-run measures of one flight, as ``make sim`` and a Monte Carlo row report them.

    Parameters
    ----------
    flight : slosh.sim.closed_loop.Flight
    modes : int
        Slosh modes of the plant.
    first_excitation_s : float, optional
        Start of the estimator's convergence clock (the PID-alone first
        excitation); the frequency measures need it and an adaptive flight.
    params : ndarray, shape ``(n_p, N)``, optional
        The scheduled plant parameters along ``flight.t`` (``Plant.param_names``
        order); the slosh energy needs their slosh masses and frequencies.

    Returns
    -------
    dict
        ``max_slosh_m`` (0 for ``rigid``), ``max_delta_deg``,
        ``max_delta_rate_deg_s``, ``delta_band_rms_db`` (slosh-band RMS of
        ``delta_cmd_p``; NaN without one 8 s window), ``reference_error_rms``,
        ``slosh_energy_db`` (mean slosh mechanical energy, dB re 1 J),
        ``frequency_error_pct``, ``convergence_time_s``,
        ``within_10pct_after_20s``, ``within_5pct_after_20s``,
        ``within_3pct_after_20s`` (the estimate's share of the flight after 20 s
        within 10 %, 5 % and 3 % of a true pole; NaN unless measured), ``gate_open_share`` (the share of the flight in which the
        ``paper`` estimator adapts; NaN for the other cases), ``t_end_s``.
        Every frequency measure is against ``flight.slosh_frequency``, the flown
        plant's poles.
    """
    t = flight.t
    act = flight.part("act")
    x = flight.part("x")
    plant = Plant(modes, flight.loop.bending)
    e, de = x[plant.index("e")], x[plant.index("de")]
    with np.errstate(divide="ignore", invalid="ignore"):
        band = db(slosh_band_rms(t, flight.output("delta_cmd_p"), flight.slosh_frequency)) if t.size > 1 else np.nan
    conv = err = share = share3 = share5 = float("nan")
    gate = float(np.mean(gate_open(flight.part("notch_p"), flight.loop.notch_settings))) \
        if flight.case == "paper" else float("nan")
    if flight.case in ESTIMATED and first_excitation_s is not None and t.size > 1:
        conv, err = estimator_accuracy(t, flight.output("f_est"), flight.slosh_frequency, first_excitation_s)
        late = t >= t[0] + WITHIN_AFTER_S
        if late.any():
            share = float(np.mean(within(flight.output("f_est")[late], flight.slosh_frequency[:, late], 0.10)))
            share3 = float(np.mean(within(flight.output("f_est")[late], flight.slosh_frequency[:, late], 0.03)))
            share5 = float(np.mean(within(flight.output("f_est")[late], flight.slosh_frequency[:, late], 0.05)))
    energy = float("nan")
    if params is not None:
        p = params[:, :t.size]
        energy = energy_db(slosh_energy(e, de, p[plant.index("m_s")], p[plant.index("omega_y")],
                                        p[plant.index("omega_z")]))
    return {"max_slosh_m": float(np.abs(e).max()) if flight.case != "rigid" else 0.0,
            "max_delta_deg": float(np.degrees(np.abs(act[[0, 2]]).max())),
            "max_delta_rate_deg_s": float(np.degrees(np.abs(act[[1, 3]]).max())), "delta_band_rms_db": band,
            "reference_error_rms": float(np.sqrt(np.mean(flight.output("e") ** 2))),
            "slosh_energy_db": energy, "frequency_error_pct": err, "convergence_time_s": conv,
            "within_10pct_after_20s": share, "within_5pct_after_20s": share5, "within_3pct_after_20s": share3,
            "gate_open_share": gate,
            "t_end_s": float(t[-1])}


def flight_visibility(flight):
    """:func:`slosh.sim.metrics.visibility` of a flight's reference error against its true poles.

    Parameters
    ----------
    flight : slosh.sim.closed_loop.Flight

    Returns
    -------
    dict
    """
    return visibility(flight.t, flight.output("r"), flight.slosh_frequency)


def within_once_visible(flight, visible, tolerance):
    """The share of the flight from the first visible line on with the estimate within ``tolerance`` of a true pole.

    Parameters
    ----------
    flight : slosh.sim.closed_loop.Flight
    visible : dict
        :func:`flight_visibility` (of the flight itself, or of the case whose signals define it).
    tolerance : float
        Relative.

    Returns
    -------
    float
        NaN if the slosh is never visible.
    """
    if not np.isfinite(visible["first_s"]):
        return float("nan")
    late = flight.t >= visible["first_s"]
    return float(np.mean(within(flight.output("f_est")[late], flight.slosh_frequency[:, late], tolerance)))


def first_excitation(flight, modes):
    """Time of the first slosh displacement past :data:`EXCITATION_M`: the estimator's convergence clock.

    Parameters
    ----------
    flight : slosh.sim.closed_loop.Flight
        Usually the PID-alone case, whose slosh no filter has touched.
    modes : int
        Slosh modes of the plant.

    Returns
    -------
    float
        s; the flight's start if the slosh never reaches it.
    """
    hit = np.abs(flight.part("x")[Plant(modes, flight.loop.bending).index("e")]).max(axis=0) > EXCITATION_M
    return float(flight.t[np.argmax(hit)]) if hit.any() else float(flight.t[0])


def _energy(sim, flight):
    """Slosh energy history of a flight with the flown plant's masses and frequencies, its quasi-static and its
    oscillating parts, J (:func:`slosh.sim.metrics.energy_parts`)."""
    ix, ixx = sim.schedule.plant.index, flight.loop.plant.index  # rigid parameters, the flown plant's states
    p = true_params(sim.schedule, flight.t, sim.scenario.truth)
    mass = p[ix("m_s")] * (1e-6 if flight.case == "rigid" else 1.0)
    omega_y, omega_z = p[ix("omega_y")], p[ix("omega_z")]
    x = flight.part("x")
    e = x[ixx("e")]
    return energy_parts(e, x[ixx("de")], mass, omega_y, omega_z, max(1, int(round(QUASI_STATIC_S / sim.scenario.dt))))


def summary(sim):
    """The ``summary.json`` contract as a dict (see ``docs/simulation.md``), and the analysis behind it.

    Parameters
    ----------
    sim : Simulation

    Returns
    -------
    data : dict
        JSON-ready summary.
    analysis : dict
        ``"margins"`` (:class:`slosh.gnc.stability.Margins`), ``"damping"`` (ideal
        filters) and ``"damping_flown"`` (filters as flown), each a dict of
        :class:`slosh.gnc.stability.SloshDamping` per case; ``"bending"``, with
        bending flown, :class:`slosh.gnc.stability.BendingMargins` per case as
        flown (None for a rigid flight).
    """
    f, modes = sim.flights, sim.schedule.modes
    # the same span for every case: up to the earliest end (a diverged case ends early)
    t_end = min(fl.t[-1] for fl in f.values())
    t0 = float(f["rigid"].t[0])
    band, energy, quasi_static, oscillating, histories = {}, {}, {}, {}, {}
    for case, fl in f.items():
        keep = fl.t <= t_end
        band[case] = {
            "q": db(slosh_band_rms(fl.t[keep], fl.part("x")[fl.loop.plant.index("q")][keep], fl.slosh_frequency[:, keep])),
            "delta": db(slosh_band_rms(fl.t[keep], fl.output("delta_cmd_p")[keep], fl.slosh_frequency[:, keep])),
        }
        total, static, swing = _energy(sim, fl)
        histories[case] = (fl.t[keep], total[keep])
        energy[case] = energy_db(histories[case][1])
        quasi_static[case] = energy_db(static[keep])
        oscillating[case] = energy_db(swing[keep])
    edges = np.linspace(t0, t_end, SEGMENTS + 1)
    segments = []
    for lo, hi in zip(edges[:-1], edges[1:]):
        seg = {case: energy_db(e[(t >= lo) & (t <= hi)]) for case, (t, e) in histories.items()}
        segments.append({"span_s": [float(lo), float(hi)], "slosh_energy_db": seg,
                         **{f"slosh_energy_adaptive_vs_{c}": seg[c] - seg["adaptive"]
                            for c in ("pid", "fixed", "paper")}})
    t_x = first_excitation(f["pid"], modes)
    metrics = {case: flight_metrics(fl, modes, t_x) for case, fl in f.items()}
    def finite(v):  # NaN: not measured (a flight shorter than 20 s; JSON has no NaN)
        return None if not np.isfinite(v) else float(v)

    visible = flight_visibility(f["adaptive"])
    estimates = {case: {"convergence_time_s": finite(metrics[case]["convergence_time_s"]),
                        "median_error_pct": finite(metrics[case]["frequency_error_pct"]),
                        "within_10pct_after_20s": finite(metrics[case]["within_10pct_after_20s"]),
                        "within_5pct_after_20s": finite(metrics[case]["within_5pct_after_20s"]),
                        "within_3pct_after_20s": finite(metrics[case]["within_3pct_after_20s"]),
                        "within_5pct_once_visible": finite(within_once_visible(f[case], visible, 0.05)),
                        "gate_open_share": finite(metrics[case]["gate_open_share"])}
                 for case in ESTIMATED}
    estimates["adaptive"] |= {"first_visible_s": finite(visible["first_s"]),
                              "visible_share": finite(visible["share"]),
                              "adaptation_gain_db": energy["scheduled"] - energy["adaptive"],
                              "adaptation_limit_db": energy["scheduled"] - energy["informed"]}
    times = sim.gains.t
    margins = sim.gains.margins or rigid_margins(sim.schedule, sim.gains, sim.config, times)
    rho = sim.scenario.notch.rho
    loops = {case: fl.loop for case, fl in f.items()}
    fixed_hz = float(np.arccos(-loops["fixed"].fixed_k0) / (2 * np.pi * sim.scenario.dt))
    prior = slosh_prior(sim.schedule)
    placement = loops["adaptive"].placement
    offset, width = loops["adaptive"].notch_shape(times)
    ideal = {
        "pid": {"notch": None, "rho": rho},
        "fixed": {"notch": fixed_hz, "rho": rho},
        "paper": {"notch": "tracking", "rho": rho,
                  "band": (loops["paper"].notch_settings.f_min, loops["paper"].notch_settings.f_max)},
        "adaptive": {"notch": [(o * fk,) for o, fk in zip(offset, prior.at(times))], "rho": width},
    }
    # the notches each flight flew at the design times, read once (NaN: not flown, diverged before)
    notches = {case: f[case].notches(times) for case in ("pid", "fixed", "paper", "adaptive")}
    as_flown = {case: {"notch": n["notch"], "rho": n["rho"]} for case, n in notches.items()}
    # every analysis on one linearization, the loops they share tracked once
    both = slosh_dampings(sim.schedule, sim.gains, {("ideal", c): a for c, a in ideal.items()}
                          | {("flown", c): a for c, a in as_flown.items()}, sim.config, times)
    damping = {case: both["ideal", case] for case in ideal}
    flown = {case: both["flown", case] for case in as_flown}
    before = times <= sim.schedule.t_end - BURNOUT_MARGIN_S
    # the lightest pole of any kind as flown, all cases in one batch: a notch's own unstable pole away from
    # the slosh modes does not show in the modes' damping
    cases = tuple(flown)
    f_flown = np.concatenate([notches[c]["hz"] for c in cases])
    w_flown = np.concatenate([notches[c]["rho"] for c in cases])
    lightest = lightest_as_flown(sim.schedule, sim.gains, sim.config, np.tile(times, len(cases)), f_flown, w_flown,
                                 2 * prior.f_max).reshape(len(cases), times.size)
    flown_report = {}
    for case, d, light in zip(cases, flown.values(), lightest):
        worst = np.nanmin(d.damping, axis=1)
        worst[~np.isfinite(notches[case]["hz"])] = np.nan  # not flown (diverged before)
        ok = before & np.isfinite(worst)
        flown_report[case] = {"min_to_5s_before_burnout": float(np.min(worst[ok])) if ok.any() else None,
                              "t_s": [float(t) for t in times],
                              "min_over_modes": [float(v) if np.isfinite(v) else None for v in worst],
                              "lightest_pole_min_to_5s_before_burnout": float(np.min(light[ok])) if ok.any() else None,
                              "lightest_pole": [float(v) if np.isfinite(v) else None for v in light]}
    per_case = {}
    for case, fl in f.items():
        m = metrics[case]
        per_case[case] = {
            "max_slosh_displacement_m": m["max_slosh_m"],
            "max_delta_deg": m["max_delta_deg"],
            "max_delta_rate_deg_s": m["max_delta_rate_deg_s"],
            "reference_error_rms": m["reference_error_rms"],
            "slosh_energy_db": energy[case],
            "t_end": m["t_end_s"],
            "diverged": str(fl.divergence) if fl.divergence else None,
        }
    bending, bending_margins_flown = _bending_report(sim, per_case, times, before, notches)
    limits = sim.scenario.vehicle.actuator
    return bending | {
        "scenario": sim.scenario.name,
        "backend": sim.backend,
        "span_s": [t0, float(t_end)],
        "slosh_energy_db": energy,
        "slosh_energy_quasi_static_db": quasi_static,
        "slosh_energy_oscillating_db": oscillating,
        "slosh_band_rms_db": band,
        "reduction_db": {
            "slosh_energy_adaptive_vs_pid": energy["pid"] - energy["adaptive"],
            "slosh_energy_adaptive_vs_fixed": energy["fixed"] - energy["adaptive"],
            "slosh_energy_adaptive_vs_paper": energy["paper"] - energy["adaptive"],
            "segments": segments,
            "actuator_adaptive_vs_pid": band["pid"]["delta"] - band["adaptive"]["delta"],
            "actuator_adaptive_vs_fixed": band["fixed"]["delta"] - band["adaptive"]["delta"],
            "q_adaptive_vs_pid": band["pid"]["q"] - band["adaptive"]["q"],
        },
        "slosh_damping": {case: float(np.nanmin(d.damping[before])) for case, d in damping.items()},
        "slosh_damping_flown": flown_report,
        "notch": {"band_hz": [prior.f_min, prior.f_max], "f_init_hz": prior.f_init, "t_s": [float(t) for t in times],
                  "offset": [float(o) for o in offset],
                  "pole": [int(j) for j in placement.pole(times)] if placement else [0] * times.size,
                  "notch_rho": [float(w) for w in np.broadcast_to(width, times.shape)],
                  "fixed_hz": fixed_hz},
        "estimate": estimates,
        "frequency_error_pct_median": estimates["adaptive"]["median_error_pct"],
        "convergence_time_s": estimates["adaptive"]["convergence_time_s"],
        "first_excitation_s": t_x,
        "max_slosh_displacement_m": {c: v["max_slosh_displacement_m"] for c, v in per_case.items()},
        "max_delta_deg": {c: v["max_delta_deg"] for c, v in per_case.items()},
        "max_delta_rate_deg_s": {c: v["max_delta_rate_deg_s"] for c, v in per_case.items()},
        "reference_error_rms": {c: v["reference_error_rms"] for c, v in per_case.items()},
        "limits": {"gimbal_deg": float(np.degrees(limits.gimbal_limit)),
                   "rate_deg_s": float(np.degrees(limits.rate_limit))},
        "rigid_margins": {"gain_margin_db_min": float(np.nanmin(margins.gm_db)),
                          "phase_margin_deg_min": float(np.nanmin(margins.pm_deg)),
                          "aero_gain_margin_db_min": float(np.nanmin(margins.gm_low_db))},
        "cases": per_case,
    }, {"margins": margins, "damping": damping, "damping_flown": flown, "bending": bending_margins_flown}


def _bending_report(sim, per_case, times, before, notches):
    """With bending modes flown: each case's deflection and load (added to ``per_case``), the top-level
    ``bending`` entry with the closed-loop bending damping as flown, and each case's ``BendingMargins`` as flown
    (for the figures); ``{}, None`` for a rigid flight."""
    k = sim.flights["rigid"].loop.bending
    if not k:
        return {}, None
    for case, fl in sim.flights.items():
        per_case[case]["bending"] = deflection_measures(sim.schedule, fl) | {
            "moment_at_max_q": moment_at_max_q(sim.schedule, fl)}
    flown = flown_schedule(sim.schedule, sim.scenario.truth)
    # the loop as flown: the slosh notch of each case and the bending notch each case flew, on the flown plant
    bending_filter = sim.flights["rigid"].loop.bending_filter
    lin = linearize(flown, times, bending=k)  # one linearization for every case's loop
    true_hz = np.atleast_2d(lin.bending_frequency)[:, 0]
    margins = {case: flexible_margins(lin, flown.vehicle.actuator, sim.gains, sim.config, n["notch"], n["rho"],
                                      imu=n["imu"]) for case, n in notches.items()}

    def lowest(values):
        v = values[before]
        return float(np.nanmin(v)) if np.isfinite(v).any() else None

    flown_notch = {}
    if bending_filter is not None:
        notch = {case: n["bending_hz"] for case, n in notches.items()}
        error = {case: 100 * np.abs(f / true_hz - 1) for case, f in notch.items()}
        flown_notch = {"notch_hz_flown": {case: [float(v) for v in f] for case, f in notch.items()},
                       "mode_hz_true": [float(f) for f in true_hz],
                       "notch_error_pct_max_to_5s_before_burnout": {c: float(e[before].max()) for c, e in error.items()}}
    return {"bending": {"modes": k, "t_s": [float(t) for t in times],
                        "filter": sim.scenario.bending_filter,
                        "notch_hz": None if bending_filter is None else [float(f) for f in bending_filter.at(times)[0]],
                        **flown_notch,
                        "closed_loop_damping": {case: [[float(v) for v in row] for row in m.damping]
                                                for case, m in margins.items()},
                        "closed_loop_damping_min_to_5s_before_burnout": {c: lowest(m.damping) for c, m in margins.items()},
                        "gain_margin_db": {case: [[float(-v) for v in row] for row in m.gain_db]
                                           for case, m in margins.items()},
                        "gain_margin_db_min_to_5s_before_burnout": {c: lowest(-m.gain_db) for c, m in margins.items()},
                        "stable": {case: [bool(v) for v in m.stable] for case, m in margins.items()},
                        # the slosh poles of the same loops: what the bending notch's lag costs the slosh
                        "slosh_damping_min_to_5s_before_burnout": {c: lowest(np.nanmin(m.slosh_damping, axis=1))
                                                                   for c, m in margins.items()}}}, margins


def timeseries(sim):
    """Header and rows of ``timeseries.csv``: one row per step and case.

    Parameters
    ----------
    sim : Simulation

    Returns
    -------
    header : list of str
        Column names: case, t, the states, the actuator, the loop outputs, the true slosh frequencies and,
        with a bending notch, its frequency as flown (``f_bending_notch``, Hz).
    blocks : list of (str, numpy.ndarray)
        Per case, its name and its rows, shape ``(steps, len(header) - 1)``.
    """
    names = next(iter(sim.flights.values())).loop.plant.state_names
    modes = sim.schedule.modes
    notched = next(iter(sim.flights.values())).bending_notch is not None
    header = (["case", "t"] + list(names) + ["delta_p", "delta_p_rate", "delta_y", "delta_y_rate"]
              + list(Loop.OUTPUTS) + [f"f_true{i}" for i in range(1, modes + 1)] + (["f_bending_notch"] if notched else []))
    blocks = []
    for case, fl in sim.flights.items():
        data = np.vstack([fl.t, fl.part("x"), fl.part("act"), fl.outputs, fl.slosh_frequency]
                         + ([fl.bending_notch] if notched else [])).T
        blocks.append((case, data))
    return header, blocks


def write_timeseries(sim, path):
    """Write :func:`timeseries` as the CSV file ``path``, by Arrow's CSV writer.

    Each number is the shortest decimal text that reads back to the same double
    (``nan``, ``inf`` and ``-0`` included), so the file holds what was flown exactly.

    Parameters
    ----------
    sim : Simulation
    path : str or os.PathLike
        A new file; replaced if it exists.

    Returns
    -------
    None
    """
    import pyarrow as pa
    from pyarrow import csv

    header, blocks = timeseries(sim)
    options = csv.WriteOptions(include_header=False, quoting_style="none")
    with open(path, "wb") as fh:
        fh.write((",".join(header) + "\n").encode())
        for case, rows in blocks:
            columns = [pa.array([case] * rows.shape[0])] + [pa.array(rows[:, j]) for j in range(rows.shape[1])]
            csv.write_csv(pa.Table.from_arrays(columns, names=header), fh, options)


def write(sim, out, figures=True):
    """Write ``timeseries.csv``, ``summary.json`` and the figures as the folder ``out``.

    The folder follows the write rule of :mod:`slosh.output`: it must be new,
    empty or a results folder of an earlier run, which it replaces whole in
    one rename; on failure ``out`` is left as it was.

    Parameters
    ----------
    sim : Simulation
    out : str or os.PathLike
    figures : bool
        Also draw the figures.

    Returns
    -------
    dict
        The summary.

    Raises
    ------
    slosh.errors.InputError
        If the rule forbids writing ``out`` (checked before anything is computed).
    """
    from slosh.sim import figures as fig

    def fill(tmp):
        # Arrow writes the CSV without holding the GIL: beside the analysis and the figures
        with ThreadPoolExecutor(1) as pool:
            table = pool.submit(write_timeseries, sim, tmp / "timeseries.csv")
            data, analysis = summary(sim)
            (tmp / "summary.json").write_text(json_text(data))  # strict JSON: a NaN is null
            if figures:
                fig.write_all(sim, analysis, tmp)
            table.result()
        return data

    return write_folder(out, fill, source="write", field="out")
