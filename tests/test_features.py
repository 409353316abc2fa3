"""``training.features``: the model's input (the envelope-order spectrum: its band, log compression,
whitening, amplitude channel, the kurtogram band) and the classical features."""

import numpy as np
import pytest

from training.data import WindowSpec
from training.features import envelope_order, represent


@pytest.mark.parametrize(("fs_hz", "speed_rpm"), [(25600.0, 10000.0), (51200.0, 10000.0), (51200.0, 25000.0)])
def test_envelope_order_peaks_at_modulation_order(fs_hz, speed_rpm):
    """An AM carrier modulated at 8.2 shaft orders peaks at order 8.2 whatever the speed and sample rate."""
    n = 4096
    t = np.arange(n) / fs_hz
    f_m = 8.2 * speed_rpm / 60
    x = (1 + 0.5 * np.cos(2 * np.pi * f_m * t)) * np.sin(2 * np.pi * 6000 * t)
    spec = envelope_order(x[None], fs_hz, speed_rpm, max_order=32.0, n_orders=512)
    orders = np.linspace(32 / 512, 32, 512)
    assert spec.shape == (1, 512)
    res = fs_hz / n / (speed_rpm / 60)  # SES bin width in orders
    assert abs(orders[np.argmax(spec[0])] - 8.2) <= res / 2 + 1 / 16


@pytest.mark.parametrize("rep", ["raw", "envelope_order"])
def test_represent_is_gain_invariant(rep):
    x = np.random.default_rng(0).standard_normal((3, 1, 2048))
    a = represent(x, rep, [51200.0] * 3, [10000.0] * 3)
    b = represent(250.0 * x + 3.0, rep, [51200.0] * 3, [10000.0] * 3)
    np.testing.assert_allclose(a, b, atol=1e-4)


def test_log_envelope_compresses_lines_and_stays_scale_free():
    """log1p(SES / median): the same peak, gain-invariant, and a weak second line no longer vanishes beside a
    strong one (in the z-scored linear spectrum its peak is 0.12 of the strong line's; in log 0.52)."""
    fs, rpm, n = 51200.0, 10000.0, 4096
    t = np.arange(n) / fs
    fr = rpm / 60
    rng = np.random.default_rng(0)
    env = 1 + 0.5 * np.cos(2 * np.pi * 3.5 * fr * t) + 0.07 * np.cos(2 * np.pi * 11.0 * fr * t)
    x = env * np.sin(2 * np.pi * 6000 * t) + 0.05 * rng.standard_normal(n)
    orders = np.linspace(32 / 512, 32, 512)
    lin = envelope_order(x[None], fs, rpm)[0]
    log = envelope_order(x[None], fs, rpm, log=True)[0]
    np.testing.assert_allclose(log, envelope_order(40.0 * x[None], fs, rpm, log=True)[0], atol=1e-4)
    assert abs(orders[np.argmax(log)] - 3.5) <= 0.25 and abs(orders[np.argmax(lin)] - 3.5) <= 0.25
    near = np.abs(orders - 11.0) <= 0.25
    weak_lin, weak_log = lin[near].max() / lin.max(), log[near].max() / log.max()
    assert weak_log > 3 * weak_lin and weak_log > 0.3, (weak_lin, weak_log)


def test_low_order_floor_reads_the_floor_below_it():
    """``low_order_floor``: a slow level wander (0.2 orders, five revolutions per cycle) stands out in the lowest bins
    of the plain input, up to the next Fourier bin of the five-revolution window (0.4 orders); with the floor at 0.4
    orders those bins read the spectrum's median, the fault line at 3.6 orders is the peak, and the bins above keep
    their order (the z-score moves them alike)."""
    fs, rpm, n = 12000.0, 1800.0, 2000  # five revolutions
    t = np.arange(n) / fs
    fr = rpm / 60
    rng = np.random.default_rng(1)
    env = (1 + 0.6 * np.cos(2 * np.pi * 0.2 * fr * t)) * (1 + 0.3 * np.cos(2 * np.pi * 3.5 * fr * t))
    x = (env * np.sin(2 * np.pi * 3000 * t) + 0.05 * rng.standard_normal(n))[None]
    orders = np.linspace(32 / 512, 32, 512)
    low = orders < 0.4
    plain = envelope_order(x, fs, rpm, log=True)[0]
    floored = envelope_order(x, fs, rpm, log=True, floor_below=0.4)[0]
    assert plain[low].max() > np.percentile(plain, 99)  # the wander stands out without the floor
    assert np.ptp(floored[low]) == 0.0 and abs(floored[low][0] - np.median(floored)) < 0.05
    assert abs(orders[np.argmax(floored)] - 3.6) <= 0.25
    hi = ~low
    assert (np.argsort(floored[hi], kind="stable") == np.argsort(plain[hi], kind="stable")).mean() > 0.99
    spec = WindowSpec(representation="envelope_order", envelope_log=True, low_order_floor=0.4)
    np.testing.assert_allclose(spec.inputs(x[:, None], [fs], [rpm])[0, 0], floored, atol=1e-3)  # z-scored window
    with pytest.raises(ValueError, match="low_order_floor"):
        WindowSpec(low_order_floor=-0.1)


