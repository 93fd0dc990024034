"""The figures of ``make sim``, mirroring the paper's figures 4-9, plus stability and Bode.

- fig4: pitch rate of the nonlinear model with and without slosh (PID alone);
- fig5: the same question on the linear pitch model: closed-loop response to
  a 1 deg attitude-command step at three flight times, with and without slosh;
- fig6: both adaptive estimates (the paper's and the project's) and the applied
  notches against the true slosh frequencies;
- fig7: slosh-mass displacement, PID alone against the adaptive notch;
- fig8: the error between the plant and the reference model;
- fig9: pitch rate of every case;
- stability.png: rigid margins, and the closed-loop slosh damping along the
  flight with the ideal filters beside the filters as flown;
- bode.png: the loop transfer function at three flight times.
"""

import control
import numpy as np

__all__ = ["write_all"]

_COLOURS = {"rigid": "0.5", "pid": "tab:red", "fixed": "tab:orange", "paper": "tab:green", "adaptive": "tab:blue"}
_LABELS = {"rigid": "rigid (no slosh)", "pid": "slosh, PID", "fixed": "slosh, PID + fixed notch",
           "paper": "slosh, PID + the paper's adaptive notch", "adaptive": "slosh, PID + adaptive notch"}


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _snapshot_times(sim):
    """Three flight times for the linear figures: early, middle and late in the flown span."""
    t = sim.flights["rigid"].t
    return np.round(t[0] + (t[-1] - t[0]) * np.array([0.15, 0.5, 0.8]))


