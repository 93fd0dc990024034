"""Command-line interface: ``slosh`` (the console command of the package) or ``python -m slosh``.

- ``--version``: the installed package's version;

- ``vehicle show NAME|FILE [--plot PNG]``: the schedule of a vehicle;
- ``linearize --vehicle NAME|FILE --t T [--json] [--plot PNG]``: the pitch
  transfer function, its poles and zeros, and the slosh modes at time ``T``;
- ``sim --scenario NAME|FILE [--backend compiled|numpy] [--out DIR]``: the four
  closed-loop cases, written to ``results/<scenario>/`` (see :mod:`slosh.sim.simulation`);
  ``--mc-run I [--mc-seed S]`` instead replays run ``I`` of a Monte Carlo campaign;
- ``montecarlo --scenario FILE --runs N ...``: a dispersed campaign on Dask
  (:mod:`slosh.campaign.montecarlo`).

Exit status (``docs/reliability.md``): 0 on success; 2 on a usage error or
invalid input (one line on stderr, ``FILE: FIELD = VALUE: RULE``, nothing on
stdout, no file written); 130 when interrupted (Ctrl-C: one line, nothing
partial left); 1 when the operating system refuses a write (one line naming the
path) or on an internal error, a bug: one line saying so and naming the log
file that holds its traceback. Output folders and plots follow the write rule
of :mod:`slosh.output`; JSON output is strict (``null``, never ``NaN``).
"""

import argparse
import dataclasses
import os
import sys
import tempfile
import traceback
from functools import cache

import numpy as np

from slosh.campaign.montecarlo import MAX_RUNS, main_montecarlo
from slosh.campaign.montecarlo import add_parser as add_montecarlo_parser
from slosh.errors import InputError, bounded_integer, real_times
from slosh.output import check_folder, check_plot, json_text, safe_name, write_plot
from slosh.sim.scenario import MAX_SEED

__all__ = ["main", "parser"]


class _Parser(argparse.ArgumentParser):
    """argparse with its usage errors as one line (``command line: ...``), exit status 2."""

    def error(self, message):
        self.exit(2, f"command line: {message} (see {self.prog} --help)\n")


def _version():
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("slosh")
    except PackageNotFoundError:  # the source tree on sys.path without an install
        return "unknown (not installed)"


@cache  # built once per process: main() may be called many times in one (the tests do)
def parser():
    """The ``slosh`` command's argument parser, with every subcommand.

    Returns
    -------
    argparse.ArgumentParser
        Its errors are one line and exit 2, like every input error of the command.
    """
    top = _Parser(prog="slosh", description="Launch-vehicle attitude dynamics with fuel slosh.")
    top.add_argument("--version", action="version", version=f"slosh {_version()}")
    commands = top.add_subparsers(dest="command", required=True)
    vehicle = commands.add_parser("vehicle", help="vehicle descriptions")
    actions = vehicle.add_subparsers(dest="action", required=True)
    show = actions.add_parser("show", help="print the schedule of a vehicle at a few times")
    show.add_argument("vehicle", metavar="NAME|FILE", help="name in vehicles/ or path to a TOML file")
    show.add_argument("--plot", metavar="PNG", help="also save mass, CG, slosh frequencies and masses against time")
    lin = commands.add_parser("linearize", help="pitch transfer function q/delta_p at a flight time")
    lin.add_argument("--vehicle", default="default", metavar="NAME|FILE")
    lin.add_argument("--t", type=float, required=True, metavar="T", help="flight time, s")
    lin.add_argument("--json", action="store_true", help="print JSON instead of text")
    lin.add_argument("--plot", metavar="PNG", help="save Bode and pole-zero maps with and without slosh")
    sim = commands.add_parser("sim", help="closed-loop flight of a scenario, four cases")
    sim.add_argument("--scenario", default="default", metavar="NAME|FILE")
    sim.add_argument("--backend", choices=("compiled", "numpy"), default="compiled")
    sim.add_argument("--out", metavar="DIR", help="results folder (default results/<scenario>)")
    sim.add_argument("--mc-run", type=int, metavar="I", help="replay run I of the scenario's Monte Carlo campaign")
    sim.add_argument("--mc-seed", type=int, metavar="S", help="campaign seed of the replay (default: the file's)")
    add_montecarlo_parser(commands)
    return top


