"""Tests of the adaptive notch (the paper's (11)-(16)) against independent references."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from slosh.errors import InputError
from slosh.gnc.notch import (
    AdaptiveNotch,
    NotchBank,
    gate_open,
    initial_state,
    notch_function,
    notch_settings,
    notch_update,
    state_names,
)
from slosh.gnc.sections import FixedNotch

DT = 0.01
ESTIMATORS = [pytest.param(1, id="plain"), pytest.param(2, id="decimated")]


def noisy_tone(f0, duration, snr_db=10.0, seed=0, amplitude=None):
    """Unit sine (optionally times ``amplitude(t)``) plus white noise at ``snr_db``."""
    rng = np.random.default_rng(seed)
    t = np.arange(0, duration, DT)
    a = 1.0 if amplitude is None else amplitude(t)
    sigma = 10 ** (-snr_db / 20) / math.sqrt(2)
    return t, a * (np.sin(2 * np.pi * f0 * t + 1.0) + sigma * rng.standard_normal(t.size))


def track(f, u, y_m=None):
    """Run ``f`` over ``u``; return outputs, frequency and ``K0`` histories."""
    y_m = np.zeros_like(u) if y_m is None else y_m
    out = np.empty((3, u.size))
    for i, (ui, mi) in enumerate(zip(u, y_m)):
        out[:, i] = f.step(ui, mi), f.frequency, f.k0
    return out


def test_adaptive_notch_filters_with_11():
    """With adaptation frozen by a converged pure tone, y obeys (11) sample by sample."""
    f = AdaptiveNotch(DT, 0.8, decimate=1)
    t = np.arange(0, 20, DT)
    u = np.sin(2 * np.pi * 0.8 * t)
    out = track(f, u)
    k0, rho = out[2], f.settings.rho
    # Reference: the difference equation of (11) with the K0 used at each sample.
    x1 = x2 = 0.0
    k_used = np.concatenate([[-math.cos(2 * math.pi * 0.8 * DT)], k0[:-1]])
    for i, ui in enumerate(u):
        x = ui - k_used[i] * (1 + rho) * x1 - rho * x2
        assert out[0, i] == pytest.approx(x + 2 * k_used[i] * x1 + x2, abs=1e-9)
        x1, x2 = x, x1
    # The notch at the right frequency removes the tone (the passband gain is 1.01).
    assert np.sqrt(np.mean(out[0, t > 10] ** 2)) < 0.02


@pytest.mark.parametrize("decimate", ESTIMATORS)
def test_tone_in_noise_converges(decimate):
    """0.8 Hz at SNR 10 dB from 0.5 Hz: within 5 % by 5 s, within 3 % after 10 s."""
    t, u = noisy_tone(0.8, 30.0)
    freq = track(AdaptiveNotch(DT, 0.5, decimate=decimate), u)[1]
    rel = np.abs(freq / 0.8 - 1)
    assert rel[t >= 5].max() < 0.05
    assert rel[t >= 10].max() < 0.03


@pytest.mark.parametrize("decimate", ESTIMATORS)
def test_tone_over_slow_rigid_motion(decimate):
    """Rigid motion reproduced by y_m: the estimate still lands within 3 % by 10 s."""
    t, u = noisy_tone(0.8, 30.0, seed=1)
    rigid = 2 * np.sin(2 * np.pi * 0.05 * t)
    freq = track(AdaptiveNotch(DT, 0.5, decimate=decimate), u + rigid, rigid)[1]
    assert np.abs(freq[t >= 10] / 0.8 - 1).max() < 0.03


def test_prefilter_rejects_reference_model_error():
    """A reference 10 % low in gain biases the plain estimator, not the default one."""
    t, u = noisy_tone(0.8, 30.0, seed=2)
    rigid = 2 * np.sin(2 * np.pi * 0.05 * t)
    err = {m: np.abs(track(AdaptiveNotch(DT, 0.5, decimate=m), u + rigid,
                           0.9 * rigid)[1][t >= 10] / 0.8 - 1).max() for m in (1, 2)}
    assert err[2] < 0.03 < err[1]


@pytest.mark.parametrize("decimate", ESTIMATORS)
def test_chirp_is_tracked(decimate):
    """0.7 -> 1 Hz linear chirp over 100 s at SNR 10 dB: within 3 % after 10 s."""
    t = np.arange(0, 100, DT)
    rng = np.random.default_rng(3)
    u = np.sin(2 * np.pi * (0.7 * t + 0.15 * t**2 / 100)) + 0.2236 * rng.standard_normal(t.size)
    freq = track(AdaptiveNotch(DT, 0.7, decimate=decimate), u)[1]
    f_inst = 0.7 + 0.3 * t / 100
    assert np.abs(freq[t >= 10] / f_inst[t >= 10] - 1).max() < 0.03


@pytest.mark.parametrize("decimate", ESTIMATORS)
def test_amplitude_step_down_stays_converged(decimate):
    """Tone and noise drop 10x at 15 s: the estimate stays within 3 % throughout."""
    t, u = noisy_tone(0.8, 30.0, seed=4, amplitude=lambda t: np.where(t < 15, 1.0, 0.1))
    freq = track(AdaptiveNotch(DT, 0.5, decimate=decimate), u)[1]
    assert np.abs(freq[t >= 10] / 0.8 - 1).max() < 0.03


@pytest.mark.parametrize("decimate", ESTIMATORS)
def test_amplitude_step_up_reconverges(decimate):
    """Tone and noise jump 10x at 15 s: back within 3 % 5 s later, and staying.

    The jump's transient outweighs the remembered data 100:1 and pulls the
    estimate by up to 40 % for about 2 s (``docs/notch.md``); the band clamp keeps
    the notch stable meanwhile.
    """
    t, u = noisy_tone(0.8, 30.0, seed=4, amplitude=lambda t: np.where(t < 15, 1.0, 10.0))
    freq = track(AdaptiveNotch(DT, 0.5, decimate=decimate), u)[1]
    rel = np.abs(freq / 0.8 - 1)
    assert rel[(t >= 10) & (t < 15)].max() < 0.03
    assert rel[t >= 20].max() < 0.03


@pytest.mark.parametrize("decimate", ESTIMATORS)
def test_zero_input_does_not_move_estimate(decimate):
    """Zero input: output exactly 0 and the estimate exactly f_init, no NaN."""
    f = AdaptiveNotch(DT, 0.6, decimate=decimate)
    out = track(f, np.zeros(1000))
    assert np.all(out[0] == 0.0)
    assert np.all(out[1] == pytest.approx(0.6, rel=1e-12))
    assert np.all(np.isfinite(f.state)) and f.rejected == 0


@pytest.mark.parametrize("decimate", ESTIMATORS)
def test_the_estimate_holds_until_the_notch_sees_a_signal(decimate):
    """Zeros for 2 s, then a 0.8 Hz tone: gate_open (d > 0) is False and the estimate exactly f_init while the
    input is zero, and the estimator adapts from the tone's first samples on."""
    t = np.arange(0, 6, DT)
    u = np.where(t >= 2, np.sin(2 * np.pi * 0.8 * (t - 2)), 0.0)
    f = AdaptiveNotch(DT, 0.6, decimate=decimate)
    states, freq = np.empty((f.state.size, t.size)), np.empty(t.size)
    for i, ui in enumerate(u):
        f.step(ui, 0.0)
        states[:, i], freq[i] = f.state, f.frequency
    quiet = t < 2
    assert not gate_open(states[:, quiet], f.settings).any() and np.all(freq[quiet] == freq[0])
    assert freq[0] == pytest.approx(0.6, rel=1e-12)
    assert gate_open(states[:, t >= 2.1], f.settings).all() and abs(freq[-1] / 0.8 - 1) < 0.05


