"""The first bending mode's margins along the flight with three bending filters, and the design's cost.

Run ``.venv/bin/python benchmarks/bending_margins.py [VEHICLE]`` (default
``default``); it prints the markdown tables of ``docs/bending.md``. It designs the
gains and the slosh placement as ``make sim`` does, then at every design point of
the gains analyses the sampled loop with the flexible plant (every bending mode of
the vehicle) and the placed slosh notch
(:func:`slosh.gnc.stability.bending_margins`) with

* ``lowpass``: the fixed 10 rad/s rate low-pass alone (what the loop flies today);
* ``fixed``: that low-pass and a unit-gain notch (``rho`` 0.9) fixed at the first
  mode's frequency at maximum dynamic pressure, on the rate path;
* ``fixed imu``: the same fixed notch on the sensed rate and attitude;
* ``designed``: :func:`slosh.gnc.bending_filter.design_bending_filter`.

Per point: the first mode's gain margin (``-gain_db``), its phase margin where the
loop gain is above 0 dB, its closed-loop damping and whether the whole loop is
stable; then the rigid margins with the designed filter, and the design's CPU time
(``time.process_time``, one process).
"""

import sys
import time

import numpy as np

from slosh.gnc.autopilot import LoopConfig, second_order_lowpass
from slosh.gnc.bending_filter import TARGET_DAMPING, TARGET_GM_DB, TARGET_PM_DEG, design_bending_filter, notch_sections
from slosh.gnc.design import design
from slosh.gnc.placement import design_placement
from slosh.gnc.prior import slosh_prior
from slosh.gnc.stability import bending_margins, rigid_margins
from slosh.vehicle.schedule import Schedule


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
    cases = {
        "lowpass": bending_margins(schedule, gains, k, config, t, notch, rho_s),
        "fixed": bending_margins(schedule, gains, k, config, t, notch, rho_s, rate=rate_fixed),
        "fixed imu": bending_margins(schedule, gains, k, config, t, notch, rho_s, imu=fixed[:, None, :]),
        "designed": bending_margins(schedule, gains, k, config, t, notch, rho_s, rate=rate_designed,
                                    imu=designed.sections(t)),
    }
    print(f"vehicle {name}: max q at {t_q:.1f} s, first mode there {f_q:.3f} Hz; designed: rate low-pass "
          f"{'kept' if designed.lowpass else 'removed'}, design CPU {cpu:.2f} s\n")
    print("Cells: first mode's gain margin (dB) [/ phase margin where above 0 dB] / closed-loop damping; "
          "**U**: the closed loop is unstable.\n")
    print("| t (s) | mode 1 (Hz) | " + " | ".join(cases) + " | designed rho |")
    print("| ---: | ---: | " + " | ".join("---" for _ in cases) + " | ---: |")
    for j in range(t.size):
        print(f"| {t[j]:.0f} | {cases['lowpass'].frequency[j, 0]:.3f} | "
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


if __name__ == "__main__":
    main(*sys.argv[1:2])
