"""The one way slosh writes its outputs, and the rule it follows.

The write rule: slosh replaces or adds to a folder only when it can prove the
folder is its own, and replaces a single file only when the file proves it is a
slosh plot. It never deletes, renames or replaces anything else. So:

- **proof.** A folder is slosh's own when it holds its marker file (a
  :class:`Marker`), whose first line says which tool wrote it and whose other
  lines are the manifest: ``<sha256>  <name>`` for every file the tool wrote
  there (:func:`foreign`). Every other entry of the folder (a file not in the
  manifest, a file whose bytes no longer have its digest, a link, an empty
  folder) is foreign, and a folder holding a foreign entry is refused with one
  line naming the first of them (:func:`check_folder`);
- **a folder at once** (:func:`write_folder`) is built in a temporary sibling
  ``.<name>.slosh-tmp-<pid>`` that carries the marker from its first moment,
  gets its manifest once filled, and is moved into place in one rename; the
  folder it replaces (proven slosh's) is moved aside to
  ``.<name>.slosh-old-<pid>`` and removed only after the new one is in place. On
  failure the temporary folder is removed and the old folder is left as it was;
  the temporary folders of a process that was killed are removed by the next
  write beside them;
- **a folder file by file** (a campaign, :func:`record`): a file is written
  under a temporary name that the manifest lists as ``pending`` before it
  exists, its digest is added to the manifest, then it is renamed into place;
  so a kill at any moment leaves only entries the manifest proves;
- **a plot** (:func:`write_plot`) is a PNG carrying a ``tEXt`` chunk with the
  SHA-256 of the rest of its bytes (:func:`mark_png`): an existing file is
  replaced only if that digest still matches (an unedited slosh plot);
- **names.** Folder names derived from file names go through
  :func:`safe_name`, so a file stem can never name ``.``, ``..`` or another
  folder; a name too long for the file system (with the temporary names built
  from it) is refused before any work.

This module imports nothing of slosh but :mod:`slosh.errors`, so that the code
generator (``slosh.derive``) and the runtime share it without the generator
depending on the runtime.
"""

import hashlib
import io
import json
import math
import os
import re
import shutil
import struct
import tempfile
import zlib
from dataclasses import dataclass
from pathlib import Path

from slosh.errors import InputError

__all__ = ["Marker", "RESULTS", "PENDING", "safe_name", "digest", "manifest", "is_marked", "foreign", "start",
           "record", "check_folder", "write_folder", "mark_png", "is_own_png", "check_plot", "write_plot", "alive",
           "json_text"]


@dataclass(frozen=True)
class Marker:
    """The file that proves a folder is slosh's own, and holds its manifest.

    Attributes
    ----------
    name : str
        File name inside the folder.
    text : str
        Its first line, ending in a newline: which tool wrote the folder. The
        lines after it are the manifest, ``<sha256>  <name>`` (or
        ``pending  <name>`` for a temporary file about to be written).
    derived : tuple of str
        Folders another program makes inside it from the tool's own files, which
        are not foreign (Python's ``__pycache__`` beside generated modules once
        they are imported); replaced with the folder.
    """

    name: str
    text: str
    derived: tuple = ()


#: The marker of a results folder of ``python -m slosh sim``.
RESULTS = Marker(".slosh-output", "slosh results folder: written by python -m slosh, replaced whole by its next run\n")

#: The manifest's word for a temporary file the tool is about to write.
PENDING = "pending"

_SIBLING = re.compile(r"\.(?P<name>.+)\.slosh-(?:tmp|old)-(?P<pid>\d+)")
_LINE = re.compile(r"(?P<digest>[0-9a-f]{64}|pending)  (?P<name>[^\n]+)")
_MAX_MARKER_BYTES = 16 << 20
_PID_DIGITS = 10  # the longest pid a temporary name can carry (2^32)


def safe_name(stem, default="results"):
    """A folder name made from a file stem: letters, digits, ``-`` and ``_`` only.

    Parameters
    ----------
    stem : str
        Usually ``Path(file).stem``; any text.
    default : str
        The name when nothing of ``stem`` is left.

    Returns
    -------
    str
        Every other character replaced by ``_``, so never ``.``, ``..``, empty,
        hidden or holding a separator.

    Examples
    --------
    >>> safe_name(".."), safe_name("my run/1"), safe_name("")
    ('__', 'my_run_1', 'results')
    """
    name = re.sub(r"[^A-Za-z0-9_-]", "_", str(stem))[:100]
    return name or default


