import warnings

import numpy as np
import pytest
import scipy.signal
from numpy.testing import assert_allclose

from acbb_sim.physics.spectra import (
    amplitude_spectrum,
    comparison_metrics,
    crest_factor,
    harmonic_energy,
    kurtogram,
    kurtogram_band,
    kurtosis,
    prewhiten,
    rms,
    spectral_peak,
    squared_envelope_spectrum,
)

FS = 51_200.0


def _t(n, fs=FS):
    return np.arange(n) / fs


# --- amplitude spectrum ---------------------------------------------------------------------------


@pytest.mark.parametrize("window", ["hann", "flattop", None])
def test_amplitude_spectrum_on_bin_sine_reads_its_amplitude(window):
    n = 4096  # bin 12.5 Hz: 1 kHz is bin 80
    x = 3.0 * np.sin(2 * np.pi * 1000.0 * _t(n))
    freqs, amp = amplitude_spectrum(x, FS, window=window)
    assert freqs.shape == amp.shape == (n // 2 + 1,)
    k = np.argmax(amp)
    assert freqs[k] == 1000.0
    assert_allclose(amp[k], 3.0, rtol=0.01)


def test_amplitude_spectrum_dc_and_batch_axes():
    n = 1024
    t = _t(n)
    x = np.stack([2.0 + 0 * t, 0.5 * np.cos(2 * np.pi * 50 * FS / n * t)])[None]  # (1, 2, n)
    freqs, amp = amplitude_spectrum(x, FS, window=None)
    assert amp.shape == (1, 2, n // 2 + 1)
    assert_allclose(amp[0, 0, 0], 2.0)  # DC is not doubled
    assert_allclose(amp[0, 1, 50], 0.5)
    assert_allclose(freqs[1], FS / n)


# --- squared envelope spectrum --------------------------------------------------------------------


def _am_signal(n=51_200, fc=8000.0, fm=137.0, m=0.5):
    t = _t(n)
    return (1 + m * np.cos(2 * np.pi * fm * t)) * np.cos(2 * np.pi * fc * t)


@pytest.mark.parametrize("band", [None, (5000.0, 11000.0)])
def test_ses_of_am_carrier_peaks_at_modulation_frequency(band):
    x = _am_signal() + 0.2 * np.random.default_rng(0).standard_normal(51_200)
    freqs, ses = squared_envelope_spectrum(x, FS, band=band)
    df = freqs[1] - freqs[0]
    assert abs(spectral_peak(freqs, ses, 20.0, 2000.0) - 137.0) <= df
    # Normalisation: |x_a|^2 = (1 + m cos)^2 contains 2 m cos(w_m t), read as m = 0.5 at f_m.
    assert_allclose(ses[np.argmin(np.abs(freqs - 137.0))], 0.5, rtol=0.05)


def test_ses_window_keeps_a_line_between_two_bins():
    # fm 137.5 Hz falls half-way between the 1 Hz bins of 1 s: unwindowed it spreads over the two (scalloping of a
    # boxcar, 3.9 dB), under a Hann window it reads nearer its height (1.4 dB); the window's gain is divided out
    x = _am_signal(fm=137.5)
    freqs, plain = squared_envelope_spectrum(x, FS)
    _, hann = squared_envelope_spectrum(x, FS, window="hann")
    near = np.abs(freqs - 137.5) < 1.0
    assert plain[near].max() == pytest.approx(0.5 * 0.637, rel=0.05)  # sinc(1/2) = 2/pi
    assert hann[near].max() == pytest.approx(0.5 * 0.849, rel=0.05)  # Hann's scalloping at half a bin
    assert np.array_equal(plain, squared_envelope_spectrum(x, FS, window=None)[1])


@pytest.mark.parametrize(
    "band, match",
    [
        ((0.0, 1000.0), "band"),
        ((2000.0, 1000.0), "band"),
        ((1000.0, FS / 2), "fs/2"),
        ((1000.0,), "pair"),
    ],
)
def test_ses_invalid_band_raises(band, match):
    with pytest.raises(ValueError, match=match):
        squared_envelope_spectrum(_am_signal(4096), FS, band=band)


def test_ses_of_impulse_train_through_resonance_peaks_at_repetition_rate():
    # Impulses every 512 samples (100 Hz) ring a 5 kHz, zeta = 0.05 resonance: a localised-fault signature
    # whose SES shows the repetition rate (Randall & Antoni 2011).
    n, f_rep, fn, zeta = 51_200, 100.0, 5000.0, 0.05
    train = np.zeros(n)
    train[:: int(FS / f_rep)] = 1.0
    th = _t(1024)
    wn = 2 * np.pi * fn
    h = np.exp(-zeta * wn * th) * np.sin(wn * np.sqrt(1 - zeta**2) * th)
    x = np.convolve(train, h)[:n] + 0.05 * np.random.default_rng(1).standard_normal(n)
    for band in (None, (3000.0, 7000.0)):
        freqs, ses = squared_envelope_spectrum(x, FS, band=band)
        assert spectral_peak(freqs, ses, 20.0, 1000.0) == pytest.approx(f_rep, abs=freqs[1])
        assert harmonic_energy(freqs, ses, f_rep) > 10 * harmonic_energy(freqs, ses, 137.0)


# --- peaks and harmonics --------------------------------------------------------------------------


def test_spectral_peak_and_harmonic_energy_on_constructed_spectrum():
    freqs = np.arange(0.0, 1000.0, 1.0)
    spec = np.zeros_like(freqs)
    spec[[100, 200, 300, 400]] = [4.0, 3.0, 2.0, 1.0]
    spec[202] = 0.5  # inside the default +-2-bin tolerance of 2 f0
    spec[150] = 10.0  # not a harmonic
    assert spectral_peak(freqs, spec, 0.0, 999.0) == 150.0
    assert spectral_peak(freqs, spec, 160.0, 999.0) == 200.0
    assert harmonic_energy(freqs, spec, 100.0) == pytest.approx(4 + 3 + 0.5 + 2)
    assert harmonic_energy(freqs, spec, 100.0, n_harmonics=4, tol_hz=0.0) == pytest.approx(10.0)
    batch = np.stack([spec, 2 * spec])
    assert_allclose(spectral_peak(freqs, batch, 160.0, 999.0), [200.0, 200.0])
    assert_allclose(harmonic_energy(freqs, batch, 100.0), [9.5, 19.0])
    with pytest.raises(ValueError, match="no bin"):
        spectral_peak(freqs, spec, 2000.0, 3000.0)
    with pytest.raises(ValueError, match="f0"):
        harmonic_energy(freqs, spec, 0.0)


# --- comparison metrics ---------------------------------------------------------------------------


def test_comparison_metrics_hand_computed():
    # e = a - b = [1, -1, 2, 0]: rmse = sqrt(6/4), mae = 4/4 = 1, mean = 0.5,
    # sd = sqrt(((0.5)^2 + (1.5)^2 + (1.5)^2 + (0.5)^2) / 4) = sqrt(5/4).
    m = comparison_metrics([2.0, 0.0, 5.0, 3.0], [1.0, 1.0, 3.0, 3.0])
    assert set(m) == {"rmse", "mae", "sd"}
    assert_allclose(m["rmse"], np.sqrt(1.5))
    assert_allclose(m["mae"], 1.0)
    assert_allclose(m["sd"], np.sqrt(1.25))
    with pytest.raises(ValueError, match="equal shapes"):
        comparison_metrics([1.0, 2.0], [1.0, 2.0, 3.0])


# --- time-domain indicators -----------------------------------------------------------------------


def test_kurtosis_gaussian_is_three_impulses_much_larger():
    rng = np.random.default_rng(2)
    assert kurtosis(rng.standard_normal(200_000)) == pytest.approx(3.0, abs=0.1)
    train = np.zeros(51_200)
    train[::512] = 1.0
    train += 0.01 * rng.standard_normal(train.size)
    assert kurtosis(train) > 100.0
    assert kurtosis(np.zeros((3, 4, 1000)) + rng.standard_normal((3, 4, 1000))).shape == (3, 4)


def test_crest_factor_and_rms_of_sine():
    x = 2.0 * np.sin(2 * np.pi * 100.0 * _t(5120))  # 10 whole periods, 512 samples each, peak sampled
    assert_allclose(rms(x), np.sqrt(2.0), rtol=1e-12)
    assert_allclose(crest_factor(x), np.sqrt(2.0), rtol=1e-12)
    assert_allclose(crest_factor(np.stack([x, 3 * x])), [np.sqrt(2.0)] * 2, rtol=1e-12)


def _modulated_noise_beside_two_tones(fs=12000.0, n=8192, rate=105.0, seed=0):
    """A bearing-like cyclostationary signal: white noise pulsed at ``rate`` [Hz] (a raised cosine to the 8th
    power), beside two unit tones 60 Hz apart and off the bin grid (their beat: 60 Hz)."""
    t = np.arange(n) / fs
    pulses = (0.5 * (1 + np.cos(2 * np.pi * rate * t))) ** 8
    noise = 0.1 * pulses * np.random.default_rng(seed).standard_normal(n)
    return noise + np.sin(2 * np.pi * 2900 * t) + np.sin(2 * np.pi * 2960 * t)


def test_prewhiten_flat_spectrum_same_length_and_phase():
    x = np.random.default_rng(1).standard_normal((2, 1001))
    for window, tapered in ((None, x), ("hann", x * np.hanning(1002)[:-1])):
        w = prewhiten(x, window=window)
        assert w.shape == x.shape
        assert_allclose(np.abs(np.fft.rfft(w, axis=-1)), 1.0, rtol=1e-9)
        assert_allclose(np.angle(np.fft.rfft(w, axis=-1)[:, 1:-1]),
                        np.angle(np.fft.rfft(tapered, axis=-1)[:, 1:-1]), atol=1e-9)
    assert_allclose(prewhiten(np.zeros(16)), 0.0)  # zero bins stay zero, no NaN


def test_prewhiten_exposes_impacts_under_discrete_tones():
    """In the band of a pulsed noise 20 dB under it, two tones beat at their 60 Hz spacing and hide the 105 Hz
    pulse rate; after cepstrum pre-whitening (tapered) the tones weigh a few bins each and the pulse rate leads."""
    fs, band = 12000.0, (2500.0, 3500.0)
    x = _modulated_noise_beside_two_tones(fs)
    f, plain = squared_envelope_spectrum(x, fs, band=band)
    _, white = squared_envelope_spectrum(prewhiten(x), fs, band=band)
    lo = (f > 20) & (f < 400)
    assert abs(f[lo][np.argmax(plain[lo])] - 60.0) < 2.0
    assert abs(f[lo][np.argmax(white[lo])] - 105.0) < 2.0
    assert white[lo].max() > 5 * np.median(white[lo])


# --- kurtogram ------------------------------------------------------------------------------------


def _impulses_through_resonance(fs, fn, n=2048, f_rep=97.0, zeta=0.03, noise=1.0, seed=0):
    """A localised-fault signature: unit impulses every ``1 / f_rep`` [s] ring a resonance ``fn`` [Hz] of damping
    ``zeta``, scaled to unit RMS, plus white noise of RMS ``noise`` (0 dB SNR by default)."""
    train = np.zeros(n)
    train[np.round(np.arange(0.0, n / fs, 1.0 / f_rep) * fs).astype(int)] = 1.0
    th = np.arange(n) / fs
    wn = 2 * np.pi * fn
    h = np.exp(-zeta * wn * th) * np.sin(wn * np.sqrt(1 - zeta**2) * th)
    x = np.convolve(train, h)[:n]
    return x / np.std(x) + noise * np.random.default_rng(seed).standard_normal(n)


def _sk_full_length(x, fs, f_lo, f_hi):
    """Slow reference: SK of the n-point analytic signal (scipy.signal.hilbert) band-passed by zeroing its FFT
    outside ``f_lo <= f < f_hi`` (``<= fs/2`` for the top band)."""
    n = x.shape[-1]
    xa = np.fft.fft(scipy.signal.hilbert(x - x.mean()))
    f = np.fft.fftfreq(n, 1 / fs)
    f[n // 2] = fs / 2 if n % 2 == 0 else f[n // 2]  # Nyquist as +fs/2
    tol = 1e-9 * fs
    keep = (f >= f_lo - tol) & ((f < f_hi - tol) | (abs(f_hi - fs / 2) < tol))
    p = np.abs(np.fft.ifft(np.where(keep, xa, 0.0))) ** 2
    return np.mean(p**2) / np.mean(p) ** 2 - 2.0


def test_kurtogram_band_tree_for_max_level_2():
    # Antoni 2007, Fig. 2: levels 0, 1, 1.6 (= log2 3), 2 with 1, 2, 3, 4 bands tiling [0, fs/2] = [0, 6000] Hz.
    level, f_lo, f_hi, sk = kurtogram(np.random.default_rng(0).standard_normal((5, 256)), 12_000.0, max_level=2)
    assert sk.shape == (5, 10)
    assert_allclose(level, [0, 1, 1, np.log2(3), np.log2(3), np.log2(3), 2, 2, 2, 2])
    assert_allclose(f_lo, [0, 0, 3000, 0, 2000, 4000, 0, 1500, 3000, 4500])
    assert_allclose(f_hi, [6000, 3000, 6000, 2000, 4000, 6000, 1500, 3000, 4500, 6000])
    # The default tree, max_level 4: 2^5 - 1 dyadic + 3 + 6 + 12 one-third-level bands.
    assert kurtogram(np.zeros(2048), 12_000.0)[0].size == 31 + 21


@pytest.mark.parametrize("n", [2048, 1001])
def test_kurtogram_equals_full_length_envelope_reference(n):
    # The baseband inverse FFT on L >= 2m - 1 points gives the same moments as the n-point envelope (Parseval).
    x = _impulses_through_resonance(12_000.0, 3100.0, n=n)
    level, f_lo, f_hi, sk = kurtogram(x, 12_000.0, max_level=4)
    ref = [_sk_full_length(x, 12_000.0, lo, hi) for lo, hi in zip(f_lo, f_hi, strict=True)]
    assert_allclose(sk, ref, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("fs, fn", [(12_000.0, 3100.0), (51_200.0, 20_000.0)])
def test_kurtogram_band_finds_the_excited_resonance(fs, fn):
    # 3.1 kHz rather than 3 kHz = fs/4, which is an edge of every band but the 1/3-level ones.
    x = _impulses_through_resonance(fs, fn)
    lo, hi = kurtogram_band(x, fs)
    assert lo.shape == hi.shape == ()
    assert lo < fn < hi
    assert hi - lo < fs / 4
    lo, hi = kurtogram_band(x, fs, min_hz=fn - 1000.0)  # bands starting below fn - 1 kHz excluded
    assert fn - 1000.0 <= lo < fn < hi


def test_kurtogram_of_white_noise_is_near_zero_in_every_band():
    # Gaussian noise in a band of m bins gives an envelope of about m independent circular Gaussian samples,
    # |c|^2 ~ Exp(1) (E|c|^2k = k!). To first order SK - 0 = mean(g) + 2 with g = |c|^4 - 4 |c|^2, and
    # var(g) = (24 - 8 * 6 + 16 * 2) - (2 - 4)^2 = 4, so std(SK) ~ 2 / sqrt(m). Bound: 6 of them per band
    # (416 values here; the measured spread is ~0.8 of this estimate).
    n, fs = 16_384, 12_000.0
    x = np.random.default_rng(3).standard_normal((8, n))
    level, f_lo, f_hi, sk = kurtogram(x, fs)
    m = (f_hi - f_lo) / (fs / n)  # bins per band
    assert np.all(np.abs(sk) < 6 * 2 / np.sqrt(m))
    assert np.abs(sk).max() < 0.6


def test_kurtogram_band_of_batch_equals_loop_over_windows():
    fs = 51_200.0
    x = np.stack([_impulses_through_resonance(fs, fn, seed=s) for s, fn in enumerate([20e3, 8e3, 14e3, 3e3])])
    x = np.concatenate([x, np.random.default_rng(9).standard_normal((2, 2048))])  # (6, 2048)
    lo, hi = kurtogram_band(x, fs)
    assert lo.shape == hi.shape == (6,)
    single = np.array([kurtogram_band(row, fs) for row in x])  # (6, 2)
    assert_allclose(lo, single[:, 0])
    assert_allclose(hi, single[:, 1])
    lo3, hi3 = kurtogram_band(x.reshape(2, 3, 2048), fs)  # leading axes carried through
    assert_allclose(lo3.ravel(), lo)
    assert_allclose(hi3.ravel(), hi)


def test_kurtogram_band_of_zero_or_constant_window_is_the_whole_band():
    fs = 12_000.0
    x = np.stack([np.zeros(2048), np.full(2048, 3.0), _impulses_through_resonance(fs, 3100.0)])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        lo, hi = kurtogram_band(x, fs)
        lo_m, hi_m = kurtogram_band(x, fs, min_hz=1000.0)
        sk = kurtogram(x, fs)[3]
    assert_allclose(lo[:2], 0.0)
    assert_allclose(hi[:2], fs / 2)
    assert_allclose(lo_m[:2], 0.0)
    assert_allclose(hi_m[:2], fs / 2)
    assert lo[2] < 3100.0 < hi[2] < fs / 2
    assert np.isnan(sk[:2]).all() and np.isfinite(sk[2]).all()


def test_kurtogram_band_of_a_tone_ties_to_the_whole_band():
    # A tone on a bin has a constant envelope: SK = 1 - 2 = -1 in each band holding it, undefined (no energy,
    # only the round-off of the synthetic sine) elsewhere; the tie goes to level 0.
    fs, n = 12_000.0, 2048
    x = 1e6 * np.cos(2 * np.pi * 300 * fs / n * np.arange(n) / fs) + 5.0
    level, f_lo, f_hi, sk = kurtogram(x, fs)
    holds = (f_lo <= 300 * fs / n) & (300 * fs / n < f_hi)
    assert_allclose(sk[holds], -1.0, atol=1e-9)
    assert np.isnan(sk[~holds]).all()
    assert_allclose(kurtogram_band(x, fs), (0.0, fs / 2))


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"max_level": 10}, "max_level"),
        ({"max_level": -1}, "max_level"),
        ({"max_level": 2.0}, "max_level"),
        ({"min_hz": 6000.0}, "min_hz"),
        ({"min_hz": -1.0}, "min_hz"),
    ],
)
def test_kurtogram_band_invalid_arguments_raise(kwargs, match):
    with pytest.raises(ValueError, match=match):
        kurtogram_band(np.ones(1024), 12_000.0, **kwargs)


def test_band_passed_ses_is_that_of_a_freshly_designed_filter():
    """The band-pass design is cached (``butter_bandpass``): the SES is bit for bit that of ``scipy.signal.butter``
    designed for the call, and a caller changing the sections it was given changes nothing later."""
    from acbb_sim.physics.spectra import butter_bandpass

    rng = np.random.default_rng(4)
    x = rng.standard_normal((3, 4000))
    fs, band = 12000.0, (1800.0, 5400.0)
    sos = scipy.signal.butter(4, band, btype="bandpass", output="sos", fs=fs)
    y = scipy.signal.sosfiltfilt(sos, x, axis=-1)
    env2 = np.abs(scipy.signal.hilbert(y, axis=-1)) ** 2
    env2 -= env2.mean(axis=-1, keepdims=True)
    for _ in range(2):  # designed, then from the cache
        _, ses = squared_envelope_spectrum(x, fs, band=band)
        assert np.array_equal(ses, np.abs(np.fft.rfft(env2, axis=-1)) / x.shape[-1])
    got = butter_bandpass(4, *band, fs)
    assert np.array_equal(got, sos)
    got[:] = 0.0
    assert np.array_equal(butter_bandpass(4, *band, fs), sos)