def test_envelope_segments_average_the_spectra_of_the_window_segments():
    """Welch's averaging: with two segments the spectrum is the mean of the two halves' spectra (on the halves'
    order axis, five revolutions' resolution from ten), a steady fault line stays the peak, and the noise floor's
    scatter falls against one five-revolution window's; one segment is the plain spectrum, bit for bit."""
    from acbb_sim.physics.spectra import squared_envelope_spectrum

    fs, rpm, n = 12000.0, 1800.0, 4000  # ten revolutions
    fr = rpm / 60
    t = np.arange(n) / fs
    rng = np.random.default_rng(3)
    x = ((1 + 0.3 * np.cos(2 * np.pi * 3.6 * fr * t)) * np.sin(2 * np.pi * 3000 * t)
         + 0.6 * rng.standard_normal(n))[None]
    orders = np.linspace(32 / 512, 32, 512)
    raw = envelope_order(x, fs, rpm, normalise="unit_sum", min_order=0.0, segments=2)[0]  # (512,), unit sum
    f, ses = squared_envelope_spectrum(x[:, :2000].reshape(1, 2000), fs)
    _, ses2 = squared_envelope_spectrum(x[:, 2000:].reshape(1, 2000), fs)
    want = np.interp(orders, f / fr, (ses[0] + ses2[0]) / 2, right=0.0)
    np.testing.assert_allclose(raw, want / want.sum(), rtol=1e-9)
    np.testing.assert_array_equal(envelope_order(x, fs, rpm, log=True, segments=1),
                                  envelope_order(x, fs, rpm, log=True))
    # the floor's scatter (its coefficient of variation away from the line, its harmonic and the lowest orders),
    # two segments against one five-turn window: about 1 / sqrt(2) of it (0.66-0.74 over seeds 0-3)
    welch = envelope_order(x, fs, rpm, log=True, segments=2)[0]
    assert abs(orders[np.argmax(welch)] - 3.6) <= 0.25
    away = (orders > 1) & (orders < 25) & (np.abs(orders - 3.6) > 0.5) & (np.abs(orders - 7.2) > 0.5)
    one = envelope_order(x[:, :2000], fs, rpm, normalise="unit_sum", min_order=0.0)[0]
    cv = {k: a[away].std() / a[away].mean() for k, a in (("welch", raw), ("one", one))}
    assert cv["welch"] < 0.8 * cv["one"]
    with pytest.raises(ValueError, match="segments"):
        envelope_order(x, fs, rpm, segments=0)
    with pytest.raises(ValueError, match="envelope_segments"):
        WindowSpec(envelope_segments=0)
    spec = WindowSpec(representation="envelope_order", envelope_log=True, envelope_segments=2)
    zx = (x - x.mean()) / x.std()  # the spec z-scores each window first
    np.testing.assert_allclose(spec.inputs(x[:, None], [fs], [rpm])[0, 0],
                               envelope_order(zx, fs, rpm, log=True, segments=2)[0], atol=1e-4)


