"""The slosh estimator on signals whose answer is known: a line at a known scale, a hump, a burst, noise."""

import numpy as np
import pytest

from slosh.gnc.estimator import CONFIRM, DEADBAND, SCALES, WINDOW_S, ScaleEstimator

DT = 0.01
T = np.arange(0, 70, DT)
PRIOR = np.vstack([0.7 + 0.3 * T / T[-1], 0.8 + 0.4 * T / T[-1]])  # two scheduled poles, drifting as tanks drain


def phase(f):
    return 2 * np.pi * np.cumsum(f) * DT


def fly(signal, estimator=None):
    """Feed ``signal`` chunk by chunk as the closed loop does; the scale after each update."""
    est = estimator or ScaleEstimator(PRIOR, DT, 1)
    history = []
    for k in range(100, T.size + 1, 100):
        history.append(float(est.update(k, signal[None, :k])[0]))
    return np.array(history), est


def tone(scale, pole=0, amplitude=1.0, start=0.0, stop=np.inf):
    on = (T >= start) & (T < stop)
    return amplitude * np.sin(scale * phase(PRIOR[pole])) * on


def noise(seed=0, sigma=1.0):
    return np.random.default_rng(seed).normal(scale=sigma, size=T.size)


@pytest.mark.parametrize("scale", [1.3, 0.7, 1.12, 0.88])
def test_a_line_at_a_scale_of_one_pole_is_acquired_and_followed(scale):
    """A drifting line at ``scale`` times the one scheduled pole, in white noise: the estimate is that scale."""
    one = ScaleEstimator(PRIOR[:1], DT, 1)
    history, _ = fly(tone(scale, amplitude=0.5) + noise(), one)
    t = np.arange(1, history.size + 1)
    acquired = t[np.argmax(np.abs(history / scale - 1) < 0.03)]
    # the window fills in 20 s; then three updates confirm a new line
    assert acquired <= WINDOW_S + CONFIRM + 2
    assert np.all(np.abs(history[t >= acquired] / scale - 1) < 0.02)


@pytest.mark.parametrize("scale, pole", [(1.3, 0), (0.7, 0), (1.25, 1), (0.65, 1)])
def test_with_two_poles_one_of_the_estimated_poles_sits_on_the_line(scale, pole):
    """One line cannot say which tank it is: the scale puts one of the scheduled poles on it, and stays within the
    deadband of it (read as the other tank's, the held scale drifts with the two poles' ratio, 5 % over 70 s here)."""
    history, _ = fly(tone(scale, pole, amplitude=0.5) + noise())
    line = scale * PRIOR[pole][99::100]
    error = np.min(np.abs(history[None, :] * PRIOR[:, 99::100] / line - 1), axis=0)
    assert np.all(error[int(WINDOW_S) + CONFIRM + 6:] < DEADBAND)


def test_a_line_within_the_deadband_leaves_the_prior_and_one_beyond_it_is_taken():
    """In closed loop a slosh line sits a few per cent off its open-loop pole: that does not move the estimate."""
    one = ScaleEstimator(PRIOR[:1], DT, 1)
    assert np.all(fly(tone(1.03, amplitude=0.5) + noise(), one)[0] == 1.0)
    assert abs(fly(tone(1.06, amplitude=0.5) + noise(), ScaleEstimator(PRIOR[:1], DT, 1))[0][-1] - 1.06) < 0.01


def test_a_line_where_the_closed_loop_puts_it_is_read_as_the_model_error():
    """The loop moves a line off its pole by a ratio that depends on the model error (here 1 + 0.1 (s - 1), so 1.02
    at s = 1.2): given that ratio, the line at 1.2 x 1.02 times the pole reads s = 1.2, and without it 1.224."""
    one = PRIOR[:1]
    ratio = np.broadcast_to((1 + 0.1 * (SCALES - 1))[None, :, None], (1, SCALES.size, T.size))
    line = tone(1.2 * 1.02, amplitude=0.5) + noise()
    informed, _ = fly(line, ScaleEstimator(one, DT, 1, line_ratio=ratio))
    naive, _ = fly(line, ScaleEstimator(one, DT, 1))
    assert abs(informed[-1] - 1.2) < 0.004
    assert abs(naive[-1] - 1.224) < 0.004


@pytest.mark.parametrize("seed", range(3))
def test_white_noise_alone_leaves_the_prior_whatever_the_seed(seed):
    history, _ = fly(noise(10 + seed))
    assert np.all(history == 1.0)


def test_a_broad_hump_is_not_a_line():
    """The rigid loop's answer to wind: noise through a resonance of damping 0.3 at 0.68 Hz (0.8 times the
    prior's middle), standing far above the floor; the same power as a line is acquired."""
    from scipy import signal

    w = 2 * np.pi * 0.68
    b, a = signal.bilinear([w**2], [1, 2 * 0.3 * w, w**2], fs=1 / DT)
    hump = signal.lfilter(b, a, noise(4, 50.0))
    history, _ = fly(hump + noise(5))
    assert np.all(history == 1.0)
    line = 0.8 * PRIOR[0][99::100]
    scales, _ = fly(tone(0.8, amplitude=np.std(hump) * np.sqrt(2)) + noise(5))
    assert np.min(np.abs(scales[-1] * PRIOR[:, -1] / line[-1] - 1)) < 0.03


def test_a_burst_of_a_few_seconds_is_not_acquired():
    """The loop ringing after a gust lasts a few seconds; a slosh line lasts tens."""
    history, _ = fly(tone(1.3, amplitude=1.0, start=40, stop=42) + noise(6))
    assert np.all(history == 1.0)


def test_the_scale_depends_on_the_past_only_and_not_on_the_batch():
    """Causal: the scale after step k is the same whatever follows; a flight's scale is its own in a batch."""
    base = tone(1.3, amplitude=0.3) + noise(8)
    changed = base.copy()
    changed[4000:] = noise(9)[4000:]
    a, _ = fly(base)
    b, _ = fly(changed)
    np.testing.assert_array_equal(a[:40], b[:40])
    batch = ScaleEstimator(PRIOR, DT, 2)
    both = np.vstack([base, noise(3)])
    scales = [batch.update(k, both[:, :k]).copy() for k in range(100, T.size + 1, 100)]
    np.testing.assert_allclose(np.array(scales)[:, 0], a, rtol=1e-12)  # the batch's matrix product rounds alike
    np.testing.assert_array_equal(np.array(scales)[:, 1], 1.0)
