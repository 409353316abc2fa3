import math

import numpy as np
import pytest
import scipy.signal
from numpy.testing import assert_allclose

from acbb_sim.physics.sensor import Mode, add_noise, mode_sos, random_modes, resample, transfer_path


def _transmissibility(f, fn, zeta):
    """|T(j w)| of a base-excited SDOF (Inman, Engineering Vibration, Sec. 2.4)."""
    r = np.asarray(f) / fn
    return np.sqrt((1 + (2 * zeta * r) ** 2) / ((1 - r**2) ** 2 + (2 * zeta * r) ** 2))


# --- Mode -----------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"frequency_hz": 0.0, "damping_ratio": 0.05}, "frequency_hz"),
        ({"frequency_hz": -1e3, "damping_ratio": 0.05}, "frequency_hz"),
        ({"frequency_hz": 1e3, "damping_ratio": 0.0}, "damping_ratio"),
        ({"frequency_hz": 1e3, "damping_ratio": 1.0}, "damping_ratio"),
        ({"frequency_hz": 1e3, "damping_ratio": 0.05, "weight": -0.1}, "weight"),
    ],
)
def test_mode_validation_names_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        Mode(**kwargs)


def test_mode_is_frozen():
    m = Mode(5e3, 0.05)
    with pytest.raises(AttributeError):
        m.frequency_hz = 1.0


# --- transfer path --------------------------------------------------------------------------------


@pytest.mark.parametrize("zeta", [0.02, 0.08])
def test_discrete_response_matches_analogue_sdof(zeta):
    fs, fn = 1e6, 5e3
    sos = mode_sos(Mode(fn, zeta), fs)
    f = np.array([0.0, 0.3 * fn, fn])
    _, h = scipy.signal.sosfreqz(sos, worN=f, fs=fs)
    assert_allclose(np.abs(h), _transmissibility(f, fn, zeta), rtol=0.01)
    assert_allclose(abs(h[0]), 1.0, rtol=1e-9)  # DC gain 1
    assert_allclose(abs(h[2]), math.sqrt(1 + 4 * zeta**2) / (2 * zeta), rtol=1e-6)  # exact by prewarping


@pytest.mark.parametrize("fs, fn", [(12e3, 500.0), (12e3, 0.45 * 12e3), (20e6, 500.0), (20e6, 0.45 * 20e6)])
def test_mode_stable_and_exact_at_dc_and_fn_over_range(fs, fn):
    zeta = 0.02
    sos = mode_sos(Mode(fn, zeta), fs)
    assert np.all(np.abs(np.roots(sos[0, 3:])) < 1)
    _, h = scipy.signal.sosfreqz(sos, worN=[0.0, fn], fs=fs)
    assert_allclose(np.abs(h), [1.0, _transmissibility(fn, fn, zeta)], rtol=1e-6)


def test_highly_oversampled_mode_matches_analogue_impulse_response():
    # fs = 20 MHz, fn = 500 Hz: poles within 4e-6 of z = 1. The bilinear impulse response times fs equals
    # the analogue h(t) = exp(-zeta wn t) [2 zeta wn cos(wd t) + wn^2 (1 - 2 zeta^2) / wd sin(wd t)].
    fs, fn, zeta = 20e6, 500.0, 0.02
    n = int(2 * fs / fn)
    x = np.zeros(n)
    x[0] = 1.0
    y = transfer_path(x, fs, [Mode(fn, zeta)]) * fs
    t = np.arange(n) / fs
    wn = 2 * np.pi * fn
    wd = wn * np.sqrt(1 - zeta**2)
    h = np.exp(-zeta * wn * t) * (
        2 * zeta * wn * np.cos(wd * t) + wn**2 * (1 - 2 * zeta**2) / wd * np.sin(wd * t)
    )
    assert_allclose(y[1:], h[1:], atol=1e-5 * np.max(np.abs(h)))


def test_impulse_response_rings_at_fn_and_decays_with_zeta():
    fs, fn, zeta = 1e6, 5e3, 0.03
    n = 2**16
    x = np.zeros(n)
    x[0] = 1.0
    y = transfer_path(x, fs, (Mode(fn, zeta, weight=7.0),))  # a lone mode's weight normalises to 1
    spec = np.abs(np.fft.rfft(y))
    f_peak = np.fft.rfftfreq(n, 1 / fs)[np.argmax(spec)]
    assert f_peak == pytest.approx(fn, rel=0.02)
    # Log decrement over m periods: delta = ln(x_0 / x_m) / m = 2 pi zeta / sqrt(1 - zeta^2) (Inman, Ch. 1).
    peaks, _ = scipy.signal.find_peaks(y[1:])
    amps = y[1:][peaks]
    m = 8
    delta = np.log(amps[0] / amps[m]) / m
    zeta_est = delta / np.sqrt(4 * np.pi**2 + delta**2)
    assert zeta_est == pytest.approx(zeta, rel=0.1)


