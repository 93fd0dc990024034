"""The runtime contract of the generated vehicle-slosh plant.

>>> from slosh.plant import Plant
>>> plant = Plant(modes=1)
>>> plant.state_names[:4]
('x_I', 'y_I', 'z_I', 'q_w')

``rhs`` and ``mass_matrix`` call the NumPy backend; ``casadi_rhs`` and friends
are the same equations as ``casadi.Function`` objects.
"""

import importlib
import re
from functools import cached_property
from pathlib import Path

import numpy as np

from slosh.errors import InputError, bounded_integer, front_door

__all__ = ["Plant"]


def _derive_command(modes, bending):
    """How to add a model to the installed ``slosh.generated``: a command every install has."""
    import slosh.generated

    folder = Path(slosh.generated.__file__).parent
    found = [m for f in folder.glob("plant_*.py") if (m := re.fullmatch(r"plant_(\d+)(?:_b(\d+))?\.py", f.name))]
    rigid = {int(m[1]) for m in found if m[2] is None}
    flexible = {(int(m[1]), int(m[2])) for m in found if m[2] is not None}
    if bending:
        flexible.add((modes, bending))
    else:
        rigid.add(modes)
    counts = " ".join(map(str, sorted(rigid)))
    pairs = " ".join(f"{n}:{k}" for n, k in sorted(flexible))
    option = f" --bending {pairs}" if pairs else ""
    return (f"no generated model: `python -m slosh.derive --out {folder} {counts}{option}` regenerates this "
            "installation's models with it"
            f' (in a source checkout: make derive MODES="{counts}" BENDING="{pairs}")')


