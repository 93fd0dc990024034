"""CasADi backend: Python that builds the plant as ``casadi.Function`` objects on SX."""

from .emitter import Emitter, header_lines, output_lines, read_arguments

__all__ = ["CasadiEmitter"]

_PLANT = ("mass_matrix", "forcing", "dynamics", "attitude")


def _body(block, eom):
    return read_arguments(block, eom) + output_lines(block, lambda mat: f"ca.SX({mat.rows}, {mat.cols})",
                                                     lambda mat, i, j: f"{i}, {j}")


class CasadiEmitter(Emitter):
    """Emit ``casadi_plant_<n>.py`` whose ``functions()`` returns rhs, mass matrix, forcing and attitude."""

    def filename(self, name):
        return f"casadi_plant_{name}.py"

    def render(self, model, digest):
        eom = model.eom
        n, k, model_id = eom.modes, eom.bending, model.name
        n_x, n_u, n_p = len(eom.x), len(eom.u), len(eom.p)
        out = [f"# {line}" for line in header_lines(digest, {k: model.ops[k] for k in _PLANT})]
        out += [
            f'"""Launch vehicle with {n} slosh mode(s){f" and {k} bending mode(s)" if k else ""}: CasADi backend '
            '(SX graph)."""',
            "",
            "import casadi as ca",
            "from casadi import cos, sin, sqrt  # noqa: F401",
            "",
            '__all__ = ["functions"]',
        ]
        for name in _PLANT:
            block = model.blocks[name]
            out += ["", "", f"def _{block.name}({', '.join('_' + a for a in block.args)}):"]
            out += _body(block, eom)
        out += [
            "",
            "",
            "def functions():",
            '    """``{"rhs", "mass_matrix", "forcing", "attitude"}``: ``casadi.Function`` objects on SX."""',
            f"    x = ca.SX.sym('x', {n_x})",
            f"    u = ca.SX.sym('u', {n_u})",
            f"    p = ca.SX.sym('p', {n_p})",
            "    M, f, kinematics = _dynamics(x, u, p)",
            "    # M is symmetric positive definite: its sparse LDL^T (minimum-degree order, no pivoting needed) is a",
            "    # third of the instructions of the QR that ca.solve expands on SX",
            "    D, Lt, order = ca.ldl(M, True)",
            "    nu_dot = ca.ldl_solve(f, D, Lt, order)",
            f"    xdot = ca.vertcat(kinematics, nu_dot[:6], x[{13 + 2 * n + k}:], nu_dot[6:])",
            "    return {",
            f"        'rhs': ca.Function('rhs_{model_id}', [x, u, p], [xdot], ['x', 'u', 'p'], ['xdot']),",
            f"        'mass_matrix': ca.Function('mass_matrix_{model_id}', [x, p], [_mass_matrix(x, p)], ['x', 'p'], ['M']),",
            f"        'forcing': ca.Function('forcing_{model_id}', [x, u, p], [_forcing(x, u, p)], ['x', 'u', 'p'], ['f']),",
            f"        'attitude': ca.Function('attitude_{model_id}', [x], [_attitude(x)], ['x'], ['C']),",
            "    }",
            "",
        ]
        return "\n".join(out)
