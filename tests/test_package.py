"""The built wheel works outside the checkout: package data, front door, CLI."""

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def test_wheel_installed_outside_the_checkout_runs(tmp_path):
    src = tmp_path / "src"  # a copy, so that the build writes nothing into the checkout
    src.mkdir()
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(ROOT / name, src / name)
    for name in ("slosh", "derive", "generated"):
        shutil.copytree(ROOT / name, src / name, ignore=shutil.ignore_patterns("__pycache__"))
    pip = [sys.executable, "-m", "pip", "--disable-pip-version-check", "-q"]
    subprocess.run(pip + ["wheel", "--no-deps", "--no-build-isolation", "-w", str(tmp_path / "dist"), str(src)],
                   check=True, capture_output=True)
    wheel, = (tmp_path / "dist").glob("slosh-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    assert "slosh/data/vehicles/default.toml" in names and "slosh/data/scenarios/default.toml" in names
    assert "slosh/generated/plant_1.py" in names and "slosh/derive/energies.py" in names
    site = tmp_path / "site"
    subprocess.run(pip + ["install", "--no-deps", "--target", str(site), str(wheel)], check=True, capture_output=True)
    away = tmp_path / "elsewhere"
    away.mkdir()
    env = dict(os.environ, PYTHONPATH=str(site))
    where = subprocess.run([sys.executable, "-c", "import slosh.vehicle.definition as d; print(d.__file__)"],
                           cwd=away, env=env, check=True, capture_output=True, text=True).stdout
    assert Path(where.strip()).is_relative_to(site)
    shown = subprocess.run([sys.executable, "-m", "slosh", "vehicle", "show", "default"], cwd=away, env=env,
                           capture_output=True, text=True)
    assert shown.returncode == 0, shown.stderr
    assert shown.stdout.startswith("vehicle default (physical)")
