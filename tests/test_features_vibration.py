"""Vibration features against closed forms (sines of known amplitude and frequency) and
against numpy / scipy on random signals; every expected value is built here, without the
code under test."""

import warnings

import numpy as np
import pytest
import scipy.signal
import scipy.stats
import torch

from trav_nets.features import (
    SARVADEVABHATLA_COEFFICIENTS_PER_AXIS,
    VIBRATION_STAT_NAMES,
    amplitude_distance,
    band_power,
    crest_factor,
    fourier_features,
    fourier_frequencies_hz,
    kurtosis,
    rms,
    skewness,
    spectrogram,
    spectrogram_frequencies_hz,
    standard_deviation,
    vibration_cost,
    vibration_stats,
)

RATE = 100.0


def sine(amplitude, freq_hz, n, rate=RATE, phase=0.0, offset=0.0):
    t = np.arange(n) / rate
    return offset + amplitude * np.sin(2 * np.pi * freq_hz * t + phase)


def as_windows(*channels):
    """(1, C, T) float64 tensor from C 1-D arrays."""
    return torch.tensor(np.stack(channels)[None], dtype=torch.float64)


def random_windows(n=5, c=3, t=170, seed=0, offset=9.81):
    rng = np.random.default_rng(seed)
    x = offset + rng.standard_normal((n, c, t)) * rng.uniform(0.1, 2.0, (n, c, 1))
    x += rng.standard_t(3, (n, c, t)) * 0.2  # heavy tails: kurtosis well away from 3
    x += np.cumsum(rng.standard_normal((n, c, t)), axis=-1) * 0.05  # skew and low frequencies
    return x


# ---------------------------------------------------------------- Sarvadevabhatla Fourier


def test_sarvadevabhatla_feature_count_is_267_over_three_axes():
    assert 3 * SARVADEVABHATLA_COEFFICIENTS_PER_AXIS == 267
    out = fourier_features(torch.zeros(2, 3, 170))
    assert out.shape == (2, 267)


def test_fourier_amplitude_spectrum_of_sines_closed_form():
    # 176 samples = the 89-bin grid exactly; bin k at k * 100 / 176 Hz
    n = 176
    k1, a1 = 12, 0.7
    x = sine(a1, k1 * RATE / n, n, offset=9.81)
    nyq = 0.3 * np.cos(np.pi * np.arange(n))  # amplitude 0.3 at Nyquist (bin 88)
    out = fourier_features(as_windows(x, nyq, np.zeros(n))).reshape(3, 89).numpy()
    expected = np.zeros((3, 89))
    expected[0, 0], expected[0, k1] = 9.81, a1
    expected[1, 88] = 0.3
    np.testing.assert_allclose(out, expected, atol=1e-12)
    freqs = fourier_frequencies_hz(n, RATE)
    assert freqs[k1] == pytest.approx(12 * 100 / 176) and freqs[-1] == pytest.approx(50.0)