def test_transfer_path_dc_gain_weights_and_batch():
    fs = 100e3
    modes = (Mode(3e3, 0.05, 1.0), Mode(9e3, 0.03, 3.0))
    x = np.ones((2, 3, 20_000))
    y = transfer_path(x, fs, modes)
    assert y.shape == x.shape
    assert_allclose(y[..., -100:], 1.0, atol=1e-6)  # step settles at the DC gain 1
    # Weighted sum of the single modes, weights normalised to 1/4 and 3/4.
    single = [transfer_path(x[0, 0], fs, [m]) for m in modes]
    assert_allclose(y[1, 2], 0.25 * single[0] + 0.75 * single[1], rtol=1e-12)
    # A weight of zero removes the mode.
    assert_allclose(transfer_path(x[0, 0], fs, [modes[0], Mode(9e3, 0.03, 0.0)]), single[0])


def test_transfer_path_empty_modes_returns_copy():
    x = np.arange(10.0)
    y = transfer_path(x, 1e4, ())
    assert_allclose(y, x)
    assert y is not x
    y[0] = 99.0
    assert x[0] == 0.0


def test_transfer_path_mode_above_nyquist_raises():
    with pytest.raises(ValueError, match="fs/2"):
        transfer_path(np.zeros(16), 12e3, [Mode(2e3, 0.05), Mode(6e3, 0.05)])
    with pytest.raises(ValueError, match="weights"):
        transfer_path(np.zeros(16), 12e3, [Mode(2e3, 0.05, 0.0)])


# --- random modes ---------------------------------------------------------------------------------


def test_random_modes_ranges_and_reproducibility():
    draws = [random_modes(np.random.default_rng(s)) for s in range(300)]
    counts = {len(d) for d in draws}
    assert counts == {1, 2, 3}
    modes = [m for d in draws for m in d]
    f = np.array([m.frequency_hz for m in modes])
    assert f.min() >= 2e3 and f.max() <= 15e3
    # Log-uniform: the median sits near the geometric mean sqrt(2e3 * 15e3) = 5.5 kHz.
    assert np.median(f) == pytest.approx(np.sqrt(2e3 * 15e3), rel=0.1)
    assert all(0.02 <= m.damping_ratio <= 0.08 and 0.2 <= m.weight <= 1.0 for m in modes)
    assert random_modes(np.random.default_rng(5)) == random_modes(np.random.default_rng(5))
    assert len(random_modes(np.random.default_rng(0), n_modes=(0, 0))) == 0
    with pytest.raises(ValueError, match="damping_ratio"):
        random_modes(np.random.default_rng(0), damping_ratio=(0.1, 1.5))


# --- noise ----------------------------------------------------------------------------------------


def _snr_db(clean, noisy):
    return 10 * np.log10(np.mean(clean**2, axis=-1) / np.mean((noisy - clean) ** 2, axis=-1))


@pytest.mark.parametrize("color", ["white", "pink"])
@pytest.mark.parametrize("snr_db", [-10.0, 0.0, 20.0])
def test_add_noise_realises_requested_snr(color, snr_db):
    fs = 51_200.0
    t = np.arange(2**16) / fs
    x = np.stack([np.sin(2 * np.pi * 1e3 * t), 5.0 * np.sin(2 * np.pi * 3e3 * t)])  # different powers
    y = add_noise(x, snr_db, np.random.default_rng(3), color=color)
    assert y.shape == x.shape
    assert_allclose(_snr_db(x, y), snr_db, atol=0.3)
    # The noise is not a scaled copy of the signal.
    assert abs(np.corrcoef(x[0], y[0] - x[0])[0, 1]) < 0.05