@pytest.mark.parametrize("decimate", ESTIMATORS)
def test_one_huge_sample_never_locks_the_notch(decimate):
    """A 1.2 Hz tone with one sample of 1e160: nothing rejected, finite output, back within 3 % in 10 s."""
    t, u = noisy_tone(1.2, 40.0, seed=12)
    u[np.searchsorted(t, 15.0)] = 1e160
    f = AdaptiveNotch(DT, 1.0, decimate=decimate)
    out = track(f, u)
    assert f.rejected == 0 and np.all(np.isfinite(out))
    assert np.abs(out[1][t >= 25] / 1.2 - 1).max() < 0.03
    assert np.sqrt(np.mean(out[0][t >= 30] ** 2)) < 0.3  # the tone is notched again


def test_a_steady_huge_tone_is_filtered_not_rejected():
    """A 1.2 Hz tone of amplitude 1e150 is saturated, not rejected, and still tracked."""
    t = np.arange(0, 30, DT)
    f = AdaptiveNotch(DT, 1.0)
    out = track(f, 1e150 * np.sin(2 * np.pi * 1.2 * t))
    assert f.rejected == 0 and np.all(np.isfinite(out))
    assert f.frequency == pytest.approx(1.2, rel=0.03)


@pytest.mark.parametrize("decimate", ESTIMATORS)
def test_nan_burst_is_rejected(decimate):
    """NaN/inf samples hold the state, repeat the last output, count, and recover."""
    t, u = noisy_tone(0.8, 30.0, seed=7)
    y_m = np.zeros_like(u)
    burst = (t >= 15) & (t < 16)
    u[burst] = np.nan
    u[np.flatnonzero(burst)[::7]] = np.inf
    y_m[np.flatnonzero(burst)[::5]] = -np.inf
    y_m[np.flatnonzero(t >= 16)[0]] = np.nan  # a bad reference alone is rejected too
    f = AdaptiveNotch(DT, 0.5, decimate=decimate)
    i0 = np.flatnonzero(burst)[0]
    for i in range(i0):
        f.step(u[i], y_m[i])
    before, y_before = f.state.copy(), f.step(u[i0 - 1], y_m[i0 - 1])
    before = f.state.copy()
    for i in np.flatnonzero(burst):
        assert f.step(u[i], y_m[i]) == y_before
        assert f.last_rejected
    counters = [state_names(f.settings).index(k) for k in ("rejected", "last_rejected")]
    np.testing.assert_array_equal(np.delete(f.state, counters), np.delete(before, counters))
    assert f.rejected == np.count_nonzero(burst)
    rest = track(f, u[~burst & (t >= 16)], y_m[~burst & (t >= 16)])
    assert f.rejected == np.count_nonzero(burst) + 1
    assert np.all(np.isfinite(rest)) and not f.last_rejected
    assert abs(f.frequency / 0.8 - 1) < 0.03


