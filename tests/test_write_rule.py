"""The write rule of ``docs/reliability.md``, one test (or more) per clause.

A folder is slosh's own only when its marker lists every entry with its SHA-256;
a folder holding anything else is refused, naming the first foreign entry, and
never replaced. A plot is replaced only when its bytes prove it is an unchanged
slosh plot. The digests here are computed with :mod:`hashlib` on the files
themselves, not read back from the code under test.
"""

import contextlib
import hashlib
import io
import os
import signal
import struct
import subprocess
import sys
import zlib
from pathlib import Path

import pytest

from slosh.cli import main
from slosh.errors import InputError
from slosh.output import (
    PENDING,
    RESULTS,
    Marker,
    check_folder,
    check_plot,
    foreign,
    is_own_png,
    manifest,
    mark_png,
    record,
    start,
    write_folder,
    write_plot,
)


def _fill(**files):
    def fill(d):
        for name, text in files.items():
            (d / name).parent.mkdir(parents=True, exist_ok=True)
            (d / name).write_text(text)
        return sorted(files)
    return fill


def _sha(path):
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _snapshot(folder):
    return {str(p.relative_to(folder)): (p.read_bytes() if p.is_file() else None) for p in sorted(folder.rglob("*"))}


def _refused(out, match):
    before = _snapshot(out.parent)
    with pytest.raises(InputError, match=match) as error:
        write_folder(out, _fill(**{"a.txt": "new"}))
    assert "\n" not in str(error.value)
    assert _snapshot(out.parent) == before, "a refusal changed files"


# --- proof: the marker lists every file with its digest -----------------------------------------------------------

def test_the_marker_lists_every_file_slosh_wrote_with_its_digest(tmp_path):
    out = tmp_path / "out"
    assert write_folder(out, _fill(**{"a.txt": "one", "sub/b.csv": "1,2"})) == ["a.txt", "sub/b.csv"]
    lines = (out / RESULTS.name).read_text().splitlines()
    assert lines[0] + "\n" == RESULTS.text
    assert sorted(lines[1:]) == sorted([f"{_sha(out / 'a.txt')}  a.txt", f"{_sha(out / 'sub' / 'b.csv')}  sub/b.csv"])
    assert foreign(out, RESULTS) is None


def test_an_own_folder_is_replaced_whole(tmp_path):
    out = tmp_path / "out"
    write_folder(out, _fill(**{"a.txt": "one", "old.txt": "first run only"}))
    write_folder(out, _fill(**{"a.txt": "two"}))
    assert sorted(p.name for p in out.iterdir()) == [RESULTS.name, "a.txt"] and (out / "a.txt").read_text() == "two"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]  # no temporary folder left


def test_a_file_the_user_added_is_named_and_nothing_is_replaced(tmp_path):
    out = tmp_path / "out"
    write_folder(out, _fill(**{"a.txt": "one"}))
    (out / "my notes.txt").write_text("mine")
    _refused(out, r"--out = .*: holds my notes.txt, which slosh did not write")


def test_a_file_slosh_wrote_and_the_user_edited_is_foreign(tmp_path):
    out = tmp_path / "out"
    write_folder(out, _fill(**{"a.txt": "one", "b.txt": "two"}))
    (out / "b.txt").write_text("edited by hand")
    _refused(out, "holds b.txt, which slosh did not write")


def test_a_folder_holding_only_the_names_slosh_writes_is_not_slosh_s(tmp_path):
    out = tmp_path / "default"
    out.mkdir()
    (out / "summary.json").write_text("{}")
    (out / "timeseries.csv").write_text("my data")
    _refused(out, r"non-empty folder slosh did not make \(no .slosh-output; it holds summary.json\)")


def test_a_marker_with_another_first_line_is_no_marker(tmp_path):
    out = tmp_path / "out"
    write_folder(out, _fill(**{"a.txt": "one"}))
    marker = out / RESULTS.name
    marker.write_text("my own file\n" + marker.read_text().split("\n", 1)[1])
    _refused(out, "no .slosh-output; it holds .slosh-output")