def digest(path):
    """SHA-256 of a file's bytes.

    Parameters
    ----------
    path : str or os.PathLike

    Returns
    -------
    str
        64 hex digits.
    """
    h = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def manifest(folder, marker):
    """The manifest of ``folder``: what its marker file says slosh wrote there.

    Parameters
    ----------
    folder : str or os.PathLike
    marker : Marker

    Returns
    -------
    dict of str to set of str, or None
        Relative name to the digests (or :data:`PENDING`) listed for it; ``None``
        if the folder has no marker file of that name starting with
        ``marker.text``. A torn last line (a write killed mid-line) is skipped.
    """
    path = Path(folder) / marker.name
    try:
        if path.is_symlink() or not path.is_file() or path.stat().st_size > _MAX_MARKER_BYTES:
            return None
        text = path.read_text(encoding="utf-8", errors="replace")
    except OSError:
        return None
    if not text.startswith(marker.text):
        return None
    listed = {}
    for line in text[len(marker.text):].split("\n"):
        match = _LINE.fullmatch(line)
        if match:
            listed.setdefault(match["name"], set()).add(match["digest"])
    return listed


def is_marked(folder, marker):
    """Whether ``folder`` carries ``marker`` (whatever else it holds).

    Parameters
    ----------
    folder : str or os.PathLike
    marker : Marker

    Returns
    -------
    bool
    """
    return manifest(folder, marker) is not None


def foreign(folder, marker, listed=None, ignore=None):
    """The first entry of ``folder`` that its manifest does not prove slosh wrote.

    Entries are visited in sorted order, depth first. A regular file is proven
    when the manifest lists its name with its current digest, or as
    :data:`PENDING`; a folder when it holds a proven file and nothing foreign;
    the marker file by itself. Anything else (a link, a device, an empty
    folder, an unlisted or changed file) is foreign.

    Parameters
    ----------
    folder : str or os.PathLike
    marker : Marker
    listed : dict, optional
        The manifest, if already read (:func:`manifest`); read here otherwise.
    ignore : callable, optional
        ``ignore(rel)`` true for entries not to judge (a campaign's view of other
        campaigns' chunk files).

    Returns
    -------
    str or None
        The entry's path relative to ``folder`` (``/``-separated), or ``None``
        if every entry is proven. Without a marker, the first entry.
    """
    root = Path(folder)
    listed = manifest(root, marker) if listed is None else listed
    marked, listed = listed is not None, listed or {}

    def visit(directory, prefix):
        try:
            entries = sorted(os.scandir(directory), key=lambda e: e.name)
        except OSError:
            return prefix.rstrip("/") or ".", False
        proven = False
        for entry in entries:
            rel = prefix + entry.name
            if (rel == marker.name and marked) or (ignore is not None and ignore(rel)):
                continue
            if marked and entry.name in marker.derived and entry.is_dir() and not entry.is_symlink():
                continue
            if entry.is_symlink():
                return rel, False
            if entry.is_dir():
                bad, inner = visit(entry.path, rel + "/")
                if bad is not None:
                    return bad, False
                if not inner:
                    return rel, False
                proven = True
            elif entry.is_file() and rel in listed and (PENDING in listed[rel] or _digest_in(entry.path, listed[rel])):
                proven = True
            else:
                return rel, False
        return None, proven

    return visit(root, "")[0]


def _digest_in(path, digests):
    try:
        return digest(path) in digests
    except OSError:
        return False


def start(folder, marker):
    """Create ``folder`` (it must not exist or be empty) with its marker and an empty manifest.

    Parameters
    ----------
    folder : str or os.PathLike
    marker : Marker

    Returns
    -------
    None
    """
    path = Path(folder)
    path.mkdir(parents=True, exist_ok=True)
    with open(path / marker.name, "x", encoding="utf-8") as handle:
        handle.write(marker.text)


def record(folder, marker, name, value):
    """Add one line to the manifest of ``folder``: ``name`` has digest ``value`` (or is :data:`PENDING`).

    The line is appended in one write, so a kill leaves at most a torn last line,
    which :func:`manifest` skips. Earlier lines stay: every content the tool wrote
    under a name is proven, the last one and the ones a kill may have left.

    Parameters
    ----------
    folder : str or os.PathLike
    marker : Marker
    name : str
        Relative to ``folder``.
    value : str
        A digest (:func:`digest`) or :data:`PENDING`.

    Returns
    -------
    None
    """
    fd = os.open(Path(folder) / marker.name, os.O_WRONLY | os.O_APPEND)
    try:
        os.write(fd, f"{value}  {name}\n".encode())
    finally:
        os.close(fd)