@pytest.mark.parametrize("decimate", [1, 2, 10])
def test_casadi_update_equals_numpy(decimate):
    """casadi.SX and numpy give the same states and outputs to 1e-12, NaN included."""
    s = notch_settings(DT, decimate=decimate)
    fun = notch_function(s)
    rng = np.random.default_rng(8)
    u = np.sin(2 * np.pi * 0.9 * DT * np.arange(1500)) + 0.5 * rng.standard_normal(1500)
    y_m = 0.3 * rng.standard_normal(1500)
    u[700:720] = np.nan
    y_m[800] = np.inf
    x_np = x_ca = initial_state(s, 0.5)
    for ui, mi in zip(u, y_m):
        with np.errstate(invalid="ignore"):
            x_np, y_np = notch_update(x_np, ui, mi, s)
        x_ca, y_ca = fun(x_ca, ui, mi)
        x_ca = np.asarray(x_ca).ravel()
        np.testing.assert_allclose(x_ca, x_np, rtol=1e-12, atol=1e-12)
        assert float(y_ca) == pytest.approx(float(y_np), rel=1e-12, abs=1e-12)
    assert x_np[state_names(s).index("rejected")] == 21


def test_bank_notches_two_modes():
    """Two adaptive stages in disjoint bands find 0.6 Hz and 2 Hz; a fixed stage passes."""
    t = np.arange(0, 30, DT)
    rng = np.random.default_rng(9)
    u = (np.sin(2 * np.pi * 0.6 * t) + 0.5 * np.sin(2 * np.pi * 2.0 * t)
         + 0.1 * rng.standard_normal(t.size))
    bank = NotchBank([AdaptiveNotch(DT, 0.8, f_min=0.2, f_max=1.2),
                      AdaptiveNotch(DT, 1.6, f_min=1.2, f_max=3.0),
                      FixedNotch(DT, 5.0)])
    y = np.array([bank.step(v, 0.0) for v in u])
    f1, f2, f3 = bank.frequency
    assert f1 == pytest.approx(0.6, rel=0.03) and f2 == pytest.approx(2.0, rel=0.03)
    assert f3 == 5.0
    # Both modes removed: what is left is about the (filtered) noise.
    assert np.sqrt(np.mean(y[t > 20] ** 2)) < 0.15


