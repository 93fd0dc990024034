"""State, input and parameter names: the contract of ``docs/conventions.md``.

The tuples fix the order used by every generated function.
"""

__all__ = ["state_names", "input_names", "param_names", "state_slices", "param_slices", "RIGID_PARAMS", "MODE_PARAMS"]

RIGID_PARAMS = (
    "m", "I_xx", "I_yy", "I_zz",
    "T", "x_g",
    "S_ref", "C_A", "C_N_alpha", "x_cp",
    "rho", "wind_x", "wind_y", "wind_z",
    "g0", "R_e",
)
MODE_PARAMS = ("m_s", "x_s", "omega_y", "omega_z", "zeta_y", "zeta_z")


def state_names(modes):
    """State names for a model with ``modes`` slosh modes (13 + 4n entries).

    Parameters
    ----------
    modes : int
        Number of slosh modes ``n``.

    Returns
    -------
    tuple of str
        Length ``13 + 4 n``: ``x_I y_I z_I q_w q_x q_y q_z u v w p q r``, then
        ``e_y1 e_z1 ... e_yn e_zn`` and ``de_y1 de_z1 ... de_yn de_zn``.
    """
    e = [f"e_{axis}{i}" for i in range(1, modes + 1) for axis in "yz"]
    return (
        ("x_I", "y_I", "z_I", "q_w", "q_x", "q_y", "q_z", "u", "v", "w", "p", "q", "r")
        + tuple(e)
        + tuple("d" + name for name in e)
    )


def input_names():
    """TVC gimbal angles, pitch then yaw.

    Returns
    -------
    tuple of str
        ``("delta_p", "delta_y")``, both rad.
    """
    return ("delta_p", "delta_y")


def param_names(modes):
    """Parameter names: the rigid set, then six per slosh mode.

    Parameters
    ----------
    modes : int
        Number of slosh modes ``n``.

    Returns
    -------
    tuple of str
        Length ``16 + 6 n``: :data:`RIGID_PARAMS`, then :data:`MODE_PARAMS`
        suffixed ``1`` ... ``n``, mode by mode.
    """
    return RIGID_PARAMS + tuple(f"{name}{i}" for i in range(1, modes + 1) for name in MODE_PARAMS)


def state_slices(modes):
    """Named groups of state positions: the blocks of the state and, per axis, the slosh coordinates.

    Parameters
    ----------
    modes : int
        Number of slosh modes.

    Returns
    -------
    dict of str to slice
        ``position``, ``quaternion``, ``velocity``, ``rates``, ``e``, ``de`` (all modes, ``2 modes`` long)
        and ``e_y``, ``e_z``, ``de_y``, ``de_z`` (one entry per mode, mode 1 first).
    """
    n = 2 * modes
    return {
        "position": slice(0, 3), "quaternion": slice(3, 7), "velocity": slice(7, 10), "rates": slice(10, 13),
        "e": slice(13, 13 + n), "de": slice(13 + n, 13 + 2 * n),
        "e_y": slice(13, 13 + n, 2), "e_z": slice(14, 14 + n, 2),
        "de_y": slice(13 + n, 13 + 2 * n, 2), "de_z": slice(14 + n, 14 + 2 * n, 2),
    }


def param_slices(modes):
    """Per-mode parameter groups: ``m_s`` is ``m_s1, m_s2, ...``, and so on for every name of ``MODE_PARAMS``.

    Parameters
    ----------
    modes : int
        Number of slosh modes.

    Returns
    -------
    dict of str to slice
        Each slice picks ``modes`` entries of the parameter vector, mode 1 first.
    """
    start, step = len(RIGID_PARAMS), len(MODE_PARAMS)
    return {name: slice(start + k, start + k + step * modes, step) for k, name in enumerate(MODE_PARAMS)}
