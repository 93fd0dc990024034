"""Write every backend for a set of rigid and flexible models, atomically, with a manifest."""

import json

from slosh.output import Marker, write_folder

from .emit_casadi import CasadiEmitter
from .emit_markdown import EquationsEmitter
from .emit_numpy import NumpyEmitter
from .emitter import build_model, header_lines, source_hash

__all__ = ["EMITTERS", "MARKER", "generate", "write"]

#: A folder is the generator's own when this marker lists every file in it with its digest (:mod:`slosh.output`).
MARKER = Marker(".slosh-generated", "slosh generated code: written by python -m slosh.derive (make derive), replaced "
                "whole by its next run\n", derived=("__pycache__",))  # the interpreter's cache of the modules

EMITTERS = (NumpyEmitter(), CasadiEmitter(), EquationsEmitter())


def generate(modes, bending=()):
    """Render every file for ``modes``, and for the flexible models ``bending``.

    Parameters
    ----------
    modes : sequence of int
        Slosh mode counts of the rigid models, each ``>= 1``, in the order they are written.
    bending : sequence of (int, int)
        ``(slosh modes, bending modes)`` of each flexible model, bending modes ``>= 1``.

    Returns
    -------
    dict of str to str
        File name to text, the manifest included.
    """
    digest = source_hash()
    bending = [tuple(pair) for pair in bending]
    files, manifest = {}, {"source_sha256": digest, "options": {"modes": list(modes)}, "models": {}}
    if bending:
        manifest["options"]["bending"] = [list(pair) for pair in bending]
    for n, k in [(n, 0) for n in modes] + bending:
        model = build_model(n, k)
        for emitter in EMITTERS:
            files[emitter.filename(model.name)] = emitter.render(model, digest)
        manifest["models"][model.name] = {"ops": model.ops}
    files["__init__.py"] = "\n".join(f"# {line}" for line in header_lines(digest, {})) + (
        '\n"""Code generated from ``derive/``; see ``manifest.json``."""\n')
    files["manifest.json"] = json.dumps(manifest, indent=2, sort_keys=True) + "\n"
    return files


def write(files, out):
    """Replace folder ``out`` by ``files`` in one rename, by the write rule of :mod:`slosh.output`.

    Parameters
    ----------
    files : dict of str to str
        File name to text, as :func:`generate` returns them (``manifest.json`` included).
    out : str or os.PathLike
        The folder: new, empty, or one this generator wrote (its ``.slosh-generated`` lists every file in it).

    Raises
    ------
    slosh.errors.InputError
        If ``out`` is a file or a folder the generator did not write; nothing is written then.
    """

    def fill(folder):
        for name, text in files.items():
            (folder / name).write_text(text, encoding="utf-8")

    write_folder(out, fill, MARKER, source="python -m slosh.derive", field="--out")
