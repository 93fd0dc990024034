"""How much slosh damping any placement of the notch can give, against what the scheduled one gives.

Run ``.venv/bin/python benchmarks/placement_limit.py SCENARIO [SCENARIO ...]``; it
prints a markdown table (the one in ``docs/notch.md``). For each scenario it designs
the gains and the placement as ``make sim`` does and, at the gains' design times up
to 5 s before burnout, computes the closed-loop damping of every slosh mode
(:func:`slosh.gnc.stability.slosh_dampings`, the analysis of ``summary.json``) with
the notch exactly on the nominal estimate (the prior):

* ``passive``: the open-loop damping of the mode that is lightest with the best shape;
* ``pid``: no filter;
* ``best shape``: at each time the best of every candidate of the placement
  (every pole, offset and width, and no filter), so the most any notch of this
  family can give there;
* ``scheduled``: the placement's own shape.

Each column is the lightest mode at the time where ``best shape`` is least, and
the minimum over the flight. Where ``best shape`` stays below a target, no
placement of the notch reaches it: the mode's damping is bounded by its passive
value and the loop's small authority over it at that point.
"""

import sys

import numpy as np

from slosh.gnc.autopilot import LoopConfig
from slosh.gnc.design import design
from slosh.gnc.placement import design_placement
from slosh.gnc.prior import slosh_prior
from slosh.gnc.stability import slosh_dampings
from slosh.sim.scenario import load_scenario
from slosh.vehicle.schedule import Schedule


def limit(name):
    """The row of one scenario: the worst time and the damping of its lightest mode per column."""
    scenario = load_scenario(name)
    schedule = Schedule(scenario.vehicle)
    config = LoopConfig.from_mapping(scenario.autopilot | {"dt": scenario.dt}, scenario.source)
    gains = design(schedule, config)
    prior = slosh_prior(schedule)
    placement = design_placement(schedule, gains, config, prior)
    times = gains.t[gains.t <= schedule.t_end - 5.0]
    poles = prior.poles(times)
    poles[0] = prior.at(times)
    offset, width = placement.at(times)
    # every candidate and the scheduled shape on one linearization
    analyses = {(0, 0.0, 0.98): {}} | {(mode, o, rho): {"notch": [(o * f,) for f in poles[mode]], "rho": rho}
                                       for mode, o, rho in placement.candidates if o > 0}
    runs = slosh_dampings(schedule, gains, analyses | {"scheduled": {
        "notch": [(o * f,) for o, f in zip(offset, prior.at(times))], "rho": width}}, config, times)
    scheduled = runs.pop("scheduled").damping.min(axis=1)
    lightest = {c: d.damping.min(axis=1) for c, d in runs.items()}
    best = np.max(list(lightest.values()), axis=0)
    k = int(np.argmin(best))
    winner = max(runs, key=lambda c: lightest[c][k])
    mode = int(np.argmin(runs[winner].damping[k]))
    return dict(name=scenario.name, t=times[k], passive=runs[winner].open_loop_damping[k, mode],
                pid=lightest[(0, 0.0, 0.98)][k], best=best[k], scheduled=scheduled[k], best_min=best.min(),
                scheduled_min=scheduled.min(), pid_min=lightest[(0, 0.0, 0.98)].min())


def main(names):
    print("| scenario | worst time (s) | passive | pid | best shape | scheduled | min over the flight: pid / best "
          "shape / scheduled |")
    print("| --- | ---: | ---: | ---: | ---: | ---: | --- |")
    for name in names:
        r = limit(name)
        print(f"| {r['name']} | {r['t']:.1f} | {r['passive']:.4f} | {r['pid']:.4f} | {r['best']:.4f} | "
              f"{r['scheduled']:.4f} | {r['pid_min']:.4f} / {r['best_min']:.4f} / {r['scheduled_min']:.4f} |")


if __name__ == "__main__":
    main(sys.argv[1:] or ["default"])
