"""The runtime contract of the generated vehicle-slosh plant.

>>> from slosh.plant import Plant
>>> plant = Plant(modes=1)
>>> plant.state_names[:4]
('x_I', 'y_I', 'z_I', 'q_w')

``rhs`` and ``mass_matrix`` call the NumPy backend; ``casadi_rhs`` and friends
are the same equations as ``casadi.Function`` objects.
"""

import importlib
from functools import cached_property

import numpy as np

__all__ = ["Plant"]


class Plant:
    """Launch vehicle with ``modes`` spring-mass slosh modes.

    Parameters
    ----------
    modes : int
        Number of slosh modes; a model for it must have been generated
        (``make derive MODES="..."``).

    Raises
    ------
    ValueError
        If ``modes`` is not a positive integer or was not generated.
    """

    def __init__(self, modes=1):
        if not isinstance(modes, int) or isinstance(modes, bool) or modes < 1:
            raise ValueError(f"Plant: modes = {modes!r}: must be an integer >= 1")
        try:
            self._numpy = importlib.import_module(f"slosh.generated.plant_{modes}")
            self._casadi_module = importlib.import_module(f"slosh.generated.casadi_plant_{modes}")
        except ModuleNotFoundError:
            raise ValueError(
                f"Plant: no generated model for modes = {modes}: "
                f'run `make derive MODES="1 2 3 {modes}"` to generate it'
            ) from None
        self.modes = modes

    @property
    def state_names(self):
        """State names, in the order of ``x``."""
        return self._numpy.STATE_NAMES

    @property
    def input_names(self):
        """Input names, in the order of ``u``."""
        return self._numpy.INPUT_NAMES

    @property
    def param_names(self):
        """Parameter names, in the order of ``p``."""
        return self._numpy.PARAM_NAMES

    def params(self, **values):
        """Parameter vector in ``param_names`` order.

        Raises
        ------
        ValueError
            Naming every missing and every unknown parameter.
        """
        missing = [n for n in self.param_names if n not in values]
        unknown = sorted(set(values) - set(self.param_names))
        if missing or unknown:
            parts = []
            if missing:
                parts.append("missing " + ", ".join(missing))
            if unknown:
                parts.append("unknown " + ", ".join(unknown))
            raise ValueError(f"Plant(modes={self.modes}).params: " + "; ".join(parts))
        return np.array([values[n] for n in self.param_names], dtype=float)

    def rhs(self, x, u, p):
        """State derivative; ``x``, ``u``, ``p`` may carry a trailing batch axis."""
        return self._numpy.rhs(x, u, p)

    def mass_matrix(self, x, p):
        """Mass matrix ``M(e)`` for ``nu = [V, omega, de]``."""
        return self._numpy.mass_matrix(x, p)

    def forcing(self, x, u, p):
        """Forcing ``f`` of ``M nu_dot = f``."""
        return self._numpy.forcing(x, u, p)

    @property
    def pitch_param_names(self):
        """The parameters the pitch linearization reads."""
        return self._numpy.PITCH_PARAM_NAMES

    def pitch_state_space(self, p, u0):
        """Pitch plane ``E x_dot = A x + B delta_p`` about ``u = u0``; see ``slosh.gnc.linear``.

        Returns
        -------
        E, A : ndarray, shape ``(k, k[, N])``
        B : ndarray, shape ``(k[, N])``
            With ``x = [w, q, e_z1.., de_z1..]``, ``k = 2 + 2 modes``.
        """
        return self._numpy.pitch_state_space(p, u0)

    @property
    def pitch_tf_closed_form(self):
        """Generated ``(p, u0) -> (num, den)`` of ``q/delta_p``, or ``None`` past one mode."""
        return getattr(self._numpy, "pitch_tf", None)

    @cached_property
    def _casadi(self):
        return self._casadi_module.functions()

    @property
    def casadi_rhs(self):
        """``casadi.Function`` ``[x, u, p] -> [xdot]``."""
        return self._casadi["rhs"]

    @property
    def casadi_mass_matrix(self):
        """``casadi.Function`` ``[x, p] -> [M]``."""
        return self._casadi["mass_matrix"]

    @property
    def casadi_forcing(self):
        """``casadi.Function`` ``[x, u, p] -> [f]``."""
        return self._casadi["forcing"]
