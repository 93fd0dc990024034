"""The model-error sweep, by error bin: ``montecarlo_model_error`` flown for the adaptive, scheduled and informed cases.

Every run has the tanks' slosh frequency wrong by its own factor (uniform 0.7-1.3,
the same draws in the three campaigns, the same seed); the autopilot, the notch's
prior and its placement come from the vehicle file. Per 0.1-wide bin of the
factor: runs, failed runs, the median slosh energy of each case (dB re 1 J), and
for the adaptive case the median share of the flight after 20 s with the
estimate within 5 % of a true pole, the median share from the first visible line
on (runs where a line is visible), and the median gain over ``scheduled``.

    .venv/bin/python benchmarks/model_error.py [RUNS]

prints the table as Markdown (``docs/notch.md``).
"""

import sys
import tempfile
from pathlib import Path

import numpy as np

from slosh.campaign.dispersion import loads_campaign
from slosh.campaign.folder import read_rows
from slosh.campaign.montecarlo import execute
from slosh.sim.scenario import read_scenario

CASES = ("adaptive", "scheduled", "informed")


def campaign_rows(runs, workers=2):
    text, label, name = read_scenario("montecarlo_model_error")
    rows = {}
    with tempfile.TemporaryDirectory() as tmp:
        for case in CASES:
            campaign = loads_campaign(text.replace('case = "adaptive"', f'case = "{case}"'), label, name)
            out = Path(tmp) / case
            execute(campaign, runs, out, workers=workers, progress=False)
            rows[case] = read_rows(out)
    return rows


def table(rows):
    scale = np.asarray(rows["adaptive"]["slosh_frequency"], float)
    edges = np.round(np.arange(0.7, 1.3001, 0.1), 6)
    lines = ["| true / model | runs | failed (adaptive / scheduled / informed) | energy adaptive | scheduled | informed "
             "| gain over scheduled | estimate within 5 % after 20 s | within 5 % once visible |",
             "| --- | ---: | --- | ---: | ---: | ---: | ---: | ---: | ---: |"]
    col = {c: {k: np.asarray(v, float) if k != "error" else v for k, v in rows[c].items()} for c in CASES}
    for lo, hi in zip(edges[:-1], edges[1:]):
        k = (scale >= lo) & (scale < hi + (1e-9 if hi >= 1.3 else 0))
        if not k.any():
            continue
        med = {c: float(np.nanmedian(col[c]["slosh_energy_db"][k])) for c in CASES}
        gain = float(np.nanmedian(col["scheduled"]["slosh_energy_db"][k] - col["adaptive"]["slosh_energy_db"][k]))
        failed = " / ".join(str(int(np.sum(col[c]["failed"][k]))) for c in CASES)
        w5 = float(np.nanmedian(col["adaptive"]["within_5pct_after_20s"][k]))
        vis = col["adaptive"]["within_5pct_once_visible"][k]
        vis_text = f"{np.nanmedian(vis):.0%} ({int(np.sum(np.isfinite(vis)))} runs)" if np.isfinite(vis).any() else "—"
        lines.append(f"| {lo:.1f}–{hi:.1f} | {int(k.sum())} | {failed} | {med['adaptive']:.2f} | {med['scheduled']:.2f} "
                     f"| {med['informed']:.2f} | {gain:+.2f} | {w5:.0%} | {vis_text} |")
    return "\n".join(lines)


if __name__ == "__main__":
    print(table(campaign_rows(int(sys.argv[1]) if len(sys.argv) > 1 else 100)))
