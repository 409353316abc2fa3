"""``acbb_sim.dataset.simulate``: the shaft-rate and mains amplitude modulation (Randall & Antoni, MSSP 25 (2011)
485), the structural floor and the tones of one sample: the lines they put into the envelope spectrum."""

import numpy as np
import pytest

from acbb_sim.dataset.simulate import SimulationConfig, simulate
from acbb_sim.physics.bearing import get_preset
from acbb_sim.physics.spectra import squared_envelope_spectrum

FS = 12000.0


def _ses(row, band=(1800.0, 5400.0)):
    y = np.asarray(row["accel_y_m_s2"], float)
    return squared_envelope_spectrum(y, FS, band=band)


def _line_ratio(freqs, ses, f0, tol_bins=2):
    """Peak of the SES within +-tol_bins of f0 over the median of the SES (a line-to-floor ratio)."""
    df = freqs[1] - freqs[0]
    near = np.abs(freqs - f0) <= tol_bins * df
    return float(ses[near].max() / np.median(ses[1:]))


@pytest.fixture(scope="module")
def skf():
    return get_preset("skf6205")


def _cfg(skf, **kw):
    base = dict(bearing=skf, speed_rpm=1797.0, radial_load_n=300.0, axial_load_n=0.0, fault="healthy",
                duration_s=1.0, fs_hz=FS, noise_rms_m_s2=1.0, seed=3)
    base.update(kw)
    return SimulationConfig(**base)


def test_line_modulation_puts_twice_mains_into_the_envelope(skf):
    plain = simulate(_cfg(skf))
    mod = simulate(_cfg(skf, line_am=0.5, line_hz=60.0))
    f, s0 = _ses(plain)
    _, s1 = _ses(mod)
    assert _line_ratio(f, s1, 120.0) > 10 * _line_ratio(f, s0, 120.0)  # noise alone: max of 5 bins ~ 7
    assert _line_ratio(f, s1, 120.0) > 50  # a clear line
    assert mod["line_am"] == 0.5 and plain["line_am"] == 0.0


def test_shaft_modulation_puts_shaft_lines_on_an_outer_race_fault(skf):
    kw = dict(fault="outer_race", defect_length_mm=0.356, defect_depth_mm=0.279, excitation="rectangular")
    plain = simulate(_cfg(skf, **kw))
    mod = simulate(_cfg(skf, shaft_am=0.4, **kw))
    f, s0 = _ses(plain)
    _, s1 = _ses(mod)
    fr = 1797.0 / 60.0
    assert _line_ratio(f, s1, fr) > 5 * _line_ratio(f, s0, fr)
    # the fault line is still there
    assert _line_ratio(f, s1, plain["bpfo_hz"]) > 50


def test_modulation_depth_validated(skf):
    with pytest.raises(ValueError, match=r"shaft_am: must be a modulation depth in \[0, 0.6\]"):
        _cfg(skf, shaft_am=0.8)
    with pytest.raises(ValueError, match="line_hz: must be a frequency > 0"):
        _cfg(skf, line_hz=-50.0)


def test_pulse_modulation_mean_one_and_bounds():
    from acbb_sim.dataset.simulate import _pulse_modulation

    f0, n = 30.0, 120000  # 300 whole periods at 12 kHz
    t = np.arange(n) / FS
    for depth, power in [(1.0, 0.5), (1.0, 8.0), (0.3, 3.0), (0.9, 32.0)]:
        m = _pulse_modulation(t, f0, depth, power, np.random.default_rng(1))
        assert m.mean() == pytest.approx(1.0, rel=1e-6)  # the Wallis normalisation
        # the minimum 1 - d is reached between samples: 0.016 rad apart, q = 0.5 is ~|theta - pi| / 2 there
        assert m.min() >= 1.0 - depth - 1e-12 and m.min() == pytest.approx(1.0 - depth, abs=5e-3)
    # q = 1, d = 1 is the cosine law of depth 1: 1 + cos
    m = _pulse_modulation(t, f0, 1.0, 1.0, np.random.default_rng(1))
    spec = np.abs(np.fft.rfft(m - 1.0)) / (n / 2)
    assert spec[300] == pytest.approx(1.0, rel=1e-6) and spec[600] < 1e-9


