"""The first bending mode's margins along the flight with three bending filters, and the design's cost.

Run ``.venv/bin/python benchmarks/bending_margins.py [VEHICLE]`` (default
``default``); it prints the markdown tables of ``docs/bending.md``. It designs the
gains and the slosh placement as ``make sim`` does, then at every design point of
the gains analyses the sampled loop with the flexible plant (every bending mode of
the vehicle) and the placed slosh notch
(:func:`slosh.gnc.stability.bending_margins`) with

* ``none``: no bending filter;
* ``lowpass``: the fixed 10 rad/s rate low-pass alone (what the loop flies today);
* ``fixed``: that low-pass and a unit-gain notch (``rho`` 0.9) fixed at the first
  mode's frequency at maximum dynamic pressure, on the rate path;
* ``scheduled rate``: the low-pass and the notch at the first mode's frequency at
  every point (``rho`` 0.9), on the rate path only;
* ``fixed imu``: the same fixed notch on the sensed rate and attitude;
* ``designed``: :func:`slosh.gnc.bending_filter.design_bending_filter`.

Per point: the first mode's gain margin (``-gain_db``), its phase margin where the
loop gain is above 0 dB, its closed-loop damping and whether the whole loop is
stable; then the rigid margins with the designed filter, the design's CPU time
(``time.process_time``, one process), and the designed notch (on the nominal
frequency) with every mode's frequency of the plant scaled by 0.9 … 1.1 (the Monte
Carlo's ±10 % dispersion): the plant's transfer functions from
:func:`slosh.gnc.linear.pitch_coefficients` with ``omega_b`` scaled.
"""

import sys
import time
from types import SimpleNamespace

import control
import numpy as np

from slosh.gnc.autopilot import LoopConfig, second_order_lowpass
from slosh.gnc.bending_filter import TARGET_DAMPING, TARGET_GM_DB, TARGET_PM_DEG, design_bending_filter, notch_sections
from slosh.gnc.design import design
from slosh.gnc.linear import linearize, pitch_coefficients
from slosh.gnc.placement import design_placement
from slosh.gnc.prior import slosh_prior
from slosh.gnc.stability import bending_margins, flexible_margins, rigid_margins
from slosh.plant import Plant
from slosh.vehicle.schedule import Schedule

SCALES = (0.9, 0.95, 1.0, 1.05, 1.1)


def scaled(schedule, t, bending, scale):
    """The flexible linearization's pitch model with every bending frequency times ``scale`` (what
    :func:`slosh.gnc.stability.flexible_margins` reads): its transfer functions and their poles."""
    lin = linearize(schedule, t, bending=bending)
    plant = Plant(schedule.modes, bending)
    p = schedule.flexible_params(t, bending).copy()
    p[plant.index("omega_b")] *= scale
    num, den = pitch_coefficients(p, schedule.axial_air_speed(t), schedule.modes, bending)
    tfs = [control.tf(np.trim_zeros(num[:, k], "f"), den[:, k]) for k in range(t.size)]
    f, z = np.array(lin.bending_frequency) * scale, np.array(lin.bending_damping)
    for k, tf in enumerate(tfs):  # each mode's pole: the one nearest the nominal pole scaled
        poles = tf.poles()[tf.poles().imag > 0]
        for j in range(bending):
            x = poles[np.argmin(np.abs(np.abs(poles) - 2 * np.pi * f[k, j]))]
            f[k, j], z[k, j] = abs(x) / (2 * np.pi), -x.real / abs(x)
    return SimpleNamespace(t=t, pitch_tf=tfs, slosh_frequency=lin.slosh_frequency, slosh_damping=lin.slosh_damping,
                           bending_frequency=f, bending_damping=z)


def _cell(m, k):
    pm = "" if not np.isfinite(m.pm_deg[k, 0]) else f" / {m.pm_deg[k, 0]:.0f}°"
    return f"{m.margin_db[k, 0]:+.1f}{pm} / {m.damping[k, 0]:.4f}{'' if m.stable[k] else ' **U**'}"


