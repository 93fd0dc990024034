"""Bending modes in model perturbations and campaigns: [truth] and [dispersions] of the bending scales, the
campaign's bending rows, and a stiffer mode flown against one without the effect."""

import numpy as np
import pytest
from conftest import shared_schedule

from slosh.campaign import batch
from slosh.campaign.dispersion import loads_campaign
from slosh.cli import main as cli
from slosh.errors import InputError
from slosh.gnc.stability import bending_margins
from slosh.plant import Plant
from slosh.sim.inputs import true_params
from slosh.sim.scenario import SCENARIO_DIR, loads_scenario

SMALL = (SCENARIO_DIR / "montecarlo_small.toml").read_text()
# the PID case flies the bending notch without the adaptive estimator: the cheapest flight with the mode held
FLEXIBLE = (SMALL.split("[dispersions]\n")[0].replace("[simulation]\n", "[simulation]\nbending = 1\n")
            .replace("t_end = 20.0", "t_end = 12.0").replace('case = "adaptive"', 'case = "pid"')
            .replace("chunk = 4", "chunk = 1"))
STIFFER = 1.3
# one noise for every run, so the runs differ by the mode's frequency alone; seed 3 draws 1.3 for run 0, 1.0 for run 1
CAMPAIGN = FLEXIBLE + f"[dispersions]\nbending_frequency = {{ choices = [1.0, {STIFFER}] }}\n" \
                      "noise_seed = { choices = [7] }\n"
SEED = 3


def test_truth_scales_the_bending_rows_of_the_flown_plant_and_nothing_else():
    """[truth] bending_frequency and gyro_slope1 multiply omega_b1 and sigma_gyro1 exactly, in the flight's rows
    and in the perturbed schedule's own flexible parameters (what the analyses as flown linearize); every other
    row, the slosh ones included, is the unperturbed plant's bit for bit."""
    schedule = shared_schedule("default")
    t = np.linspace(10.0, 13.0, 7)
    p0 = true_params(schedule, t, {}, 1)
    p = true_params(schedule, t, ({"bending_frequency": 1.2}, {"gyro_slope1": 0.9}), 1)
    names = Plant(schedule.modes, 1).param_names
    row = {n: k for k, n in enumerate(names)}
    np.testing.assert_allclose(p[row["omega_b1"]], 1.2 * p0[row["omega_b1"]], rtol=1e-15)
    np.testing.assert_allclose(p[row["sigma_gyro1"]], 0.9 * p0[row["sigma_gyro1"]], rtol=1e-15)
    rest = [k for n, k in row.items() if n not in ("omega_b1", "sigma_gyro1")]
    np.testing.assert_array_equal(p[rest], p0[rest])
    flown = schedule.perturbed({"bending_frequency": 1.2}, {"gyro_slope1": 0.9}).flexible_params(t, 1)
    np.testing.assert_array_equal(flown[[row["omega_b1"], row["sigma_gyro1"]]],
                                  [1.2 * schedule.flexible_params(t, 1)[row["omega_b1"]],
                                   0.9 * schedule.flexible_params(t, 1)[row["sigma_gyro1"]]])
    scenario = loads_scenario('vehicle = "default"\n[simulation]\nbending = 1\n[truth]\nbending_mass = 1.5\n'
                              "gyro_slope1 = 0.8\n", "t.toml", "t")
    assert scenario.truth == {"bending_mass": 1.5, "gyro_slope1": 0.8}


@pytest.mark.parametrize("bending, body, field, rule", [
    (1, "bending_frequency2 = 1.1", "truth.bending_frequency2", "unknown key"),  # as slosh_damping3 on 2 modes
    (0, "gyro_slope = 1.1", "truth.gyro_slope", "the flight is rigid"),
    (0, "bending_mass1 = 1.1", "truth.bending_mass1", "the flight is rigid"),
    (1, "bending_frequency = 2.5", "truth.bending_frequency", "<= 2"),
    (1, "bending_mass = 0.1", "truth.bending_mass", ">= 0.5"),
    (1, "gyro_slope = -0.5", "truth.gyro_slope", ">= 0"),
])
def test_bad_bending_truth_is_one_line(bending, body, field, rule):
    with pytest.raises(InputError) as error:
        loads_scenario(f'vehicle = "default"\n[simulation]\nbending = {bending}\n[truth]\n{body}\n', "my.toml", "my")
    text = str(error.value)
    assert text.startswith(f"my.toml: {field} = ") and rule in text and "\n" not in text, text