def test_pulse_shaft_modulation_puts_shaft_sidebands_on_the_outer_race_line(skf):
    kw = dict(fault="outer_race", defect_length_mm=0.356, defect_depth_mm=0.279, excitation="rectangular")
    cos = simulate(_cfg(skf, shaft_am=0.4, **kw))
    pulse = simulate(_cfg(skf, shaft_am=1.0, shaft_power=6.0, **kw))
    f, s0 = _ses(cos)
    _, s1 = _ses(pulse)
    fr, bpfo = 1797.0 / 60.0, cos["bpfo_hz"]
    # A pulse is rich in shaft harmonics (3x: 119 against 17 under the cosine law) and its second sidebands stand
    # as high as the fault line (132 and 173 against 216 here; the cosine law: 44 and 54 against 621).
    assert _line_ratio(f, s1, 3 * fr) > 5 * _line_ratio(f, s0, 3 * fr)
    carrier = _line_ratio(f, s1, bpfo)
    assert carrier > 20
    for line in (bpfo - 2 * fr, bpfo + 2 * fr):
        assert _line_ratio(f, s1, line) > 0.4 * carrier, line
        assert _line_ratio(f, s0, line) < 0.15 * _line_ratio(f, s0, bpfo), line
    assert pulse["shaft_power"] == 6.0 and cos["shaft_power"] == 0.0


def test_pulse_modulation_validated(skf):
    _cfg(skf, shaft_am=1.0, shaft_power=2.0)  # depth up to 1 with the pulse law
    with pytest.raises(ValueError, match=r"shaft_am: must be a modulation depth in \[0, 1\]"):
        _cfg(skf, shaft_am=1.2, shaft_power=2.0)
    with pytest.raises(ValueError, match=r"shaft_power: must be a number in \[0, 32"):
        _cfg(skf, shaft_am=0.5, shaft_power=-1.0)


def test_random_modulation_is_slow_positive_and_mean_one():
    from acbb_sim.dataset.simulate import _random_modulation

    n, fs = 2**17, 12000.0
    m = _random_modulation(n, fs, 60.0, 0.8, np.random.default_rng(2))
    assert m.min() > 0 and m.mean() == pytest.approx(1.0, abs=0.1)
    assert np.log(m).std() == pytest.approx(0.8, rel=1e-6)  # sigma is the log-amplitude std
    p = np.abs(np.fft.rfft(np.log(m))) ** 2
    f = np.fft.rfftfreq(n, 1 / fs)
    assert p[f > 60.0].sum() < 1e-20 * p.sum()  # nothing above the bandwidth


def test_random_modulation_puts_a_low_order_hump_into_every_fault(skf):
    kw = dict(fault="inner_race", defect_length_mm=0.356, defect_depth_mm=0.279, excitation="rectangular")
    plain = simulate(_cfg(skf, **kw))
    wandering = simulate(_cfg(skf, random_am=0.8, random_am_hz=30.0, **kw))
    f, s0 = _ses(plain)
    _, s1 = _ses(wandering)
    low = (f > 3) & (f < 25)  # below the 1x line (30 Hz): between the lines of a periodic signal
    assert np.median(s1[low]) > 10 * np.median(s0[low])
    assert _line_ratio(f, s1, plain["bpfi_hz"]) > 20 and wandering["random_am"] == 0.8
    with pytest.raises(ValueError, match="random_am_hz: must be a bandwidth"):
        _cfg(skf, random_am=0.5, random_am_hz=7000.0)


def test_structural_floor_puts_a_hump_into_a_healthy_envelope_and_zero_keeps_the_stream(skf):
    from acbb_sim.physics.sensor import Mode

    modes = (Mode(3200.0, 0.03),)
    plain = simulate(_cfg(skf, noise_rms_m_s2=5.0, transfer_modes=modes))
    zero = simulate(_cfg(skf, noise_rms_m_s2=5.0, transfer_modes=modes, noise_structural=0.0))
    assert np.array_equal(plain["accel_y_m_s2"], zero["accel_y_m_s2"]) and plain["noise_structural"] == 0.0
    full = simulate(_cfg(skf, noise_rms_m_s2=5.0, transfer_modes=modes, noise_structural=1.0))
    assert full["noise_structural"] == 1.0
    assert np.sqrt(np.mean(np.asarray(full["accel_y_m_s2"], float) ** 2)) == pytest.approx(5.0, rel=0.02)

    def hump(row):  # median SES at 0.5-2.5 orders over 12-20 orders
        f, s = _ses(row)
        fr = 1797.0 / 60.0
        return np.median(s[(f > 0.5 * fr) & (f < 2.5 * fr)]) / np.median(s[(f > 12 * fr) & (f < 20 * fr)])

    assert hump(plain) < 1.4 and hump(full) > 2.5  # magnitude spectrum: sqrt of the power ratio (~15 here)
    # no floor, no effect; the row still holds the value as given (a row determines its simulation)
    assert simulate(_cfg(skf, noise_rms_m_s2=None, noise_structural=0.7))["noise_structural"] == 0.7