def _report(schedule, times):
    """The schedule at ``times`` as lines of text."""
    p = dict(zip(schedule.param_names, schedule.params(times)))
    v = schedule.vehicle
    lines = [f"vehicle {v.name} ({v.form}): {v.description}",
             f"span {schedule.t_start:g} .. {schedule.t_end:g} s, {schedule.modes} slosh mode(s): "
             + ", ".join(schedule.mode_labels),
             "stations x_g, x_cp, x_s are relative to O, the rigid-part CG",
             f"tank f_i: frequency of slosh mode i alone, sqrt(k_i / m_si), {_tank_source(schedule)}; "
             "the slosh poles of the coupled pitch dynamics differ (slosh linearize)"]
    columns = [("t s", times), ("h km", schedule.altitude(times) / 1e3), ("Mach", schedule.mach(times)),
               ("qbar kPa", schedule.qbar(times) / 1e3), ("a m/s2", schedule.accel(times)),
               ("theta deg", np.degrees(schedule.theta(times))), ("m kg", p["m"]), ("I_yy kg m2", p["I_yy"]),
               ("T kN", p["T"] / 1e3), ("x_g m", p["x_g"]), ("x_cp m", p["x_cp"]), ("rho kg/m3", p["rho"])]
    for i in range(1, schedule.modes + 1):
        columns += [(f"m_s{i} kg", p[f"m_s{i}"]), (f"x_s{i} m", p[f"x_s{i}"]),
                    (f"tank f_{i} Hz", p[f"omega_y{i}"] / (2 * np.pi))]
    for title, values in columns:
        lines.append(f"{title:>11} " + " ".join(f"{value:>10.4g}" for value in values))
    return lines + _bending_report(v, times)


def _bending_report(vehicle, times):
    """The vehicle's bending modes at ``times`` as lines of text; one line if it flies rigid."""
    from slosh.vehicle.bending import bending_modes

    if not vehicle.elastic_modes:
        return ["no bending structure: the vehicle flies rigid"]
    b = bending_modes(vehicle, times)
    lines = [f"{vehicle.elastic_modes} bending mode(s): shape phi and slope sig (1/m) at the gimbal (_g), the gyro "
             "and each slosh mass (_s<i>)"]
    for j in range(vehicle.elastic_modes):
        k = j + 1
        columns = [(f"fb{k} Hz", b.omega[j] / (2 * np.pi)), (f"Mb{k} kg", b.modal_mass[j]), (f"zeta_b{k}", b.zeta[j]),
                   (f"phi{k}_g", b.shape_gimbal[j]), (f"sig{k}_g", b.slope_gimbal[j]),
                   (f"phi{k}_gyro", b.shape_gyro[j]), (f"sig{k}_gyro", b.slope_gyro[j])]
        for i in range(b.shape_slosh.shape[1]):
            columns += [(f"phi{k}_s{i + 1}", b.shape_slosh[j, i]), (f"sig{k}_s{i + 1}", b.slope_slosh[j, i])]
        lines += [f"{title:>11} " + " ".join(f"{value:>10.4g}" for value in values) for title, values in columns]
    return lines


def _tank_source(schedule):
    """Where a vehicle's tank slosh frequencies come from, for the printed labels."""
    return "SP-106" if schedule.vehicle.form == "physical" else "lumped table"


def _plot(schedule, target):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = np.linspace(schedule.t_start, schedule.t_end, 301)
    p = dict(zip(schedule.param_names, schedule.params(t)))
    slosh = [p[f"m_s{i}"] for i in range(1, schedule.modes + 1)]
    flexible = schedule.vehicle.elastic_modes > 0
    fig, axes = plt.subplots(3 if flexible else 2, 2, figsize=(10, 10 if flexible else 7), sharex=True)
    axes[0, 0].plot(t, p["m"] / 1e3, label="rigid part")
    axes[0, 0].plot(t, (p["m"] + sum(slosh)) / 1e3, label="total")
    axes[0, 0].set(ylabel="mass (t)")
    axes[0, 0].legend()
    axes[0, 1].plot(t, -p["x_g"], label="O above gimbal")
    axes[0, 1].set(ylabel="CG: O relative to gimbal (m)")
    for i, label in enumerate(schedule.mode_labels, start=1):
        axes[1, 0].plot(t, p[f"omega_y{i}"] / (2 * np.pi), label=label)
        axes[1, 1].plot(t, p[f"m_s{i}"], label=label)
    axes[1, 0].set(xlabel="time (s)", ylabel="SP-106 tank slosh frequency (Hz)")
    axes[1, 1].set(xlabel="time (s)", ylabel="slosh mass (kg)")
    axes[1, 0].legend()
    if flexible:
        _plot_bending(axes[2], schedule)
    fig.suptitle(f"vehicle {schedule.vehicle.name}")
    fig.tight_layout()
    fig.savefig(target, dpi=100, format="png")
    plt.close(fig)


