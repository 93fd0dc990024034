"""Tests of the second-order sections: the notch (11) as a section, against independent references."""

import math

import numpy as np
from scipy import signal

from slosh.gnc.sections import FixedNotch

DT = 0.01


def test_fixed_notch_matches_freqz_of_11():
    """Impulse response FFT equals (11) by scipy.signal.freqz to 1e-9; zero at f."""
    f_n, rho = 0.8, 0.98
    k0 = -math.cos(2 * math.pi * f_n * DT)
    b, a = [1, 2 * k0, 1], [1, k0 * (1 + rho), rho]
    notch = FixedNotch(DT, f_n, rho)
    n = 1 << 14  # poles at radius sqrt(rho): the tail after n samples is ~1e-72
    h = np.array([notch.step(1.0 if i == 0 else 0.0) for i in range(n)])
    w, ref = signal.freqz(b, a, worN=n, whole=True)
    np.testing.assert_allclose(np.fft.fft(h), ref, rtol=0, atol=1e-9)
    _, at_zero = signal.freqz(b, a, worN=[2 * math.pi * f_n * DT])
    assert abs(at_zero[0]) < 1e-12
    # The paper's form: gain 2 / (1 + rho) far from the notch.
    _, far = signal.freqz(b, a, worN=[0.0, math.pi])
    np.testing.assert_allclose(abs(far), 2 / (1 + rho), rtol=1e-12)
