"""The interface every backend emitter implements, and what they share.

An emitter turns one :class:`~.equations_of_motion.EquationsOfMotion` into the
text of one file.  The numeric backends receive the same CSE blocks, so the
NumPy and CasADi code evaluate literally the same operations.
"""

import hashlib
from dataclasses import dataclass
from pathlib import Path

import sympy as sp
from sympy.printing.pycode import PythonCodePrinter

from .equations_of_motion import derive
from .names import model_name
from .pitch_linear import a_x_symbol, linearize_pitch, u0_symbol
from .rotation import dcm

__all__ = ["Emitter", "Model", "CseBlock", "cse_block", "build_model", "source_hash", "header_lines", "print_expr",
           "output_lines", "read_arguments"]

_PRINTER = PythonCodePrinter({"fully_qualified_modules": False})


def print_expr(expr):
    """Python text of ``expr`` using bare ``sin``, ``cos`` and ``sqrt``.

    NumPy and CasADi both export those names, so one text serves both backends.

    Parameters
    ----------
    expr : sympy.Expr

    Returns
    -------
    str
    """
    return _PRINTER.doprint(expr)


def read_arguments(block, eom):
    """Lines binding each symbol the block reads to its argument element.

    Arguments arrive as ``_x``, ``_u``, ``_p`` and ``_u0``: the state names
    ``u``, ``p`` and ``q`` would shadow undecorated ones.

    Parameters
    ----------
    block : CseBlock
    eom : EquationsOfMotion
        Its ``x``, ``u`` and ``p`` give each symbol's position in its argument.

    Returns
    -------
    list of str
        One indented line per symbol of ``block.free_symbols()``, in that
        order, e.g. ``"    m = _p[0]"``.
    """
    where = {s: f"_{arg}[{k}]" for arg, vec in (("x", eom.x), ("u", eom.u), ("p", eom.p)) for k, s in enumerate(vec)}
    where[u0_symbol] = "_u0"
    return [f"    {s.name} = {where[s]}" for s in block.free_symbols()]


def output_lines(block, allocate, index):
    """Lines computing the block's subexpressions, filling each output entry by entry, and returning them.

    Parameters
    ----------
    block : CseBlock
    allocate : callable
        ``allocate(mat) -> str``: the backend's expression of an empty output
        shaped like the SymPy matrix ``mat``.
    index : callable
        ``index(mat, i, j) -> str``: the backend's subscript of entry ``(i, j)``.

    Returns
    -------
    list of str
        Indented lines; zero entries are left as allocated.
    """
    lines = [f"    {s.name} = {print_expr(e)}" for s, e in block.replacements]
    for name, mat in block.outputs.items():
        lines.append(f"    {name} = {allocate(mat)}")
        lines += [f"    {name}[{index(mat, i, j)}] = {print_expr(mat[i, j])}"
                  for i in range(mat.rows) for j in range(mat.cols) if mat[i, j] != 0]
    lines.append(f"    return {', '.join(block.outputs)}")
    return lines


@dataclass(frozen=True)
class CseBlock:
    """Common subexpressions shared by a group of outputs.

    Attributes
    ----------
    name : str
        Function name.
    args : tuple of str
        Argument names: the vectors ``"x"``, ``"u"``, ``"p"`` and the scalar ``"u0"``.
    replacements : list of (sympy.Symbol, sympy.Expr)
        Subexpressions in evaluation order; each reads only earlier ones.
    outputs : dict of str to sympy.Matrix
        Outputs after substitution of the replacements.
    ops : int
        Operation count of the block (``sympy.count_ops``).
    """

    name: str
    args: tuple
    replacements: list
    outputs: dict
    ops: int

    def free_symbols(self):
        """Symbols the block reads, sorted by name for stable output.

        Returns
        -------
        list of sympy.Symbol
            State, input and parameter symbols (and ``u0``) of the outputs and
            replacements, without the replacement symbols.
        """
        found = set()
        for _, expr in self.replacements:
            found |= expr.free_symbols
        for mat in self.outputs.values():
            found |= mat.free_symbols
        found -= {s for s, _ in self.replacements}
        return sorted(found, key=lambda s: s.name)


def cse_block(name, args, outputs):
    """Apply CSE jointly to every matrix in ``outputs``.

    Parameters
    ----------
    name : str
        Function name.
    args : tuple of str
        Argument names, as :attr:`CseBlock.args`.
    outputs : dict of str to sympy.Matrix
        Output name to matrix, in the order the function returns them.

    Returns
    -------
    CseBlock
    """
    mats = list(outputs.values())
    replacements, reduced = sp.cse(mats, symbols=sp.numbered_symbols("_c"), order="canonical")
    ops = sum(sp.count_ops(e) for _, e in replacements) + sum(sp.count_ops(m) for m in reduced)
    return CseBlock(name, args, replacements, dict(zip(outputs, reduced)), int(ops))


