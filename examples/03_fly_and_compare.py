# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # Fly and compare
#
# `make sim` runs `slosh sim --scenario default`: the default vehicle flown in several cases
# that share the schedule, the gains and the noise, so that their differences are the slosh
# and the filter in the rate path alone (`docs/simulation.md`). This tutorial flies the same
# scenario over its first 90 s (max q, the gust near 10 km, and the adaptive notch's
# placement switching on at 60 s), then reads what it wrote: `summary.json` with `json`, and
# `timeseries.csv` with pyarrow.

# %%
import json
import shlex
import subprocess
import sysconfig
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pyarrow.compute as pc
from pyarrow import csv

import slosh
from slosh.sim.scenario import SCENARIO_DIR

SLOSH = Path(sysconfig.get_path("scripts")) / "slosh"  # the console command installed with the package


def run(command):
    """Run ``slosh COMMAND`` as a terminal would, print its output, fail if it fails."""
    done = subprocess.run([SLOSH, *shlex.split(command)], capture_output=True, text=True)
    print(done.stdout + done.stderr, end="")
    done.check_returncode()


work = Path(tempfile.mkdtemp(prefix="slosh-fly-"))

# %% [markdown]
# ## Fly
#
# The shipped default scenario with an end time: a scenario may end the flight before burnout.

# %%
text = (SCENARIO_DIR / "default.toml").read_text()
scenario_file = work / "first_90s.toml"
scenario_file.write_text(text.replace("[simulation]\n", "[simulation]\nt_end = 90.0  # s\n", 1))
run(f"sim --scenario {scenario_file} --out {work / 'results'}")

# %% [markdown]
# ## `summary.json`
#
# One entry per case under `cases`; the scalar measures per case beside them. The list of
# cases is read from the file, not assumed.

# %%
summary = json.loads((work / "results" / "summary.json").read_text())
cases = list(summary["cases"])
print(f"{'case':>9} {'slosh energy dB':>16} {'max slosh m':>12} {'max gimbal deg':>15}  diverged")
for case in cases:
    c = summary["cases"][case]
    print(f"{case:>9} {c['slosh_energy_db']:16.2f} {c['max_slosh_displacement_m']:12.4f} {c['max_delta_deg']:15.3f}  "
          f"{c['diverged'] or 'no'}")
print("cases with a frequency estimate:", list(summary["estimate"]))

# %% [markdown]
# ## `timeseries.csv`
#
# A row per step and case (9 000 steps of 0.01 s a case here); pyarrow reads it in a fraction of a second:

# %%
table = csv.read_csv(work / "results" / "timeseries.csv")
print(table.num_rows, "rows;", ", ".join(table.column_names))
flights = {case: table.filter(pc.equal(table["case"], case)) for case in cases}

# %% [markdown]
# ## The slosh energy
#
# The slosh's mechanical energy `E = Σᵢ ½ m_sᵢ (ė_yᵢ² + ė_zᵢ² + ω_yᵢ² e_yᵢ² + ω_zᵢ² e_zᵢ²)`,
# with each tank's scheduled slosh mass and frequency at the row's time (the `rigid` case
# flies with its slosh masses scaled by 1e-6). Its mean in dB is the summary's
# `slosh_energy_db`; computed here from the CSV, it must give the same numbers.

# %%
schedule = slosh.Schedule(slosh.load_scenario(scenario_file).vehicle)


def slosh_energy(rows, case):
    """Slosh mechanical energy (J) at each row of one case."""
    t = rows["t"].to_numpy()
    p = dict(zip(schedule.param_names, schedule.params(t)))
    energy = np.zeros_like(t)
    for i in range(1, schedule.modes + 1):
        m_s = p[f"m_s{i}"] * (1e-6 if case == "rigid" else 1.0)
        e_y, e_z, de_y, de_z = (rows[f"{name}{i}"].to_numpy() for name in ("e_y", "e_z", "de_y", "de_z"))
        energy += 0.5 * m_s * (de_y**2 + de_z**2 + (p[f"omega_y{i}"] * e_y) ** 2 + (p[f"omega_z{i}"] * e_z) ** 2)
    return t, energy


fig, ax = plt.subplots(figsize=(10, 4))
for case in cases:
    t, energy = slosh_energy(flights[case], case)
    mean_db = 10 * np.log10(energy.mean())
    print(f"{case:>9}: {mean_db:.4f} dB from the CSV, {summary['slosh_energy_db'][case]:.4f} dB in summary.json")
    assert abs(mean_db - summary["slosh_energy_db"][case]) < 1e-6
    if case != "rigid":  # 60 dB below the others
        ax.plot(t, 10 * np.log10(energy, where=energy > 0, out=np.full_like(energy, np.nan)), lw=0.8, label=case)
ax.set(xlabel="flight time (s)", ylabel="slosh energy (dB re 1 J)", ylim=(-40, None),
       title="slosh mechanical energy, first 90 s of the default flight")
ax.legend()
fig.tight_layout()

# %% [markdown]
# ## The frequency estimate
#
# The cases with an estimator write it as `f_est`; `f_true<i>` are the true slosh poles of the
# flown model and `f_notch` the frequency the notch is applied at (0: no filter, as the
# adaptive case's placement decides up to 60 s).

# %%
estimated = [case for case in cases if case in summary["estimate"]]
fig, axes = plt.subplots(len(estimated), 1, figsize=(10, 3 * len(estimated)), sharex=True, squeeze=False)
for ax, case in zip(axes[:, 0], estimated):
    rows = flights[case]
    t = rows["t"].to_numpy()
    for i in range(1, schedule.modes + 1):
        ax.plot(t, rows[f"f_true{i}"].to_numpy(), "k", lw=0.8, alpha=0.6, label="true slosh poles" if i == 1 else None)
    ax.plot(t, rows["f_est"].to_numpy(), label="estimate f_est")
    applied = rows["f_notch"].to_numpy()
    ax.plot(t, np.where(applied > 0, applied, np.nan), "--", label="applied notch f_notch")
    ax.set(ylabel="frequency (Hz)", title=case, ylim=(0.3, 1.6))
    ax.legend(fontsize=8, loc="upper left")
axes[-1, 0].set_xlabel("flight time (s)")
fig.tight_layout()

# %%
import shutil  # noqa: E402

shutil.rmtree(work)