def main(name="default"):
    schedule = Schedule(name)
    config = LoopConfig()
    gains = design(schedule, config)
    prior = slosh_prior(schedule)
    placement = design_placement(schedule, gains, config, prior)
    t = gains.t
    offset, rho_s = placement.at(t)
    notch = [(o * f,) if o > 0 else () for o, f in zip(offset, prior.at(t))]
    start = time.process_time()
    designed = design_bending_filter(schedule, gains, config, placement, prior)
    cpu = time.process_time() - start
    k = schedule.vehicle.elastic_modes
    grid = np.linspace(schedule.t_start, schedule.t_end, 301)
    t_q = grid[np.argmax(schedule.qbar(grid))]
    m_q = bending_margins(schedule, gains, k, config, [t_q])
    f_q = float(m_q.frequency[0, 0])
    b, a = second_order_lowpass(config.bending_omega, config.bending_zeta, config.dt)
    lowpass = np.array([*b, a[1], a[2]])
    fixed = notch_sections(np.full(t.size, f_q), 0.9, config.dt)
    rate_fixed = np.stack([np.tile(lowpass, (t.size, 1)), fixed], axis=1)
    rate_designed = None if designed.lowpass else np.zeros((t.size, 0, 5))
    scheduled = notch_sections(designed.frequency, 0.9, config.dt)
    cases = {
        "none": bending_margins(schedule, gains, k, config, t, notch, rho_s, rate=np.zeros((t.size, 0, 5))),
        "lowpass": bending_margins(schedule, gains, k, config, t, notch, rho_s),
        "fixed": bending_margins(schedule, gains, k, config, t, notch, rho_s, rate=rate_fixed),
        "scheduled rate": bending_margins(schedule, gains, k, config, t, notch, rho_s,
                                          rate=np.stack([np.tile(lowpass, (t.size, 1)), scheduled], axis=1)),
        "fixed imu": bending_margins(schedule, gains, k, config, t, notch, rho_s, imu=fixed[:, None, :]),
        "designed": bending_margins(schedule, gains, k, config, t, notch, rho_s, rate=rate_designed,
                                    imu=designed.sections(t)),
    }
    print(f"vehicle {name}: max q at {t_q:.1f} s, first mode there {f_q:.3f} Hz; designed: rate low-pass "
          f"{'kept' if designed.lowpass else 'removed'}, design CPU {cpu:.2f} s\n")
    print("Cells: first mode's gain margin (dB) [/ phase margin where above 0 dB] / closed-loop damping; "
          "**U**: the closed loop is unstable.\n")
    print("| t (s) | mode 1 (Hz) | phase at the peak, lowpass (deg) | " + " | ".join(cases) + " | designed rho |")
    print("| ---: | ---: | ---: | " + " | ".join("---" for _ in cases) + " | ---: |")
    for j in range(t.size):
        print(f"| {t[j]:.0f} | {cases['lowpass'].frequency[j, 0]:.3f} | {cases['lowpass'].phase_deg[j, 0]:.0f} | "
              + " | ".join(_cell(m, j) for m in cases.values()) + f" | {designed.rho[j]:.2f} |")
    print("\n| filter | points meeting the targets | unstable points | smallest gain margin (dB) | "
          "smallest mode-1 damping | smallest slosh damping | mode 2 smallest gain margin (dB) |")
    print("| --- | ---: | ---: | ---: | ---: | ---: | ---: |")
    for label, m in cases.items():
        met = m.met(TARGET_GM_DB, TARGET_PM_DEG, TARGET_DAMPING)
        gm2 = f"{m.margin_db[:, 1].min():.1f}" if m.margin_db.shape[1] > 1 else "—"
        unstable = ", ".join(f"{x:.0f}" for x in t[~m.stable]) or "none"
        print(f"| {label} | {met.sum()} of {t.size} | {unstable} | {m.margin_db[:, 0].min():+.1f} | "
              f"{m.damping[:, 0].min():.4f} | {m.slosh_damping.min():.4f} | {gm2} |")
    today = rigid_margins(schedule, gains, config, t)
    r = designed.rigid
    print("\n| rigid loop | upper GM min (dB) | PM min (deg) | gain-reduction margin min (dB) |")
    print("| --- | ---: | ---: | ---: |")
    for label, x in (("10 rad/s low-pass (today)", today), ("designed filter", r)):
        print(f"| {label} | {x.gm_db.min():.2f} | {x.pm_deg.min():.1f} | {x.gm_low_db.min():.2f} |")
    print("\n| plant's bending frequencies over the model's | points meeting the targets | unstable points | "
          "smallest mode-1 gain margin (dB) | smallest mode-1 damping |")
    print("| ---: | ---: | ---: | ---: | ---: |")
    for scale in SCALES:
        m = flexible_margins(scaled(schedule, t, k, scale), schedule.vehicle.actuator, gains, config, notch, rho_s,
                             rate=rate_designed, imu=designed.sections(t))
        met = m.met(TARGET_GM_DB, TARGET_PM_DEG, TARGET_DAMPING)
        print(f"| {scale:.2f} | {met.sum()} of {t.size} | {(~m.stable).sum()} | {m.margin_db[:, 0].min():+.1f} | "
              f"{m.damping[:, 0].min():.4f} |")


if __name__ == "__main__":
    main(*sys.argv[1:2])