@pytest.mark.parametrize("entry", ["link", "empty folder", "folder with a file"])
def test_links_and_folders_slosh_did_not_write_are_foreign(tmp_path, entry):
    out = tmp_path / "out"
    write_folder(out, _fill(**{"a.txt": "one"}))
    if entry == "link":
        (out / "z").symlink_to(out / "a.txt")
    else:
        (out / "z").mkdir()
        if entry == "folder with a file":
            (out / "z" / "x").write_text("x")
    _refused(out, "holds z(/x)?, which slosh did not write")


def test_a_marker_written_by_fill_is_replaced_by_the_manifest(tmp_path):
    gen = Marker(".gen", "generator\n")
    out = tmp_path / "gen"
    write_folder(out, _fill(**{"manifest.json": "{}"}), gen)
    assert manifest(out, gen) == {"manifest.json": {_sha(out / "manifest.json")}}
    with pytest.raises(InputError, match="no .slosh-output"):
        check_folder(out)  # another tool's marker is not this one's


# --- one rename; failure and kills ------------------------------------------------------------------------------------

def test_a_failed_write_leaves_the_old_folder_and_no_temporary(tmp_path):
    out = tmp_path / "out"
    write_folder(out, _fill(**{"a.txt": "one"}))
    before = _snapshot(tmp_path)

    def broken(d):
        (d / "a.txt").write_text("half")
        raise RuntimeError("disk full")

    with pytest.raises(RuntimeError):
        write_folder(out, broken)
    assert _snapshot(tmp_path) == before


def test_an_os_error_names_the_folder(tmp_path):
    import errno

    def full(d):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    with pytest.raises(OSError) as error:
        write_folder(tmp_path / "out", full)
    assert error.value.filename == str(tmp_path / "out") and list(tmp_path.iterdir()) == []


def test_a_folder_filled_meanwhile_is_not_replaced(tmp_path):
    out = tmp_path / "out"

    def intruder(d):
        out.mkdir()
        (out / "mine.txt").write_text("user")

    with pytest.raises(InputError, match="non-empty folder"):
        write_folder(out, intruder)
    assert [p.name for p in tmp_path.iterdir()] == ["out"] and (out / "mine.txt").read_text() == "user"


def _dead_pid():
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait()
    return child.pid


def test_leftovers_of_dead_writes_are_cleaned_and_nothing_else(tmp_path):
    dead, alive = _dead_pid(), os.getppid()
    stale = tmp_path / f".out.slosh-tmp-{dead}"
    stale.mkdir()
    (stale / RESULTS.name).write_text(RESULTS.text)
    (stale / "half.csv").write_text("1,2")
    busy = tmp_path / f".out.slosh-tmp-{alive}"  # a live process's write: not ours to touch
    busy.mkdir()
    (busy / RESULTS.name).write_text(RESULTS.text)
    foreign_ = tmp_path / f".out.slosh-old-{dead}"  # the right name, but no marker: the user's
    foreign_.mkdir()
    (foreign_ / "thesis.tex").write_text("x")
    other = tmp_path / f".other.slosh-tmp-{dead}"  # another folder's leftover: its own next write cleans it
    other.mkdir()
    write_folder(tmp_path / "out", _fill(**{"a.txt": "new"}))
    assert not stale.exists()
    assert busy.is_dir() and (foreign_ / "thesis.tex").read_text() == "x" and other.is_dir()


