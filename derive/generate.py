"""Write every backend for a set of mode counts, atomically, with a manifest."""

import json
import os
import shutil
import tempfile
from pathlib import Path

from .emit_casadi import CasadiEmitter
from .emit_markdown import EquationsEmitter
from .emit_numpy import NumpyEmitter
from .emitter import build_model, header_lines, source_hash

__all__ = ["EMITTERS", "generate", "write"]

EMITTERS = (NumpyEmitter(), CasadiEmitter(), EquationsEmitter())


def generate(modes):
    """Render every file for ``modes`` (a sequence of mode counts).

    Parameters
    ----------
    modes : sequence of int
        Mode counts, each ``>= 1``.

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
    """Replace directory ``out`` by ``files``; on failure ``out`` is left as it was.

    Parameters
    ----------
    files : dict of str to str
        File name to text, as from :func:`generate`.
    out : str or os.PathLike
        Output directory; its parent must exist.
    """
    out = Path(out).resolve()
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}-", dir=out.parent))
    tmp.chmod(0o755)  # mkdtemp makes it private
    try:
        for name, text in files.items():
            (tmp / name).write_text(text, encoding="utf-8")
        old = None
        if out.exists():
            old = out.with_name(f".{out.name}-old-{os.getpid()}")
            out.rename(old)
        tmp.rename(out)
        if old is not None:
            shutil.rmtree(old)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp)
