"""State, input and parameter names: the contract of ``docs/conventions.md``.

The tuples fix the order used by every generated function.  A flexible model
(``bending > 0``, ``docs/bending.md``) appends its bending coordinates after the
slosh ones, two gimbal-acceleration inputs after the gimbal angles, and the
engine's and the modes' parameters after the slosh ones; with ``bending = 0``
every name and position is that of the rigid model.
"""

__all__ = ["state_names", "input_names", "param_names", "state_slices", "param_slices", "model_name",
           "RIGID_PARAMS", "MODE_PARAMS", "ENGINE_PARAMS", "BENDING_PARAMS"]

RIGID_PARAMS = (
    "m", "I_xx", "I_yy", "I_zz",
    "T", "x_g",
    "S_ref", "C_A", "C_N_alpha", "x_cp",
    "rho", "wind_x", "wind_y", "wind_z",
    "g0", "R_e",
)
MODE_PARAMS = ("m_s", "x_s", "omega_y", "omega_z", "zeta_y", "zeta_z")
#: The gimballed engine's static moment and inertia about the gimbal (the tail-wags-dog reaction).
ENGINE_PARAMS = ("S_e", "J_e")
#: Per bending mode: modal mass, frequency, damping, shape and slope at the gimbal, slope at the gyro.
BENDING_PARAMS = ("M_b", "omega_b", "zeta_b", "phi_g", "sigma_g", "sigma_gyro")


def model_name(modes, bending=0):
    """The suffix of a model's generated files: ``"2"`` rigid, ``"2_b1"`` with one bending mode.

    Parameters
    ----------
    modes, bending : int
        Slosh and bending mode counts.

    Returns
    -------
    str
    """
    return f"{modes}_b{bending}" if bending else f"{modes}"


def _coordinates(modes, bending):
    return [f"e_{axis}{i}" for i in range(1, modes + 1) for axis in "yz"] + [f"eta{j}" for j in range(1, bending + 1)]


def state_names(modes, bending=0):
    """State names for a model with ``modes`` slosh and ``bending`` bending modes (13 + 4n + 2k entries).

    Parameters
    ----------
    modes : int
        Number of slosh modes ``n``.
    bending : int
        Number of bending modes ``k``.

    Returns
    -------
    tuple of str
        Length ``13 + 4 n + 2 k``: ``x_I y_I z_I q_w q_x q_y q_z u v w p q r``, then
        ``e_y1 e_z1 ... e_yn e_zn eta1 ... etak`` and ``de_y1 de_z1 ... de_zn deta1 ... detak``.
    """
    q = _coordinates(modes, bending)
    return (
        ("x_I", "y_I", "z_I", "q_w", "q_x", "q_y", "q_z", "u", "v", "w", "p", "q", "r")
        + tuple(q)
        + tuple("d" + name for name in q)
    )


def input_names(bending=0):
    """TVC gimbal angles, pitch then yaw; a flexible model adds their angular accelerations.

    Parameters
    ----------
    bending : int
        Number of bending modes.

    Returns
    -------
    tuple of str
        ``("delta_p", "delta_y")``, rad; for ``bending > 0`` also ``("dd_delta_p", "dd_delta_y")``,
        rad/s^2 (the engine's inertia reacts to them).
    """
    return ("delta_p", "delta_y") + (("dd_delta_p", "dd_delta_y") if bending else ())


def param_names(modes, bending=0):
    """Parameter names: the rigid set, six per slosh mode, then the engine and each bending mode.

    Parameters
    ----------
    modes : int
        Number of slosh modes ``n``.
    bending : int
        Number of bending modes ``k``.

    Returns
    -------
    tuple of str
        Length ``16 + 6 n``, plus ``2 + k (6 + n)`` for ``k > 0``: :data:`RIGID_PARAMS`, then
        :data:`MODE_PARAMS` suffixed ``1`` ... ``n``, mode by mode; then :data:`ENGINE_PARAMS`, and per
        bending mode ``j`` :data:`BENDING_PARAMS` suffixed ``j`` and the shapes ``phi_s<i>_b<j>`` at the
        slosh masses ``i = 1 .. n``.
    """
    names = RIGID_PARAMS + tuple(f"{name}{i}" for i in range(1, modes + 1) for name in MODE_PARAMS)
    if not bending:
        return names
    per_mode = tuple(
        name for j in range(1, bending + 1)
        for name in [f"{b}{j}" for b in BENDING_PARAMS] + [f"phi_s{i}_b{j}" for i in range(1, modes + 1)])
    return names + ENGINE_PARAMS + per_mode


def state_slices(modes, bending=0):
    """Named groups of state positions: the blocks of the state and, per axis, the slosh coordinates.

    Parameters
    ----------
    modes : int
        Number of slosh modes.
    bending : int
        Number of bending modes.

    Returns
    -------
    dict of str to slice
        ``position``, ``quaternion``, ``velocity``, ``rates``, ``e``, ``de`` (all modes, ``2 modes`` long)
        and ``e_y``, ``e_z``, ``de_y``, ``de_z`` (one entry per mode, mode 1 first); for ``bending > 0``
        also ``eta`` and ``deta``.
    """
    n, k = 2 * modes, bending
    rate = 13 + n + k  # first coordinate rate
    groups = {
        "position": slice(0, 3), "quaternion": slice(3, 7), "velocity": slice(7, 10), "rates": slice(10, 13),
        "e": slice(13, 13 + n), "de": slice(rate, rate + n),
        "e_y": slice(13, 13 + n, 2), "e_z": slice(14, 14 + n, 2),
        "de_y": slice(rate, rate + n, 2), "de_z": slice(rate + 1, rate + 1 + n, 2),
    }
    if k:
        groups.update(eta=slice(13 + n, 13 + n + k), deta=slice(rate + n, rate + n + k))
    return groups


def param_slices(modes, bending=0):
    """Per-mode parameter groups: ``m_s`` is ``m_s1, m_s2, ...``, and so on for every name of ``MODE_PARAMS``.

    A flexible model adds the groups of :data:`BENDING_PARAMS` (``M_b`` is ``M_b1, M_b2, ...``).

    Parameters
    ----------
    modes : int
        Number of slosh modes.
    bending : int
        Number of bending modes.

    Returns
    -------
    dict of str to slice
        Each slice picks ``modes`` (or ``bending``) entries of the parameter vector, mode 1 first.
    """
    start, step = len(RIGID_PARAMS), len(MODE_PARAMS)
    groups = {name: slice(start + k, start + k + step * modes, step) for k, name in enumerate(MODE_PARAMS)}
    if bending:
        start, step = start + step * modes + len(ENGINE_PARAMS), len(BENDING_PARAMS) + modes
        groups.update({name: slice(start + k, start + k + step * bending, step)
                       for k, name in enumerate(BENDING_PARAMS)})
    return groups
