"""NumPy backend: a plain module per mode count, vectorized over columns."""

from .emitter import Emitter, header_lines, output_lines, read_arguments
from .names import param_slices, state_slices

__all__ = ["NumpyEmitter"]

_DOCS = {
    "mass_matrix": "Mass matrix ``M`` for ``nu = [V, omega, de]``, shape ``(n_nu, n_nu[, N])``.",
    "forcing": "Forcing ``f`` of ``M nu_dot = f``, shape ``(n_nu[, N])``.",
    "dynamics": "``M``, ``f`` and the kinematics ``[r_I_dot, q_dot]`` under one CSE.",
    "attitude": "DCM ``C(q)`` (body to inertial) of the state's quaternion, shape ``(3, 3[, N])``.",
    "pitch_state_space": "Pitch plane ``E x_dot = A x + B delta_p`` about ``u = u0``, ``x = [w, q, e_z.., de_z..]``.",
    "pitch_state_space_flexible": "Pitch plane ``E x_dot = A x + B delta_p + B_dd delta_p_ddot``, gyro ``y = C x``, "
                                  "about ``u = u0``, ``x = [w, q, e_z.., eta.., de_z.., deta..]``.",
    "pitch_tf": "Coefficients of ``q/delta_p``, highest power of ``s`` first: ``num``, ``den``.",
}


_CONSTANTS = ("MODES", "BENDING", "STATE_NAMES", "INPUT_NAMES", "PARAM_NAMES", "STATE_INDEX", "INPUT_INDEX", "PARAM_INDEX",
              "STATE_SLICES", "PARAM_SLICES", "PITCH_PARAM_NAMES")


def _bending_title(k):
    return f" and {k} bending mode(s)" if k else ""


def _index(symbols):
    return "{" + ", ".join(f"{s.name!r}: {k}" for k, s in enumerate(symbols)) + "}"


def _slices(groups):
    return "{" + ", ".join(f"{name!r}: slice({g.start}, {g.stop}, {g.step or 1})" for name, g in groups.items()) + "}"


def _body(block, eom):
    lines = [f"    _{a} = np.asarray({a}, dtype=float)" for a in block.args]
    axes = ", ".join(f"_{a}.shape" if a == "u0" else f"_{a}.shape[1:]" for a in block.args)
    lines.append(f"    shape = np.broadcast_shapes({axes})")
    lines += read_arguments(block, eom)
    return lines + output_lines(block, lambda mat: f"np.zeros(({mat.rows}, {mat.cols}) + shape)" if mat.cols > 1
                                else f"np.zeros(({mat.rows},) + shape)",
                                lambda mat, i, j: f"{i}, {j}" if mat.cols > 1 else f"{i}")


class NumpyEmitter(Emitter):
    """Emit ``plant_<n>.py``: the plant functions, ``rhs`` and the pitch linearization."""

    def filename(self, name):
        return f"plant_{name}.py"

    def render(self, model, digest):
        eom = model.eom
        n, k = eom.modes, eom.bending
        pitch_reads = set(model.blocks["pitch_state_space"].free_symbols())
        out = [f"# {line}" for line in header_lines(digest, model.ops)]
        out += [
            f'"""Launch vehicle with {n} slosh mode(s){_bending_title(k)}: NumPy backend.',
            "",
            "Every function takes ``x`` of shape ``(n_x,)`` or ``(n_x, N)``, and likewise",
            "``u``, ``p`` and the scalar ``u0``; columns are independent evaluations and",
            "broadcast together.",
            '"""',
            "",
            "import numpy as np",
            "from numpy import cos, sin, sqrt  # noqa: F401",
            "",
            f"__all__ = {[*_CONSTANTS, *model.blocks, 'rhs']!r}",
            "",
            f"MODES = {n}",
            f"BENDING = {k}",
            f"STATE_NAMES = {tuple(s.name for s in eom.x)!r}",
            f"INPUT_NAMES = {tuple(s.name for s in eom.u)!r}",
            f"PARAM_NAMES = {tuple(s.name for s in eom.p)!r}",
            "# positions of every name in x, u and p (the names of the three are disjoint)",
            f"STATE_INDEX = {_index(eom.x)}",
            f"INPUT_INDEX = {_index(eom.u)}",
            f"PARAM_INDEX = {_index(eom.p)}",
            "# named groups: blocks of x, per-axis slosh coordinates, per-mode parameters (mode 1 first)",
            f"STATE_SLICES = {_slices(state_slices(n, k))}",
            f"PARAM_SLICES = {_slices(param_slices(n, k))}",
            "# the parameters the pitch linearization reads",
            f"PITCH_PARAM_NAMES = {tuple(s.name for s in eom.p if s in pitch_reads)!r}",
        ]
        for block in model.blocks.values():
            doc = _DOCS[block.name + ("_flexible" if k and block.name == "pitch_state_space" else "")]
            out += ["", "", f"def {block.name}({', '.join(block.args)}):", f'    """{doc}"""']
            out += _body(block, eom)
        n_q = 2 * n + k  # generalized coordinates: slosh, then bending
        out += [
            "",
            "",
            "def rhs(x, u, p):",
            '    """State derivative ``x_dot``, same shape as the broadcast of ``x``, ``u``, ``p``."""',
            "    M, f, kinematics = dynamics(x, u, p)",
            "    x = np.asarray(x, dtype=float)",
            "    # batch axis first for np.linalg.solve, then back to columns",
            "    nu_dot = np.linalg.solve(np.moveaxis(M, (0, 1), (-2, -1)), np.moveaxis(f, 0, -1)[..., None])",
            "    nu_dot = np.moveaxis(nu_dot[..., 0], -1, 0)",
            "    # transposes make broadcasting align the batch axes, not the state axis",
            f"    de = np.broadcast_to(x[{13 + n_q}:].T, f.shape[:0:-1] + ({n_q},)).T",
            "    return np.concatenate([kinematics, nu_dot[:6], de, nu_dot[6:]])",
            "",
        ]
        return "\n".join(out)