def test_a_killed_write_is_cleaned_by_the_next(tmp_path):
    code = ("import sys, time; from slosh.output import write_folder; "
            "write_folder(sys.argv[1], lambda d: (open(d / 'a.txt', 'w').write('x'), print('in', flush=True), "
            "time.sleep(60)))")
    proc = subprocess.Popen([sys.executable, "-c", code, str(tmp_path / "out")], stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline() == "in\n"
        assert [p.name for p in tmp_path.iterdir()] == [f".out.slosh-tmp-{proc.pid}"]
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    write_folder(tmp_path / "out", _fill(**{"a.txt": "again"}))
    assert [p.name for p in tmp_path.iterdir()] == ["out"]


# --- a folder file by file (a campaign) -------------------------------------------------------------------------------

def test_file_by_file_every_state_a_kill_can_leave_is_proven(tmp_path):
    from slosh.campaign.folder import MARKER, write_file

    out = tmp_path / "mc"
    start(out, MARKER)
    states = []

    def write(tmp):
        tmp.write_text("rows")
        states.append(foreign(out, MARKER))  # killed here: the temporary file is listed as pending
    write_file(out, "chunk.parquet", write)
    assert states == [None] and foreign(out, MARKER) is None
    listed = manifest(out, MARKER)
    assert listed["chunk.parquet"] == {_sha(out / "chunk.parquet")} and PENDING in listed[f".chunk.{os.getpid()}.tmp.parquet"]
    (out / MARKER.name).write_bytes((out / MARKER.name).read_bytes() + b"0123abc  half a li")  # a torn last line
    assert foreign(out, MARKER) is None
    (out / "late.txt").write_text("unlisted")
    assert foreign(out, MARKER) == "late.txt"


def test_a_campaign_killed_before_its_record_is_begun_again(tmp_path):
    from slosh.campaign.dispersion import load_campaign
    from slosh.campaign.folder import MARKER, begin, survey
    from slosh.campaign.montecarlo import campaign_digest

    campaign = load_campaign("montecarlo_small")
    key = campaign_digest(campaign, campaign.seed)
    start(tmp_path / "mc", MARKER)  # killed here, before campaign.json
    path, new, done, blocked, ignored = survey(tmp_path / "mc", campaign, campaign.seed, key, resume=False)
    assert (new, done, blocked, ignored) == (True, set(), {}, [])
    begin(path, campaign, campaign.seed, key)
    assert foreign(path, MARKER) is None and (path / "campaign.json").is_file()


def test_only_listed_temporaries_of_dead_processes_are_removed(tmp_path):
    from slosh.campaign.folder import MARKER, clean_temporaries

    dead = _dead_pid()
    start(tmp_path / "mc", MARKER)
    names = [f".chunk-00003.{dead}.tmp.parquet", f".summary.{dead}.tmp.md", f".chunk-00004.{os.getpid()}.tmp.parquet",
             f".notes.{dead}.tmp.txt", ".notes.txt"]
    for name in names[:3]:
        record(tmp_path / "mc", MARKER, name, PENDING)
    for name in names:
        (tmp_path / "mc" / name).write_text("x")
    clean_temporaries(tmp_path / "mc", manifest(tmp_path / "mc", MARKER))
    assert sorted(p.name for p in (tmp_path / "mc").iterdir()) == sorted([MARKER.name, *names[2:]])


# --- plots ------------------------------------------------------------------------------------------------------------

def _png(extra=b""):
    """A valid 1x1 PNG, written here by hand (signature, IHDR, IDAT, IEND)."""
    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", 1, 1, 8, 0, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(b"\x00\x7f" + extra)) + chunk(b"IEND", b""))


def test_a_marked_plot_proves_itself_and_an_edited_one_does_not(tmp_path):
    plain, marked = _png(), mark_png(_png())
    (tmp_path / "a.png").write_bytes(marked)
    assert is_own_png(tmp_path / "a.png")
    k = marked.index(b"slosh-plot")
    proof = marked[k + len(b"slosh-plot\0"):marked.index(b"IEND") - 8]
    assert proof == b"sha256 " + hashlib.sha256(plain).hexdigest().encode()
    edited = bytearray(marked)
    edited[len(b"\x89PNG\r\n\x1a\n") + 16] ^= 1  # one bit of the image header
    (tmp_path / "b.png").write_bytes(bytes(edited))
    (tmp_path / "c.png").write_bytes(plain)  # a PNG from elsewhere
    (tmp_path / "d.png").write_bytes(marked + b"x")
    assert not any(is_own_png(tmp_path / n) for n in ("b.png", "c.png", "d.png", "missing.png"))


@pytest.mark.parametrize("kind", ["photo", "edited plot", "text", "folder", "link", "in a missing folder"])
def test_a_plot_never_replaces_a_file_slosh_did_not_write(tmp_path, kind):
    target = tmp_path / "t.png"
    if kind == "photo":
        target.write_bytes(_png(b"holiday"))
    elif kind == "edited plot":
        target.write_bytes(mark_png(_png()).replace(b"IEND", b"IEND") + b"\0")
    elif kind == "text":
        target.write_text("thesis")
    elif kind == "folder":
        target.mkdir()
    elif kind == "link":
        target.symlink_to(tmp_path / "elsewhere.png")
    else:
        target = tmp_path / "no" / "t.png"
    before = _snapshot(tmp_path)
    with pytest.raises(InputError, match=r"^command line: --plot = .*: (is an existing file slosh did not write|must "
                                         r"be a PNG file, not a folder or a link|must be in an existing folder)"):
        write_plot(target, lambda f: f.write(_png()))
    assert _snapshot(tmp_path) == before


def test_a_slosh_plot_is_replaced_and_no_temporary_is_left(tmp_path):
    target = tmp_path / "t.png"
    write_plot(target, lambda f: f.write(_png(b"one")))
    first = target.read_bytes()
    write_plot(target, lambda f: f.write(_png(b"two")))
    assert target.read_bytes() != first and is_own_png(target)
    assert [p.name for p in tmp_path.iterdir()] == ["t.png"]


def test_a_plot_that_cannot_be_written_names_the_file(tmp_path, monkeypatch):
    import errno

    def full(f):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    with pytest.raises(OSError) as error:
        write_plot(tmp_path / "t.png", full)
    assert error.value.filename == str(tmp_path / "t.png") and list(tmp_path.iterdir()) == []


def test_the_cli_plot_refuses_a_photo_and_writes_a_proven_plot(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "photo.png").write_bytes(_png(b"holiday"))
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        assert main(["vehicle", "show", "textbook", "--plot", "photo.png"]) == 2
        assert main(["vehicle", "show", "textbook", "--plot", "mine.png"]) == 0
    assert err.getvalue() == ("command line: --plot = 'photo.png': is an existing file slosh did not write (not an "
                              "unchanged slosh plot): choose another name\n")
    assert (tmp_path / "photo.png").read_bytes() == _png(b"holiday") and is_own_png(tmp_path / "mine.png")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mine.png", "photo.png"]


# --- names --------------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("name, rule", [("", "must be a path"), ("x" * 300, "too long for the file system"),
                                        ("x" * 250, "too long for the file system"),
                                        ("a/" + "y" * 256 + "/b", "too long for the file system")])
def test_names_the_file_system_cannot_hold_are_refused_before_any_work(tmp_path, name, rule):
    out = tmp_path / name if name else name
    with pytest.raises(InputError, match=rule):
        check_folder(out)
    with pytest.raises(InputError, match=rule):
        check_plot(str(tmp_path / (name or "")) + ".png" if name else "")
    assert list(tmp_path.iterdir()) == []


def test_a_long_name_within_the_limit_is_written(tmp_path):
    out = tmp_path / ("x" * 200)
    write_folder(out, _fill(**{"a.txt": "one"}))
    assert (out / "a.txt").read_text() == "one"


def test_the_generated_folder_is_the_generator_s_own():
    from slosh.derive.generate import MARKER

    generated = Path(__file__).resolve().parent.parent / "generated"
    assert foreign(generated, MARKER) is None
    assert set(manifest(generated, MARKER)) == {p.name for p in generated.iterdir() if p.name != MARKER.name}
