"""Command-line interface: ``python -m slosh vehicle show NAME|FILE [--plot PNG]``.

Exit status 0 on success, 2 on a usage error or an invalid vehicle file (one
line on stderr, nothing on stdout).
"""

import argparse
import sys

import numpy as np

from slosh.vehicle import VehicleError

__all__ = ["main"]


def _parser():
    parser = argparse.ArgumentParser(prog="python -m slosh", description="Launch-vehicle attitude dynamics with fuel slosh.")
    commands = parser.add_subparsers(dest="command", required=True)
    vehicle = commands.add_parser("vehicle", help="vehicle descriptions")
    actions = vehicle.add_subparsers(dest="action", required=True)
    show = actions.add_parser("show", help="print the schedule of a vehicle at a few times")
    show.add_argument("vehicle", metavar="NAME|FILE", help="name in vehicles/ or path to a TOML file")
    show.add_argument("--plot", metavar="PNG", help="also save mass, CG, slosh frequencies and masses against time")
    return parser


def _report(schedule, times):
    """The schedule at ``times`` as lines of text."""
    p = dict(zip(schedule.param_names, schedule.params(times)))
    v = schedule.vehicle
    lines = [f"vehicle {v.name} ({v.form}): {v.description}",
             f"span {schedule.t_start:g} .. {schedule.t_end:g} s, {schedule.modes} slosh mode(s): "
             + ", ".join(schedule.mode_labels),
             "stations x_g, x_cp, x_s are relative to O, the rigid-part CG"]
    columns = [("t s", times), ("h km", schedule.altitude(times) / 1e3), ("Mach", schedule.mach(times)),
               ("qbar kPa", schedule.qbar(times) / 1e3), ("a m/s2", schedule.accel(times)),
               ("theta deg", np.degrees(schedule.theta(times))), ("m kg", p["m"]), ("I_yy kg m2", p["I_yy"]),
               ("T kN", p["T"] / 1e3), ("x_g m", p["x_g"]), ("x_cp m", p["x_cp"]), ("rho kg/m3", p["rho"])]
    for i in range(1, schedule.modes + 1):
        columns += [(f"m_s{i} kg", p[f"m_s{i}"]), (f"x_s{i} m", p[f"x_s{i}"]),
                    (f"f_{i} Hz", p[f"omega_y{i}"] / (2 * np.pi))]
    for title, values in columns:
        lines.append(f"{title:>11} " + " ".join(f"{value:>10.4g}" for value in values))
    return lines


def _plot(schedule, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = np.linspace(schedule.t_start, schedule.t_end, 301)
    p = dict(zip(schedule.param_names, schedule.params(t)))
    slosh = [p[f"m_s{i}"] for i in range(1, schedule.modes + 1)]
    fig, axes = plt.subplots(2, 2, figsize=(10, 7), sharex=True)
    axes[0, 0].plot(t, p["m"] / 1e3, label="rigid part")
    axes[0, 0].plot(t, (p["m"] + sum(slosh)) / 1e3, label="total")
    axes[0, 0].set(ylabel="mass (t)")
    axes[0, 0].legend()
    axes[0, 1].plot(t, -p["x_g"], label="O above gimbal")
    axes[0, 1].set(ylabel="CG: O relative to gimbal (m)")
    for i, label in enumerate(schedule.mode_labels, start=1):
        axes[1, 0].plot(t, p[f"omega_y{i}"] / (2 * np.pi), label=label)
        axes[1, 1].plot(t, p[f"m_s{i}"], label=label)
    axes[1, 0].set(xlabel="time (s)", ylabel="slosh frequency (Hz)")
    axes[1, 1].set(xlabel="time (s)", ylabel="slosh mass (kg)")
    axes[1, 0].legend()
    fig.suptitle(f"vehicle {schedule.vehicle.name}")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _vehicle_show(args):
    from slosh.schedule import Schedule

    try:
        schedule = Schedule(args.vehicle)
    except VehicleError as error:
        print(error, file=sys.stderr)
        return 2
    times = np.linspace(schedule.t_start, schedule.t_end, 6)
    lines = _report(schedule, times)
    if args.plot:
        try:
            _plot(schedule, args.plot)
        except OSError as error:
            print(f"{args.plot}: cannot write the plot ({error.strerror})", file=sys.stderr)
            return 2
    print("\n".join(lines))
    return 0


def main(argv=None):
    """Run the command line.

    Parameters
    ----------
    argv : list of str, optional
        Arguments without the program name; ``sys.argv[1:]`` by default.

    Returns
    -------
    int
        Exit status.
    """
    args = _parser().parse_args(argv)
    return _vehicle_show(args)
