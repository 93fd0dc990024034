"""A campaign folder on disk: its marker, its record, its chunk files and what proves them.

A campaign writes into a folder it made and marked (:data:`MARKER`,
:mod:`slosh.output`). The folder holds the campaign record
``campaign.json`` (:data:`RECORD`: the scenario, the campaign digest, the seed
and the chunk size) and one Parquet file per finished chunk,
``chunk-<c>-<tag>.parquet``, whose metadata carries the campaign digest and
whose name carries its first 16 hex digits. Every file is written by the write
rule (:func:`write_file`): a temporary file the manifest lists as pending, its
digest, one rename; so a kill at any point leaves a folder whose every file is
either proven by the manifest or a listed temporary that :func:`clean_temporaries`
removes. ``--resume`` counts only the chunks both the manifest and the digest prove
(:func:`survey`); any other chunk file is named and never touched.
"""

import json
import os
import re
from pathlib import Path

from slosh.errors import InputError
from slosh.output import PENDING, Marker, alive, check_folder, digest, is_marked, json_text, manifest, record, start

__all__ = ["MARKER", "RECORD", "begin", "clean_temporaries", "read_rows", "survey", "write_chunk", "write_file"]

#: The campaign record's file name.
RECORD = "campaign.json"

#: A campaign folder is slosh's own when this marker lists every file in it with its digest (:mod:`slosh.output`).
MARKER = Marker(".slosh-campaign", "slosh campaign folder: written by python -m slosh montecarlo, continued by "
                                   "--resume\n")

_CHUNK = re.compile(r"chunk-(\d{5,})-([0-9a-f]{16})\.parquet")
_TEMPORARY = re.compile(r"\..+\.(\d+)\.tmp(?:\.\w+)?")
_DIGEST_KEY = b"slosh.campaign_digest"


def _tag(key):
    """The part of a campaign digest a chunk's file name carries."""
    return key[:16]


def _chunk_name(chunk, key):
    """The file name of chunk ``chunk`` of the campaign of digest ``key``."""
    return f"chunk-{chunk:05d}-{_tag(key)}.parquet"


def _chunk_like(rel):
    """Whether a folder entry looks like a chunk file of some campaign: ignored on resume unless it is this one's."""
    return "/" not in rel and rel.startswith("chunk-")


def _proven(path, listed):
    try:
        return path.is_file() and not path.is_symlink() and digest(path) in listed.get(path.name, ())
    except OSError:
        return False


def _chunks(path, listed, key):
    """The chunk files of a campaign folder, sorted into three kinds.

    Returns
    -------
    ours : dict of int to pathlib.Path
        This campaign's chunk files that the manifest proves were written here.
    blocked : dict of int to str
        Files at this campaign's chunk names that it did not write (it cannot fly those chunks).
    ignored : list of str
        Every other ``chunk-*`` entry: another campaign's chunk, a copy, an old name.
    """
    ours, blocked, ignored = {}, {}, []
    for entry in sorted(path.iterdir()):
        if not _chunk_like(entry.name):
            continue
        match = _CHUNK.fullmatch(entry.name)
        if not match or match[2] != _tag(key):
            ignored.append(entry.name)
        elif _proven(entry, listed):
            ours[int(match[1])] = entry
        else:
            blocked[int(match[1])] = entry.name
    return ours, blocked, ignored


def _record_of(path, listed):
    """The campaign record of a proven folder, or None if it has none yet (killed before writing it)."""
    meta_path = path / RECORD
    if not meta_path.exists():
        return None
    try:
        old = json.loads(meta_path.read_text(encoding="utf-8"))
        if not isinstance(old, dict) or not isinstance(old.get("digest"), str):
            raise ValueError("not an object with a digest")
    except (ValueError, OSError) as error:
        raise InputError(str(meta_path), "file", RECORD, f"is not a campaign record ({type(error).__name__}): "
                                                        "choose another --out") from None
    return old


