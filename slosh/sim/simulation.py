"""``make sim``: fly the four cases of a scenario and measure them.

The cases (:data:`slosh.sim.closed_loop.CASES`) share the schedule, the gains and
the noise seed, so their differences are the slosh and the notch alone.
:func:`summary` computes the ``summary.json`` contract; :func:`write` writes a
results folder by the write rule of :mod:`slosh.output`.
"""

import json
from dataclasses import dataclass

import numpy as np

from slosh.gnc.autopilot import LoopConfig
from slosh.gnc.design import design
from slosh.sim.closed_loop import CASES, Loop, lift_off_frequency, run_cases
from slosh.sim.metrics import db, estimator_accuracy, slosh_band_rms
from slosh.vehicle.schedule import Schedule
from slosh.gnc.stability import rigid_margins, slosh_damping
from slosh.output import write_folder

__all__ = ["Simulation", "simulate", "flight_metrics", "summary", "write", "timeseries"]

EXCITATION_M = 1e-3  # slosh displacement that counts as the first excitation


@dataclass
class Simulation:
    """A scenario flown in every case, with what the analysis needs."""

    scenario: object
    schedule: Schedule
    config: LoopConfig
    gains: object
    flights: dict
    backend: str


def simulate(scenario, backend="compiled", progress=None):
    """Design the gains and fly every case.

    Parameters
    ----------
    scenario : slosh.sim.scenario.Scenario
    backend : {"compiled", "numpy"}
    progress : callable, optional
        ``progress(case, fraction)``.

    Returns
    -------
    Simulation
        The schedule, loop settings and gains (designed once), and ``flights``:
        ``{case: slosh.sim.closed_loop.Flight}`` for every case of
        :data:`slosh.sim.closed_loop.CASES`, flown on the shared per-step inputs.
    """
    config = LoopConfig.from_mapping(scenario.autopilot | {"dt": scenario.dt}, scenario.source)
    schedule = Schedule(scenario.vehicle)
    gains = design(schedule, config)
    flights = run_cases(schedule, scenario, CASES, gains, config, backend=backend, progress=progress)
    return Simulation(scenario, schedule, config, gains, flights, backend)


def flight_metrics(flight, modes, first_excitation_s=None):
    """The per-run measures of one flight, as ``make sim`` and a Monte Carlo row report them.

    Parameters
    ----------
    flight : slosh.sim.closed_loop.Flight
    modes : int
        Slosh modes of the plant.
    first_excitation_s : float, optional
        Start of the estimator's convergence clock (the PID-alone first
        excitation); the frequency measures need it and an adaptive flight.

    Returns
    -------
    dict
        ``max_slosh_m`` (0 for ``rigid``), ``max_delta_deg``,
        ``max_delta_rate_deg_s``, ``delta_band_rms_db`` (slosh-band RMS of
        ``delta_cmd_p``; NaN without one 8 s window), ``reference_error_rms``,
        ``frequency_error_pct``, ``convergence_time_s`` (NaN unless measured),
        ``t_end_s``.
    """
    t = flight.t
    act = flight.part("act")
    e = flight.part("x")[13:13 + 2 * modes]
    with np.errstate(divide="ignore", invalid="ignore"):
        band = db(slosh_band_rms(t, flight.output("delta_cmd_p"), flight.slosh_frequency)) if t.size > 1 else np.nan
    conv = err = float("nan")
    if flight.case == "adaptive" and first_excitation_s is not None and t.size > 1:
        conv, err = estimator_accuracy(t, flight.output("f_est"), flight.slosh_frequency, first_excitation_s)
    return {"max_slosh_m": float(np.abs(e).max()) if flight.case != "rigid" else 0.0,
            "max_delta_deg": float(np.degrees(np.abs(act[[0, 2]]).max())),
            "max_delta_rate_deg_s": float(np.degrees(np.abs(act[[1, 3]]).max())), "delta_band_rms_db": band,
            "reference_error_rms": float(np.sqrt(np.mean(flight.output("e") ** 2))),
            "frequency_error_pct": err, "convergence_time_s": conv, "t_end_s": float(t[-1])}


def _first_excitation(flight, modes):
    e = flight.part("x")[13:13 + 2 * modes]
    hit = np.abs(e).max(axis=0) > EXCITATION_M
    return float(flight.t[np.argmax(hit)]) if hit.any() else float(flight.t[0])


