import json

import numpy as np
import pytest
from conftest import REALDATA

from acbb_sim.cli.acbb import main
from training.compare import ENVELOPE_ORDERS, compare_signals
from training.features import envelope_order

IR007 = REALDATA / "cwru" / "12k_DE" / "12k_Drive_End_IR007_0_105.mat"


def _impulses(f0, fs=12000.0, n=12000, seed=0):
    t = np.arange(n) / fs
    x = 0.1 * np.random.default_rng(seed).normal(size=n)
    for t0 in np.arange(0, t[-1], 1 / f0):
        m = t >= t0
        x[m] += np.exp(-(t[m] - t0) * 900) * np.sin(2 * np.pi * 3000 * (t[m] - t0))
    return x


def test_identical_signals():
    x = _impulses(107.0)
    r = compare_signals(x, 12000.0, x, 12000.0, 29.95, 107.0)
    assert r["table67"]["rmse"] == pytest.approx(0.0, abs=1e-12)
    assert r["envelope_distance"] == pytest.approx(0.0, abs=1e-12)
    assert r["fault_line_hz"]["measured"] == r["fault_line_hz"]["simulated"]


def test_different_fault_lines_are_far():
    a, b = _impulses(107.0), _impulses(162.0, seed=1)
    same = compare_signals(a, 12000.0, _impulses(107.0, seed=2), 12000.0, 29.95, 107.0)["envelope_distance"]
    diff = compare_signals(a, 12000.0, b, 12000.0, 29.95, 107.0)["envelope_distance"]
    assert diff > 2 * same


def test_order_axis_is_speed_independent():
    # The same fault order at two speeds gives nearly the same order spectrum.
    o = ENVELOPE_ORDERS
    s1, s2 = (envelope_order(x - x.mean(), 12000.0, 60.0 * shaft_hz, orders=o, normalise="unit_sum")[0]
              for x, shaft_hz in ((_impulses(3.5848 * 30.0), 30.0), (_impulses(3.5848 * 28.0, seed=3), 28.0)))
    assert s1.sum() == pytest.approx(1.0) and not s1[o < 0.5].any()  # a distribution, the DC region dropped
    win = (o > 2) & (o < 5)  # the first harmonic; the impulse train's harmonics are about as tall
    assert o[win][np.argmax(s1[win])] == pytest.approx(3.5848, abs=0.05)
    assert o[win][np.argmax(s2[win])] == pytest.approx(3.5848, abs=0.05)
    assert 0.5 * np.abs(s1 - s2).sum() < 0.5


@pytest.mark.skipif(not IR007.is_file(), reason="real CWRU data not found")
def test_compare_cli_on_cwru(tmp_path, capsys):
    sim = tmp_path / "s.parquet"
    assert main(["simulate", "--preset", "skf6205", "--speed-rpm", "1797", "--radial-load-n", "300", "--axial-load-n",
                 "0", "--fault", "inner_race", "--defect-length-mm", "0.178", "--duration-s", "0.5", "--fs-hz",
                 "12000", "--snr-db", "10", "--out", str(sim)]) == 0
    capsys.readouterr()
    assert main(["compare", "--real", str(IR007), "--sim", str(sim)]) == 0
    r = json.loads(capsys.readouterr().out)
    # Both the measured IR007 record and the simulation show the inner-race line at BPFI (~162 Hz) within 2 bins.
    assert abs(r["fault_line_error_hz"]["measured_vs_simulated"]) <= 4.0
    assert set(r) >= {"table67", "envelope_distance", "kurtosis", "crest_factor"}


def test_compare_cli_errors(tmp_path, capsys):
    assert main(["compare", "--real", str(tmp_path / "none.mat"), "--sim", "x.parquet"]) != 0
    np.save(tmp_path / "a.npy", np.zeros(100))
    assert main(["compare", "--real", str(tmp_path / "a.npy"), "--sim", "x.parquet"]) != 0
    assert "--fs-hz" in capsys.readouterr().err


# --- pinned numbers: what the code before the one-spectrum refactor (fd94123) computed, to float rounding so that
# another FFT build still passes --------------------------------------------------------------------------------

def _signal(n, fs_hz, f0_hz, seed, amp=4.0):
    """White noise plus a 3 kHz ring struck at ``f0_hz`` [Hz], decaying over a period."""
    t = np.arange(n) / fs_hz
    ring = np.exp(-((t * f0_hz) % 1.0) * 40.0) * np.sin(2 * np.pi * 3000.0 * t)
    return np.random.default_rng(seed).normal(size=n) + amp * ring


def test_envelope_distance_is_unchanged():
    """``compare_signals``'s ``envelope_distance`` (the total-variation distance between the unit-sum envelope-order
    spectra of two signals, 0 equal .. 1 disjoint) between 1 s at 12 kHz and 1 s at 24 kHz (resampled to 12 kHz) of
    unit white noise plus a ring of amplitude 4 struck at 107.4 Hz, the BPFO of the SKF 6205 at 1797 rpm (shaft
    29.95 Hz: 3.59 orders), different noise draws.

    0.2377 is mostly the two noise floors, not the line: the same line with another noise draw at the same rate is
    0.228 away, noise alone 0.254. So the value pins the arithmetic, the resampling from 24 kHz, the order axis
    ``ENVELOPE_ORDERS`` and the unit-sum normalisation, as fd94123 computed it (``rel=1e-9``); the tests above hold
    the physics (identical signals at 0, other fault lines farther than the same one).
    """
    r = compare_signals(_signal(12000, 12000.0, 107.4, 1), 12000.0, _signal(24000, 24000.0, 107.4, 2), 24000.0,
                        29.95, 107.4)
    assert r["envelope_distance"] == pytest.approx(0.23771120065037107, rel=1e-9)