def read_rows(out):
    """The rows of a campaign folder, as ``{column: numpy array}`` sorted by run (empty dict if none).

    Only the chunk files of the campaign that ``campaign.json`` names, and that
    the folder's manifest proves it wrote, are read.

    Parameters
    ----------
    out : str or os.PathLike
        Campaign folder.

    Returns
    -------
    dict of str to numpy.ndarray
        One array per column, each of shape ``(runs,)``.

    Raises
    ------
    slosh.errors.InputError
        If a chunk file cannot be read, naming the file to delete.
    """
    import numpy as np
    import pyarrow as pa

    path = Path(out)
    listed = manifest(path, MARKER)
    meta = None if listed is None else _record_of(path, listed)
    if meta is None:
        return {}
    ours = _chunks(path, listed, meta["digest"])[0]
    if not ours:
        return {}
    table = pa.concat_tables([_read_chunk(p) for p in ours.values()], promote_options="default")
    order = np.argsort(table.column("run").to_numpy(), kind="stable")
    return {name: np.asarray(table.column(name).to_numpy(zero_copy_only=False))[order] for name in table.column_names}


def _read_chunk(path):
    import pyarrow.parquet as pq

    try:
        return pq.read_table(path)
    except Exception as error:  # pyarrow raises several types for a damaged file
        raise InputError(str(path), "file", path.name, f"is not a readable chunk ({type(error).__name__}): "
                                                       "delete it and --resume flies its runs again") from None


def _check_chunks(ours, campaign, seed, key):
    """Validate this campaign's chunk files; returns the finished runs.

    Each file must carry the campaign digest and hold exactly the columns this
    campaign writes, the seed, its own chunk number and runs inside its chunk's
    range, each once; so no run can be counted twice.
    """
    from slosh.campaign.batch import campaign_metrics

    columns = {"run", "seed", "chunk", "failed", "passed", "error", *campaign_metrics(campaign),
               *(d.name for d in campaign.dispersions)}
    size, done = campaign.chunk, set()
    for chunk, path in ours.items():
        table = _read_chunk(path)
        delete = f"delete {path} and --resume flies its runs again"
        carried = (table.schema.metadata or {}).get(_DIGEST_KEY, b"").decode(errors="replace")
        if carried != key:
            raise InputError(str(path), "campaign digest", carried[:16] or None, f"must be {key[:16]}...: {delete}")
        if set(table.column_names) != columns:
            odd = sorted(set(table.column_names) ^ columns)
            raise InputError(str(path), "columns", odd[:3], f"not this campaign's schema: {delete}")
        runs = [int(i) for i in table.column("run").to_pylist()]
        for name, want in (("chunk", chunk), ("seed", seed)):
            values = set(table.column(name).to_pylist())
            if values != {want}:
                raise InputError(str(path), name, sorted(values - {want})[:3] or None,
                                 f"must be {want} in every row: {delete}")
        bad = [i for i in runs if not chunk * size <= i < (chunk + 1) * size]
        if bad:
            raise InputError(str(path), "run", bad[0], f"must lie in chunk {chunk}'s runs {chunk * size} .. "
                                                       f"{(chunk + 1) * size - 1}: {delete}")
        if len(set(runs)) != len(runs):
            twice = next(i for i in runs if runs.count(i) > 1)
            raise InputError(str(path), "run", twice, f"appears twice: {delete}")
        done.update(runs)
    return done


def write_file(out, name, write):
    """Write ``out/name`` by the write rule: a temporary file the manifest lists first, its digest, one rename.

    A kill at any point leaves either the old state, a temporary file the
    manifest lists as pending (:func:`clean_temporaries`), or the file and its digest.

    Parameters
    ----------
    out : str or os.PathLike
        A campaign folder (marked with :data:`MARKER`).
    name : str
        File name inside it.
    write : callable
        ``write(tmp)`` writes the bytes to the temporary path ``tmp`` (pathlib.Path).

    Raises
    ------
    OSError
        Naming ``out/name`` (a full disk reports no file); no temporary file is left.
    """
    path = Path(out) / name
    tmp = _temporary(path)
    try:
        record(out, MARKER, tmp.name, PENDING)
        write(tmp)
        record(out, MARKER, name, digest(tmp))
        os.replace(tmp, path)
    except OSError as error:
        if error.filename is None or str(error.filename) == str(tmp):
            error.filename = str(path)
        raise
    finally:
        if tmp.exists():
            tmp.unlink()