def _rate_figure(sim, cases, title, path):
    plt = _plt()
    fig, ax = plt.subplots(figsize=(10, 4.5))
    for case in cases:
        fl = sim.flights[case]
        ax.plot(fl.t, np.degrees(fl.part("x")[sim.schedule.plant.index("q")]), color=_COLOURS[case], lw=0.8, label=_LABELS[case])
    ax.set(xlabel="flight time (s)", ylabel="pitch rate q (deg/s)", title=title)
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _fig5(sim, path):
    from slosh.gnc.linear import linearize
    from slosh.gnc.stability import open_loop, plant_zoh

    plt = _plt()
    times = _snapshot_times(sim)
    lin = linearize(sim.schedule, times)
    dt = sim.config.dt
    T = np.arange(int(20 / dt)) * dt
    fig, axes = plt.subplots(1, 3, figsize=(13, 4), sharey=True)
    for ax, k in zip(axes, range(times.size)):
        kp, ki, kd = sim.gains.at(times[k])
        attitude = control.tf([kp + ki * dt, -kp], [1, -1], dt)
        delay = control.tf([1], [1] + [0] * sim.config.delay_steps, dt)
        for tf, label, colour in ((lin.pitch_tf_rigid[k], "rigid", "0.5"), (lin.pitch_tf[k], "slosh", "tab:red")):
            actuator = sim.schedule.vehicle.actuator
            loop = open_loop(tf, actuator, (kp, ki, kd), sim.config)
            to_q = plant_zoh(tf, actuator, dt)[0, :]
            # q / theta_cmd = G_q D A / (1 + L): the command enters through the attitude path
            closed = control.ss(to_q) * control.ss(delay) * control.ss(attitude) * control.feedback(1, loop)
            resp = control.step_response(closed, T=T)
            ax.plot(resp.time, np.squeeze(resp.outputs), color=colour, lw=1.0, label=label)
        ax.set(title=f"linear model, t = {times[k]:g} s", xlabel="time after a 1 deg attitude step (s)")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("pitch rate q (deg/s)")
    axes[0].legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _fig6(sim, path):
    plt = _plt()
    fig, ax = plt.subplots(figsize=(10, 4.5))
    t = sim.flights["adaptive"].t
    for i, label in enumerate(sim.schedule.mode_labels):
        ax.plot(t, sim.flights["adaptive"].slosh_frequency[i], "k--" if i == 0 else "k:", lw=1.2,
                label=f"true: {label}")
    for case, what in (("paper", "paper's estimate"), ("adaptive", "adaptive estimate")):
        fl = sim.flights[case]
        ax.plot(fl.t, fl.output("f_est"), color=_COLOURS[case], lw=1.0, label=what)
    ad = sim.flights["adaptive"]
    ax.plot(ad.t, ad.output("f_notch"), color=_COLOURS["adaptive"], lw=0.8, ls="-.", label="adaptive: applied notch")
    fx = sim.flights["fixed"]
    ax.plot(fx.t, fx.output("f_est"), color=_COLOURS["fixed"], lw=1.0, label="fixed notch")
    ax.set(xlabel="flight time (s)", ylabel="frequency (Hz)", title="estimation of the slosh frequency")
    ax.grid(alpha=0.3)
    ax.legend(fontsize="small")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _fig7(sim, path):
    plt = _plt()
    modes = sim.schedule.modes
    fig, axes = plt.subplots(modes, 1, figsize=(10, 2.6 * modes + 1), sharex=True, squeeze=False)
    for i, label in enumerate(sim.schedule.mode_labels):
        ax = axes[i, 0]
        for case in ("pid", "adaptive"):
            fl = sim.flights[case]
            e_z = fl.part("x")[sim.schedule.plant.index(f"e_z{i + 1}")]
            ax.plot(fl.t, 100 * e_z, color=_COLOURS[case], lw=0.8, label=_LABELS[case])
        ax.set(ylabel=f"e_z{i + 1} (cm)", title=f"slosh displacement, {label}")
        ax.grid(alpha=0.3)
    axes[0, 0].legend()
    axes[-1, 0].set_xlabel("flight time (s)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _fig8(sim, path):
    plt = _plt()
    fl = sim.flights["adaptive"]
    fig, ax = plt.subplots(figsize=(10, 4.5))
    ax.plot(fl.t, np.degrees(fl.output("e")), lw=0.7)
    ax.set(xlabel="flight time (s)", ylabel="y - y_m (deg/s)", title="error between the actual and reference model")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _bode(sim, path):
    from slosh.gnc.linear import linearize
    from slosh.gnc.stability import open_loop

    plt = _plt()
    times = _snapshot_times(sim)
    lin = linearize(sim.schedule, times)
    omega = np.logspace(-1.5, np.log10(np.pi / sim.config.dt) - 0.01, 1500)
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(10, 7), sharex=True)
    for k, t in enumerate(times):
        loop = open_loop(lin.pitch_tf[k], sim.schedule.vehicle.actuator, sim.gains.at(t), sim.config)
        resp = control.frequency_response(loop, omega)
        a1.semilogx(omega / (2 * np.pi), 20 * np.log10(np.abs(resp.magnitude.ravel())), label=f"t = {t:g} s")
        a2.semilogx(omega / (2 * np.pi), np.degrees(np.unwrap(resp.phase.ravel())))
    a1.axhline(0, color="k", lw=0.6)
    a2.axhline(-180, color="k", lw=0.6)
    a1.set(ylabel="|L| (dB)", title="loop transfer function broken at the actuator, PID alone, with slosh")
    a2.set(xlabel="frequency (Hz)", ylabel="phase (deg)")
    a1.legend()
    for ax in (a1, a2):
        ax.grid(alpha=0.3, which="both")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _stability(sim, analysis, path):
    plt = _plt()
    m = analysis["margins"]
    fig, (a1, a2, a3) = plt.subplots(3, 1, figsize=(10, 10), sharex=True)
    a1.plot(m.t, m.gm_db, label="gain margin (dB)")
    a1.plot(m.t, m.pm_deg, label="phase margin (deg)")
    a1.plot(m.t, m.gm_low_db, label="aerodynamic gain-reduction margin (dB)")
    a1.axhline(6, color="tab:blue", ls=":")
    a1.axhline(30, color="tab:orange", ls=":")
    a1.set(title="rigid loop margins (sampled, all lags)")
    a1.legend()
    for ax, key, title in ((a2, "damping", "ideal filters (estimate = true mode)"),
                           (a3, "damping_flown", "filters as flown (estimate and shape read from the flight)")):
        d = analysis[key]
        for case in ("pid", "fixed", "paper", "adaptive"):
            for i in range(d[case].damping.shape[1]):
                ax.plot(d[case].t, d[case].damping[:, i], color=_COLOURS[case], ls="-" if i == 0 else "--",
                        label=f"{_LABELS[case]}, {sim.schedule.mode_labels[i]}")
        ax.axhline(0, color="k", lw=0.8)
        ax.axhline(0.005, color="k", lw=0.6, ls=":")
        ax.set(ylabel="closed-loop slosh damping", title=f"slosh stability along the flight: {title}")
        ax.set_ylim(-0.03, 0.05)
    a3.set_xlabel("flight time (s)")
    a2.legend(fontsize=6, ncol=2)
    for ax in (a1, a2, a3):
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write_all(sim, analysis, out):
    """Write every figure into folder ``out``.

    Parameters
    ----------
    sim : slosh.sim.simulation.Simulation
    analysis : dict
        The second value of :func:`slosh.sim.simulation.summary`.
    out : pathlib.Path
        An existing folder.

    Returns
    -------
    None
    """
    _rate_figure(sim, ("rigid", "pid"), "effect of fuel slosh on the pitch rate, nonlinear model", out / "fig4.png")
    _fig5(sim, out / "fig5.png")
    _fig6(sim, out / "fig6.png")
    _fig7(sim, out / "fig7.png")
    _fig8(sim, out / "fig8.png")
    _rate_figure(sim, ("rigid", "pid", "fixed", "paper", "adaptive"), "pitch rate in every case", out / "fig9.png")
    _stability(sim, analysis, out / "stability.png")
    _bode(sim, out / "bode.png")
