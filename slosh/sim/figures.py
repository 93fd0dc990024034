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
- bode.png: the loop transfer function at three flight times;
- bending.png (a flight with bending modes): each mode's coordinate, its
  largest deflection along the vehicle, in every case;
- bending_spectrogram.png (with bending): the spectrogram of the pitch rate
  gyro's reading with PID alone (the slosh unfiltered), with the true slosh and
  bending frequencies drawn over it;
- bending_bode.png (with bending): the pitch loop at maximum dynamic pressure
  with the flexible plant and the bending notch where the pid case flew it (python-control),
  each bending frequency and its gain margin marked.
"""

import dataclasses

import control
import numpy as np
from matplotlib.figure import Figure
from scipy.signal import lfilter, spectrogram

from slosh.gnc import sampled_loop
from slosh.gnc.linear import linearize
from slosh.gnc.stability import BENDING_BAND, tf_arrays
from slosh.sim.inputs import flown_schedule, interpolate_rows, time_grid

__all__ = ["write_all"]

#: Bins of the min/max decimation of a time history: about two per pixel of the 10-inch, 110-dpi plots.
ENVELOPE_BINS = 2000

#: s: segment of the gyro's spectrogram. 0.25 Hz bins part the slosh (0.7-1.3 Hz) from the bending mode
#: (3-6 Hz) and from zero; the modes move by a few per cent in a segment.
SPECTROGRAM_SEGMENT_S = 4.0

#: s: spacing of the mode slopes at the gyro behind its reading, linear between (on the default vehicle the
#: first mode's slope at the gyro moves by 1-8 % in 30 s, docs/bending.md).
_SLOPE_GRID_S = 5.0

_BENDING_FILTERS = {"designed": "designed bending notch", "tracking": "bending notch tracking the mode",
                    "fixed": "bending notch held at its max-q design",
                    "lowpass": "rate low-pass alone"}

_COLOURS = {"rigid": "0.5", "pid": "tab:red", "fixed": "tab:orange", "paper": "tab:green", "adaptive": "tab:blue"}
_LABELS = {"rigid": "rigid (no slosh)", "pid": "slosh, PID", "fixed": "slosh, PID + fixed notch",
           "paper": "slosh, PID + the paper's adaptive notch", "adaptive": "slosh, PID + adaptive notch"}


def _figure(rows=1, cols=1, *, figsize, **kwargs):
    """A figure outside pyplot (no window, no global state) and its axes."""
    fig = Figure(figsize=figsize)
    return fig, fig.subplots(rows, cols, **kwargs)


def _save(fig, path):
    fig.tight_layout()
    # tight_layout leaves a placeholder layout engine, for which savefig would lay the figure out once more
    fig.set_layout_engine(None)
    # zlib level 3: the same pixels, encoded in about 70 % of the time of the default 6, for 9 % more bytes
    fig.savefig(path, dpi=110, pil_kwargs={"compress_level": 3})


def _snapshot_times(sim):
    """Three flight times for the linear figures: early, middle and late in the flown span."""
    t = sim.flights["rigid"].t
    return np.round(t[0] + (t[-1] - t[0]) * np.array([0.15, 0.5, 0.8]))


def _envelope(t, y, bins=ENVELOPE_BINS):
    """The samples at each bin's minimum and maximum of ``y``, in time order: drawn at no more than
    ``bins`` pixels across, the line covers the pixels of the full one, every peak included."""
    t, y = np.asarray(t), np.asarray(y)
    per = y.size // bins
    if per < 3 or not np.isfinite(y).all():
        return t, y
    n = per * (y.size // per)
    rows = y[:n].reshape(-1, per)
    lo, hi = rows.argmin(axis=1), rows.argmax(axis=1)
    base = per * np.arange(rows.shape[0])
    keep = np.concatenate([base + np.minimum(lo, hi), base + np.maximum(lo, hi), np.arange(n, y.size)])
    keep = np.unique(np.concatenate([[0], keep]))  # sorted; the first sample too, where the line starts
    return t[keep], y[keep]


def _history(ax, t, y, **style):
    """``ax.plot`` of a time history through :func:`_envelope`."""
    ax.plot(*_envelope(t, y), **style)


def _rate_figure(sim, cases, title, path):
    fig, ax = _figure(figsize=(10, 4.5))
    for case in cases:
        fl = sim.flights[case]
        _history(ax, fl.t, np.degrees(fl.part("x")[fl.loop.plant.index("q")]), color=_COLOURS[case], lw=0.8,
                 label=_LABELS[case])
    ax.set(xlabel="flight time (s)", ylabel="pitch rate q (deg/s)", title=title)
    ax.grid(alpha=0.3)
    ax.legend()
    _save(fig, path)


def _attitude_steps(schedule, gains, config, tfs, times, steps):
    """Pitch rate of the sampled linear loop after a unit attitude-command step, at each time.

    ``q / theta_cmd = P_q (1 + L)^-1 z^-d A`` (:mod:`slosh.gnc.stability`): the command
    passes the attitude path ``A = Kp + Ki dt z / (z - 1)`` and the delay, then drives
    the loop closed at the actuator input, whose plant gives ``q``. ``tfs`` are the
    continuous ``q/delta_p`` at ``times`` ``(T,)``; returns ``(T, steps)``, sample
    ``i`` at ``i dt`` after the step.
    """
    dt, d = config.dt, config.delay_steps
    kp, ki, kd = (np.atleast_1d(g) for g in gains.at(times))
    command = np.array([lfilter([p + i * dt, -p], [1.0, -1.0], np.ones(steps)) for p, i in zip(kp, ki)])
    command = np.pad(command, ((0, 0), (d, 0)))[:, :steps]
    q = np.empty((times.size, steps))
    for ks, num, den in tf_arrays(tfs):
        plant = sampled_loop.plant_matrices(num, den, schedule.vehicle.actuator, dt)
        A, B, C, D = sampled_loop.loop_matrices(num, den, schedule.vehicle.actuator, (kp[ks], ki[ks], kd[ks]), config,
                                                plant=plant)
        Ap, Bp, Cp, Dp = plant
        x, xp = np.zeros(A.shape[:2]), np.zeros(Ap.shape[:2])
        for i in range(steps):
            u = (command[ks, i] - np.einsum("tj,tj->t", C[:, 0], x)) / (1 + D[:, 0, 0])  # u = r - L u
            q[ks, i] = np.einsum("tj,tj->t", Cp[:, 0], xp) + Dp[:, 0, 0] * u
            x = np.einsum("tij,tj->ti", A, x) + B[:, :, 0] * u[:, None]
            xp = np.einsum("tij,tj->ti", Ap, xp) + Bp[:, :, 0] * u[:, None]
    return q


def _loop_response(schedule, gains, config, tfs, times, omega):
    """``L(exp(j omega dt))`` of the loop with PID alone at each time, ``(T, F)`` (see :func:`_attitude_steps`)."""
    kp, ki, kd = (np.atleast_1d(g) for g in gains.at(times))
    out = np.empty((times.size, omega.size), complex)
    for ks, num, den in tf_arrays(tfs):
        loop = sampled_loop.loop_matrices(num, den, schedule.vehicle.actuator, (kp[ks], ki[ks], kd[ks]), config)
        out[ks] = sampled_loop.frequency_response(loop, omega, config.dt)
    return out


def _fig5(sim, lin, times, path):
    dt = sim.config.dt
    T = np.arange(int(20 / dt)) * dt
    responses = [(_attitude_steps(sim.schedule, sim.gains, sim.config, tfs, times, T.size), label, colour)
                 for tfs, label, colour in ((lin.pitch_tf_rigid, "rigid", "0.5"), (lin.pitch_tf, "slosh", "tab:red"))]
    fig, axes = _figure(1, 3, figsize=(13, 4), sharey=True)
    for ax, k in zip(axes, range(times.size)):
        for q, label, colour in responses:
            ax.plot(T, q[k], color=colour, lw=1.0, label=label)
        ax.set(title=f"linear model, t = {times[k]:g} s", xlabel="time after a 1 deg attitude step (s)")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("pitch rate q (deg/s)")
    axes[0].legend()
    _save(fig, path)


def _fig6(sim, path):
    fig, ax = _figure(figsize=(10, 4.5))
    t = sim.flights["adaptive"].t
    for i, label in enumerate(sim.schedule.mode_labels):
        _history(ax, t, sim.flights["adaptive"].slosh_frequency[i], color="k", ls="--" if i == 0 else ":", lw=1.2,
                 label=f"true: {label}")
    for case, what in (("paper", "paper's estimate"), ("adaptive", "adaptive estimate")):
        fl = sim.flights[case]
        _history(ax, fl.t, fl.output("f_est"), color=_COLOURS[case], lw=1.0, label=what)
    ad = sim.flights["adaptive"]
    _history(ax, ad.t, ad.output("f_notch"), color=_COLOURS["adaptive"], lw=0.8, ls="-.",
             label="adaptive: applied notch")
    fx = sim.flights["fixed"]
    _history(ax, fx.t, fx.output("f_est"), color=_COLOURS["fixed"], lw=1.0, label="fixed notch")
    ax.set(xlabel="flight time (s)", ylabel="frequency (Hz)", title="estimation of the slosh frequency")
    ax.grid(alpha=0.3)
    ax.legend(fontsize="small")
    _save(fig, path)


def _fig7(sim, path):
    modes = sim.schedule.modes
    fig, axes = _figure(modes, 1, figsize=(10, 2.6 * modes + 1), sharex=True, squeeze=False)
    for i, label in enumerate(sim.schedule.mode_labels):
        ax = axes[i, 0]
        for case in ("pid", "adaptive"):
            fl = sim.flights[case]
            e_z = fl.part("x")[fl.loop.plant.index(f"e_z{i + 1}")]
            _history(ax, fl.t, 100 * e_z, color=_COLOURS[case], lw=0.8, label=_LABELS[case])
        ax.set(ylabel=f"e_z{i + 1} (cm)", title=f"slosh displacement, {label}")
        ax.grid(alpha=0.3)
    axes[0, 0].legend()
    axes[-1, 0].set_xlabel("flight time (s)")
    _save(fig, path)


def _fig8(sim, path):
    fl = sim.flights["adaptive"]
    fig, ax = _figure(figsize=(10, 4.5))
    _history(ax, fl.t, np.degrees(fl.output("e")), lw=0.7)
    ax.set(xlabel="flight time (s)", ylabel="y - y_m (deg/s)", title="error between the actual and reference model")
    ax.grid(alpha=0.3)
    _save(fig, path)


def _bode(sim, lin, times, path):
    omega = np.logspace(-1.5, np.log10(np.pi / sim.config.dt) - 0.01, 1500)
    response = _loop_response(sim.schedule, sim.gains, sim.config, lin.pitch_tf, times, omega)
    fig, (a1, a2) = _figure(2, 1, figsize=(10, 7), sharex=True)
    for k, t in enumerate(times):
        a1.semilogx(omega / (2 * np.pi), 20 * np.log10(np.abs(response[k])), label=f"t = {t:g} s")
        a2.semilogx(omega / (2 * np.pi), np.degrees(np.unwrap(np.angle(response[k]))))
    a1.axhline(0, color="k", lw=0.6)
    a2.axhline(-180, color="k", lw=0.6)
    a1.set(ylabel="|L| (dB)", title="loop transfer function broken at the actuator, PID alone, with slosh")
    a2.set(xlabel="frequency (Hz)", ylabel="phase (deg)")
    a1.legend()
    for ax in (a1, a2):
        ax.grid(alpha=0.3, which="both")
    _save(fig, path)


def _stability(sim, analysis, path):
    m = analysis["margins"]
    fig, (a1, a2, a3) = _figure(3, 1, figsize=(10, 10), sharex=True)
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
    _save(fig, path)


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
    times = _snapshot_times(sim)
    lin = linearize(sim.schedule, times)  # the linear figures' models
    _rate_figure(sim, ("rigid", "pid"), "effect of fuel slosh on the pitch rate, nonlinear model", out / "fig4.png")
    _fig5(sim, lin, times, out / "fig5.png")
    _fig6(sim, out / "fig6.png")
    _fig7(sim, out / "fig7.png")
    _fig8(sim, out / "fig8.png")
    _rate_figure(sim, ("rigid", "pid", "fixed", "paper", "adaptive"), "pitch rate in every case", out / "fig9.png")
    _stability(sim, analysis, out / "stability.png")
    _bode(sim, lin, times, out / "bode.png")
    if sim.flights["rigid"].loop.bending:
        _bending(sim, out / "bending.png")
        label = _BENDING_FILTERS[sim.scenario.bending_filter]
        flown = flown_schedule(sim.schedule, sim.scenario.truth)
        _bending_spectrogram(_gyro_spectrogram(flown, sim.flights["pid"]), analysis["bending"]["pid"],
                             sim.flights["pid"], label, out / "bending_spectrogram.png")
        pid = sim.flights["pid"]
        _bending_bode(_max_q_loop(sim.schedule, flown, sim.gains, sim.config, pid.loop.bending, _as_flown(pid)),
                      label, out / "bending_bode.png")


def _as_flown(flight):
    """The flight's bending filter with the notch where it flew (a tracking notch moves off its schedule)."""
    flt = flight.loop.bending_filter
    if flt is None:
        return None
    return dataclasses.replace(flt, t=flight.t, frequency=flight.bending_notch, rho=flt.at(flight.t)[1],
                               tracking=False)


