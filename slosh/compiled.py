"""Compile a ``casadi.Function`` to native code, with a cache on disk.

>>> from slosh.plant import Plant
>>> from slosh.compiled import compiled
>>> rhs = compiled(Plant(modes=1).casadi_rhs)
>>> rhs.name_in()
['x', 'u', 'p']

CasADi's own ``casadi.Function`` runs in its virtual machine (VM). Its
``CodeGenerator`` writes the same function as self-contained C, which the system
C compiler turns into a shared library that ``casadi.external`` loads back as a
``casadi.Function`` with the same inputs and outputs. CasADi has no compile
cache, so :func:`compiled` keys each library by a SHA-256 hash of the generated
C, the compiler and its flags, and reuses it on later calls and in later
processes once the library's bytes match the SHA-256 digest in its name.

The cache directory is ``$SLOSH_CACHE`` if set, else
``$XDG_CACHE_HOME/slosh``, else ``~/.cache/slosh``. Libraries are written to a
temporary name and moved into place with :func:`os.replace`, so two processes
compiling the same function at once both end with a complete library.

The compiler is ``$CC`` if set, else the first of ``cc``, ``gcc``, ``clang`` on
``PATH``. With none, :func:`compiled` returns the function unchanged (the VM;
same results, slower) and warns once per process.
"""

import hashlib
import os
import platform
import shutil
import subprocess
import tempfile
import warnings
from pathlib import Path

import casadi as ca

__all__ = ["compiled", "cache_dir", "find_compiler", "CompilerWarning", "FLAGS", "stats"]

#: Compiler flags. No ``-ffast-math``: the library must match the VM to rounding.
FLAGS = ("-O3", "-shared", "-fPIC")

#: Counters since import: ``compiles`` (libraries built), ``hits`` (reused from
#: the cache), ``fallbacks`` (no compiler; VM returned).
stats = {"compiles": 0, "hits": 0, "fallbacks": 0}

_warned_no_compiler = False


class CompilerWarning(UserWarning):
    """No C compiler was found; CasADi functions run in the VM."""


def cache_dir():
    """Directory of the compiled libraries (not created here).

    Returns
    -------
    pathlib.Path
        ``$SLOSH_CACHE``, else ``$XDG_CACHE_HOME/slosh``, else ``~/.cache/slosh``.
    """
    if os.environ.get("SLOSH_CACHE"):
        return Path(os.environ["SLOSH_CACHE"]).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base).expanduser() / "slosh"


def find_compiler():
    """The C compiler :func:`compiled` would use.

    Returns
    -------
    str or None
        Absolute path of ``$CC`` (if set, and only it) or of the first of
        ``cc``, ``gcc``, ``clang`` on ``PATH``; ``None`` if there is none.
    """
    if os.environ.get("CC"):
        return shutil.which(os.environ["CC"])
    for name in ("cc", "gcc", "clang"):
        path = shutil.which(name)
        if path:
            return path
    return None


def _c_source(function):
    gen = ca.CodeGenerator(f"{function.name()}.c", {"with_header": False})
    gen.add(function)
    return gen.dump()


def _key(source, compiler):
    digest = hashlib.sha256()
    for part in (source, compiler, " ".join(FLAGS), ca.__version__, platform.machine()):
        digest.update(part.encode())
        digest.update(b"\0")
    return digest.hexdigest()[:24]


def _digest(path):
    """First 16 hex digits of the SHA-256 of a file's bytes."""
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()[:16]


def _cached(stem, directory):
    """The library ``<stem>-<digest>.so`` whose bytes have that digest, or ``None``.

    A library whose bytes no longer match its name (truncated, overwritten) is
    removed, to be compiled again.
    """
    for path in sorted(directory.glob(f"{stem}-*.so")):
        try:
            if _digest(path) == path.name[len(stem) + 1:-3]:
                return path
            path.unlink()
        except FileNotFoundError:
            pass
    return None


def _build(source, compiler, directory, stem):
    """Compile ``source`` into ``<directory>/<stem>-<digest>.so`` atomically; returns its path.

    The compiler runs in a private temporary folder on the relative name
    ``<stem>.c``, so two processes building the same function make the same
    bytes, hence the same name, and the second ``os.replace`` changes nothing.
    """
    directory.mkdir(mode=0o700, parents=True, exist_ok=True)
    build = Path(tempfile.mkdtemp(prefix=".build-", dir=directory))
    try:
        (build / f"{stem}.c").write_text(source)
        done = subprocess.run([compiler, *FLAGS, f"{stem}.c", "-o", f"{stem}.so", "-lm"], capture_output=True,
                              text=True, cwd=build)
        if done.returncode != 0:
            raise RuntimeError(
                f"compiled: {compiler} failed (exit {done.returncode}) on the C of {stem}:\n{done.stderr}"
            )
        target = directory / f"{stem}-{_digest(build / f'{stem}.so')}.so"
        os.replace(build / f"{stem}.so", target)
    finally:
        shutil.rmtree(build, ignore_errors=True)
    stats["compiles"] += 1
    return target


def compiled(function):
    """The same function, compiled to native code through CasADi's C code generator.

    Parameters
    ----------
    function : casadi.Function
        Any function CasADi can generate C for (SX or MX, ``map``,
        ``mapaccum``, ...). Its name must be a valid C identifier (CasADi's
        names are).

    Returns
    -------
    casadi.Function
        A ``casadi.external`` function with the same name, inputs and outputs,
        loaded from the cached shared library; or ``function`` itself if no C
        compiler is available (a :class:`CompilerWarning` is issued once per
        process).

    Raises
    ------
    TypeError
        If ``function`` is not a ``casadi.Function``.
    RuntimeError
        If the compiler exists but fails; its error output is included.

    Notes
    -----
    The library is ``<cache_dir()>/<name>_<hash>-<digest>.so``, the hash taken
    over the generated C, the compiler path, :data:`FLAGS`, the CasADi version
    and the machine type, the digest over the library's own bytes. An existing
    library is loaded without compiling only if its bytes still have its digest;
    else it is removed and compiled again. This catches a truncated or replaced
    file, not someone who can write the cache on purpose: the cache folder is
    made private (mode 700).
    """
    global _warned_no_compiler
    if not isinstance(function, ca.Function):
        raise TypeError(f"compiled: expected a casadi.Function, got {type(function).__name__}")
    compiler = find_compiler()
    if compiler is None:
        stats["fallbacks"] += 1
        if not _warned_no_compiler:
            _warned_no_compiler = True
            warnings.warn(
                "slosh.compiled: no C compiler ($CC, cc, gcc or clang) found; "
                "CasADi functions run in the slower VM",
                CompilerWarning,
                stacklevel=2,
            )
        return function
    source = _c_source(function)
    name = function.name()
    stem = f"{name}_{_key(source, compiler)}"
    target = _cached(stem, cache_dir())
    if target is not None:
        stats["hits"] += 1
    else:
        target = _build(source, compiler, cache_dir(), stem)
    return ca.external(name, str(target))