def test_tones_put_their_lines_into_the_envelope_of_a_healthy_floor(skf):
    # seed 0: the plain floor's largest chance bin near a line is 5-9x its median, so the 10x margin below holds
    # for most seeds, not all (under data format 5 seed 3 gives 87.0 against 9.2 at 333 Hz)
    plain = simulate(_cfg(skf, seed=0))
    toned = simulate(_cfg(skf, seed=0, tones=((45.0, 0.4), (333.0, 0.4))))
    f, s0 = _ses(plain)
    _, s1 = _ses(toned)
    for f0 in (45.0, 333.0):
        assert _line_ratio(f, s1, f0) > 10 * _line_ratio(f, s0, f0) and _line_ratio(f, s1, f0) > 50
    assert toned["tones"] == "[[45.0, 0.4], [333.0, 0.4]]" and plain["tones"] == "[]"
    assert np.array_equal(plain["accel_y_m_s2"], simulate(_cfg(skf, seed=0, tones=()))["accel_y_m_s2"])
    # without a floor they modulate nothing, but they draw their phases: the row holds them as given
    assert simulate(_cfg(skf, noise_rms_m_s2=None, tones=((45.0, 0.4),)))["tones"] == "[[45.0, 0.4]]"


def test_the_floor_amplitude_under_tones_is_the_absolute_value_of_their_sum():
    from acbb_sim.dataset.simulate import _tone_modulation

    t = np.arange(20000) / 20000.0
    phases = 2 * np.pi * np.random.default_rng(5).random(3)
    # depths summing below 1: the factor is 1 + sum itself, to the last bit (the rows of every grid that kept them so)
    small = ((10.0, 0.3), (20.0, 0.3), (30.0, 0.3))
    want = np.ones_like(t)
    for (f, d), p in zip(small, phases, strict=True):
        want += d * np.cos(2 * np.pi * f * t + p)
    assert np.array_equal(_tone_modulation(t, small, np.random.default_rng(5)), want) and want.min() > 0
    # depths summing past 1: the sum dips below 0 and the floor's amplitude is its absolute value
    big = ((10.0, 0.8), (20.0, 0.8), (30.0, 0.8))
    raw = np.ones_like(t)
    for (f, d), p in zip(big, phases, strict=True):
        raw += d * np.cos(2 * np.pi * f * t + p)
    got = _tone_modulation(t, big, np.random.default_rng(5))
    assert raw.min() < -0.1 and np.array_equal(got, np.abs(raw)) and got.min() >= 0


def test_a_channel_does_not_depend_on_which_others_are_made(skf):
    """y alone, x alone and both: each channel's signal is the same to the last bit (the transfer path and the
    resampling filter each row of the (channels, n) block alone), with a transfer path and an outer-race fault."""
    kw = dict(fault="outer_race", defect_length_mm=0.356, duration_s=0.2, snr_db=10.0)
    both = simulate(_cfg(skf, channels=("accel_y_m_s2", "accel_x_m_s2"), **kw))
    y = simulate(_cfg(skf, channels=("accel_y_m_s2",), **kw))
    x = simulate(_cfg(skf, channels=("accel_x_m_s2",), **kw))
    assert np.array_equal(both["accel_y_m_s2"], y["accel_y_m_s2"]) and x["accel_y_m_s2"] is None
    assert np.array_equal(both["accel_x_m_s2"], x["accel_x_m_s2"]) and y["accel_x_m_s2"] is None
    assert not np.array_equal(both["accel_x_m_s2"], both["accel_y_m_s2"])
