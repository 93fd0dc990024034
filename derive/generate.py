"""Write every backend for a set of mode counts, atomically, with a manifest."""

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


def generate(modes):
    """Render every file for ``modes``.

    Parameters
    ----------
    modes : sequence of int
        Slosh mode counts, each ``>= 1``, in the order they are written.

    Returns
    -------
    dict of str to str
        File name to text, the manifest included.
    """
    digest = source_hash()
    files, manifest = {}, {"source_sha256": digest, "options": {"modes": list(modes)}, "models": {}}
    for n in modes:
        model = build_model(n)
        for emitter in EMITTERS:
            name = emitter.filename(n)
            files[name] = emitter.render(model, digest)
        manifest["models"][str(n)] = {"ops": model.ops}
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
