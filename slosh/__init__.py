"""slosh: launch-vehicle attitude dynamics with spring-mass fuel slosh.

The equations are derived symbolically in :mod:`slosh.derive`, emitted into
:mod:`slosh.generated`, and used at run time through :class:`slosh.plant.Plant`.
"""

__all__ = []
