"""``vehicle show``: output, plot and the one-line error with status 2."""

import subprocess
import sys

import pytest

from slosh.cli import main
from slosh.vehicle.definition import VEHICLE_DIR


def test_show_prints_the_schedule_and_plots(tmp_path, capsys):
    png = tmp_path / "textbook.png"
    assert main(["vehicle", "show", "textbook", "--plot", str(png)]) == 0
    out = capsys.readouterr().out
    assert "vehicle textbook (lumped)" in out and "f_1 Hz" in out
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_invalid_file_exits_2_with_one_line_and_no_output(tmp_path, capsys):
    bad = tmp_path / "x.toml"
    text = (VEHICLE_DIR / "default.toml").read_text()
    bad.write_text(text.replace("radius = 1.5\nbottom = 4.0", "radius = -1.5\nbottom = 4.0", 1))
    assert main(["vehicle", "show", str(bad)]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err == f"{bad}: tanks[1].radius = -1.5: must be > 0\n"


def test_error_in_a_fresh_interpreter_has_no_traceback(tmp_path):
    bad = tmp_path / "x.toml"
    bad.write_text('form = "lumped"\n')
    code = "import sys; from slosh.cli import main; sys.exit(main(sys.argv[1:]))"
    run = subprocess.run([sys.executable, "-c", code, "vehicle", "show", str(bad)], capture_output=True, text=True)
    assert run.returncode == 2 and run.stdout == ""
    assert run.stderr.count("\n") == 1 and "Traceback" not in run.stderr


@pytest.mark.parametrize("argv", [[], ["vehicle"], ["vehicle", "show"]])
def test_usage_errors_exit_2(argv):
    with pytest.raises(SystemExit) as error:
        main(argv)
    assert error.value.code == 2


def test_mode_count_without_a_generated_plant_is_a_one_line_error(tmp_path, capsys):
    many = tmp_path / "many.toml"
    text = (VEHICLE_DIR / "default.toml").read_text()
    many.write_text(text.replace('name = "LOX"', 'name = "LOX"\nmodes = 49', 1))
    assert main(["vehicle", "show", str(many)]) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err.startswith(f"{many}: modes = 50: ")
    assert captured.err.count("\n") == 1


# --- what the command line tells apart: bad input (2), a refused write (1), a bug (1, logged), Ctrl-C (130) ---------

def _run(argv):
    import contextlib
    import io

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        status = main(argv)
    return status, out.getvalue(), err.getvalue()


def test_an_internal_error_is_one_line_pointing_to_its_traceback(tmp_path, monkeypatch):
    import tempfile

    import slosh.vehicle.schedule as schedule

    def broken(self, t):
        raise ValueError("operands could not be broadcast together with shapes (1,300) (1,400)")

    monkeypatch.setattr(schedule.Schedule, "params", broken)
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    monkeypatch.chdir(tmp_path)
    status, out, err = _run(["vehicle", "show", "textbook"])
    (log,) = tmp_path.glob("slosh-internal-error-*.log")
    assert (status, out) == (1, "") and err.count("\n") == 1
    assert err == ("python -m slosh vehicle: internal error, a bug in slosh, not in your input (ValueError: operands "
                   f"could not be broadcast together with shapes (1,300) (1,400)); traceback in {log}\n")
    text = log.read_text()
    assert "Traceback (most recent call last)" in text and "in broken" in text and "vehicle show textbook" in text


def test_a_refusal_raised_after_the_flights_is_still_input_and_writes_nothing(tmp_path, monkeypatch):
    import slosh.sim.simulation as simulation
    from slosh.errors import InputError

    def analysis_refuses(sim):
        raise InputError("summary", "notch.fixed", 1000.0, "above the Nyquist frequency")

    monkeypatch.setattr(simulation, "simulate", lambda scenario, backend, progress: object())
    monkeypatch.setattr(simulation, "summary", analysis_refuses)
    monkeypatch.chdir(tmp_path)
    assert _run(["sim", "--scenario", "default", "--out", "r"]) == (
        2, "", "summary: notch.fixed = 1000.0: above the Nyquist frequency\n")
    assert list(tmp_path.iterdir()) == []


def test_a_full_disk_names_the_folder_and_leaves_nothing(tmp_path, monkeypatch):
    import errno
    import os

    import slosh.sim.simulation as simulation
    from slosh.output import write_folder

    def write(sim, out):
        def fill(folder):
            (folder / "summary.json").write_text("{")
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))  # a write() names no file
        return write_folder(out, fill)

    monkeypatch.setattr(simulation, "simulate", lambda scenario, backend, progress: object())
    monkeypatch.setattr(simulation, "write", write)
    monkeypatch.chdir(tmp_path)
    assert _run(["sim", "--scenario", "default", "--out", "r"]) == (
        1, "", "python -m slosh sim: r: No space left on device\n")
    assert list(tmp_path.iterdir()) == []


def test_a_campaign_file_that_cannot_be_written_names_it_and_leaves_no_temporary(tmp_path):
    import errno
    import os

    import pytest

    from slosh.campaign.folder import MARKER, write_file
    from slosh.output import foreign, start

    start(tmp_path / "mc", MARKER)

    def full(tmp):
        tmp.write_bytes(b"")  # matplotlib opens the file, then the disk is full
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    with pytest.raises(OSError) as error:
        write_file(tmp_path / "mc", "histograms.png", full)
    assert error.value.filename == str(tmp_path / "mc" / "histograms.png")
    assert [p.name for p in (tmp_path / "mc").iterdir()] == [MARKER.name] and foreign(tmp_path / "mc", MARKER) is None


def test_usage_errors_are_one_line(capsys):
    import pytest

    with pytest.raises(SystemExit) as error:
        main(["linearize", "--t", "soon"])
    assert error.value.code == 2
    assert capsys.readouterr().err == ("command line: argument --t: invalid float value: 'soon' "
                                       "(see slosh linearize --help)\n")
