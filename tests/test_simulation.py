"""The files of a results folder: ``timeseries.csv`` holds the flown numbers exactly."""

import numpy as np

from slosh.sim import simulation


def test_timeseries_csv_reads_back_to_the_same_doubles(tmp_path, monkeypatch):
    """Every number, the awkward ones too (NaN, infinities, -0, subnormals, 17 digits), reads back bit for bit."""
    rng = np.random.default_rng(7)
    special = np.array([np.nan, np.inf, -np.inf, -0.0, 0.0, 5e-324, 1e-300, 0.1, 1 / 3, 2.0**60, 1e22, -1.5e-7])
    blocks = [("rigid", rng.normal(size=(50, 3)) * 10.0 ** rng.integers(-30, 30, size=(50, 3))),
              ("adaptive", np.resize(special, (4, 3)))]
    monkeypatch.setattr(simulation, "timeseries", lambda sim: (["case", "t", "x", "y"], blocks))
    path = tmp_path / "timeseries.csv"
    simulation.write_timeseries(None, path)
    lines = path.read_text().splitlines()
    assert lines[0] == "case,t,x,y" and len(lines) == 1 + 50 + 4
    assert [line.split(",")[0] for line in lines[1:]] == ["rigid"] * 50 + ["adaptive"] * 4
    back = np.array([[float(v) for v in line.split(",")[1:]] for line in lines[1:]])
    expected = np.vstack([rows for _, rows in blocks])
    assert back.tobytes() == expected.tobytes()  # NaN and the sign of zero included
