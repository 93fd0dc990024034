"""Compare the paper's plain notch estimator with the decimated one.

Run ``.venv/bin/python benchmarks/notch_estimator.py``; it prints a markdown table
(the one in ``docs/notch.md``). Every scenario runs at 100 Hz over ``SEEDS``
noise realisations at once (the numpy update is element-wise over a batch).

Scenarios (unit-amplitude slosh tone, white noise, ``f_init`` 0.5 Hz):

* ``tone``: 0.8 Hz tone at SNR 10 dB, 60 s; ``y_m = 0``.
* ``tone 0.3`` / ``tone 2.0``: the same at 0.3 Hz and 2 Hz.
* ``rigid``: the 0.8 Hz tone plus a 0.05 Hz rigid motion of amplitude 2 that the
  reference ``y_m`` reproduces exactly, SNR 10 dB on the tone.
* ``rigid 10%``: the same with a reference 10 % low in gain (model error).
* ``bending``: the 0.8 Hz tone plus a 6 Hz bending mode of equal amplitude.
* ``SNR 0 dB``: the 0.8 Hz tone at SNR 0 dB.
* ``chirp``: 0.7 -> 1 Hz linear chirp over 100 s, SNR 10 dB.
* ``decay``: 0.8 Hz tone for 30 s, then noise alone for 60 s (the notched slosh).
* ``step down`` / ``step up``: 0.8 Hz tone at SNR 10 dB whose amplitude (and
  noise) drops or jumps by 10x at 30 s, for 60 s more.

Columns: ``t3%`` the median time after which the estimate stays within 3 % (s,
"-" if never); ``bias`` and ``rms`` the mean and RMS relative error, and ``worst``
the largest of any seed, over the evaluation window: the last 30 s of the steady
scenarios, after 10 s for the chirp (relative to the instantaneous frequency),
and the 60 s after the change for ``decay`` and the steps.
"""

import math

import numpy as np

from slosh.gnc.notch import initial_state, notch_frequencies, notch_settings, notch_update

DT = 0.01
SEEDS = 20
SNR_DB = 10.0
CONFIGS = {"plain (M=1)": 1, "M=2": 2, "M=5": 5, "M=10": 10}


def _noise(rng, n, snr_db=SNR_DB):
    sigma = 1 / math.sqrt(2) * 10 ** (-snr_db / 20)
    return sigma * rng.standard_normal((n, SEEDS))


def scenarios():
    """Yield ``(name, u, y_m, f_true, window)``; arrays are (samples, seeds)."""
    rng = np.random.default_rng(1)
    for name, f0 in (("tone", 0.8), ("tone 0.3", 0.3), ("tone 2.0", 2.0)):
        t = np.arange(0, 60, DT)[:, None]
        u = np.sin(2 * np.pi * f0 * t + rng.uniform(0, 2 * np.pi, SEEDS))
        yield name, u + _noise(rng, t.shape[0]), 0 * u, f0 + 0 * t, t[:, 0] >= 30
    t = np.arange(0, 60, DT)[:, None]
    rigid = np.repeat(2 * np.sin(2 * np.pi * 0.05 * t), SEEDS, axis=1)
    u = rigid + np.sin(2 * np.pi * 0.8 * t) + _noise(rng, t.shape[0])
    yield "rigid", u, rigid, 0.8 + 0 * t, t[:, 0] >= 30
    yield "rigid 10%", u, 0.9 * rigid, 0.8 + 0 * t, t[:, 0] >= 30
    tone = np.sin(2 * np.pi * 0.8 * t + rng.uniform(0, 2 * np.pi, SEEDS))
    bending = np.sin(2 * np.pi * 6.0 * t + rng.uniform(0, 2 * np.pi, SEEDS))
    u = tone + bending + _noise(rng, t.shape[0])
    yield "bending", u, 0 * u, 0.8 + 0 * t, t[:, 0] >= 30
    u = tone + _noise(rng, t.shape[0], snr_db=0.0)
    yield "SNR 0 dB", u, 0 * u, 0.8 + 0 * t, t[:, 0] >= 30
    t = np.arange(0, 100, DT)[:, None]
    f_inst = 0.7 + 0.3 * t / 100
    phase = 2 * np.pi * (0.7 * t + 0.15 * t**2 / 100)
    u = np.sin(phase + rng.uniform(0, 2 * np.pi, SEEDS)) + _noise(rng, t.shape[0])
    yield "chirp", u, 0 * u, f_inst + 0 * u, t[:, 0] >= 10
    t = np.arange(0, 90, DT)[:, None]
    tone = np.sin(2 * np.pi * 0.8 * t) * (t < 30)
    yield "decay", tone + _noise(rng, t.shape[0]), 0 * tone, 0.8 + 0 * t, t[:, 0] >= 30
    for name, gain in (("step down", 0.1), ("step up", 10.0)):
        amp = np.where(t < 30, 1.0, gain)
        u = amp * (np.sin(2 * np.pi * 0.8 * t) + _noise(rng, t.shape[0]))
        yield name, u, 0 * u, 0.8 + 0 * t, t[:, 0] >= 30


def run(decimate, u, y_m):
    """Frequency estimate (Hz) at every sample for a batch of signals."""
    s = notch_settings(DT, decimate=decimate)
    state = np.repeat(initial_state(s, 0.5)[:, None], u.shape[1], axis=1)
    f = np.empty_like(u)
    with np.errstate(invalid="ignore", over="ignore"):
        for i in range(u.shape[0]):
            state, _ = notch_update(state, u[i], y_m[i], s)
            f[i] = notch_frequencies(state, s)[0]
    return f


def metrics(f, f_true, window):
    """Settling time, bias, RMS and worst relative error as in the module doc."""
    rel = f / f_true - 1
    outside = np.abs(rel) > 0.03
    last_out = np.where(outside.any(axis=0),
                        outside.shape[0] - 1 - np.argmax(outside[::-1], axis=0), -1)
    settled = last_out < outside.shape[0] - 1
    t3 = np.median(np.where(settled, (last_out + 1) * DT, np.inf))
    w = rel[window]
    return t3, w.mean(), np.sqrt((w**2).mean()), np.abs(w).max()


def main():
    print("| scenario | estimator | t3% (s) | bias % | rms % | worst % |")
    print("| --- | --- | ---: | ---: | ---: | ---: |")
    for name, u, y_m, f_true, window in scenarios():
        for label, m in CONFIGS.items():
            t3, bias, rms, worst = metrics(run(m, u, y_m), f_true, window)
            t3s = "-" if math.isinf(t3) else f"{t3:.1f}"
            print(f"| {name} | {label} | {t3s} | {100 * bias:+.2f} | {100 * rms:.2f}"
                  f" | {100 * worst:.2f} |")


if __name__ == "__main__":
    main()
