"""scripts/experiments/fault_line_visibility.py: a window shows its label when its fault line clears the noise
threshold."""

import numpy as np
import pytest


@pytest.fixture(scope="module")
def mod(load_script):
    return load_script("experiments/fault_line_visibility")


def test_pulsed_noise_at_bpfo_shows_outer_race_and_white_noise_shows_nothing(mod):
    fs, n, rng = 12000.0, 2048, np.random.default_rng(0)
    freqs = {"shaft": 29.95, "bpfo": 107.36, "bpfi": 162.2, "bsf": 70.6, "ftf": 11.9}
    t = np.arange(4 * n) / fs
    pulses = (0.5 * (1 + np.cos(2 * np.pi * freqs["bpfo"] * t))) ** 16
    faulty = (pulses * rng.standard_normal(t.size)).reshape(4, n)
    noise = rng.standard_normal((4, n))
    thr = mod.noise_thresholds(fs, freqs, n, n_windows=150)
    assert thr[(0.40, 0.49, False)] > 2 * thr[(0.15, 0.45, False)]  # the narrow band's noise floor sits lower
    shown = mod.shows_label(faulty, fs, freqs, "outer_race", thr)
    assert len(shown) == 2 * len(mod.BANDS) and shown[(0.15, 0.45, False)].all() and shown[(0.15, 0.45, True)].all()
    assert not any(v.any() for v in mod.shows_label(noise, fs, freqs, "outer_race", thr).values())
    assert not any(v.any() for v in mod.shows_label(faulty, fs, freqs, "inner_race", thr).values())


def test_bad_real_spec_is_one_usage_error(mod, capsys):
    with pytest.raises(SystemExit) as exc:
        mod.main(["/no/such/dir"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "expected cwru:DIR or manifest:FILE.csv" in err and "Traceback" not in err
