"""The vehicle and its flight: vehicle files, SP-106 slosh, mass properties,
the atmosphere and wind, the nominal trajectory and the parameter schedule.

This layer imports only :mod:`slosh.plant` and :mod:`slosh.compiled`; nothing
here knows about the autopilot or the simulation.
"""

__all__ = []