def write_chunk(out, chunk, rows, key):
    """Write one chunk's rows as ``chunk-<chunk>-<tag>.parquet``, carrying the campaign digest, by :func:`write_file`.

    Parameters
    ----------
    out : str or os.PathLike
        The campaign folder.
    chunk : int
        Chunk number.
    rows : list of dict
        One row per run, every row with the same keys (the columns); ``error`` is text.
    key : str
        The campaign digest (:func:`slosh.campaign.montecarlo.campaign_digest`).
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    columns = {name: [row[name] for row in rows] for name in rows[0]}
    table = pa.table({name: pa.array(values, type=pa.string() if name == "error" else None)
                      for name, values in columns.items()})
    table = table.replace_schema_metadata({_DIGEST_KEY: key.encode()})
    write_file(out, _chunk_name(chunk, key), lambda tmp: pq.write_table(table, tmp))


def _temporary(path):
    """The temporary name of ``path`` while it is written: ``.<name>.<pid>.tmp<suffix>``."""
    return path.with_name(f".{path.stem}.{os.getpid()}.tmp{path.suffix}")


def clean_temporaries(out, listed):
    """Remove the temporary files that killed processes left: listed as pending in the manifest, process gone.

    Parameters
    ----------
    out : str or os.PathLike
        The campaign folder.
    listed : dict of str to set of str
        Its manifest (:func:`slosh.output.manifest`). A temporary file it does
        not list as pending, or whose writer is alive, is kept.
    """
    for path in Path(out).glob(".*.tmp*"):
        match = _TEMPORARY.fullmatch(path.name)
        if match and PENDING in listed.get(path.name, ()) and path.is_file() and not alive(int(match[1])):
            path.unlink()


def survey(out, campaign, seed, key, resume):
    """Check the folder by the write rule and read what this campaign already did there.

    Writes nothing, except that a resumed campaign removes the temporary files
    of its killed writers (:func:`clean_temporaries`).

    Parameters
    ----------
    out : str or os.PathLike
        The results folder (it may not exist yet).
    campaign : slosh.campaign.dispersion.Campaign
    seed : int
        Campaign seed.
    key : str
        The campaign digest (:func:`slosh.campaign.montecarlo.campaign_digest`).
    resume : bool
        Whether a campaign already in ``out`` is to be continued.

    Returns
    -------
    path : pathlib.Path
    new : bool
        Whether the campaign record is still to be written.
    done : set of int
        Finished runs.
    blocked : dict of int to str
        Chunks this campaign cannot write (a file it did not write holds the name).
    ignored : list of str
        Chunk files of other campaigns (or copies): never counted.

    Raises
    ------
    slosh.errors.InputError
        If ``out`` may not be written (:func:`slosh.output.check_folder`, chunk
        files of any campaign aside), holds a campaign and ``resume`` is false,
        holds another campaign, or a chunk file of this one fails its checks.
    """
    given = str(out)
    path = check_folder(out, MARKER, ignore=_chunk_like)
    listed = manifest(path, MARKER)
    old = None if listed is None else _record_of(path, listed)
    if old is None:
        ignored = [] if listed is None else _chunks(path, listed, key)[2]
        return path, True, set(), {}, ignored
    if not resume:
        raise InputError("command line", "--out", given,
                         "holds a campaign: pass --resume to continue it, or choose another --out")
    meta = _meta(campaign, seed, key)
    for name in ("digest", "seed", "chunk"):
        if old.get(name) != meta[name]:
            raise InputError(str(path / RECORD), name, old.get(name),
                             f"is {meta[name]!r} now: not the same campaign (its file, its vehicle file, the seed or "
                             "the slosh code differ); choose another --out")
    clean_temporaries(path, listed)
    ours, blocked, ignored = _chunks(path, listed, key)
    return path, False, _check_chunks(ours, campaign, seed, key), blocked, ignored


def _meta(campaign, seed, key):
    return {"scenario": campaign.label, "digest": key, "seed": seed, "chunk": campaign.chunk, "case": campaign.case}


def begin(path, campaign, seed, key):
    """Make the campaign folder: its marker (unless a run killed before its record made it), then its record.

    Parameters
    ----------
    path : pathlib.Path
        The folder, as :func:`survey` returns it.
    campaign : slosh.campaign.dispersion.Campaign
    seed : int
        Campaign seed.
    key : str
        The campaign digest (:func:`slosh.campaign.montecarlo.campaign_digest`).
    """
    try:
        if not is_marked(path, MARKER):
            start(path, MARKER)
    except OSError as error:
        if error.filename is None:
            error.filename = str(path)
        raise
    write_file(path, RECORD, lambda tmp: tmp.write_text(json_text(_meta(campaign, seed, key)), encoding="utf-8"))