def _plot_bending(axes, schedule):
    """Bending frequencies, and the mode slope at the gyro, against time on the two ``axes``."""
    from slosh.vehicle.bending import bending_modes

    b = bending_modes(schedule.vehicle, np.linspace(schedule.t_start, schedule.t_end, 61))
    for j in range(schedule.vehicle.elastic_modes):
        axes[0].plot(b.t, b.omega[j] / (2 * np.pi), label=f"bending mode {j + 1}")
        axes[1].plot(b.t, b.slope_gyro[j], label=f"bending mode {j + 1}")
    axes[0].set(xlabel="time (s)", ylabel="bending frequency (Hz)")
    axes[1].set(xlabel="time (s)", ylabel="mode slope at the gyro (1/m)")
    axes[0].legend()


def _vehicle_show(args):
    from slosh.vehicle.schedule import Schedule

    if args.plot is not None:
        check_plot(args.plot)  # before the work: a file slosh did not write is never replaced
    schedule = Schedule(args.vehicle)
    times = np.linspace(schedule.t_start, schedule.t_end, 6)
    lines = _report(schedule, times)
    if args.plot is not None:
        write_plot(args.plot, lambda target: _plot(schedule, target))
    print("\n".join(lines))
    return 0


def _complex_pairs(values):
    return [[float(z.real), float(z.imag)] for z in values]


def _linear_report(lin, schedule):
    tf, rigid = lin.pitch_tf, lin.pitch_tf_rigid
    p = dict(zip(schedule.param_names, schedule.params(lin.t)))
    tank = [float(p[f"omega_z{i}"] / (2 * np.pi)) for i in range(1, schedule.modes + 1)]
    return {
        "vehicle": schedule.vehicle.name, "t": lin.t, "u0": float(lin.u0), "tank": _tank_source(schedule),
        "num": [float(c) for c in tf.num[0][0]], "den": [float(c) for c in tf.den[0][0]],
        "poles": _complex_pairs(lin.poles), "zeros": _complex_pairs(lin.zeros),
        "rigid": {"num": [float(c) for c in rigid.num[0][0]], "den": [float(c) for c in rigid.den[0][0]],
                  "poles": _complex_pairs(rigid.poles())},
        # frequency_hz and damping: the slosh pole of the pitch model; tank_frequency_hz: SP-106, the mode alone
        "slosh_modes": [{"label": label, "empty": bool(e), "frequency_hz": None if e else float(f),
                         "damping": None if e else float(z), "tank_frequency_hz": None if e else f_tank}
                        for label, e, f, z, f_tank in zip(schedule.mode_labels, _empty_modes(schedule, lin.t),
                                                          lin.slosh_frequency, lin.slosh_damping, tank)],
    }


def _empty_modes(schedule, t):
    """Per slosh mode, whether its tank is empty at ``t`` (at and after burnout): no mode to report."""
    from slosh.vehicle.mass_properties import propellant_mass

    v = schedule.vehicle
    if v.form != "physical":
        return [False] * schedule.modes
    left = propellant_mass(v, t)
    return [bool(m <= 0) for m, tank in zip(left, v.tanks) for _ in range(tank.modes)]


def _linear_text(report):
    fmt = lambda zs: ", ".join(f"{re:.4g}{im:+.4g}j" for re, im in zs)  # noqa: E731
    poly = lambda cs: " ".join(f"{c:+.6g}" for c in cs)  # noqa: E731
    lines = [f"vehicle {report['vehicle']}, t = {report['t']:g} s, u0 = {report['u0']:.4g} m/s",
             "q/delta_p, coefficients highest power of s first:",
             f"  num: {poly(report['num'])}", f"  den: {poly(report['den'])}",
             f"poles: {fmt(report['poles'])}", f"zeros: {fmt(report['zeros'])}",
             f"rigid poles: {fmt(report['rigid']['poles'])}"]
    lines += [f"slosh {m['label']}: tank empty, no slosh" if m["empty"] else
              f"slosh {m['label']}: pole in pitch {m['frequency_hz']:.4f} Hz, damping {m['damping']:.4g} "
              f"(tank alone, {report['tank']}: {m['tank_frequency_hz']:.4f} Hz)"
              for m in report["slosh_modes"]]
    return lines


