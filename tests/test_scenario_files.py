"""A path written in a scenario or campaign file is read beside that file, whatever the working folder."""

from pathlib import Path

import pytest

from slosh.campaign.dispersion import load_campaign
from slosh.errors import InputError
from slosh.sim.scenario import SCENARIO_DIR, load_scenario
from slosh.vehicle.definition import VEHICLE_DIR, load


@pytest.fixture
def folders(tmp_path, monkeypatch):
    """``elsewhere/`` (the working folder) and ``runs/`` holding ``my.toml``, a copy of the textbook vehicle."""
    (tmp_path / "elsewhere").mkdir()
    (tmp_path / "runs").mkdir()
    (tmp_path / "runs" / "my.toml").write_text((VEHICLE_DIR / "textbook.toml").read_text())
    monkeypatch.chdir(tmp_path / "elsewhere")
    return tmp_path / "runs"


def test_relative_vehicle_path_is_read_beside_the_scenario(folders):
    (folders / "mine.toml").write_text('vehicle = "my.toml"\n[simulation]\nt_end = 20.0\n')
    for given in ("../runs/mine.toml", folders / "mine.toml"):  # relative to the working folder, or absolute
        scenario = load_scenario(given)
        assert Path(scenario.vehicle.source).resolve() == (folders / "my.toml").resolve()
        assert scenario.vehicle.name == "my" and scenario.vehicle.description == load("textbook").description
    (folders / "sub").mkdir()
    (folders / "sub" / "up.toml").write_text('vehicle = "../my.toml"\n')
    assert Path(load_scenario(folders / "sub" / "up.toml").vehicle.source).resolve() == (folders / "my.toml").resolve()
    assert load_scenario("textbook").vehicle.name == "textbook"  # a bare name is still a shipped vehicle


def test_missing_relative_vehicle_names_the_path_it_looked_at(folders):
    (folders / "lost.toml").write_text('vehicle = "nowhere.toml"\n')
    with pytest.raises(InputError) as error:
        load_scenario("../runs/lost.toml")
    assert str(error.value).startswith("../runs/nowhere.toml: ")


def test_campaign_file_reads_its_relative_vehicle_beside_it(folders):
    text = (SCENARIO_DIR / "montecarlo_small.toml").read_text()
    (folders / "my.toml").write_text((VEHICLE_DIR / "default.toml").read_text())
    (folders / "camp.toml").write_text(text.replace('vehicle = "default"', 'vehicle = "my.toml"'))
    campaign = load_campaign("../runs/camp.toml")
    assert campaign.scenario.vehicle.name == "my" and campaign.label == "../runs/camp.toml"
    assert campaign.scenario.vehicle.tanks == load_campaign("montecarlo_small").scenario.vehicle.tanks
