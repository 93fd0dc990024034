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
