"""The adaptive notch's prior, from the vehicle itself: band, initial value and fallback.

The schedule knows every tank's slosh over the flight; the frequency at which
the slosh shows in the pitch rate is the slosh pole of the pitch model
(:func:`slosh.gnc.linear.slosh_modes`, 5-20 % above the SP-106 tank frequency).
The prior follows the lowest of those poles along the nominal flight: the
estimator starts there, relaxes toward it when the slosh is below the noise
(:mod:`slosh.gnc.notch`), and its band spans every pole of the flight widened by
``spread`` for the dispersions of the slosh frequency (the Monte Carlo default
draws them within +-15 %) and for what the linear model leaves out. The band
stops :data:`BURNOUT_MARGIN_S` (5 s) before burnout: there the draining tanks' poles fall toward the
rigid loop's frequencies, where no notch belongs.
"""

from dataclasses import dataclass

import numpy as np

from slosh.gnc.linear import slosh_poles

__all__ = ["SloshPrior", "slosh_prior", "SPREAD", "GRID_S", "BURNOUT_MARGIN_S"]

SPREAD = 0.2
"""Relative widening of the band: the +-15 % frequency dispersion and a margin."""

GRID_S = 2.0
"""Spacing of the prior's time grid, s."""

_LAST_S = 1.0  # the last second before burnout, with the tanks nearly empty, is not slosh
BURNOUT_MARGIN_S = 5.0
"""s: the slosh analyses stop this long before burnout. There the tanks drain fast and their poles fall
toward the rigid loop's frequencies, where no notch belongs: the band, the placement's design points and the
damping reported as flown all end here."""


@dataclass(frozen=True)
class SloshPrior:
    """Scheduled slosh poles of a vehicle's flight and the band they give.

    Attributes
    ----------
    t : ndarray, shape ``(G,)``
        Grid times, s.
    frequency : ndarray, shape ``(modes, G)``
        Slosh pole frequency of each mode, Hz.
    f_min, f_max : float
        Band of the estimate, Hz.
    """

    t: np.ndarray
    frequency: np.ndarray
    f_min: float
    f_max: float

    def at(self, t):
        """The prior frequency (lowest pole) at times ``t``.

        Parameters
        ----------
        t : array_like, shape ``(N,)``

        Returns
        -------
        ndarray, shape ``(N,)``
            Hz, inside ``[f_min, f_max]``.
        """
        f = np.interp(np.asarray(t, float), self.t, self.frequency.min(axis=0))
        return np.clip(f, self.f_min, self.f_max)

    def poles(self, t):
        """Every scheduled slosh pole at times ``t``, sorted, lowest first.

        Parameters
        ----------
        t : array_like, shape ``(N,)``

        Returns
        -------
        ndarray, shape ``(modes, N)``
            Hz; row 0 is :meth:`at` before its clip to the band.
        """
        f = np.sort(self.frequency, axis=0)
        return np.array([np.interp(np.asarray(t, float), self.t, row) for row in f]).reshape(len(f), -1)

    @property
    def f_init(self):
        """The prior at the first grid time (lift-off), Hz."""
        return float(self.at(self.t[:1])[0])


def slosh_prior(schedule, spread=SPREAD):
    """The prior of a vehicle's nominal flight.

    Parameters
    ----------
    schedule : slosh.vehicle.schedule.Schedule
    spread : float
        Relative widening of the band, in [0, 0.5).

    Returns
    -------
    SloshPrior
    """
    end = max(schedule.t_start + GRID_S, schedule.t_end - _LAST_S)
    t = np.linspace(schedule.t_start, end, max(2, int((end - schedule.t_start) / GRID_S) + 1))
    f = slosh_poles(schedule, t)
    inside = f[:, t <= max(t[0], schedule.t_end - BURNOUT_MARGIN_S)]
    return SloshPrior(t=t, frequency=f, f_min=float(np.nanmin(inside) * (1 - spread)),
                      f_max=float(np.nanmax(inside) * (1 + spread)))