def _linear_plot(lin, target):
    import matplotlib

    matplotlib.use("Agg")
    import control
    import matplotlib.pyplot as plt

    omega = np.logspace(-1, 2, 2000)
    fig, axes = plt.subplots(2, 2, figsize=(11, 7))
    for sys_, label in ((lin.pitch_tf, "with slosh"), (lin.pitch_tf_rigid, "rigid")):
        mag, phase, w = control.frequency_response(sys_, omega)
        axes[0, 0].semilogx(w / (2 * np.pi), 20 * np.log10(np.abs(mag)), label=label)
        axes[1, 0].semilogx(w / (2 * np.pi), np.degrees(np.unwrap(phase)), label=label)
    axes[0, 0].set(ylabel="|q/delta_p| (dB)", title=f"Bode, t = {lin.t:g} s")
    axes[1, 0].set(xlabel="frequency (Hz)", ylabel="phase (deg)")
    axes[0, 0].legend()
    for ax, sys_, title in ((axes[0, 1], lin.pitch_tf, "poles and zeros, with slosh"),
                            (axes[1, 1], lin.pitch_tf_rigid, "poles and zeros, rigid")):
        p, z = sys_.poles(), sys_.zeros()
        ax.plot(p.real, p.imag, "x", ms=9, label="poles")
        ax.plot(z.real, z.imag, "o", mfc="none", ms=9, label="zeros")
        ax.axvline(0, color="0.6", lw=0.8)
        ax.set(xlabel="Re (1/s)", ylabel="Im (rad/s)", title=title)
        ax.legend()
    fig.tight_layout()
    fig.savefig(target, dpi=100, format="png")
    plt.close(fig)


def _linearize(args):
    from slosh.gnc.linear import linearize
    from slosh.vehicle.definition import load
    from slosh.vehicle.schedule import Schedule

    if not np.isfinite(args.t):
        raise InputError("command line", "--t", args.t, "must be a finite flight time, s")
    if args.plot is not None:
        check_plot(args.plot)
    vehicle = load(args.vehicle)
    real_times("linearize", "t", args.t, *vehicle.span)  # before the nominal flight, as linearize will
    schedule = Schedule(vehicle)
    lin = linearize(schedule, args.t)
    report = _linear_report(lin, schedule)
    if args.plot is not None:
        write_plot(args.plot, lambda target: _linear_plot(lin, target))
    print(json_text(report) if args.json else "\n".join(_linear_text(report)), end="" if args.json else "\n")
    return 0


def _replay(args):
    from slosh.campaign.batch import metrics, nominal, run_params
    from slosh.campaign.dispersion import load_campaign
    from slosh.campaign.montecarlo import replay

    bounded_integer("command line", "--mc-run", args.mc_run, 0, MAX_RUNS - 1)
    if args.mc_seed is not None:
        bounded_integer("command line", "--mc-seed", args.mc_seed, 0, MAX_SEED)
    from slosh.campaign.dispersion import draw, noise_rng
    from slosh.sim.simulation import simulate, write

    campaign = load_campaign(args.scenario)
    out = args.out if args.out is not None else f"results/{safe_name(campaign.scenario.name)}-run{args.mc_run}"
    check_folder(out)  # before the flights
    flight = replay(args.scenario, args.mc_seed, args.mc_run)
    if flight.divergence:
        print(f"run {args.mc_run}: {flight.divergence}", file=sys.stderr)
    seed = campaign.seed if args.mc_seed is None else args.mc_seed
    nom = nominal(campaign)
    values = draw(campaign, seed, args.mc_run)
    print(json_text(metrics(nom, flight, run_params(nom, seed, args.mc_run), values)), end="")
    # the run's whole results folder: every case on its flown plant (the scenario's [truth], then the run's
    # dispersions) and its noise
    scenario = dataclasses.replace(campaign.scenario, truth=(campaign.scenario.truth,
                                                             {k: v for k, v in values.items() if k != "noise_seed"}))
    with _Progress() as progress:
        sim = simulate(scenario, backend=args.backend, progress=progress, rng=noise_rng(values, seed, args.mc_run))
    write(sim, out)
    print(f"wrote {out}/", file=sys.stderr)
    return 0