@dataclass(frozen=True)
class Model:
    """What the emitters render for one model: a slosh mode count and a bending mode count.

    Attributes
    ----------
    eom : EquationsOfMotion
        From :func:`~.equations_of_motion.derive`.
    pitch : PitchLinearization
        From :func:`~.pitch_linear.linearize_pitch` of ``eom``.
    blocks : dict of str to CseBlock
        ``mass_matrix``, ``forcing``, ``dynamics`` (M, f and the kinematics under
        one CSE, as the rhs uses them), ``attitude`` (the DCM ``C(q)`` of the
        state's quaternion), ``pitch_state_space`` and, for one mode of a rigid
        vehicle, ``pitch_tf``.
    """

    eom: object
    pitch: object
    blocks: dict

    @property
    def name(self):
        """The suffix of the model's files, ``"2"`` or ``"2_b1"`` (:func:`~.names.model_name`)."""
        return model_name(self.eom.modes, self.eom.bending)

    @property
    def ops(self):
        """Operation count of each block."""
        return {name: b.ops for name, b in self.blocks.items()}


def build_model(modes, bending=0):
    """Derive, linearize and CSE everything for ``modes`` slosh modes and ``bending`` bending modes.

    Parameters
    ----------
    modes : int
        Number of slosh modes, ``>= 1``.
    bending : int
        Number of bending modes, ``>= 0``.

    Returns
    -------
    Model
    """
    eom = derive(modes, bending)
    pitch = linearize_pitch(eom)
    f = eom.f
    a_x = {a_x_symbol: pitch.a_x_definition}
    pitch_outputs = {"E": pitch.E, "A": pitch.A.xreplace(a_x), "B": pitch.B}
    if pitch.B_dd is not None:
        pitch_outputs.update(B_dd=pitch.B_dd, C=pitch.C)
    blocks = [
        cse_block("mass_matrix", ("x", "p"), {"M": eom.M}),
        cse_block("forcing", ("x", "u", "p"), {"f": f}),
        cse_block("dynamics", ("x", "u", "p"), {"M": eom.M, "f": f, "kinematics": eom.kinematics}),
        cse_block("attitude", ("x",), {"C": dcm(*(s for s in eom.x if s.name in ("q_w", "q_x", "q_y", "q_z")))}),
        cse_block("pitch_state_space", ("p", "u0"), pitch_outputs),
    ]
    if pitch.num is not None:
        blocks.append(cse_block("pitch_tf", ("p", "u0"), {
            "num": sp.Matrix(pitch.num).xreplace(a_x), "den": sp.Matrix(pitch.den).xreplace(a_x)}))
    return Model(eom, pitch, {b.name: b for b in blocks})


def source_hash():
    """SHA-256 over the ``derive/`` sources, by relative path then bytes.

    Returns
    -------
    str
        Hex digest, 64 characters.
    """
    h = hashlib.sha256()
    root = Path(__file__).resolve().parent
    for path in sorted(root.glob("*.py")):
        h.update(path.name.encode())
        h.update(path.read_bytes())
    return h.hexdigest()


def header_lines(digest, ops):
    """The 'do not edit' header, without comment markers.

    Parameters
    ----------
    digest : str
        From :func:`source_hash`.
    ops : dict of str to int
        Operation count per block name (:attr:`Model.ops`); empty writes ``ops: -``.

    Returns
    -------
    list of str
        Three lines.
    """
    counts = ", ".join(f"{name}={n}" for name, n in ops.items())
    return [
        "generated by make derive — do not edit",
        f"derive/ sha256: {digest}",
        f"ops: {counts}" if counts else "ops: -",
    ]


class Emitter:
    """One backend: file name and text for one model."""

    def filename(self, name):
        """Name of the file written for a model.

        Parameters
        ----------
        name : str
            The model's suffix, :attr:`Model.name` (``"2"``, ``"2_b1"``).

        Returns
        -------
        str
            File name inside ``generated/``.
        """
        raise NotImplementedError

    def render(self, model, digest):
        """Text of the file.

        Parameters
        ----------
        model : Model
            From :func:`build_model`.
        digest : str
            From :func:`source_hash`.

        Returns
        -------
        str
            Complete file text.
        """
        raise NotImplementedError