def test_whitened_views_stack_plain_first_and_count_channels():
    x = np.random.default_rng(0).standard_normal((3, 2, 2048))
    fs, rpm = [12000.0] * 3, [1797.0] * 3
    off = represent(x, "envelope_order", fs, rpm, envelope_band=(0.15, 0.45))
    on = represent(x, "envelope_order", fs, rpm, envelope_band=(0.15, 0.45), envelope_whiten="whitened")
    both = represent(x, "envelope_order", fs, rpm, envelope_band=(0.15, 0.45), envelope_whiten="both",
                     amplitude=True)
    assert both.shape == (3, 6, 512)
    np.testing.assert_allclose(both[:, :2], off, atol=1e-6)
    np.testing.assert_allclose(both[:, 2:4], on, atol=1e-6)
    assert not np.allclose(on, off, atol=1e-2)
    for mode, n in (("none", 2), ("whitened", 2), ("both", 4)):
        spec = WindowSpec(representation="envelope_order", channels=("accel_y_m_s2", "accel_x_m_s2"),
                          envelope_whiten=mode)
        assert spec.input_channels == n == spec.inputs(x, fs, rpm).shape[1]
    with pytest.raises(ValueError, match="envelope_whiten"):
        represent(x, "envelope_order", fs, rpm, envelope_whiten="yes")
    with pytest.raises(ValueError, match="envelope_whiten"):
        WindowSpec(representation="envelope_order", envelope_whiten=True)


@pytest.mark.parametrize("rep", ["raw", "envelope_order"])
def test_amplitude_channel_carries_the_level_only(rep):
    x = np.random.default_rng(0).standard_normal((3, 1, 2048))
    a = represent(x, rep, [51200.0] * 3, [10000.0] * 3, amplitude=True)
    b = represent(250.0 * x + 3.0, rep, [51200.0] * 3, [10000.0] * 3, amplitude=True)
    assert a.shape[1] == 2
    np.testing.assert_allclose(a[:, 0], b[:, 0], atol=1e-4)  # the signal channel stays scale-free
    np.testing.assert_allclose(b[:, 1] - a[:, 1], np.log10(250.0), atol=1e-5)  # the level channel moves by log10(g)
    np.testing.assert_allclose(a[:, 1], np.broadcast_to(np.log10(x.std(axis=-1)), a[:, 1].shape), atol=1e-5)


def test_envelope_band_config_and_effect():
    from training.train import load_config

    assert load_config(None, {"envelope_band": [0.15, 0.45]}).envelope_band == (0.15, 0.45)
    with pytest.raises(ValueError, match="envelope_band"):
        load_config(None, {"envelope_band": [0.45, 0.15]})
    # A 100 Hz modulation of a 4 kHz carrier plus a strong 300 Hz tone: the band-passed envelope keeps the
    # modulation line and drops the tone's influence.
    fs, n = 12000.0, 4096
    t = np.arange(n) / fs
    x = (1 + 0.8 * np.cos(2 * np.pi * 100 * t)) * np.sin(2 * np.pi * 4000 * t) + 5 * np.sin(2 * np.pi * 300 * t)
    full = envelope_order(x[None], np.array([fs]), np.array([1500.0]))[0]
    banded = envelope_order(x[None], np.array([fs]), np.array([1500.0]), band=(0.15, 0.45))[0]
    orders = np.linspace(0, 32.0, 512)
    k = np.argmin(np.abs(orders - 4.0))  # 100 Hz at 25 Hz shaft = order 4
    assert banded[k] > full[k]


def test_kurtogram_band_picks_the_resonance_per_window():
    """envelope_band="kurtogram": each window is demodulated in its own most impulsive band, so a fault comb whose
    resonance lies outside a fixed band still shows."""
    fs, rpm = 12000.0, 1797.0
    rng = np.random.default_rng(1)
    t = np.arange(int(fs)) / fs
    x = 0.5 * rng.standard_normal(t.size)
    period = 60 / rpm / 3.5848
    for t0 in np.arange(0, 1, period):  # impacts at BPFO ringing at 1 kHz, below a fixed [0.15, 0.45] fs band
        k = t >= t0
        x[k] += 3 * np.exp(-(t[k] - t0) * 800) * np.sin(2 * np.pi * 1000 * (t[k] - t0))
    orders = np.linspace(32 / 512, 32, 512)
    line = np.argmin(abs(orders - 3.5848))
    peak = {}
    for band in ((0.15, 0.45), "kurtogram"):
        spec = WindowSpec(representation="envelope_order", window_revolutions=5, envelope_band=band)
        e = spec.inputs(spec.cut(x[None], fs, rpm), np.full(5, fs), np.full(5, rpm))[:, 0]
        peak[band if isinstance(band, str) else "fixed"] = np.mean(e[:, line - 1:line + 2].max(axis=1))
    assert peak["kurtogram"] > 4 and peak["kurtogram"] > peak["fixed"] + 2


