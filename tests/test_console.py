"""The ``slosh`` console command: version, entry point, progress bars on a terminal only, frequency labels."""

import fcntl
import json
import os
import pty
import re
import struct
import subprocess
import sys
import termios
import tomllib
from importlib.metadata import entry_points, version
from pathlib import Path

import numpy as np
import pytest

from slosh.cli import main
from slosh.sim.loop import CASES
from slosh.sim.scenario import SCENARIO_DIR
from slosh.vehicle.definition import VEHICLE_DIR

ROOT = Path(__file__).resolve().parent.parent
SLOSH = Path(sys.executable).with_name("slosh")  # the console script installed beside this interpreter


def test_version_is_the_project_version(capsys):
    with open(ROOT / "pyproject.toml", "rb") as handle:
        project = tomllib.load(handle)["project"]
    assert project["scripts"]["slosh"] == "slosh.cli:main"
    (script,) = entry_points(group="console_scripts", name="slosh")
    assert script.value == "slosh.cli:main" and script.load() is main
    with pytest.raises(SystemExit) as done:
        main(["--version"])
    assert done.value.code == 0
    assert capsys.readouterr().out == f"slosh {project['version']}\n" == f"slosh {version('slosh')}\n"


def _on_a_terminal(argv, cwd):
    """Run ``argv`` with stderr on a pseudo-terminal of 100 columns; returns (exit status, stdout, stderr)."""
    leader, follower = pty.openpty()
    fcntl.ioctl(follower, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 100, 0, 0))
    proc = subprocess.Popen(argv, cwd=cwd, stdout=subprocess.PIPE, stderr=follower)
    os.close(follower)
    seen = []
    while True:
        try:
            block = os.read(leader, 1 << 16)
        except OSError:  # EIO: the child closed the terminal
            break
        if not block:
            break
        seen.append(block)
    os.close(leader)
    stdout = proc.stdout.read().decode()
    return proc.wait(timeout=120), stdout, b"".join(seen).decode()


@pytest.mark.long
def test_sim_shows_one_bar_per_case_on_a_terminal_and_nothing_in_a_log(tmp_path):
    # into a log file (slosh sim ... > log.txt 2>&1), on a scenario whose vehicle is a relative path beside the
    # scenario file; it runs while the same flight is drawn on a terminal below. The shipped textbook scenario over
    # its first 10 s: every case's bar still runs from 0 % to 100 %
    (tmp_path / "runs").mkdir()
    (tmp_path / "runs" / "my.toml").write_text((VEHICLE_DIR / "textbook.toml").read_text())
    short = (SCENARIO_DIR / "textbook.toml").read_text().replace("t_end = 80.0", "t_end = 10.0")
    assert "t_end = 10.0" in short
    (tmp_path / "runs" / "mine.toml").write_text(short.replace('vehicle = "textbook"', 'vehicle = "my.toml"'))
    (tmp_path / "short.toml").write_text(short)
    with open(tmp_path / "log.txt", "w") as log:
        logged = subprocess.Popen([SLOSH, "sim", "--scenario", "runs/mine.toml", "--out", "log"], cwd=tmp_path,
                                  stdout=log, stderr=subprocess.STDOUT)
    try:
        status, stdout, terminal = _on_a_terminal([SLOSH, "sim", "--scenario", "short.toml", "--out", "tty"], tmp_path)
        logged.wait(timeout=300)
    finally:
        if logged.poll() is None:
            logged.kill()
            logged.wait(timeout=30)
    assert status == 0 and stdout.startswith("wrote tty/")
    assert set(re.findall(r"(\w+):   0%\|", terminal)) == set(re.findall(r"(\w+): 100%\|", terminal)) == set(CASES)
    drawn = re.sub(r"\x1b\[[0-9;]*[A-Za-z]", "", terminal).splitlines()  # without the cursor movements
    assert max(len(line) for line in drawn) <= 100  # each bar drawn to the terminal's width

    lines = (tmp_path / "log.txt").read_text().splitlines()
    assert logged.returncode == 0, lines
    assert len(lines) == 1 and lines[0].startswith("wrote log/") and "\r" not in lines[0]
    assert json.loads((tmp_path / "log" / "summary.json").read_text())["slosh_energy_db"] == \
        json.loads((tmp_path / "tty" / "summary.json").read_text())["slosh_energy_db"]

def test_linearize_names_the_slosh_pole_and_the_tank_frequency(capsys):
    # the textbook vehicle's lumped mode: omega = 2 rad/s alone; coupled to the rigid body the pole moves up
    assert main(["linearize", "--vehicle", "textbook", "--t", "10"]) == 0
    line = capsys.readouterr().out.splitlines()[-1]
    assert line.startswith("slosh mode 1: pole in pitch ")
    assert line.endswith(f"(tank alone, lumped table: {2 / (2 * np.pi):.4f} Hz)")
    pole = float(line.split("pole in pitch ")[1].split(" Hz")[0])
    assert pole > 2 / (2 * np.pi) * 1.02

    assert main(["linearize", "--vehicle", "textbook", "--t", "10", "--json"]) == 0
    (mode,) = json.loads(capsys.readouterr().out)["slosh_modes"]
    assert mode["tank_frequency_hz"] == pytest.approx(2 / (2 * np.pi), rel=1e-12)
    assert mode["frequency_hz"] == pytest.approx(pole, abs=1e-4)


def test_vehicle_show_labels_its_frequencies_as_the_tanks(capsys):
    assert main(["vehicle", "show", str(VEHICLE_DIR / "default.toml")]) == 0
    out = capsys.readouterr().out.splitlines()
    assert any(line.startswith("tank f_i: ") and "SP-106" in line and "slosh linearize" in line for line in out)
    rows = [line.split()[:3] for line in out if "Hz" in line.split("  ")[0]]
    assert [row[:3] for row in rows] == [["tank", "f_1", "Hz"], ["tank", "f_2", "Hz"]]