def _name_max(directory):
    try:
        return os.pathconf(directory, "PC_NAME_MAX")
    except (OSError, ValueError):
        return 255


def _check_names(text, path, ancestor, source, field, extra):
    """Refuse a path whose new components (or the temporary names made from the last) are too long."""
    limit = _name_max(ancestor)
    parts = path.relative_to(ancestor).parts
    for k, part in enumerate(parts):
        length = len(os.fsencode(part)) + (extra if k == len(parts) - 1 else 0)
        if length > limit:
            raise InputError(source, field, text, f"the name {part[:20]!r}... is too long for the file system: "
                                                  f"at most {limit - (extra if k == len(parts) - 1 else 0)} bytes")
    try:
        path_max = os.pathconf(ancestor, "PC_PATH_MAX")
    except (OSError, ValueError):
        path_max = 4096
    if len(os.fsencode(str(path))) + extra + 64 > path_max:
        raise InputError(source, field, text, f"is too long for the file system: at most {path_max - extra - 64} "
                                              "bytes with the files slosh writes there")


def _absolute(text, source, field):
    if not text or "\0" in text:
        raise InputError(source, field, text, "must be a path")
    return Path(os.path.abspath(Path(text).expanduser()))


def _existing_ancestor(path):
    """The deepest existing folder above ``path``, found from the root down (no name too long is ever looked up)."""
    ancestor = Path(path.anchor)
    for part in path.parent.parts[1:]:
        if len(os.fsencode(part)) > _name_max(ancestor):
            break
        below = ancestor / part
        try:
            if not (below.exists() or below.is_symlink()):
                break
        except OSError:
            break
        ancestor = below
    return ancestor


def _place(text, source, field, extra):
    """``text`` made absolute, and the deepest existing entry above it, once its new names are proven to fit."""
    path = _absolute(text, source, field)
    if path.parent == path:
        raise InputError(source, field, text, "must not be a file-system root")
    ancestor = _existing_ancestor(path)
    if not ancestor.is_dir():
        raise InputError(source, field, text, f"lies under {ancestor}, which is not a folder")
    _check_names(text, path, ancestor, source, field, extra)
    return path, ancestor


def check_folder(out, marker=RESULTS, source="command line", field="--out", ignore=None):
    """Refuse an output folder the write rule forbids, before any work.

    Parameters
    ----------
    out : str or os.PathLike
        The folder to write.
    marker : Marker
        The marker an earlier run of the same tool left there.
    source, field : str
        Where ``out`` came from, for the message: the command line and its
        option, or a function and its argument.
    ignore : callable, optional
        Entries of a marked folder not to judge, as for :func:`foreign`.

    Returns
    -------
    pathlib.Path
        ``out`` made absolute.

    Raises
    ------
    slosh.errors.InputError
        If ``out`` is empty, an existing file or link, a non-empty folder
        holding an entry its manifest does not prove (the message names the
        first), lies under a file, has a name too long for the file system, or
        no folder can be made where it would be.
    """
    text = str(out)
    path, ancestor = _place(text, source, field, len(".slosh-tmp-.") + _PID_DIGITS)
    if path.is_symlink() or (path.exists() and not path.is_dir()):
        raise InputError(source, field, text, "is an existing file or link: slosh writes only folders it made")
    if path.is_dir():
        listed = manifest(path, marker)
        bad = foreign(path, marker, listed, ignore if listed is not None else None)
        if bad is not None and listed is None:
            raise InputError(source, field, text, f"is a non-empty folder slosh did not make (no {marker.name}; it "
                                                  f"holds {bad}): move its contents away or choose another folder")
        if bad is not None:
            raise InputError(source, field, text, f"holds {bad}, which slosh did not write (not in its "
                                                  f"{marker.name} with that digest): move it away or choose another "
                                                  "folder")
    try:  # the one sure test that a folder can be made there
        os.rmdir(tempfile.mkdtemp(prefix=".slosh-probe-", dir=ancestor))
    except OSError as error:
        raise InputError(source, field, text, f"no folder can be made in {ancestor} ({error.strerror})") from None
    return path


