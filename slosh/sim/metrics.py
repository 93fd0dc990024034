"""Measures of a flight: slosh mechanical energy, actuator slosh-band RMS, estimator accuracy.

* **Slosh energy** ``E = sum_i 1/2 m_si (|de_i|^2 + omega_yi^2 e_yi^2 + omega_zi^2 e_zi^2)``
  with the scheduled ``m_s`` and ``omega`` (the masses as flown: the ``rigid`` case
  carries them scaled by 1e-6, so its energy is the floor of "no slosh"). The
  mean over a span, in dB re 1 J, is the measure of how much the tanks slosh.
  Its *quasi-static* part, the potential energy of the displacement's 4 s
  running mean (the slosh masses held off-centre by the lateral load of the
  wind), is the floor that no filter in the rate path moves.
* **Visibility** of the slosh, from what was flown and the true plant alone,
  not from what the estimator believes: a slosh line is visible at ``t`` when
  the spectrum of the reference error ``r = u - y_m`` over ``[t - 10 s, t]``
  (one Hann-windowed segment, :func:`scipy.signal.welch`) has a peak within 5 %
  of a true slosh pole that stands at least 10 times above the median power
  density of the band from 0.6 times the lowest to 1.4 times the highest true
  pole. Evaluated every second.
* **Actuator slosh-band RMS**: the RMS of a signal inside ``+-20 %`` of each
  mode's true slosh frequency (the union over modes), over Hann-windowed
  segments of a spectrogram (:func:`scipy.signal.spectrogram`, linear
  detrend, density scaling), averaged over the flight. It measures what the
  actuator does in the slosh band, sensor noise included: a filter that
  removes noise lowers it whether or not the slosh moves.
"""

import numpy as np
from scipy import signal as sps
from threadpoolctl import ThreadpoolController

__all__ = ["slosh_energy", "energy_parts", "running_mean", "energy_db", "QUASI_STATIC_S", "slosh_band_rms", "db",
           "estimator_accuracy", "within", "WINDOW_S", "HOP_S", "visibility", "VISIBLE_WINDOW_S", "VISIBLE_RATIO",
           "VISIBLE_TOLERANCE"]

VISIBLE_WINDOW_S = 10.0  # s: the spectrum that says whether a slosh line is visible
VISIBLE_RATIO = 10.0  # a visible line stands this many times above the band's median power density
VISIBLE_TOLERANCE = 0.05  # and lies this close to a true slosh pole

WINDOW_S = 8.0  # s: resolves 0.125 Hz, a sixth of the band at 0.7 Hz
QUASI_STATIC_S = 4.0  # s: several periods of the slosh (0.5-1.5 Hz), short against the wind's change
HOP_S = 2.0

_BLAS = ThreadpoolController()  # inspected once: each threadpool_limits() scans the loaded libraries again


def db(x):
    """``20 log10(x)`` of an amplitude.

    Parameters
    ----------
    x : float

    Returns
    -------
    float
    """
    return float(20 * np.log10(x))


def slosh_energy(displacement, velocity, slosh_mass, omega_y, omega_z):
    """Slosh mechanical energy at each sample.

    Parameters
    ----------
    displacement, velocity : ndarray, shape ``(2 * modes, N)``
        ``e_y1, e_z1, e_y2, ...`` and their rates (the plant's state order), m and m/s.
    slosh_mass : ndarray, shape ``(modes, N)``
        kg, as flown.
    omega_y, omega_z : ndarray, shape ``(modes, N)``
        Scheduled natural frequencies, rad/s.

    Returns
    -------
    ndarray, shape ``(N,)``
        J.
    """
    e, de = np.asarray(displacement, float), np.asarray(velocity, float)
    kinetic = de[0::2] ** 2 + de[1::2] ** 2
    potential = omega_y**2 * e[0::2] ** 2 + omega_z**2 * e[1::2] ** 2
    return np.sum(0.5 * slosh_mass * (kinetic + potential), axis=0)


def energy_parts(displacement, velocity, slosh_mass, omega_y, omega_z, n):
    """Slosh energy, its quasi-static part and its oscillating part at each sample.

    The quasi-static part is the spring energy of each displacement's running
    mean over ``n`` samples (the offset under the wind's load, which no
    rate-path filter moves); the oscillating part is the energy of each
    displacement less that mean, with the velocity as flown (what a notch can
    damp).

    Parameters
    ----------
    displacement, velocity : ndarray, shape ``(2 * modes, N)``
    slosh_mass, omega_y, omega_z : ndarray, shape ``(modes, N)``
        As :func:`slosh_energy`.
    n : int
        Samples of the running mean (:data:`QUASI_STATIC_S` over the step).

    Returns
    -------
    total, quasi_static, oscillating : ndarray, shape ``(N,)``
        J.
    """
    e = np.asarray(displacement, float)
    mean = running_mean(e, n)
    return (slosh_energy(e, velocity, slosh_mass, omega_y, omega_z),
            slosh_energy(mean, 0 * e, slosh_mass, omega_y, omega_z),
            slosh_energy(e - mean, velocity, slosh_mass, omega_y, omega_z))


def running_mean(signal, n):
    """Centred running mean over ``n`` samples, per row (shorter windows at the ends).

    Parameters
    ----------
    signal : ndarray, shape ``(rows, N)``
    n : int

    Returns
    -------
    ndarray, shape ``(rows, N)``
    """
    x = np.asarray(signal, float)
    kernel, size, start = np.ones(n), x.shape[1], (n - 1) // 2
    # the centred part of the full convolution: NumPy's mode="same" is as long as the longer input, and a
    # window longer than the flight (a flight shorter than QUASI_STATIC_S) would lengthen the signal

    def centred(row):
        return np.convolve(row, kernel, mode="full")[start:start + size]

    count = centred(np.ones(size))
    return np.array([centred(row) / count for row in x])


