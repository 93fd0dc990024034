"""The built wheel works outside the checkout: package data, front door, CLI."""

import re
import shlex
import shutil
import subprocess
import sys
import sysconfig
import tomllib
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.long
def test_wheel_installed_outside_the_checkout_runs(tmp_path):
    src = tmp_path / "src"  # a copy, so that the build writes nothing into the checkout
    src.mkdir()
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(ROOT / name, src / name)
    for name in ("slosh", "derive", "generated"):
        shutil.copytree(ROOT / name, src / name, ignore=shutil.ignore_patterns("__pycache__"))
    pip = [sys.executable, "-m", "pip", "--disable-pip-version-check", "-q"]
    built = subprocess.run(pip + ["wheel", "--no-deps", "--no-build-isolation", "-w", str(tmp_path / "dist"), str(src)],
                           check=True, capture_output=True, text=True)
    assert "Warning" not in built.stderr, built.stderr  # setuptools finds every package and data file as declared
    wheel, = (tmp_path / "dist").glob("slosh-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    assert "slosh/data/vehicles/default.toml" in names and "slosh/data/scenarios/default.toml" in names
    assert "slosh/generated/plant_1.py" in names and "slosh/derive/energies.py" in names
    # a new environment that sees this one's dependencies (numpy, casadi, ...) but not its editable install
    # of the checkout: a path in a .pth file is added without running the .pth files (the finder) inside it
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True, capture_output=True)
    python = venv / "bin" / "python"
    site = Path(subprocess.run([python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                               check=True, capture_output=True, text=True).stdout.strip())
    (site / "dependencies.pth").write_text("".join(f"{p}\n" for p in {sysconfig.get_paths()[k]
                                                                     for k in ("purelib", "platlib")}))
    subprocess.run(pip + ["--python", str(python), "install", "--no-deps", str(wheel)], check=True, capture_output=True)
    assert (site / "slosh" / "data" / "scenarios" / "montecarlo_small.toml").is_file()
    away = tmp_path / "elsewhere"
    away.mkdir()
    where = subprocess.run([python, "-c", "import slosh.vehicle.definition as d; print(d.__file__)"],
                           cwd=away, check=True, capture_output=True, text=True).stdout
    assert Path(where.strip()).is_relative_to(site)
    command = venv / "bin" / "slosh"  # the console script of [project.scripts]
    shown = subprocess.run([command, "vehicle", "show", "default"], cwd=away, capture_output=True, text=True)
    assert shown.returncode == 0, shown.stderr
    assert shown.stdout.startswith("vehicle default (physical)")
    version = subprocess.run([command, "--version"], cwd=away, capture_output=True, text=True, check=True)
    assert version.stdout == f"slosh {_project_version()}\n"

    # a model not installed: the message gives a command every installation has, and it adds the model
    generated = site / "slosh" / "generated"
    assert _derive_command(python, away, 4) == ["--out", str(generated), "1", "2", "3", "4", "--bending", "2:1", "2:2"]
    for path in [*generated.glob("plant_*.py"), *generated.glob("casadi_plant_*.py")]:
        path.unlink()  # an installation without any model: deriving one mode is the cheapest check
    told = _derive_command(python, away, 1)
    assert told == ["--out", str(generated), "1"]
    subprocess.run([python, "-m", "slosh.derive", *told], cwd=away, check=True, capture_output=True)
    subprocess.run([python, "-c", "from slosh.plant import Plant; Plant(1).rhs"], cwd=away, check=True)
    assert (generated / "plant_1.py").read_text() == (ROOT / "generated" / "plant_1.py").read_text()


def _derive_command(python, cwd, modes):
    """The arguments of the ``python -m slosh.derive`` command that ``Plant(modes)`` tells to run."""
    refused = subprocess.run([python, "-c", f"from slosh.plant import Plant; Plant({modes})"], cwd=cwd,
                             capture_output=True, text=True)
    told = re.search(r"`python -m slosh\.derive ([^`]*)`", refused.stderr)
    assert refused.returncode != 0 and told, refused.stderr
    return shlex.split(told[1])


def _project_version():
    with open(ROOT / "pyproject.toml", "rb") as handle:
        return tomllib.load(handle)["project"]["version"]
