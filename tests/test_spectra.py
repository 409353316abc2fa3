import numpy as np
import pytest
from numpy.testing import assert_allclose

from acbb_sim.spectra import (
    amplitude_spectrum,
    comparison_metrics,
    crest_factor,
    harmonic_energy,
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
