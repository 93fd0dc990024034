"""Measures of a flight: slosh-band RMS, estimator accuracy and convergence, limits.

The slosh band at time ``t`` is ``+-20 %`` around each mode's true slosh
frequency at ``t`` (the union over modes).  The band RMS is taken over sliding
Hann windows: each window's detrended spectrum is integrated over the band at
the window's mean frequencies (Parseval-normalized), and the windows' band
powers are averaged over the flight.
"""

import numpy as np

__all__ = ["slosh_band_rms", "db", "estimator_accuracy", "WINDOW_S", "HOP_S"]

WINDOW_S = 8.0  # s: resolves 0.125 Hz, a sixth of the band at 0.7 Hz
HOP_S = 2.0


def db(x):
    """``20 log10(x)``."""
    return float(20 * np.log10(x))


def slosh_band_rms(t, signal, slosh_frequency, t_min=None):
    """RMS of ``signal`` inside the slosh band over the flight.

    Parameters
    ----------
    t : ndarray, shape ``(N,)``
        Uniform times, s.
    signal : ndarray, shape ``(N,)``
    slosh_frequency : ndarray, shape ``(modes, N)``
        True slosh frequency of each mode, Hz.
    t_min : float, optional
        Ignore the flight before this time.

    Returns
    -------
    float
    """
    dt = t[1] - t[0]
    n = int(round(WINDOW_S / dt))
    hop = int(round(HOP_S / dt))
    start = 0 if t_min is None else int(np.searchsorted(t, t_min))
    if t.size - start < n:
        return float("nan")
    w = np.hanning(n)
    freqs = np.fft.rfftfreq(n, dt)
    seg = np.lib.stride_tricks.sliding_window_view(signal[start:], n)[::hop]  # (windows, n)
    x = np.arange(n) - (n - 1) / 2
    mean = seg.mean(axis=1, keepdims=True)
    seg = seg - mean - (seg @ x / (x @ x))[:, None] * x  # linear detrend, least squares
    # one-sided power of each windowed segment, normalized by the window's energy
    density = (np.abs(np.fft.rfft(seg * w, axis=1)) ** 2 * 2 / (np.sum(w**2) * n)).T  # (freqs, windows)
    # (modes, windows): each window's mean frequency
    centre = np.lib.stride_tricks.sliding_window_view(slosh_frequency[:, start:], n, axis=1)[:, ::hop].mean(axis=2)
    band = ((freqs[None, :, None] >= 0.8 * centre[:, None, :]) & (freqs[None, :, None] <= 1.2 * centre[:, None, :]))
    return float(np.sqrt(np.mean(np.sum(density * band.any(axis=0), axis=0))))


def estimator_accuracy(t, f_est, slosh_frequency, t_excited, tolerance=0.03, hold=5.0):
    """Convergence time and median error of a frequency estimate.

    The error at each instant is relative to the nearest mode's true frequency.
    Convergence is the first time after ``t_excited`` from which the error stays
    within ``tolerance`` for ``hold`` seconds.

    Returns
    -------
    convergence_time : float
        Seconds after ``t_excited``; ``nan`` if never.
    median_error_pct : float
        Median of the error after convergence, %.
    """
    err = np.min(np.abs(f_est[None, :] / slosh_frequency - 1), axis=0)
    dt = t[1] - t[0]
    need = int(round(hold / dt))
    ok = err <= tolerance
    start = int(np.searchsorted(t, t_excited))
    bad = np.concatenate([[0], np.cumsum(~ok)])
    k = np.arange(start, max(start, t.size - need))
    held = k[bad[k + need] == bad[k]]  # no sample outside the tolerance in [k, k + need)
    if held.size:
        k = int(held[0])
        return float(t[k] - t_excited), float(100 * np.median(err[k:]))
    return float("nan"), float("nan")