def alive(pid):
    """Whether process ``pid`` exists (on this machine).

    Parameters
    ----------
    pid : int

    Returns
    -------
    bool
    """
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _clean_siblings(path, marker):
    """Remove the temporary folders that killed writes of ``path`` left (marked or empty only)."""
    try:
        siblings = list(path.parent.iterdir())
    except OSError:
        return
    for sibling in siblings:
        match = _SIBLING.fullmatch(sibling.name)
        if not match or match["name"] != path.name or int(match["pid"]) == os.getpid() or alive(int(match["pid"])):
            continue
        if sibling.is_dir() and not sibling.is_symlink() and (is_marked(sibling, marker) or not any(sibling.iterdir())):
            shutil.rmtree(sibling, ignore_errors=True)


def _write_manifest(folder, marker):
    """The marker file of a filled folder: its first line and every file's digest."""
    lines = [marker.text]
    for path in sorted(p for p in folder.rglob("*") if p.is_file() and not p.is_symlink()):
        rel = path.relative_to(folder).as_posix()
        if rel != marker.name:
            lines.append(f"{digest(path)}  {rel}\n")
    (folder / marker.name).write_text("".join(lines), encoding="utf-8")


def write_folder(out, fill, marker=RESULTS, source="command line", field="--out"):
    """Build a folder with ``fill`` and put it in place of ``out`` in one rename.

    Parameters
    ----------
    out : str or os.PathLike
        The folder; checked by :func:`check_folder` first.
    fill : callable
        ``fill(folder)`` writes the contents into ``folder`` (a
        :class:`pathlib.Path`, already holding the marker) and returns anything.
    marker : Marker
        Written first, then with the manifest of what ``fill`` wrote.
    source, field : str
        Name ``out`` in messages, as for :func:`check_folder`.

    Returns
    -------
    object
        What ``fill`` returned.

    Raises
    ------
    slosh.errors.InputError
        If the rule forbids writing ``out``; nothing is written then.
    OSError
        If writing fails (a full disk): with ``filename`` set to ``out`` when the
        system did not name a file; nothing is left of the new folder then.
    """
    path = check_folder(out, marker, source, field)
    _clean_siblings(path, marker)
    tmp = path.with_name(f".{path.name}.slosh-tmp-{os.getpid()}")
    old = path.with_name(f".{path.name}.slosh-old-{os.getpid()}")
    moved = False
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        for leftover in (tmp, old):  # this process's own, from an earlier call that failed hard
            if leftover.is_dir() and (is_marked(leftover, marker) or not any(leftover.iterdir())):
                shutil.rmtree(leftover)
        tmp.mkdir()
        tmp.chmod(0o755)
        (tmp / marker.name).write_text(marker.text, encoding="utf-8")
        result = fill(tmp)
        _write_manifest(tmp, marker)
        check_folder(path, marker, source, field)  # again: the user may have put something there meanwhile
        if path.is_dir():
            if any(path.iterdir()):
                path.rename(old)
                moved = True
            else:
                path.rmdir()
        tmp.rename(path)
    except OSError as error:
        if moved and not path.exists():
            old.rename(path)
        if error.filename is None:
            error.filename = str(out)
        raise
    except BaseException:
        if moved and not path.exists():
            old.rename(path)
        raise
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
    if moved:
        shutil.rmtree(old)
    return result


# --- single plots ----------------------------------------------------------------------------------------------------

_PNG = b"\x89PNG\r\n\x1a\n"
_PLOT_KEY = b"slosh-plot"


def _chunks(data):
    """The chunks of a PNG as ``(type, start, end)`` byte ranges; ``None`` if it is not a well-formed PNG."""
    if not data.startswith(_PNG):
        return None
    out, at = [], len(_PNG)
    while at + 12 <= len(data):
        (length,) = struct.unpack(">I", data[at:at + 4])
        end = at + 12 + length
        if end > len(data):
            return None
        out.append((data[at + 4:at + 8], at, end))
        at = end
        if out[-1][0] == b"IEND":
            return out if at == len(data) else None
    return None


def _proof(data):
    return b"sha256 " + hashlib.sha256(data).hexdigest().encode()