@pytest.mark.parametrize("rigid, line, field, rule", [
    (False, "bending_frequency3 = { choices = [1.0] }", "dispersions.bending_frequency3",
     "the flight has 1 bending mode(s)"),
    (True, 'bending_frequency = { distribution = "uniform", bounds = [0.9, 1.1] }', "dispersions.bending_frequency",
     "the flight is rigid ([simulation] bending = 0)"),
])
def test_a_bending_dispersion_the_flight_cannot_have_exits_2_with_one_line(tmp_path, capsys, rigid, line, field,
                                                                          rule):
    head = FLEXIBLE.replace("bending = 1\n", "") if rigid else FLEXIBLE
    path = tmp_path / "bad.toml"
    path.write_text(head + "[dispersions]\n" + line + "\n")
    out = tmp_path / "out"
    assert cli(["montecarlo", "--scenario", str(path), "--runs", "4", "--out", str(out)]) == 2
    captured = capsys.readouterr()
    message = captured.err.strip()
    assert captured.out == "" and "\n" not in message
    assert message.startswith(f"{path}: {field} = ") and rule in message, message
    assert not out.exists()


def _spectrum(flight, start):
    """Frequencies, Hz, and amplitudes of the modal rate's spectrum after ``start`` (Hann window)."""
    deta = flight.part("x")[flight.loop.plant.index("deta1")][flight.t >= start]
    return (np.fft.rfftfreq(deta.size, flight.t[1] - flight.t[0]),
            np.abs(np.fft.rfft((deta - deta.mean()) * np.hanning(deta.size))))


def test_a_stiffer_bending_draw_moves_the_flown_mode_and_deflects_less():
    """Two runs of one campaign with the same noise, one with the mode 30 % stiffer, against the run without the
    effect. The autopilot's bending notch is designed for the scheduled mode and holds it: the modal rate has no
    line at the mode. The stiffer mode flies outside the notch, lightly damped, and rings at its own frequency:
    the largest line of its modal rate between half and twice the mode sits at 1.3 times the schedule's mode
    frequency (within a bin of the 7 s window), tens of times the run without the effect there. The pitch kick
    (8 to 12 s) loads the mode; its quasi-static deflection F / (M omega^2) falls with the stiffness, so the row's
    largest deflection is the stiffer run's the smaller. The flight ends before max q: the moment is NaN."""
    campaign = loads_campaign(CAMPAIGN, "mcb.toml", "mcb")
    nom = batch.nominal(campaign)
    rows = batch.run_chunk(nom, SEED, 0, 2) + batch.run_chunk(nom, SEED, 1, 2)
    assert [r["bending_frequency"] for r in rows] == [STIFFER, 1.0] and not any(r["failed"] for r in rows)
    assert np.isnan(rows[0]["bending_moment_max_q_Nm"])
    flights = []
    for i in (0, 1):
        _, inputs, grid = batch.run_inputs(nom, SEED, i)
        flights.append(batch.fly(nom, [inputs], batch.true_frequency(nom, [grid]))[0])
    start = 5.0
    mode_hz = nom.params[nom.param_names.index("omega_b1")][nom.t >= start].mean() / (2 * np.pi)
    (hz, stiff), (_, plain) = (_spectrum(f, start) for f in flights)
    band = (hz > 0.5 * mode_hz) & (hz < 2 * mode_hz)
    line = hz[band][np.argmax(stiff[band])]
    assert abs(line - STIFFER * mode_hz) <= hz[1], (line, mode_hz)
    at = np.argmin(np.abs(hz - line))
    assert stiff[at] > 10 * plain[at] and plain[band].max() < 0.2 * stiff[at]
    # the row's deflection is the flight's largest |eta|, and the stiffer mode's is the smaller
    for r, f in zip(rows, flights):
        assert r["bending_deflection_max_m"] == np.abs(f.part("x")[f.loop.plant.index("eta1")]).max()
    assert rows[0]["bending_deflection_max_m"] < rows[1]["bending_deflection_max_m"]
    # the tracking notch (the default) searches within 25 % of its schedule: the stiffer mode is not followed
    assert [r["bending_notch_scale_end"] for r in rows] == [1.0, 1.0]
    # the rows' margins: the full frozen-time analysis (root locus and all) of each run's plant, perturbed here,
    # with the notches the run flew; the stiffer mode, outside the notch, has its loop gain at the mode above 0 dB
    times = batch.margin_times(nom)
    times = times[times <= flights[0].t[-1]]
    assert times.size >= 2
    for r, f, scale in zip(rows, flights, (STIFFER, 1.0)):
        n = f.notches(times)
        m = bending_margins(shared_schedule("default").perturbed({"bending_frequency": scale}), nom.gains, 1,
                            nom.config, times, n["notch"], n["rho"], imu=n["imu"])
        assert r["bending_margin_db_min"] == pytest.approx(m.margin_db[:, 0].min(), abs=1e-9)
        # the gain crossings are root-found (brentq): 2e-9 deg apart, measured
        assert r["bending_phase_margin_deg_min"] == pytest.approx(m.pm_deg[:, 0].min(), abs=1e-6)
    assert rows[1]["bending_margin_db_min"] > 6 > 0 > rows[0]["bending_margin_db_min"]
