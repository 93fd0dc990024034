"""The estimator near its limit: a tone of known frequency in white noise, against the Cramer-Rao bound.

A line at 1.15 times a constant 1 Hz scheduled pole, in white noise, is fed to
:class:`slosh.gnc.estimator.ScaleEstimator` as the closed loop feeds it (chunks
of 1 s at 100 Hz, 200 independent flights in one batch). Its signal-to-noise
ratio is given as the estimator's own line strength: the line's power in a
20 s Hann periodogram over the noise floor, :func:`slosh.gnc.estimator.line_search`;
14 is the strength at which the ``[truth] slosh_frequency = 1.3`` flight of the
default scenario acquires its line (at 100 s), 300 the strength 20 s later
(``docs/notch.md``). The estimate's RMS frequency error over the flights and the
10 s from 30 s to 40 s is set against the Cramer-Rao bound for the frequency of
one sinusoid of amplitude ``a`` in white noise of variance ``s^2``, ``N``
samples ``T`` apart (Rife and Boorstyn):

    sigma_f >= sqrt(12 s^2 / (a^2 N (N^2 - 1))) / (2 pi T),

with the estimator's own data: ``N`` = 200 block means of 0.1 s (its 20 s
window) and their noise ``s^2``.

    .venv/bin/python benchmarks/estimator_crb.py

prints one line per strength: strength, RMS error (Hz), bound (Hz), ratio.
"""

import numpy as np

from slosh.gnc.estimator import BLOCK_S, WINDOW_S, ScaleEstimator

DT = 0.01
F_POLE, SCALE = 1.0, 1.15
FLIGHTS = 200


def rms_over_bound(strength, seed=0, t_end=40.0):
    """RMS frequency error of the estimate over [30, 40] s and the Cramer-Rao bound, Hz."""
    rng = np.random.default_rng(seed)
    t = np.arange(0, t_end, DT)
    sigma = 1.0  # per step; block means of 10 steps have sigma^2 / 10
    n = int(round(WINDOW_S / BLOCK_S))
    sigma_b2 = sigma**2 * DT / BLOCK_S
    # strength = (a / 2)^2 (2 n / 3) / sigma_b^2 for a Hann window of n samples
    a = 2 * np.sqrt(strength * sigma_b2 * 3 / (2 * n))
    phase = rng.uniform(0, 2 * np.pi, (FLIGHTS, 1))
    r = a * np.sin(2 * np.pi * SCALE * F_POLE * t[None, :] + phase) + rng.normal(scale=sigma, size=(FLIGHTS, t.size))
    est = ScaleEstimator(np.full((1, t.size), F_POLE), DT, FLIGHTS)
    errors = []
    for k in range(100, t.size + 1, 100):
        s = est.update(k, r[:, :k])
        if k * DT > 30.0:
            errors.append((s - SCALE) * F_POLE)
    rms = float(np.sqrt(np.mean(np.square(errors))))
    bound = np.sqrt(12 * sigma_b2 / (a**2 * n * (n**2 - 1))) / (2 * np.pi * BLOCK_S)
    return rms, float(bound)


def main():
    lines = []
    for strength in (14.0, 50.0, 300.0):
        rms, bound = rms_over_bound(strength)
        lines.append((strength, rms, bound, rms / bound))
        print(f"strength {strength:6.0f}: RMS error {rms:.5f} Hz, Cramer-Rao bound {bound:.5f} Hz, ratio {rms / bound:.2f}")
    return lines


if __name__ == "__main__":
    main()
