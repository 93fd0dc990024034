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
# replays the worst run, bit for bit as it flew in the campaign.

# %%
import shlex
import subprocess
import sysconfig
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from slosh.campaign.batch import fly, metrics, nominal, run_inputs, run_params, true_frequency
from slosh.campaign.dispersion import load_campaign
from slosh.plant import Plant

SLOSH = Path(sysconfig.get_path("scripts")) / "slosh"  # the console command installed with the package


def run(command):
    """Run ``slosh COMMAND`` as a terminal would, print its output, fail if it fails."""
    done = subprocess.run([SLOSH, *shlex.split(command)], capture_output=True, text=True)
    print(done.stdout + done.stderr, end="")
    done.check_returncode()


work = Path(tempfile.mkdtemp(prefix="slosh-campaign-"))

# %% [markdown]
# ## Fly 50 runs
#
# One worker process here, to keep this light (the default is one per CPU; `--scheduler
# tcp://HOST:PORT` uses a Dask cluster of your own instead, `docs/montecarlo.md`).

# %%
out = work / "mc"
run(f"montecarlo --scenario montecarlo_small --runs 50 --workers 1 --out {out}")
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
# The run with the most slosh energy. On the command line,
# `slosh sim --scenario montecarlo_small --mc-run I` flies run `I` alone, from the same seed and
# the same draws, and prints its measures. From Python, the same functions give the flights
# themselves: here the worst run and the median one, flown as one batch on the campaign's
# nominal set-up (designed once, as the campaign did). Their measures equal their rows to the
# last bit.

# %%
worst = int(np.argmax(column["slosh_energy_db"]))
typical = int(np.argsort(column["slosh_energy_db"])[len(column["run"]) // 2])
print(f"worst run {worst}: slosh energy {column['slosh_energy_db'][worst]:.2f} dB; median run {typical}: "
      f"{column['slosh_energy_db'][typical]:.2f} dB")

campaign = load_campaign("montecarlo_small")
nom = nominal(campaign)  # the gains, the notch's placement and the nominal inputs every run shares
seed = int(column["seed"][0])
drawn = [run_inputs(nom, seed, i) for i in (worst, typical)]  # (dispersed values, inputs, parameter grid)
flights = fly(nom, [inputs for _, inputs, _ in drawn], true_frequency(nom, [grid for _, _, grid in drawn]),
              width=campaign.chunk)  # the campaign's batch width: its compiled library, from the cache
for i, flight in zip((worst, typical), flights):
    for name, value in metrics(nom, flight, run_params(nom, seed, i)).items():
        inside = column[name][i]
        assert value == inside or (np.isnan(value) and np.isnan(inside)), (i, name)
print("dispersed inputs of the worst run:", {name: round(float(value), 4) for name, value in drawn[0][0].items()})

# %% [markdown]
# The slosh displacements of the two tanks, the gimbal angle and the notch's frequency estimate
# against the run's true (dispersed) slosh poles; dotted, the median run.

# %%
plant = Plant(nom.modes)
fig, axes = plt.subplots(3, 1, figsize=(10, 7.5), sharex=True)
for flight, style, who in ((flights[0], "-", f"run {worst}"), (flights[1], ":", f"run {typical}")):
    x = flight.part("x")
    for k, tank in enumerate(("LOX", "RP-1"), start=1):
        axes[0].plot(flight.t, x[plant.index(f"e_z{k}")], style, color=f"C{k - 1}", label=f"{who}, {tank}")
    axes[1].plot(flight.t, np.degrees(flight.part("act")[0]), style, color="k", label=who)
    axes[2].plot(flight.t, flight.output("f_est"), style, color="C2", label=f"{who}: estimate")
    axes[2].plot(flight.t, flight.slosh_frequency.T, style, color="0.5", lw=0.8)
axes[0].set(ylabel="slosh displacement e_z (m)", title=f"worst run {worst} (solid), median run {typical} (dotted)")
axes[1].set(ylabel="gimbal angle δ_p (deg)")
axes[2].set(xlabel="flight time (s)", ylabel="frequency (Hz)", title="estimate (green), true slosh poles (grey)")
for ax in axes:
    ax.legend(fontsize=8, ncol=2)
fig.tight_layout()

# %%
import shutil  # noqa: E402

shutil.rmtree(work)
