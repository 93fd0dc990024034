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
# # A campaign
#
# `slosh montecarlo` flies dispersed copies of one scenario on Dask, one Parquet file per
# chunk of runs, and writes a report (`docs/montecarlo.md`). This tutorial flies 50 runs of
# the shipped `montecarlo_small` campaign (the first 20 s of the default flight, adaptive
# notch, every kind of dispersion), reads the rows with pyarrow, draws their histograms and
# replays the worst run alone, bit for bit as it flew in the campaign.

# %%
import json
import shlex
import subprocess
import sysconfig
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from slosh.campaign.montecarlo import replay
from slosh.plant import Plant

SLOSH = Path(sysconfig.get_path("scripts")) / "slosh"  # the console command installed with the package


def run(command):
    """Run ``slosh COMMAND`` as a terminal would, print its output, fail if it fails; returns its stdout."""
    done = subprocess.run([SLOSH, *shlex.split(command)], capture_output=True, text=True)
    print(done.stdout + done.stderr, end="")
    done.check_returncode()
    return done.stdout


work = Path(tempfile.mkdtemp(prefix="slosh-campaign-"))

# %% [markdown]
# ## Fly 50 runs
#
# Two worker processes on this machine (`--scheduler tcp://HOST:PORT` would use a cluster of
# your own instead). The progress bar is drawn only on a terminal.

# %%
out = work / "mc"
run(f"montecarlo --scenario montecarlo_small --runs 50 --workers 2 --out {out}")
print((out / "summary.md").read_text()[:600], "...")

# %% [markdown]
# ## The rows
#
# One row per run: the run index and seed, its dispersed inputs, its measures, and whether it
# failed or passed the campaign's limits. Every chunk file is an Arrow table:

# %%
rows = pa.concat_tables(pq.read_table(path) for path in sorted(out.glob("chunk-*.parquet"))).sort_by("run")
print(rows.num_rows, "runs;", rows.num_columns, "columns:", ", ".join(rows.column_names))
column = {name: rows[name].to_numpy(zero_copy_only=False) for name in rows.column_names}
assert list(column["run"]) == list(range(50)) and not column["failed"].any()

# %% [markdown]
# ## Histograms

# %%
limits = {"max_slosh_m": 0.5, "max_delta_deg": 3.0}  # the campaign file's [montecarlo] limits
measures = ["max_slosh_m", "max_delta_deg", "slosh_energy_db", "delta_band_reduction_db"]
fig, axes = plt.subplots(1, len(measures), figsize=(14, 3.2))
for ax, name in zip(axes, measures):
    ax.hist(column[name], bins=12)
    ax.set(title=name, ylabel="runs")
    if name in limits and limits[name] < 2 * column[name].max():
        ax.axvline(limits[name], color="C3", ls="--", label="limit")
fig.tight_layout()

# %% [markdown]
# ## The worst run, replayed
#
# The run with the most slosh energy. `slosh sim --scenario FILE --mc-run I` flies that one run
# alone, from the same seed and the same draws, and prints its measures: they equal its row
# to the last bit.

# %%
worst = int(np.argmax(column["slosh_energy_db"]))
print(f"worst run {worst}: slosh energy {column['slosh_energy_db'][worst]:.2f} dB, "
      f"median {np.median(column['slosh_energy_db']):.2f} dB")
alone = json.loads(run(f"sim --scenario montecarlo_small --mc-run {worst}"))
for name, value in alone.items():
    inside = column[name][worst]
    assert value == inside or (value is None and np.isnan(inside)), name  # strict JSON: NaN is null

# %% [markdown]
# The same replay from Python returns the flight itself: the slosh displacements of the two
# tanks, the gimbal angle, and the notch's frequency estimate against the run's true
# (dispersed) slosh poles.

# %%
flight = replay("montecarlo_small", None, worst)
plant = Plant(flight.slosh_frequency.shape[0])
x = flight.part("x")
fig, axes = plt.subplots(3, 1, figsize=(10, 7.5), sharex=True)
for k, tank in enumerate(("LOX", "RP-1"), start=1):
    axes[0].plot(flight.t, x[plant.index(f"e_z{k}")], label=f"{tank}: e_z{k}")
    axes[2].plot(flight.t, flight.slosh_frequency[k - 1], "k", lw=0.8, alpha=0.6,
                 label="true slosh poles" if k == 1 else None)
axes[1].plot(flight.t, np.degrees(flight.part("act")[0]), "k")
axes[2].plot(flight.t, flight.output("f_est"), label="estimate f_est")
axes[0].set(ylabel="slosh displacement (m)", title=f"run {worst}, replayed")
axes[1].set(ylabel="gimbal angle δ_p (deg)")
axes[2].set(xlabel="flight time (s)", ylabel="frequency (Hz)")
axes[0].legend(fontsize=8)
axes[2].legend(fontsize=8)
fig.tight_layout()
print("dispersed inputs of the worst run:",
      {name: round(float(column[name][worst]), 4) for name in ("thrust", "wind", "slosh_damping", "slosh_frequency")})

# %%
import shutil  # noqa: E402

shutil.rmtree(work)
