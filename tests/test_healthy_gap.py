"""scripts/experiments/healthy_gap.py: the envelope-order statistics of healthy windows, on signals whose lines are
known."""

import numpy as np
import pytest


def _am_noise(fs, speed_rpm, orders_depths, n_turns=20, seed=0):
    """White noise amplitude-modulated at the given shaft orders, (n,)."""
    t = np.arange(int(n_turns * fs * 60 / speed_rpm)) / fs
    am = 1 + sum(d * np.cos(2 * np.pi * k * speed_rpm / 60 * t) for k, d in orders_depths)
    return np.random.default_rng(seed).normal(size=t.size) * am


def test_window_stats_find_shaft_lines_and_fault_lines(load_script):
    gap = load_script("experiments/healthy_gap")
    fs, rpm = 12000.0, 1800.0
    plain = gap.window_stats(gap._cut(_am_noise(fs, rpm, []), fs, rpm), fs, rpm, np.array([3.58, 5.42]))
    shaft = gap.window_stats(gap._cut(_am_noise(fs, rpm, [(1, 0.5), (2, 0.5), (3, 0.5)]), fs, rpm), fs, rpm,
                             np.array([3.58, 5.42]))
    fault = gap.window_stats(gap._cut(_am_noise(fs, rpm, [(3.58, 0.5), (7.16, 0.5)]), fs, rpm), fs, rpm,
                             np.array([3.58, 7.16]))
    assert plain.shape == (4, len(gap.STAT_NAMES))  # 20 turns: four 5-turn windows
    top, n_lines, at_shaft, at_fault, kurt, slope = (np.median(plain, axis=0))
    # white noise: no line 10 dB over the floor; Gaussian kurtosis about 3; a flat floor
    assert n_lines == 0 and top < 10 and kurt == pytest.approx(3.0, abs=0.5) and abs(slope) < 1.0
    # depth 0.5 at 1x-3x: lines over the floor (a cosine AM of noise, depth 0.5: about 9 dB), every one of the five
    # strongest bins at a shaft harmonic, none at a fault line
    assert np.all(shaft[:, 0] > np.max(plain[:, 0]) + 3) and np.all(shaft[:, 2] == 1) and np.all(shaft[:, 3] == 0)
    # at BPFO and 2 x BPFO: the strongest bins sit at the fault lines
    assert np.all(fault[:, 3] >= 0.8) and np.all(fault[:, 0] > np.max(plain[:, 0]) + 3)
    assert np.all(shaft[:, 4] > kurt + 2)  # the modulated noise is impulsive


def test_slope_reads_a_broadband_modulation_of_the_floor(load_script):
    """A floor amplitude-modulated by Gaussian noise of 12 shaft orders' bandwidth (``broad_modulation``, log std
    0.4) rises below 12 orders: its slope_db is over 1.5 dB, that of the unmodulated noise within 1 dB of 0."""
    from acbb_sim.dataset.simulate import _random_modulation

    gap = load_script("experiments/healthy_gap")
    fs, rpm = 12000.0, 1800.0
    n = int(40 * fs * 60 / rpm)
    rng = np.random.default_rng(1)
    noise = rng.normal(size=n)
    am = noise * _random_modulation(n, fs, 12 * rpm / 60, 0.4, rng)
    k = gap.STAT_NAMES.index("slope_db")
    plain, broad = (np.median(gap.window_stats(gap._cut(x, fs, rpm), fs, rpm, np.array([3.58]))[:, k])
                    for x in (noise, am))
    assert abs(plain) < 1.0 and broad > 1.5


def test_floor_profile_is_flat_for_white_noise_and_rises_below_a_modulations_band(load_script):
    """``floor_profile`` (medians over 50 windows): white noise within 1 dB of 0 in every one-order band; noise
    modulated broadband to 12 orders
    (log std 0.4) over 1.5 dB in the bands below 12 orders and within 1 dB of 0 in those above 16."""
    from acbb_sim.dataset.simulate import _random_modulation

    gap = load_script("experiments/healthy_gap")
    fs, rpm = 12000.0, 1800.0
    n = int(250 * fs * 60 / rpm)  # 50 windows: a band's median over them is within about 0.5 dB of its value
    rng = np.random.default_rng(2)
    noise = rng.normal(size=n)
    centres = 0.5 * (gap.PROFILE_EDGES[:-1] + gap.PROFILE_EDGES[1:])
    flat = np.median(gap.floor_profile(gap._cut(noise, fs, rpm), fs, rpm), axis=0)
    broad = np.median(gap.floor_profile(gap._cut(noise * _random_modulation(n, fs, 12 * rpm / 60, 0.4, rng), fs, rpm),
                                        fs, rpm), axis=0)
    assert flat.shape == centres.shape and np.all(np.abs(flat) < 1.0)
    assert np.all(broad[centres < 11] > 1.5) and np.all(np.abs(broad[centres > 16]) < 1.0)


def test_summary_line_gives_the_percentiles(load_script):
    gap = load_script("experiments/healthy_gap")
    stats = np.tile(np.arange(1.0, 11.0)[:, None], (1, len(gap.STAT_NAMES)))  # 1..10 in every column
    line = gap.summary_line("x", stats)
    assert line.split()[1] == "10" and "  1.90   5.50   9.10" in line


def test_main_prints_each_set_and_draws_its_floor_from_one_pass(load_script, tmp_path, capsys):
    """``--plot``: the printed statistics are those without it, and the figure is written."""
    from acbb_sim.dataset.generate import generate
    from acbb_sim.dataset.grid import load_grid

    grid = tmp_path / "g.yaml"
    grid.write_text("schema_version: 1\ndataset_id: gap\nseed: 5\nbearing: skf6205\nmodel: original\n"
                    "signal: {fs_hz: 12000, duration_s: 0.4}\n"
                    "grid: {speed_rpm: [1797], radial_load_n: [300], axial_load_n: [0], fault: [healthy, ball],"
                    " defect_length_mm: [0.356]}\nsamples_per_condition: 4\nnoise: {snr_db: 10, rms_m_s2: 1.0}\n"
                    "splits: {fractions: {train: 0.5, validation: 0.25, test: 0.25}}\n")
    generate(load_grid(grid), tmp_path / "ds", n_jobs=1, progress=False)
    gap = load_script("experiments/healthy_gap")
    args = ["--data", str(tmp_path / "ds"), "--split", "train"]
    assert gap.main(args) == 0
    plain = capsys.readouterr().out
    assert gap.main([*args, "--plot", str(tmp_path / "floor.png")]) == 0
    drawn = capsys.readouterr().out
    assert drawn.startswith(plain) and "wrote" in drawn and (tmp_path / "floor.png").stat().st_size > 0
