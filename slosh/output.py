"""The one way slosh writes a folder of results, and the rule it follows.

The write rule: slosh writes only into folders it created, or that carry its
own marker file from an earlier run. It never deletes, renames or replaces
anything else. So:

- an existing file, a non-empty folder without the marker, a path under a file
  or a place where no folder can be made is refused (:func:`check_folder`,
  :class:`slosh.errors.InputError`) before any work is done;
- a folder is built in a temporary sibling ``.<name>.slosh-tmp-<pid>`` that
  carries the marker from its first moment, then moved into place in one
  rename; the folder it replaces (marked, so slosh's own) is moved aside to
  ``.<name>.slosh-old-<pid>`` and removed only after the new one is in place;
- on failure the temporary folder is removed and the old folder is left as it
  was; the temporary folders of a process that was killed are removed by the
  next write beside them;
- folder names derived from file names go through :func:`safe_name`, so a file
  stem can never name ``.``, ``..`` or another folder.

This module imports nothing of slosh but :mod:`slosh.errors`, so that the code
generator (``slosh.derive``) and the runtime share it without the generator
depending on the runtime.
"""

import os
import re
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path

from slosh.errors import InputError

__all__ = ["Marker", "RESULTS", "safe_name", "is_marked", "check_folder", "write_folder", "alive"]


@dataclass(frozen=True)
class Marker:
    """The file that says a folder is slosh's own.

    Attributes
    ----------
    name : str
        File name inside the folder.
    text : str
        What the file holds: written as the whole file by :func:`write_folder`;
        a folder is marked when its file of that name contains this text.
    earlier, earlier_required : tuple of str
        The files an earlier version of the tool wrote, before it had the
        marker: a folder of regular files all named in ``earlier``, holding
        every one of ``earlier_required``, counts as marked too.
    """

    name: str
    text: str
    earlier: tuple = ()
    earlier_required: tuple = ()


#: The marker of a results folder of ``python -m slosh`` (``sim``).
RESULTS = Marker(".slosh-output", "slosh results folder: written by python -m slosh, replaced whole by its next run\n",
                 earlier=("summary.json", "timeseries.csv", "bode.png", "stability.png",
                          *(f"fig{k}.png" for k in range(4, 10))),
                 earlier_required=("summary.json", "timeseries.csv"))

_SIBLING = re.compile(r"\.(?P<name>.+)\.slosh-(?:tmp|old)-(?P<pid>\d+)")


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


def is_marked(folder, marker):
    """Whether ``folder`` carries ``marker``.

    Parameters
    ----------
    folder : str or os.PathLike
    marker : Marker

    Returns
    -------
    bool
    """
    path = Path(folder) / marker.name
    try:
        if path.is_file() and path.stat().st_size <= 1 << 20:
            return marker.text in path.read_text(encoding="utf-8", errors="replace")
        if not marker.earlier_required:
            return False
        entries = list(Path(folder).iterdir())
        names = {entry.name for entry in entries}
        return (set(marker.earlier_required) <= names <= set(marker.earlier)
                and all(entry.is_file() and not entry.is_symlink() for entry in entries))
    except OSError:
        return False


def check_folder(out, marker=RESULTS, source="command line", field="--out"):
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

    Returns
    -------
    pathlib.Path
        ``out`` made absolute.

    Raises
    ------
    slosh.errors.InputError
        If ``out`` is an existing file, a non-empty folder without the marker,
        lies under a file, or no folder can be made where it would be.
    """
    text = str(out)
    if not text or "\0" in text:
        raise InputError(source, field, text, "must be a path")
    path = Path(os.path.abspath(Path(text).expanduser()))
    if path.parent == path:
        raise InputError(source, field, text, "must not be a file-system root")
    if path.is_symlink() or (path.exists() and not path.is_dir()):
        raise InputError(source, field, text, "is an existing file or link: slosh writes only folders it made")
    if path.is_dir():
        try:
            empty = not any(path.iterdir())
        except OSError as error:
            raise InputError(source, field, text, f"cannot be read ({error.strerror})") from None
        if not empty and not is_marked(path, marker):
            raise InputError(source, field, text, f"is a non-empty folder slosh did not make (no {marker.name}): "
                                                    "move its contents away or choose another folder")
    ancestor = path.parent
    while not ancestor.exists() and not ancestor.is_symlink():
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise InputError(source, field, text, f"lies under {ancestor}, which is not a folder")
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
        Written first (unless ``fill`` writes a file of that name itself, as the
        code generator's manifest is).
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
    """
    path = check_folder(out, marker, source, field)
    _clean_siblings(path, marker)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.slosh-tmp-{os.getpid()}")
    old = path.with_name(f".{path.name}.slosh-old-{os.getpid()}")
    for leftover in (tmp, old):  # this process's own, from an earlier call that failed hard
        if leftover.is_dir() and (is_marked(leftover, marker) or not any(leftover.iterdir())):
            shutil.rmtree(leftover)
    tmp.mkdir()
    moved = False
    try:
        tmp.chmod(0o755)
        (tmp / marker.name).write_text(marker.text, encoding="utf-8")
        result = fill(tmp)
        check_folder(path, marker, source, field)  # again: the user may have put something there meanwhile
        if path.is_dir():
            if any(path.iterdir()):
                path.rename(old)
                moved = True
            else:
                path.rmdir()
        tmp.rename(path)
    except BaseException:
        if moved and not path.exists():
            old.rename(path)
        raise
    finally:
        if tmp.exists():
            shutil.rmtree(tmp)
    if moved:
        shutil.rmtree(old)
    return result