def energy_db(energy):
    """Mean of an energy history in dB re 1 J, ``10 log10(mean(E) / 1 J)``.

    Parameters
    ----------
    energy : ndarray, shape ``(N,)``

    Returns
    -------
    float
    """
    return float(10 * np.log10(np.mean(energy)))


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
        Same unit as ``signal``; NaN when the span is shorter than one window.
    """
    dt = t[1] - t[0]
    n = int(round(WINDOW_S / dt))
    hop = int(round(HOP_S / dt))
    start = 0 if t_min is None else int(np.searchsorted(t, t_min))
    x = np.asarray(signal, float)[start:]
    if x.size < n:
        return float("nan")
    # one BLAS thread: the detrend's least squares on one window per column is small, and a
    # multithreaded BLAS runs it ten times slower on a busy machine
    with _BLAS.limit(limits=1, user_api="blas"):
        freqs, _, density = sps.spectrogram(x, fs=1 / dt, window="hann", nperseg=n, noverlap=n - hop,
                                            detrend="linear", scaling="density", mode="psd")  # (freqs, windows)
    f_slosh = np.asarray(slosh_frequency, float)[:, start:]
    # (modes, windows): each window's mean slosh frequency
    centre = np.lib.stride_tricks.sliding_window_view(f_slosh, n, axis=1)[:, ::hop].mean(axis=2)[:, :density.shape[1]]
    band = ((freqs[None, :, None] >= 0.8 * centre[:, None, :]) & (freqs[None, :, None] <= 1.2 * centre[:, None, :]))
    powers = np.sum(density * band.any(axis=0), axis=0) * (freqs[1] - freqs[0])
    return float(np.sqrt(np.mean(powers)))


def within(f_est, slosh_frequency, tolerance):
    """Whether the estimate is within ``tolerance`` of the nearest mode at each sample.

    Parameters
    ----------
    f_est : ndarray, shape ``(N,)``
    slosh_frequency : ndarray, shape ``(modes, N)``
    tolerance : float
        Relative.

    Returns
    -------
    ndarray of bool, shape ``(N,)``
    """
    return np.min(np.abs(f_est[None, :] / slosh_frequency - 1), axis=0) <= tolerance


def estimator_accuracy(t, f_est, slosh_frequency, t_excited, tolerance=0.03, hold=5.0):
    """Convergence time and median error of a frequency estimate.

    The error at each instant is relative to the nearest mode's true frequency.
    Convergence is the first time after ``t_excited`` from which the error stays
    within ``tolerance`` for ``hold`` seconds.

    Parameters
    ----------
    t : ndarray, shape ``(N,)``
    f_est : ndarray, shape ``(N,)``
    slosh_frequency : ndarray, shape ``(modes, N)``
    t_excited : float
        Start of the clock, s.
    tolerance : float
    hold : float
        s.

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


def visibility(t, reference_error, slosh_frequency, step_s=1.0):
    """When a slosh line is visible in the reference error (module docstring).

    Parameters
    ----------
    t : ndarray, shape ``(N,)``
        Step times, s (uniform).
    reference_error : ndarray, shape ``(N,)``
        ``r = u - y_m`` as flown.
    slosh_frequency : ndarray, shape ``(modes, N)``
        The true plant's slosh poles, Hz.
    step_s : float
        Spacing of the tests, s.

    Returns
    -------
    dict
        ``t`` (test times, ``(M,)``), ``visible`` (bool, ``(M,)``), ``first_s``
        (the first visible time, NaN if never) and ``share`` (the share of the
        tests that see a line; NaN without a test).
    """
    dt = t[1] - t[0] if t.size > 1 else 1.0
    n = int(round(VISIBLE_WINDOW_S / dt))
    ends = np.arange(n, t.size + 1, max(1, int(round(step_s / dt))))
    if ends.size == 0:
        return {"t": np.empty(0), "visible": np.zeros(0, bool), "first_s": float("nan"), "share": float("nan")}
    r = np.nan_to_num(np.asarray(reference_error, float))
    segments = np.lib.stride_tricks.sliding_window_view(r, n)[ends - n]
    freq, psd = sps.welch(segments, fs=1 / dt, window="hann", nperseg=n, axis=-1)
    poles = np.asarray(slosh_frequency, float)[:, ends - 1].T  # (M, modes)
    lo, hi = 0.6 * poles.min(axis=1), 1.4 * poles.max(axis=1)
    band = (freq[None, :] >= lo[:, None]) & (freq[None, :] <= hi[:, None])
    floor = np.array([np.median(p[b]) if b.any() else np.nan for p, b in zip(psd, band)])
    near = (np.abs(freq[None, :, None] / poles[:, None, :] - 1) <= VISIBLE_TOLERANCE).any(axis=2) & band
    # a peak: a local maximum of the spectrum
    peak = np.zeros_like(near)
    peak[:, 1:-1] = (psd[:, 1:-1] >= psd[:, :-2]) & (psd[:, 1:-1] >= psd[:, 2:])
    visible = (near & peak & (psd >= VISIBLE_RATIO * floor[:, None])).any(axis=1)
    times = t[ends - 1]
    return {"t": times, "visible": visible, "first_s": float(times[np.argmax(visible)]) if visible.any() else
            float("nan"), "share": float(np.mean(visible))}