def _bending(sim, path):
    k = sim.flights["rigid"].loop.bending
    fig, axes = _figure(k, 1, figsize=(10, 2.6 * k + 1), sharex=True, squeeze=False)
    for j in range(k):
        ax = axes[j, 0]
        for case in ("pid", "fixed", "paper", "adaptive"):
            fl = sim.flights[case]
            eta = fl.part("x")[fl.loop.plant.index(f"eta{j + 1}")]
            _history(ax, fl.t, 100 * eta, color=_COLOURS[case], lw=0.8, label=_LABELS[case])
        ax.set(ylabel=f"eta{j + 1} (cm)", title=f"bending mode {j + 1}: its largest deflection along the vehicle")
        ax.grid(alpha=0.3)
    axes[0, 0].legend()
    axes[-1, 0].set_xlabel("flight time (s)")
    _save(fig, path)


def _gyro_spectrogram(flown, flight):
    """The pitch rate gyro's reading of the body, ``q + sum_j sigma_j(x_gyro) deta_j`` (noise and bias left out),
    and its spectrogram: ``(t (S,), f (F,), power (F, S))``, (rad/s)^2/Hz, segments of
    :data:`SPECTROGRAM_SEGMENT_S` overlapping by half, each with its linear trend removed (the pitch program).
    ``flown`` is the flown plant's schedule: its slopes, a ``[truth]`` ``gyro_slope`` included."""
    loop, t = flight.loop, flight.t
    x = flight.part("x")
    grid = np.clip(time_grid(t, _SLOPE_GRID_S), flown.t_start, flown.t_end)
    rows = [loop.plant.param_names.index(f"sigma_gyro{j}") for j in range(1, loop.bending + 1)]
    slope = interpolate_rows(t, grid, flown.flexible_params(grid, loop.bending)[rows])
    gyro = x[loop.plant.index("q")] + np.sum(slope * x[loop.plant.index("deta")], axis=0)
    n = int(round(SPECTROGRAM_SEGMENT_S / loop.dt))
    f, ts, power = spectrogram(gyro, fs=1 / loop.dt, nperseg=n, noverlap=n // 2, detrend="linear")
    return t[0] + ts, f, power


def _bending_spectrogram(data, margins, flight, label, path):
    """The gyro's spectrogram (dB) with the true slosh frequencies of the flight and the bending poles of the
    flown plant (``margins.frequency`` at ``margins.t``) over it."""
    ts, f, power = data
    top = 1.25 * float(np.max(margins.frequency))
    shown = f <= top
    level = 10 * np.log10(power[shown] + 1e-300)
    fig, ax = _figure(figsize=(10, 5))
    mesh = ax.pcolormesh(ts, f[shown], level, shading="nearest", cmap="viridis", vmin=level.max() - 60,
                         vmax=level.max())
    fig.colorbar(mesh, ax=ax, label="gyro PSD (dB re 1 (rad/s)^2/Hz)")
    every = max(1, flight.t.size // ENVELOPE_BINS)
    for i, fs in enumerate(flight.slosh_frequency):
        ax.plot(flight.t[::every], fs[::every], color="tab:orange", ls="--" if i == 0 else ":", lw=1.2,
                label=f"true slosh mode {i + 1}")
    for j in range(margins.frequency.shape[1]):
        ax.plot(margins.t, margins.frequency[:, j], color="tab:red", ls="--", lw=1.2,
                label=f"true bending mode {j + 1}")
    ax.set(xlabel="flight time (s)", ylabel="frequency (Hz)", ylim=(0, top),
           title=f"pitch rate gyro's reading (q + slope x bending rate), PID alone; {label}")
    ax.legend(loc="upper left", fontsize="small")
    _save(fig, path)


def _max_q_loop(schedule, flown, gains, config, bending, bending_filter):
    """The pitch loop broken at the actuator at maximum dynamic pressure (of ``schedule``), PID alone, with the
    flown plant's (``flown``) slosh and ``bending`` modes and the flight's ``bending_filter`` (None: the rate
    low-pass alone): ``(t_q, loop, bending Hz (bending,))``, ``loop`` a python-control state space."""
    tr = schedule.trajectory
    t_q = float(tr.t[np.argmax(tr.qbar)])
    lin = linearize(flown, [t_q], bending=bending)
    (_, num, den), = tf_arrays(lin.pitch_tf)
    flt = bending_filter
    A, B, C, D = sampled_loop.loop_matrices(
        num, den, schedule.vehicle.actuator, gains.at([t_q]), config,
        rate=None if flt is None or flt.lowpass else np.zeros((1, 0, 5)), imu=None if flt is None else flt.sections(t_q))
    return t_q, control.ss(A[0], B[0], C[0], D[0], config.dt), np.atleast_2d(lin.bending_frequency)[0]


def _bending_gain_margins(loop, f_bending, points=601):
    """Each bending mode's gain margin: minus the peak of ``|L|`` (dB) over its band ``f / 1.2 .. 1.2 f``, and the
    peak's frequency, Hz; ``(k,)`` each."""
    nyquist = 0.999 * np.pi / loop.dt
    margin, peak = [], []
    for f in f_bending:
        w = np.minimum(2 * np.pi * f * np.geomspace(1 / BENDING_BAND, BENDING_BAND, points), nyquist)
        mag = np.abs(control.frequency_response(loop, w).complex.ravel())
        margin.append(-20 * np.log10(mag.max()))
        peak.append(w[np.argmax(mag)] / (2 * np.pi))
    return np.array(margin), np.array(peak)


def _bending_bode(max_q, label, path):
    t_q, loop, f_bending = max_q
    w = np.logspace(-1.5, np.log10(np.pi / loop.dt) - 0.01, 1500)
    response = control.frequency_response(loop, w).complex.ravel()
    margin, peak = _bending_gain_margins(loop, f_bending)
    fig, (a1, a2) = _figure(2, 1, figsize=(10, 7), sharex=True)
    a1.semilogx(w / (2 * np.pi), 20 * np.log10(np.abs(response)), color="tab:blue")
    a2.semilogx(w / (2 * np.pi), np.degrees(np.unwrap(np.angle(response))), color="tab:blue")
    a1.axhline(0, color="k", lw=0.6)
    for phase in (-180, 180):  # L crosses -1 where the phase is an odd multiple of 180 deg
        a2.axhline(phase, color="k", lw=0.6)
    for j, (f, m, fp) in enumerate(zip(f_bending, margin, peak)):
        for ax in (a1, a2):
            ax.axvline(f, color="tab:red", ls="--", lw=0.8, label=f"bending mode {j + 1}: {f:.3f} Hz" if ax is a1 else None)
        a1.annotate("", xy=(fp, 0), xytext=(fp, -m), arrowprops={"arrowstyle": "<->", "color": "tab:red"})
        a1.text(fp * 1.1, -m / 2, f"bending gain margin {m:.1f} dB", color="tab:red", va="center")
    a1.set(ylabel="|L| (dB)", title=f"pitch loop broken at the actuator at max q (t = {t_q:g} s), slosh and bending "
           f"modes\nPID, {label}")
    a2.set(xlabel="frequency (Hz)", ylabel="phase (deg)")
    a1.legend(loc="lower left")
    for ax in (a1, a2):
        ax.grid(alpha=0.3, which="both")
    _save(fig, path)