class _Progress:
    """``progress(case, fraction)`` of :func:`slosh.sim.simulation.simulate` as one tqdm bar per case.

    Nothing is drawn when stderr is not a terminal (``disable=None``), so a log file gets no ``\\r`` lines.
    """

    def __init__(self):
        self.bars = {}

    def __call__(self, case, fraction):
        from tqdm import tqdm

        if case not in self.bars:
            self.bars[case] = tqdm(total=100, desc=f"{case:>8}", file=sys.stderr, disable=None, leave=True,
                                   bar_format="{desc}: {percentage:3.0f}%|{bar}| {elapsed}")
        bar = self.bars[case]
        bar.update(100 * fraction - bar.n)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        for bar in self.bars.values():
            bar.close()


def _sim(args):
    from slosh.sim.scenario import load_scenario
    from slosh.sim.simulation import simulate, write

    if args.mc_run is not None:
        return _replay(args)
    scenario = load_scenario(args.scenario)
    out = args.out if args.out is not None else f"results/{safe_name(scenario.name)}"
    check_folder(out)  # before the flights: a folder slosh may not write is refused now

    with _Progress() as progress:
        sim = simulate(scenario, backend=args.backend, progress=progress)
    data = write(sim, out)  # the analysis refusing what was flown leaves the folder as it was
    for case, fl in sim.flights.items():
        if fl.divergence:
            print(f"{case}: {fl.divergence}; results kept up to there", file=sys.stderr)
    energy = ", ".join(f"{case} {value:.2f}" for case, value in data["slosh_energy_db"].items())
    flown = data["slosh_damping_flown"]["adaptive"]["min_to_5s_before_burnout"]
    flown = "none" if flown is None else f"{flown:.4f}"
    error = data["frequency_error_pct_median"]
    error = "n/a" if error is None or not np.isfinite(error) else f"{error:.2f} %"
    print(f"wrote {out}/: slosh energy (dB re 1 J) {energy}; adaptive flown slosh damping {flown}; "
          f"frequency error {error}")
    return 0


_INTERRUPTED = {"montecarlo": "the chunk files finished so far are kept; --resume continues the campaign"}


def _internal_error(command, error, argv):
    """One line for a bug, its traceback kept in a log file; the path of that file (None if it cannot be written)."""
    first = (str(error).strip().splitlines() or [""])[0][:200]
    try:
        fd, path = tempfile.mkstemp(prefix="slosh-internal-error-", suffix=".log")
        with os.fdopen(fd, "w", encoding="utf-8") as log:
            log.write(f"python -m slosh {' '.join(argv)}\n\n")
            traceback.print_exception(error, file=log)
        where = f"traceback in {path}"
    except OSError:
        path, where = None, "its traceback could not be written"
    print(f"python -m slosh {command}: internal error, a bug in slosh, not in your input "
          f"({type(error).__name__}: {first}); {where}", file=sys.stderr)
    return path


def main(argv=None):
    """Run the command line.

    Parameters
    ----------
    argv : list of str, optional
        Arguments without the program name; ``sys.argv[1:]`` by default.

    Returns
    -------
    int
        Exit status: 0, 2 (bad input: one line), 130 (interrupted), 1 (a write
        the system refused, or an internal error: one line naming its log).
    """
    argv = sys.argv[1:] if argv is None else list(argv)
    args = parser().parse_args(argv)
    commands = {"vehicle": _vehicle_show, "linearize": _linearize, "sim": _sim, "montecarlo": main_montecarlo}
    try:
        return commands[args.command](args)
    except InputError as error:  # the one kind of refusal: bad input, named in one line
        print(error, file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"python -m slosh {args.command}: interrupted; "
              + _INTERRUPTED.get(args.command, "nothing was written"), file=sys.stderr)
        return 130
    except OSError as error:  # a full disk, say: the file being written was removed, nothing else changed
        where = error.filename if error.filename is not None else "(the system named no file)"
        print(f"python -m slosh {args.command}: {where}: {error.strerror or error}", file=sys.stderr)
        return 1
    except Exception as error:  # anything else is a bug, never dressed as an input error
        _internal_error(args.command, error, argv)
        return 1