@pytest.mark.parametrize("t", [170, 176, 300])
def test_fourier_matches_numpy_fft(t):
    x = random_windows(n=4, c=3, t=t)
    n_fft = max(t, 176)  # 1.7 s at 100 Hz is zero-padded to the 89-bin grid; longer kept
    ref = np.abs(np.fft.rfft(x, n=n_fft, axis=-1))[..., :89] / t
    ref[..., 1:] *= 2.0
    if n_fft == 176:
        ref[..., 88] /= 2.0  # the Nyquist bin has no conjugate twin
    out = fourier_features(torch.tensor(x))
    np.testing.assert_allclose(out.numpy(), ref.reshape(4, 3 * 89), rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(
        fourier_frequencies_hz(t, RATE), np.fft.rfftfreq(n_fft, 1 / RATE)[:89], rtol=1e-12
    )


def test_fourier_other_coefficient_counts_and_float32():
    x = random_windows(n=2, c=2, t=64)
    ref = np.abs(np.fft.rfft(x, axis=-1))[..., :10] / 64
    ref[..., 1:] *= 2.0
    out = fourier_features(torch.tensor(x, dtype=torch.float32), n_coefficients=10)
    assert out.dtype == torch.float32 and out.shape == (2, 20)
    np.testing.assert_allclose(out.numpy(), ref.reshape(2, 20), rtol=1e-4, atol=1e-5)
    with pytest.raises(ValueError, match="n_coefficients"):
        fourier_features(torch.tensor(x), n_coefficients=0)


# ---------------------------------------------------------------- TNUD eq. 10


def test_amplitude_distance_closed_form_and_numpy():
    # a sine sampled at its peaks (4 samples a period): max - min = 2 A
    x = sine(1.25, RATE / 4, 40, phase=np.pi / 2, offset=9.81)
    assert amplitude_distance(as_windows(x)).item() == pytest.approx(2.5, abs=1e-12)
    r = random_windows()
    np.testing.assert_allclose(
        amplitude_distance(torch.tensor(r)).numpy(), np.ptp(r, axis=-1), rtol=1e-12
    )


# ---------------------------------------------------------------- statistics


def test_statistics_of_a_sine_closed_form():
    a = 0.8
    x = sine(a, 10.0, 170, phase=np.pi / 2)  # 10 samples a period, 17 periods, peaks sampled
    w = as_windows(x, x + 3.0)
    assert rms(w)[0, 0].item() == pytest.approx(a / np.sqrt(2), rel=1e-12)
    assert crest_factor(w)[0, 0].item() == pytest.approx(np.sqrt(2), rel=1e-12)
    np.testing.assert_allclose(standard_deviation(w)[0].numpy(), a / np.sqrt(2), rtol=1e-12)
    np.testing.assert_allclose(kurtosis(w)[0].numpy(), 1.5, rtol=1e-12)  # Pearson, offset-free
    np.testing.assert_allclose(skewness(w)[0].numpy(), 0.0, atol=1e-12)
    # with an offset of 3: rms^2 = 9 + a^2 / 2, peak 3 + a
    assert rms(w)[0, 1].item() == pytest.approx(np.sqrt(9 + a * a / 2), rel=1e-12)
    assert crest_factor(w)[0, 1].item() == pytest.approx((3 + a) / np.sqrt(9 + a * a / 2))


def test_kurtosis_of_a_square_wave_is_one_and_skew_of_a_pulse_train():
    square = np.tile([1.0, 1.0, -1.0, -1.0], 40)
    assert kurtosis(as_windows(square)).item() == pytest.approx(1.0, rel=1e-12)
    # one sample of 1 in every n, else 0: skew = (1 - 2p) / sqrt(p (1 - p)), p = 1/n
    n = 10
    pulses = np.tile(np.eye(1, n)[0], 17)
    p = 1 / n
    assert skewness(as_windows(pulses)).item() == pytest.approx(
        (1 - 2 * p) / np.sqrt(p * (1 - p)), rel=1e-12
    )


@pytest.mark.parametrize(
    "dtype,rtol,atol", [(torch.float64, 1e-10, 0.0), (torch.float32, 2e-3, 1e-4)]
)
def test_statistics_match_numpy_and_scipy(dtype, rtol, atol):
    x = random_windows(n=6, c=4, t=170, seed=3)
    w = torch.tensor(x, dtype=dtype)
    r = np.sqrt(np.mean(x**2, axis=-1))
    refs = {
        "rms": r,
        "std": np.std(x, axis=-1),
        "kurtosis": scipy.stats.kurtosis(x, axis=-1, fisher=False, bias=True),
        "skewness": scipy.stats.skew(x, axis=-1, bias=True),
        "crest_factor": np.max(np.abs(x), axis=-1) / r,
        "amplitude_distance": np.max(x, axis=-1) - np.min(x, axis=-1),
    }
    singles = {
        "rms": rms,
        "std": standard_deviation,
        "kurtosis": kurtosis,
        "skewness": skewness,
        "crest_factor": crest_factor,
        "amplitude_distance": amplitude_distance,
    }
    stats = vibration_stats(w)
    assert stats.shape == (6, 4, 6) and stats.dtype == dtype
    assert tuple(refs) == VIBRATION_STAT_NAMES
    for i, name in enumerate(VIBRATION_STAT_NAMES):
        got, single = stats[..., i].numpy(), singles[name](w).numpy()
        np.testing.assert_allclose(got, refs[name], rtol=rtol, atol=atol, err_msg=name)
        np.testing.assert_allclose(single, refs[name], rtol=rtol, atol=atol, err_msg=name)


def test_constant_channel_has_undefined_shape_statistics_like_scipy():
    x = np.stack([np.full(170, 9.81), sine(0.5, 10.0, 170)])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # scipy warns about the constant row
        ref_k = scipy.stats.kurtosis(x, axis=-1, fisher=False, bias=True)
    for dtype in (torch.float64, torch.float32):
        k = kurtosis(torch.tensor(x[None], dtype=dtype))[0].numpy()
        s = skewness(torch.tensor(x[None], dtype=dtype))[0].numpy()
        assert np.isnan(ref_k[0]) and np.isnan(k[0]) and np.isnan(s[0])
        assert k[1] == pytest.approx(ref_k[1], rel=1e-4)
    assert torch.isnan(crest_factor(torch.zeros(1, 1, 10))).all()


# ---------------------------------------------------------------- band power


def test_band_power_of_sines_inside_and_outside_the_band():
    n = 200  # 0.5 Hz bins at 100 Hz
    a = 1.5
    cases = {
        10.0: a * a / 2,  # inside: the sine's mean square
        30.0: a * a / 2,  # on the upper edge: inside
        1.0: a * a / 2,  # on the lower edge: inside
        40.0: 0.0,  # above
        0.5: 0.0,  # below
    }
    for f, expected in cases.items():
        x = sine(a, f, n, offset=9.81)  # the offset (gravity) is removed
        got = band_power(as_windows(x), RATE).item()
        assert got == pytest.approx(expected, abs=1e-12), f
    both = sine(a, 10.0, n) + sine(2.0, 40.0, n, phase=0.3)
    assert band_power(as_windows(both), RATE).item() == pytest.approx(a * a / 2, rel=1e-12)
    # the whole band: Parseval, the variance of the signal
    assert band_power(as_windows(both), RATE, (0.0, 50.0)).item() == pytest.approx(
        np.var(both), rel=1e-12
    )


@pytest.mark.parametrize("t,rate,band", [(170, 100.0, (1.0, 30.0)), (85, 50.0, (1.0, 30.0))])
def test_band_power_matches_scipy_periodogram(t, rate, band):
    x = random_windows(n=4, c=3, t=t, seed=5)
    f, pxx = scipy.signal.periodogram(
        x, fs=rate, window="boxcar", detrend="constant", scaling="density", axis=-1
    )
    inside = (f >= band[0]) & (f <= band[1])
    ref = pxx[..., inside].sum(axis=-1) * (f[1] - f[0])
    got = band_power(torch.tensor(x), rate, band)
    np.testing.assert_allclose(got.numpy(), ref, rtol=1e-10)
    got32 = band_power(torch.tensor(x, dtype=torch.float32), rate, band)
    np.testing.assert_allclose(got32.numpy(), ref, rtol=1e-4)


def test_band_power_rejects_bad_bands():
    w = torch.zeros(1, 1, 200)
    with pytest.raises(ValueError, match="holds no frequency bin"):
        band_power(w, RATE, (1.1, 1.4))
    with pytest.raises(ValueError, match="band_hz"):
        band_power(w, RATE, (30.0, 1.0))
    with pytest.raises(ValueError, match="rate_hz"):
        band_power(w, 0.0)


# ---------------------------------------------------------------- spectrogram


@pytest.mark.parametrize("n_fft,hop", [(32, 8), (64, 16), (50, 7)])
def test_spectrogram_matches_scipy_stft_with_hamming(n_fft, hop):
    x = random_windows(n=3, c=4, t=170, seed=7)
    _, _, z = scipy.signal.stft(
        x,
        fs=RATE,
        window="hamming",
        nperseg=n_fft,
        noverlap=n_fft - hop,
        boundary=None,
        padded=False,
        detrend=False,
        axis=-1,
    )
    ref = np.abs(z)
    got = spectrogram(torch.tensor(x), n_fft=n_fft, hop_length=hop)
    assert got.shape == (3, 4, n_fft // 2 + 1, 1 + (170 - n_fft) // hop) == ref.shape
    np.testing.assert_allclose(got.numpy(), ref, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(
        spectrogram_frequencies_hz(n_fft, RATE), np.fft.rfftfreq(n_fft, 1 / RATE)
    )


def test_spectrogram_of_a_sine_on_a_bin_closed_form():
    # periodic Hamming h = 0.54 - 0.46 cos: a sine on bin k reads A/2 there and
    # A/2 * 0.23 / 0.54 on each neighbour, nothing elsewhere
    n_fft, k, a = 32, 5, 2.0
    x = sine(a, k * RATE / n_fft, 170)
    s = spectrogram(as_windows(x), n_fft=n_fft, hop_length=8)[0, 0].numpy()
    expected = np.zeros(n_fft // 2 + 1)
    expected[k] = a / 2
    expected[[k - 1, k + 1]] = a / 2 * 0.23 / 0.54
    np.testing.assert_allclose(s, np.repeat(expected[:, None], s.shape[1], 1), atol=1e-12)


def test_spectrogram_rejects_bad_sizes():
    with pytest.raises(ValueError, match="n_fft"):
        spectrogram(torch.zeros(1, 2, 20), n_fft=32)
    with pytest.raises(ValueError, match="hop_length"):
        spectrogram(torch.zeros(1, 2, 40), n_fft=32, hop_length=0)
    assert spectrogram(torch.zeros(0, 2, 40), n_fft=32).shape == (0, 2, 17, 2)


# ---------------------------------------------------------------- cost and input checks


def test_vibration_cost_kinds():
    x = random_windows(n=4, c=1, t=170)[:, 0]
    np.testing.assert_allclose(
        vibration_cost(torch.tensor(x), RATE, "amplitude_distance").numpy(), np.ptp(x, axis=-1)
    )
    f, pxx = scipy.signal.periodogram(x, fs=RATE, detrend="constant", axis=-1)
    ref = pxx[:, (f >= 1) & (f <= 30)].sum(-1) * (f[1] - f[0])
    np.testing.assert_allclose(
        vibration_cost(torch.tensor(x), RATE, "band_power").numpy(), ref, rtol=1e-10
    )
    with pytest.raises(ValueError, match="kind must be one of"):
        vibration_cost(torch.tensor(x), RATE, "rms")
    with pytest.raises(ValueError, match=r"\(N, T\)"):
        vibration_cost(torch.tensor(x[:, None]), RATE)


@pytest.mark.parametrize(
    "fn", [fourier_features, amplitude_distance, rms, kurtosis, vibration_stats, spectrogram]
)
def test_bad_windows_name_the_function_and_the_shape(fn):
    with pytest.raises(ValueError, match=rf"{fn.__name__}: windows must be a \(N, C, T\)"):
        fn(torch.zeros(4, 170))
    with pytest.raises(ValueError, match=rf"{fn.__name__}: windows must be floating"):
        fn(torch.zeros(1, 3, 170, dtype=torch.int64))
