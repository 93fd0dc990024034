"""slosh: launch-vehicle attitude dynamics with spring-mass fuel slosh.

The equations are derived symbolically in :mod:`slosh.derive`, emitted into
:mod:`slosh.generated`, and used at run time through :class:`Plant`.

The front door:

>>> import slosh
>>> vehicle = slosh.load("default")            # a vehicle file, by name or path
>>> schedule = slosh.Schedule(vehicle)         # every plant parameter against flight time
>>> lin = slosh.linearize(schedule, 60.0)      # q/delta_p, the full StateSpace, poles, zeros
>>> lin.pitch_tf.ninputs, lin.pitch_tf.noutputs
(1, 1)
>>> trimmed = slosh.trim(schedule, 60.0)       # gimbal angle, angle of attack, static slosh

``slosh.simulate(slosh.load_scenario("default"))`` flies every case of the
default scenario (``make sim``).

The layers, each importing only those before it: :class:`Plant` and the
compiled-code cache; :mod:`slosh.vehicle`; :mod:`slosh.gnc`; :mod:`slosh.sim`;
:mod:`slosh.campaign`, which only the command line imports.
"""

import importlib

__all__ = ["Plant", "load", "Vehicle", "Schedule", "linearize", "pitch_tf", "trim", "load_scenario", "simulate",
           "InputError"]

# Imported on first use, so that ``python -m slosh.derive`` never needs the generated code.
_HOME = {
    "Plant": "slosh.plant",
    "load": "slosh.vehicle.definition",
    "Vehicle": "slosh.vehicle.definition",
    "Schedule": "slosh.vehicle.schedule",
    "linearize": "slosh.gnc.linear",
    "pitch_tf": "slosh.gnc.linear",
    "trim": "slosh.gnc.linear",
    "load_scenario": "slosh.sim.scenario",
    "simulate": "slosh.sim.simulation",
    "InputError": "slosh.errors",
}


def __getattr__(name):
    if name not in _HOME:
        raise AttributeError(f"module 'slosh' has no attribute {name!r}")
    return getattr(importlib.import_module(_HOME[name]), name)


def __dir__():
    return sorted(__all__)
