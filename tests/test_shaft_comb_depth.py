"""scripts/experiments/shaft_comb_depth.py: the heights of the whole-order envelope lines of signals whose depths are
known, and the depth a height reads back as."""

import numpy as np
import pytest


def _am_noise(fs, speed_rpm, orders_depths, seconds=1.5, seed=0):
    """White noise amplitude-modulated at the given shaft orders, (n,)."""
    t = np.arange(int(seconds * fs)) / fs
    am = 1 + sum(d * np.cos(2 * np.pi * k * speed_rpm / 60 * t + k) for k, d in orders_depths)
    return np.random.default_rng(seed).normal(size=t.size) * am


def test_line_heights_grow_as_the_depth_squared_and_skip_the_mains(load_script):
    comb = load_script("experiments/shaft_comb_depth")
    fs, rpm = 51200.0, 900.0
    h = np.array([comb.line_heights(_am_noise(fs, rpm, [(2, 0.02), (3, 0.08)], seed=s), fs, rpm, None)
                  for s in range(6)])
    one, two, three = np.median(h[:, 0]), np.median(h[:, 1]), np.median(h[:, 2])
    assert one < 8  # no line at 1x: the largest of a few floor bins
    # four times the depth: 20 log10(4) = 12 dB higher, within the floor's scatter
    assert three - two == pytest.approx(12.0, abs=3.0) and two > one + 5
    # the mains modulation's lines (2x and 4x line_hz: 100 and 200 Hz, 6.67 and 13.3 orders at 900 rpm) are left out
    # where they fall within 0.07 orders of a harmonic: at 1000 rpm 2 x 50 Hz is 6.0 orders
    assert np.isnan(comb.line_heights(_am_noise(fs, 1000.0, []), fs, 1000.0, 50.0)[5])
    assert not np.isnan(comb.line_heights(_am_noise(fs, rpm, []), fs, rpm, 50.0)).any()


def test_depth_offset_reads_a_height_back_as_its_depth(load_script):
    comb = load_script("experiments/shaft_comb_depth")
    depths = np.array([[0.01, 0.03, 0.05], [0.04, np.nan, 0.025]])
    heights = 40.0 + 20 * np.log10(depths)
    # the lines of depth <= MIN_FIT_DEPTH (0.02) are left out of the fit; NaN (no such line) too
    heights[0, 0] = 99.0
    assert comb.depth_offset(heights, depths) == pytest.approx(40.0)


def test_envelope_heights_find_a_line_at_a_mains_multiple(load_script):
    comb = load_script("experiments/shaft_comb_depth")
    fs, rpm = 51200.0, 900.0
    t = np.arange(int(1.5 * fs)) / fs
    x = np.random.default_rng(1).normal(size=t.size) * (1 + 0.1 * np.cos(2 * np.pi * 300.0 * t))
    at, beside = comb.envelope_heights(x, fs, rpm, [300.0, 350.0])
    assert at > 20 and beside < 10