class Plant:
    """Launch vehicle with ``modes`` spring-mass slosh modes and ``bending`` elastic bending modes.

    Parameters
    ----------
    modes : int
        Number of slosh modes; a model for it must have been generated
        (``python -m slosh.derive``; the error message gives the command).
    bending : int
        Number of bending modes (``docs/bending.md``); 0, the default, is the
        rigid vehicle. A flexible plant adds the states ``eta1, deta1, ...``,
        the inputs ``dd_delta_p, dd_delta_y`` and the engine and modal
        parameters.

    Raises
    ------
    slosh.errors.InputError
        If ``modes`` is not a positive integer or ``bending`` a non-negative one
        (NumPy integers are accepted), or that model was not generated.
    """

    def __init__(self, modes=1, bending=0):
        modes = bounded_integer("Plant", "modes", modes, 1)
        bending = bounded_integer("Plant", "bending", bending, 0)
        name = f"{modes}_b{bending}" if bending else f"{modes}"
        try:
            self._numpy = importlib.import_module(f"slosh.generated.plant_{name}")
            self._casadi_module = importlib.import_module(f"slosh.generated.casadi_plant_{name}")
        except ModuleNotFoundError:
            raise InputError("Plant", "bending" if bending else "modes", bending or modes,
                             _derive_command(modes, bending)) from None
        self.modes = modes
        self.bending = bending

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

    def index(self, name):
        """Position of a named state, input or parameter, or the slice of a named group.

        >>> Plant(2).index("w"), Plant(2).index("m_s")
        (9, slice(16, 28, 6))

        Parameters
        ----------
        name : str
            A state name (indexes ``x``), an input name (``u``), a parameter name
            (``p``); or a group: ``position``, ``quaternion``, ``velocity``,
            ``rates``, ``e``, ``de``, ``e_y``, ``e_z``, ``de_y``, ``de_z`` (of
            ``x``), or a per-mode parameter ``m_s``, ``x_s``, ``omega_y``,
            ``omega_z``, ``zeta_y``, ``zeta_z`` (of ``p``, mode 1 first); a
            flexible plant adds ``eta``, ``deta`` (of ``x``) and ``M_b``,
            ``omega_b``, ``zeta_b``, ``phi_g``, ``sigma_g``, ``sigma_gyro`` (of
            ``p``, bending mode 1 first). The names of ``x``, ``u`` and ``p`` are
            disjoint.

        Returns
        -------
        int or slice
            An ``int`` for a single name, a ``slice`` for a group.

        Raises
        ------
        ValueError
            For a name that is none of these.
        """
        g = self._numpy
        for table in (g.STATE_INDEX, g.INPUT_INDEX, g.PARAM_INDEX, g.STATE_SLICES, g.PARAM_SLICES):
            if name in table:
                return table[name]
        raise ValueError(f"{self!r}.index: name = {name!r}: not a state, input, parameter "
                         "or group name (docs/conventions.md)")

    def params(self, **values):
        """Parameter vector in ``param_names`` order.

        Parameters
        ----------
        **values : float or array_like
            One value per name of ``param_names``, each a scalar or shape ``(N,)``.

        Returns
        -------
        numpy.ndarray
            Shape ``(n_p,)``, or ``(n_p, N)`` for arrays of values.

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
            raise ValueError(f"{self!r}.params: " + "; ".join(parts))
        return np.array([values[n] for n in self.param_names], dtype=float)

    def __repr__(self):
        return f"Plant(modes={self.modes}, bending={self.bending})" if self.bending else f"Plant(modes={self.modes})"

    @cached_property
    def _sizes(self):
        return {"x": len(self.state_names), "u": len(self.input_names), "p": len(self.param_names)}

    def _arrays(self, method, names, values):
        """``values`` as float arrays of shape ``(n,)`` or ``(n, N)`` with one ``N``, else InputError.

        Cheap on the common case (float arrays already), since the NumPy flight calls it every step.
        """
        sizes, out, batch = self._sizes, [], None
        for name, value in zip(names, values):
            a = value if type(value) is np.ndarray and value.dtype == np.float64 else None
            if a is None:
                try:
                    if np.iscomplexobj(value) or isinstance(value, (str, bytes)):
                        raise TypeError(name)
                    a = np.asarray(value, dtype=float)
                except (TypeError, ValueError):
                    raise InputError(f"Plant.{method}", name, value, "must be an array of real numbers") from None
            shape = a.shape
            if not 1 <= len(shape) <= 2 or shape[0] != sizes[name]:
                raise InputError(f"Plant.{method}", f"{name}.shape", shape,
                                 f"must be ({sizes[name]},) or ({sizes[name]}, N)")
            if len(shape) == 2:
                if batch is not None and shape[1] != batch:
                    raise InputError(f"Plant.{method}", "batch", sorted({batch, shape[1]}),
                                     "every argument's N must be the same")
                batch = shape[1]
            out.append(a)
        return out

    @front_door
    def rhs(self, x, u, p):
        """State derivative.

        Parameters
        ----------
        x : array_like, shape ``(n_x,)`` or ``(n_x, N)``
        u : array_like, shape ``(n_u,)`` or ``(n_u, N)``
            ``n_u = 2`` (gimbal angles), 4 for a flexible plant (and their accelerations).
        p : array_like, shape ``(n_p,)`` or ``(n_p, N)``
            In ``state_names``, ``input_names`` and ``param_names`` order; a
            trailing batch axis ``N`` is shared.

        Returns
        -------
        numpy.ndarray, shape ``(n_x,)`` or ``(n_x, N)``

        Raises
        ------
        slosh.errors.InputError
            If a shape is wrong.
        """
        return self._numpy.rhs(*self._arrays("rhs", "xup", (x, u, p)))

    @front_door
    def mass_matrix(self, x, p):
        """Mass matrix ``M(e)`` for ``nu = [V, omega, de]``.

        Parameters
        ----------
        x : array_like, shape ``(n_x,)`` or ``(n_x, N)``
        p : array_like, shape ``(n_p,)`` or ``(n_p, N)``

        Returns
        -------
        numpy.ndarray, shape ``(k, k)`` or ``(k, k, N)``, ``k = 6 + 2 modes + bending``

        Raises
        ------
        slosh.errors.InputError
            If a shape is wrong.
        """
        return self._numpy.mass_matrix(*self._arrays("mass_matrix", "xp", (x, p)))

    @front_door
    def forcing(self, x, u, p):
        """Forcing ``f`` of ``M nu_dot = f``.

        Parameters
        ----------
        x, u, p : array_like
            As for :meth:`rhs`.

        Returns
        -------
        numpy.ndarray, shape ``(k,)`` or ``(k, N)``

        Raises
        ------
        slosh.errors.InputError
            If a shape is wrong.
        """
        return self._numpy.forcing(*self._arrays("forcing", "xup", (x, u, p)))

    def dcm(self, x):
        """Attitude matrix ``C(q)`` of the state's quaternion, rotating body components into inertial ones.

        Generated from the derivation's rotation (``derive/rotation.py``), so
        the runtime and the equations share one formula.

        Parameters
        ----------
        x : array_like, shape ``(n_x,)`` or ``(n_x, N)``
            State(s); only the quaternion is read.

        Returns
        -------
        numpy.ndarray
            Shape ``(3, 3)`` or ``(3, 3, N)``: ``v_I = C v_B``.
        """
        return self._numpy.attitude(x)

    @property
    def pitch_param_names(self):
        """The parameters the pitch linearization reads."""
        return self._numpy.PITCH_PARAM_NAMES

    def pitch_state_space(self, p, u0):
        """Pitch plane ``E x_dot = A x + B delta_p`` about ``u = u0``; see ``slosh.gnc.linear``.

        A flexible plant adds the gimbal's angular acceleration and the rate gyro:
        ``E x_dot = A x + B delta_p + B_dd delta_p_ddot``, ``y = C x``.

        Parameters
        ----------
        p : array_like, shape ``(n_p,)`` or ``(n_p, N)``
            Parameters, in ``param_names`` order.
        u0 : float or array_like, shape ``(N,)``
            Air-relative axial speed of the reference motion, m/s.

        Returns
        -------
        E, A : ndarray, shape ``(k, k[, N])``
        B : ndarray, shape ``(k[, N])``
            With ``x = [w, q, e_z1.., de_z1..]``, ``k = 2 + 2 modes``.
        B_dd : ndarray, shape ``(k[, N])``
            Flexible plant only: ``x = [w, q, e_z1.., eta1.., de_z1.., deta1..]``,
            ``k = 2 + 2 (modes + bending)``.
        C : ndarray, shape ``(1, k[, N])``
            Flexible plant only: the rate gyro, ``q + sum sigma_gyro_j deta_j``.

        Raises
        ------
        slosh.errors.InputError
            If ``p`` has the wrong shape.
        """
        (p,) = self._arrays("pitch_state_space", "p", (p,))
        return self._numpy.pitch_state_space(p, u0)

    @property
    def pitch_tf_closed_form(self):
        """Generated ``(p, u0) -> (num, den)`` of ``q/delta_p``, or ``None`` past one mode or with bending."""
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

    @property
    def casadi_attitude(self):
        """``casadi.Function`` ``[x] -> [C]``: the attitude matrix of :meth:`dcm`, 3 x 3."""
        return self._casadi["attitude"]