def test_white_noise_is_flat_pink_noise_falls_10_db_per_decade():
    fs, n = 51_200.0, 2**18
    x = np.ones(n)
    slopes = {}
    for color in ("white", "pink"):
        noise = add_noise(x, 0.0, np.random.default_rng(4), color=color) - x
        f, pxx = scipy.signal.welch(noise, fs=fs, nperseg=4096)
        sel = (f >= 50.0) & (f <= 20e3)
        slopes[color] = 10 * np.polyfit(np.log10(f[sel]), np.log10(pxx[sel]), 1)[0]  # dB/decade
    assert slopes["white"] == pytest.approx(0.0, abs=2.0)
    assert slopes["pink"] == pytest.approx(-10.0, abs=2.0)


def test_add_noise_reproducible_and_none_and_errors():
    x = np.sin(np.linspace(0, 20, 1000))
    a = add_noise(x, 5.0, np.random.default_rng(11), color="pink")
    b = add_noise(x, 5.0, np.random.default_rng(11), color="pink")
    c = add_noise(x, 5.0, np.random.default_rng(12), color="pink")
    assert_allclose(a, b, rtol=0, atol=0)
    assert not np.allclose(a, c)
    y = add_noise(x, None, np.random.default_rng(0))
    assert_allclose(y, x)
    assert y is not x
    with pytest.raises(ValueError, match="white, pink"):
        add_noise(x, 5.0, np.random.default_rng(0), color="brown")


# --- resampling -----------------------------------------------------------------------------------