def test_classical_features_of_a_batch_are_those_of_each_window():
    """The baseline computes a recording's windows in one batch: each row's features are those of the window alone
    (to rounding), and one window keeps its (6,) shape."""
    from training.features import FEATURE_NAMES, classical_features

    rng = np.random.default_rng(7)
    t = np.arange(2003) / 12000.0
    w = rng.standard_normal((5, t.size)) * (1.0 + 0.5 * np.sin(2 * np.pi * 107.0 * t))  # modulated at "BPFO"
    one = np.array([classical_features(r, 12000.0, 107.0, 162.0, 70.0) for r in w])
    assert one.shape == (5, len(FEATURE_NAMES))
    np.testing.assert_allclose(classical_features(w, 12000.0, 107.0, 162.0, 70.0), one, rtol=1e-12, atol=1e-15)
    assert one[:, 3].min() > one[:, 4].max()  # the BPFO band holds more of the SES than the BPFI band


# --- pinned numbers: what the code before the one-spectrum refactor (fd94123) computed, to float rounding so that
# another FFT build still passes --------------------------------------------------------------------------------

def _signal(n, fs_hz, f0_hz, seed, amp=4.0):
    """White noise plus a 3 kHz ring struck at ``f0_hz`` [Hz], decaying over a period."""
    t = np.arange(n) / fs_hz
    ring = np.exp(-((t * f0_hz) % 1.0) * 40.0) * np.sin(2 * np.pi * 3000.0 * t)
    return np.random.default_rng(seed).normal(size=n) + amp * ring


@pytest.mark.parametrize(("options", "before"), [
    ({"envelope_band": (0.15, 0.45), "envelope_log": True}, [0.3761022388935089, -1.2223548889160156]),
    ({"envelope_band": None}, [0.28020185232162476, -1.1906278133392334]),
    ({"envelope_band": (0.15, 0.45), "envelope_whiten": "both"}, [2.648519277572632, -0.12250407785177231]),
    ({"envelope_band": "kurtogram", "envelope_log": True}, [0.5497022271156311, 1.1991842985153198]),
])
def test_model_input_is_unchanged(options, before):
    """The trainer's model input (``represent(..., "envelope_order")``: the window's squared-envelope spectrum on 512
    bins of 1/16 shaft order up to 32 orders, z-scored per channel) at two bins, for four input recipes: the default
    band with log compression, no band and no log, the plain and cepstrum-whitened pair (its last channel, the
    whitened one, is pinned), and the kurtogram band with log compression.

    The windows are unit white noise plus a ring of amplitude 1, which a 2048-sample window does not lift out of the
    floor, and the bins are off the ring's lines: row 0 (12 kHz, 1797 rpm, struck at 107.4 Hz = BPFO = 3.59 orders)
    at bin 5 (0.375 orders) and row 3 (25.6 kHz, 3000 rpm, struck at 170 Hz = 3.4 orders) at bin 200 (12.56 orders).
    So the values (in standard deviations of the channel) pin no physical line: they pin the arithmetic of the model
    input, band-pass, demodulation, order resampling, log, whitening and z-scoring, as fd94123 computed it
    (``rtol=1e-6``, float32). A checkpoint stores its recipe, not its inputs, so a change here changes what every
    trained model reads.
    """
    w = np.stack([_signal(2048, 12000.0, 107.4, s, 1.0) for s in range(3)]
                 + [_signal(2048, 25600.0, 170.0, 9, 1.0)])[:, None, :]  # (4, 1, 2048), two sample rates
    x = represent(w, "envelope_order", np.array([12000.0] * 3 + [25600.0]), np.array([1797.0, 1750.0, 1730.0, 3000.0]),
                  **options)
    assert x.dtype == np.float32
    np.testing.assert_allclose(x[[0, 3], -1, [5, 200]], before, rtol=1e-6)