@pytest.mark.parametrize("bad, field", [
    (dict(rho=1.0), "notch.rho"), (dict(lam=0.0), "notch.lam"), (dict(f_min=0.0), "notch.f_min"),
    (dict(f_max=25.0), "notch.f_max"),  # above 0.4 x 50 Hz, the decimated rate
    (dict(decimate=1, f_max=50.0), "notch.f_max"), (dict(decimate=0), "notch.decimate"),
    (dict(decimate=2.5), "notch.decimate"), (dict(rho=0.5, decimate=10), "notch.rho"),
    (dict(f_min=float("nan")), "notch.f_min"), (dict(rho=True), "notch.rho")])
def test_settings_are_validated_with_one_line_naming_the_field(bad, field):
    """Unstable, aliasing or mistyped choices raise InputError ``SOURCE: FIELD = VALUE: RULE``."""
    with pytest.raises(InputError) as err:
        notch_settings(DT, source="s.toml", **bad)
    message = str(err.value)
    assert message.startswith(f"s.toml: {field} = ") and "\n" not in message
    assert isinstance(err.value, ValueError)


def test_numpy_integers_are_accepted_where_ints_are():
    s = notch_settings(DT, decimate=np.int64(2))
    assert s.decimate == 2 and s.lam_est == pytest.approx(s.lam**2, rel=1e-15)


def test_f_init_outside_the_band_and_fixed_above_nyquist_are_refused():
    with pytest.raises(InputError, match="notch.f_init = 4.0: must be inside the band"):
        AdaptiveNotch(DT, 4.0)  # outside the default band
    with pytest.raises(InputError, match=r"notch.fixed = 1000.0: must be in \(0, 50\) Hz"):
        FixedNotch(DT, 1000.0)


@settings(max_examples=40, deadline=None)
@given(u=st.lists(st.floats(-1e3, 1e3) | st.just(math.nan), min_size=1, max_size=300),
       decimate=st.sampled_from([1, 2, 5]), rho=st.floats(0.8, 0.995),
       lam=st.floats(0.9, 1.0), f_init=st.floats(0.1, 3.0))
def test_fuzz_output_finite_and_k0_stable(u, decimate, rho, lam, f_init):
    """Random bounded input, NaNs included: finite output, K0 inside the band."""
    f = AdaptiveNotch(DT, f_init, decimate=decimate, rho=rho, lam=lam)
    s = f.settings
    k_lo, k_hi = (-math.cos(2 * math.pi * fb * DT) for fb in (s.f_min, s.f_max))
    for v in u:
        assert math.isfinite(f.step(v, 0.0))
        assert -1 < k_lo - 1e-12 <= f.k0 <= k_hi + 1e-12 < 1
        assert s.f_min * (1 - 1e-9) <= f.frequency <= s.f_max * (1 + 1e-9)