def _tone_amplitude(y, fs, f):
    """Least-squares amplitude of a tone at f, away from the edges."""
    n = y.size
    core = slice(n // 4, 3 * n // 4)
    t = np.arange(n)[core] / fs
    basis = np.stack([np.cos(2 * np.pi * f * t), np.sin(2 * np.pi * f * t)], axis=1)
    coef, *_ = np.linalg.lstsq(basis, y[core], rcond=None)
    return np.hypot(*coef)


def test_resample_keeps_passband_amplitude_and_rejects_aliases():
    fs_in, fs_out = 1.2288e6, 51.2e3
    n = 122_880  # 0.1 s
    t = np.arange(n) / fs_in
    x = np.stack([2.0 * np.sin(2 * np.pi * 1e3 * t), 2.0 * np.sin(2 * np.pi * 30e3 * t)])
    y = resample(x, fs_in, fs_out)
    assert y.shape == (2, math.ceil(n / 24))
    assert _tone_amplitude(y[0], fs_out, 1e3) == pytest.approx(2.0, rel=0.01)
    # 30 kHz would alias to 51.2 - 30 = 21.2 kHz; the anti-aliasing filter must remove it (> 60 dB).
    residual = np.sqrt(2) * np.std(y[1, y.shape[1] // 4 : 3 * y.shape[1] // 4])
    assert 20 * np.log10(residual / 2.0) < -60.0


@pytest.mark.parametrize("n", [1000, 1001, 1003])
def test_resample_48k_to_12k_length_and_content(n):
    t = np.arange(n) / 48e3
    x = np.sin(2 * np.pi * 500.0 * t)
    y = resample(x, 48e3, 12e3)
    assert y.shape == (math.ceil(n / 4),)
    t_out = np.arange(y.size) / 12e3
    core = slice(y.size // 4, 3 * y.size // 4)  # time-aligned: the filter delay is compensated
    assert_allclose(y[core], np.sin(2 * np.pi * 500.0 * t_out[core]), atol=1e-3)


def test_resample_upsampling_length_equal_rates_and_bad_ratio():
    x = np.random.default_rng(0).standard_normal((2, 101))
    assert resample(x, 12e3, 51.2e3).shape == (2, math.ceil(101 * 64 / 15))
    y = resample(x, 48e3, 48e3)
    assert_allclose(y, x)
    assert y is not x
    with pytest.raises(ValueError, match="fs_out / fs_in"):
        resample(x, 48e3, 48e3 * math.pi)


def test_noise_floor_level_and_reproducibility():
    from acbb_sim.physics.sensor import noise_floor

    a = noise_floor(50000, 0.7, np.random.default_rng(3))
    assert np.sqrt(np.mean(a**2)) == pytest.approx(0.7, rel=1e-9)
    assert np.array_equal(a, noise_floor(50000, 0.7, np.random.default_rng(3)))
    p = noise_floor(50000, 0.7, np.random.default_rng(3), "pink")
    assert np.sqrt(np.mean(p**2)) == pytest.approx(0.7, rel=1e-9)
    with pytest.raises(ValueError, match="rms_level"):
        noise_floor(10, -1.0, np.random.default_rng(0))


def test_structural_floor_rms_spectrum_follows_the_path_and_envelope_hump():
    """Share 1: the floor's power spectrum is the path's |H(f)|^2 (Welch vs the analytic section); its squared
    envelope has the low-frequency hump of narrow-band noise; share 0 is the flat sensor noise."""
    from acbb_sim.physics.sensor import structural_floor

    fs, n = 12000.0, 240000
    mode = Mode(3000.0, 0.03)
    a = structural_floor(n, 2.5, 1.0, (mode,), fs, np.random.default_rng(1))
    assert np.sqrt(np.mean(a**2)) == pytest.approx(2.5, rel=1e-9)
    assert np.array_equal(a, structural_floor(n, 2.5, 1.0, (mode,), fs, np.random.default_rng(1)))
    f, p = scipy.signal.welch(a, fs, nperseg=4096)
    _, h = scipy.signal.sosfreqz(mode_sos(mode, fs), worN=f, fs=fs)
    band = (f > 200) & (f < 5800)
    expected = np.abs(h[band]) ** 2
    ratio = p[band] / expected
    assert np.std(np.log(ratio)) < 0.25  # Welch scatter of a 4096-point estimate, the shape itself is exact
    assert f[np.argmax(p)] == pytest.approx(3000.0, abs=20.0)

    def envelope_hump(x):  # squared-envelope spectrum, 15-75 Hz over 350-600 Hz, of the 1.8-5.4 kHz band
        sos = scipy.signal.butter(4, [1800, 5400], "bandpass", fs=fs, output="sos")
        e = np.abs(scipy.signal.hilbert(scipy.signal.sosfiltfilt(sos, x))) ** 2
        fe, pe = scipy.signal.welch(e - e.mean(), fs, nperseg=8192)
        return np.median(pe[(fe > 15) & (fe < 75)]) / np.median(pe[(fe > 350) & (fe < 600)])

    # Gaussian noise: the squared envelope's spectrum is the autocorrelation of the band's power spectrum
    # (Randall 2011, Sec. 3.6); predicted here from the analytic |H|^2 of the section and the band filter.
    fg = np.arange(0.0, fs / 2, 0.5)
    _, hp = scipy.signal.sosfreqz(mode_sos(mode, fs), worN=fg, fs=fs)
    _, hb = scipy.signal.sosfreqz(scipy.signal.butter(4, [1800, 5400], "bandpass", fs=fs, output="sos"),
                                  worN=fg, fs=fs)
    pb = np.abs(hp) ** 2 * np.abs(hb) ** 4  # sosfiltfilt: the band filter twice

    def predicted(lo, hi):
        return np.median([np.sum(pb[: len(pb) - k] * pb[k:]) for k in range(2 * lo, 2 * hi, 3)])

    expected_hump = predicted(15, 75) / predicted(350, 600)
    assert expected_hump > 5.0  # a real hump, not a flat spectrum
    assert envelope_hump(a) == pytest.approx(expected_hump, rel=0.3)
    white = structural_floor(n, 2.5, 0.0, (mode,), fs, np.random.default_rng(1))
    assert np.sqrt(np.mean(white**2)) == pytest.approx(2.5, rel=1e-9)
    assert 0.7 < envelope_hump(white) < 1.4
    half = structural_floor(n, 2.5, 0.5, (mode,), fs, np.random.default_rng(1))
    assert envelope_hump(white) < envelope_hump(half) < envelope_hump(a)
    with pytest.raises(ValueError, match="share"):
        structural_floor(10, 1.0, 1.5, (mode,), fs, np.random.default_rng(0))


def test_structural_floor_leaves_out_modes_beyond_the_output_band():
    from acbb_sim.physics.sensor import structural_floor

    fs = 12000.0
    a = structural_floor(50000, 1.0, 1.0, (Mode(3000.0, 0.03), Mode(9000.0, 0.03)), fs, np.random.default_rng(2))
    b = structural_floor(50000, 1.0, 1.0, (Mode(3000.0, 0.03),), fs, np.random.default_rng(2))
    assert np.array_equal(a, b)
    white = structural_floor(50000, 1.0, 1.0, (Mode(9000.0, 0.03),), fs, np.random.default_rng(2))
    f, p = scipy.signal.welch(white, fs, nperseg=1024)
    assert np.max(p[1:-1]) / np.median(p[1:-1]) < 2.0  # flat: nothing left to ring
