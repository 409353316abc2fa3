"""``training.baseline``: the training-free envelope diagnosis, on synthetic signals and on real recordings."""

from pathlib import Path

import numpy as np
import pytest
from conftest import REALDATA

from acbb_sim.dataset.recordings import load_cwru, load_manifest
from acbb_sim.physics.bearing import load_bearing
from acbb_sim.physics.kinematics import kinematic_frequencies
from training.baseline import envelope_diagnosis
from training.windows import cut_windows

CWRU = REALDATA / "cwru"
needs_cwru = pytest.mark.skipif(not CWRU.is_dir(), reason=f"real CWRU data not found at {CWRU}")

# The committed manifests: their recordings are relative to the real-data root (`# root: data`), which the conftest
# sets for the session (ACBB_REAL_DATA = REALDATA), so their skip conditions look under REALDATA too.
REPO = Path(__file__).resolve().parents[1]
REAL_SETS = REPO / "datasets" / "real"
CWRU48_MANIFEST = REAL_SETS / "cwru48k_manifest.csv"
CWRU48 = REALDATA / "cwru" / "48k_DE"
needs_cwru48 = pytest.mark.skipif(
    not CWRU48.is_dir(), reason=f"real CWRU 48 kHz data not found at {CWRU48} (used by {CWRU48_MANIFEST.name})")


@needs_cwru
def test_envelope_baseline_finds_clear_faults():
    # Smith & Randall (MSSP 2015): inner-race and most outer-race files show their fault line clearly.
    recs = {r.name: r for r in load_cwru(CWRU)}
    for name, label in (("12k_Drive_End_IR007_0_105", "inner_race"), ("12k_Drive_End_OR021@6_1_235", "outer_race")):
        r = recs[name]
        calls = [envelope_diagnosis(w, r.fs_hz, r.frequencies_hz)[0] for w in cut_windows(r.signal, 2048)]
        assert np.mean([c == label for c in calls]) > 0.9


@needs_cwru48
def test_envelope_baseline_inner_race_48k():
    # Smith & Randall (MSSP 2015): IR007 shows its BPFI line clearly. 8192 samples at 48 kHz = 170 ms, the same
    # duration as the 2048-sample windows of the 12 kHz test above.
    r = next(r for r in load_manifest(CWRU48_MANIFEST) if r.name == "48k_Drive_End_IR007_0_109")
    calls = [envelope_diagnosis(w, r.fs_hz, r.frequencies_hz)[0] for w in cut_windows(r.signal, 8192)]
    assert len(calls) == 29
    assert np.mean([c == "inner_race" for c in calls]) > 0.9


def test_envelope_baseline_synthetic():
    fs, f0 = 12000.0, 107.0
    t = np.arange(8192) / fs
    rng = np.random.default_rng(0)
    x = rng.normal(size=t.size)
    for t0 in np.arange(0, t[-1], 1 / f0):
        m = t >= t0
        x[m] += 8 * np.exp(-(t[m] - t0) * 800) * np.sin(2 * np.pi * 3000 * (t[m] - t0))
    freqs = {"shaft": 30.0, "bpfo": f0, "bpfi": 162.0, "bsf": 70.7}
    assert envelope_diagnosis(x, fs, freqs)[0] == "outer_race"
    assert envelope_diagnosis(rng.normal(size=t.size), fs, freqs)[0] == "healthy"


# --- pinned numbers: what the code before the one-spectrum refactor (fd94123) computed, to float rounding so that
# another FFT build still passes --------------------------------------------------------------------------------

def _signal(n, fs_hz, f0_hz, seed, amp=4.0):
    """White noise plus a 3 kHz ring struck at ``f0_hz`` [Hz], decaying over a period."""
    t = np.arange(n) / fs_hz
    ring = np.exp(-((t * f0_hz) % 1.0) * 40.0) * np.sin(2 * np.pi * 3000.0 * t)
    return np.random.default_rng(seed).normal(size=n) + amp * ring


def test_envelope_baseline_scores_are_unchanged():
    """The envelope baseline's score of each fault family (its harmonic energy at 1-3 x BPFO, BPFI and 2 x BSF, 2 bins
    tolerance, over a flat floor at the median squared-envelope level) for four 2048-sample windows at 12 kHz of the
    SKF 6205 at 1797 rpm (BPFO 107.4, BPFI 162.2, 2 x BSF 141.2 Hz): unit white noise plus a ring of amplitude 4
    struck at BPFO, at BPFI, at 2 x BSF, and once (1 Hz: a single strike in the 0.17 s window).

    The physics the values show: in each of the first three windows the struck family scores highest (outer race
    7.05, inner race 6.56, ball 5.51), yet every score stays below the threshold of 15 (twice the 99.9th percentile
    of white noise's, 7.4), so all four windows are called healthy: a weak line is not a fault to the baseline. The
    single strike lifts the outer- and inner-race scores (9.3, 9.7) without any line. The 17-digit values are those
    the code at fd94123 computed (``rel=1e-9``): a change to the band, the floor, the harmonics or the tolerance of
    the score moves them.
    """
    fr = kinematic_frequencies(load_bearing("skf6205"), 1797.0)
    calls = [envelope_diagnosis(_signal(2048, 12000.0, f0, 0), 12000.0, fr)
             for f0 in (fr["bpfo"], fr["bpfi"], 2 * fr["bsf"], 1.0)]
    before = [{"outer_race": 7.0479778573679575, "inner_race": 5.240752911816213, "ball": 4.934099781872276},
              {"outer_race": 4.7322685316244515, "inner_race": 6.563888671248454, "ball": 4.40256157770037},
              {"outer_race": 4.752953792829701, "inner_race": 4.526204976539471, "ball": 5.505633240878903},
              {"outer_race": 9.297899842497106, "inner_race": 9.717792197092823, "ball": 5.649750186185126}]
    assert [label for label, _ in calls] == ["healthy"] * 4  # every score below the threshold of 15
    for (_, scores), pinned in zip(calls, before, strict=True):
        assert scores == pytest.approx(pinned, rel=1e-9)