def mark_png(data):
    """A PNG with the proof that slosh wrote it: a ``tEXt`` chunk holding the SHA-256 of the rest.

    Parameters
    ----------
    data : bytes
        A PNG file, as a plotting library writes it.

    Returns
    -------
    bytes
        The same image with a ``tEXt`` chunk ``slosh-plot`` before ``IEND``.
    """
    chunks = _chunks(data)
    if chunks is None or chunks[-1][0] != b"IEND":
        raise ValueError("mark_png: data is not a PNG")
    body = _PLOT_KEY + b"\0" + _proof(data)
    chunk = struct.pack(">I", len(body)) + b"tEXt" + body + struct.pack(">I", zlib.crc32(b"tEXt" + body))
    iend = chunks[-1][1]
    return data[:iend] + chunk + data[iend:]


def is_own_png(path):
    """Whether the file at ``path`` is a slosh plot, unchanged since slosh wrote it (:func:`mark_png`).

    Parameters
    ----------
    path : str or os.PathLike

    Returns
    -------
    bool
    """
    try:
        if Path(path).stat().st_size > 256 << 20:
            return False
        data = Path(path).read_bytes()
    except OSError:
        return False
    chunks = _chunks(data)
    if chunks is None:
        return False
    for kind, start, end in chunks:
        if kind == b"tEXt" and data[start + 8:end - 4].startswith(_PLOT_KEY + b"\0"):
            rest = data[:start] + data[end:]
            return data[start + 8 + len(_PLOT_KEY) + 1:end - 4] == _proof(rest)
    return False


def _plot_tmp(target):
    return target.with_name(f".{target.name}.{os.getpid()}.tmp")


def check_plot(path, source="command line", field="--plot"):
    """Refuse a plot target the write rule forbids, before the work.

    Parameters
    ----------
    path : str or os.PathLike
        The PNG file to write.
    source, field : str
        Names for the message.

    Returns
    -------
    pathlib.Path
        ``path`` made absolute.

    Raises
    ------
    slosh.errors.InputError
        If ``path`` is empty, a folder or a link, an existing file that is not
        an unchanged slosh plot (:func:`is_own_png`), not in an existing folder,
        or too long a name.
    """
    text = str(path)
    target, ancestor = _place(text, source, field, len("..tmp") + _PID_DIGITS)
    if ancestor != target.parent:
        raise InputError(source, field, text, "must be in an existing folder")
    if target.is_dir() or target.is_symlink() or (target.exists() and not target.is_file()):
        raise InputError(source, field, text, "must be a PNG file, not a folder or a link")
    if target.exists() and not is_own_png(target):
        raise InputError(source, field, text, "is an existing file slosh did not write (not an unchanged slosh "
                                              "plot): choose another name")
    return target


def write_plot(path, draw, source="command line", field="--plot"):
    """Write a PNG drawn by ``draw`` to ``path``, marked (:func:`mark_png`), through one rename.

    Parameters
    ----------
    path : str or os.PathLike
        Checked by :func:`check_plot` first.
    draw : callable
        ``draw(buffer)`` writes a PNG into a binary file object.
    source, field : str
        Names for the messages.

    Returns
    -------
    None

    Raises
    ------
    slosh.errors.InputError
        If the rule forbids writing ``path``.
    OSError
        If writing fails: ``filename`` names ``path``; no temporary file is left.
    """
    target = check_plot(path, source, field)
    tmp = _plot_tmp(target)
    try:
        buffer = io.BytesIO()
        draw(buffer)
        data = mark_png(buffer.getvalue())
        with open(tmp, "xb") as handle:
            handle.write(data)
        check_plot(path, source, field)  # again: the user may have put a file there meanwhile
        os.replace(tmp, target)
    except OSError as error:
        if error.filename is None or Path(error.filename) == tmp:
            error.filename = str(path)
        raise
    finally:
        if tmp.exists():
            tmp.unlink()


# --- strict JSON -----------------------------------------------------------------------------------------------------

def _nulls(value):
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {key: _nulls(v) for key, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_nulls(v) for v in value]
    if hasattr(value, "item") and getattr(value, "shape", None) == ():  # a NumPy scalar
        return _nulls(value.item())
    return value


def json_text(data, indent=2):
    """``data`` as strict JSON (RFC 8259): NaN and infinities written as ``null``.

    Parameters
    ----------
    data : object
        Dicts, lists, tuples, strings, numbers (NumPy scalars included), bools, None.
    indent : int

    Returns
    -------
    str
        With a final newline.
    """
    return json.dumps(_nulls(data), indent=indent, allow_nan=False) + "\n"