def summary(sim):
    """The ``summary.json`` contract as a dict (see ``docs/simulation.md``)."""
    f, modes = sim.flights, sim.schedule.modes
    # the same span for every case: up to the earliest end (a diverged case ends early)
    t_end = min(fl.t[-1] for fl in f.values())
    band = {}
    for case, fl in f.items():
        keep = fl.t <= t_end
        band[case] = {
            "q": db(slosh_band_rms(fl.t[keep], fl.part("x")[11][keep], fl.slosh_frequency[:, keep])),
            "delta": db(slosh_band_rms(fl.t[keep], fl.output("delta_cmd_p")[keep], fl.slosh_frequency[:, keep])),
        }
    ad = f["adaptive"]
    t_x = _first_excitation(f["pid"], modes)
    # the same measure restricted to where PID alone is unstable: the slosh, not the
    # sensor noise that the loop carries into the band, dominates there
    conv, err = estimator_accuracy(ad.t, ad.output("f_est"), ad.slosh_frequency, t_x)
    times = sim.gains.t
    margins = sim.gains.margins or rigid_margins(sim.schedule, sim.gains, sim.config, times)
    fixed_hz = sim.scenario.notch.fixed or lift_off_frequency(sim.schedule)
    damping = {
        "pid": slosh_damping(sim.schedule, sim.gains, sim.config, times, None, sim.scenario.notch.rho),
        "fixed": slosh_damping(sim.schedule, sim.gains, sim.config, times, fixed_hz, sim.scenario.notch.rho),
        "adaptive": slosh_damping(sim.schedule, sim.gains, sim.config, times, "tracking", sim.scenario.notch.rho,
                                  band=(sim.scenario.notch.f_min, sim.scenario.notch.f_max)),
    }
    unstable = [t for t, d in zip(damping["pid"].t, damping["pid"].damping) if np.nanmin(d) < 0]
    late = None
    if unstable:
        t0 = unstable[0]
        late = {case: db(slosh_band_rms(fl.t[fl.t <= t_end], fl.output("delta_cmd_p")[fl.t <= t_end],
                                        fl.slosh_frequency[:, fl.t <= t_end], t_min=t0)) for case, fl in f.items()}
        late = {"from_s": float(t0), "actuator_adaptive_vs_pid": late["pid"] - late["adaptive"],
                "actuator_adaptive_vs_fixed": late["fixed"] - late["adaptive"]}
    per_case = {}
    for case, fl in f.items():
        m = flight_metrics(fl, modes)
        per_case[case] = {
            "max_slosh_displacement_m": m["max_slosh_m"],
            "max_delta_deg": m["max_delta_deg"],
            "max_delta_rate_deg_s": m["max_delta_rate_deg_s"],
            "reference_error_rms": m["reference_error_rms"],
            "t_end": m["t_end_s"],
            "diverged": str(fl.divergence) if fl.divergence else None,
        }
    limits = sim.scenario.vehicle.actuator
    return {
        "scenario": sim.scenario.name,
        "backend": sim.backend,
        "span_s": [float(f["rigid"].t[0]), float(t_end)],
        "slosh_band_rms_db": band,
        "reduction_db": {
            "actuator_adaptive_vs_pid": band["pid"]["delta"] - band["adaptive"]["delta"],
            "actuator_adaptive_vs_fixed": band["fixed"]["delta"] - band["adaptive"]["delta"],
            "q_adaptive_vs_pid": band["pid"]["q"] - band["adaptive"]["q"],
        },
        "reduction_db_where_pid_unstable": late,
        "slosh_damping": {case: float(np.nanmin(d.damping)) for case, d in damping.items()},
        "slosh_damping_unstable_times_s": {
            case: [float(t) for t, d in zip(d.t, d.damping) if np.nanmin(d) < 0] for case, d in damping.items()},
        "frequency_error_pct_median": err,
        "convergence_time_s": conv,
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
    }, {"margins": margins, "damping": damping}


def timeseries(sim):
    """Header and rows of ``timeseries.csv``: one row per step and case."""
    names = sim.schedule.plant.state_names
    modes = sim.schedule.modes
    header = (["case", "t"] + list(names) + ["delta_p", "delta_p_rate", "delta_y", "delta_y_rate"]
              + list(Loop.OUTPUTS) + [f"f_true{i}" for i in range(1, modes + 1)])
    blocks = []
    for case, fl in sim.flights.items():
        data = np.vstack([fl.t, fl.part("x"), fl.part("act"), fl.outputs, fl.slosh_frequency]).T
        blocks.append((case, data))
    return header, blocks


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
        data, analysis = summary(sim)
        (tmp / "summary.json").write_text(json.dumps(data, indent=2) + "\n")
        header, blocks = timeseries(sim)
        with open(tmp / "timeseries.csv", "w") as fh:
            fh.write(",".join(header) + "\n")
            for case, rows in blocks:
                for row in rows:
                    fh.write(case + "," + ",".join(f"{v:.9g}" for v in row) + "\n")
        if figures:
            fig.write_all(sim, analysis, tmp)
        return data

    return write_folder(out, fill, source="write", field="out")
