"""Numbers that the layer refactor (one envelope-order spectrum, 2026-12-17) must not change, computed by the code
before it (main at fd94123) of what are now ``training.baseline.envelope_diagnosis``, ``training.features.represent``
and ``training.compare.compare_signals``.

The trainer's model input and the envelope baseline's scores were compared bit for bit before and after on one
machine; here they are pinned to float32 / float64 rounding so that another FFT build still passes. The inputs are
synthetic (``_signal``), so each pin is a regression of the arithmetic on a fixed input; each test's docstring says
what the pinned values are and which physical fact, if any, they show.
"""

import numpy as np
import pytest

from acbb_sim.physics.bearing import load_bearing
from acbb_sim.physics.kinematics import kinematic_frequencies
from training.baseline import envelope_diagnosis
from training.compare import compare_signals
from training.features import represent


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


def test_envelope_distance_is_unchanged():
    """``compare_signals``'s ``envelope_distance`` (the total-variation distance between the unit-sum envelope-order
    spectra of two signals, 0 equal .. 1 disjoint) between 1 s at 12 kHz and 1 s at 24 kHz (resampled to 12 kHz) of
    unit white noise plus a ring of amplitude 4 struck at 107.4 Hz, the BPFO of the SKF 6205 at 1797 rpm (shaft
    29.95 Hz: 3.59 orders), different noise draws.

    0.2377 is mostly the two noise floors, not the line: the same line with another noise draw at the same rate is
    0.228 away, noise alone 0.254. So the value pins the arithmetic, the resampling from 24 kHz, the order axis
    ``ENVELOPE_ORDERS`` and the unit-sum normalisation, as fd94123 computed it (``rel=1e-9``);
    ``tests/test_compare.py`` holds the physics (identical signals at 0, other fault lines farther than the same one).
    """
    r = compare_signals(_signal(12000, 12000.0, 107.4, 1), 12000.0, _signal(24000, 24000.0, 107.4, 2), 24000.0,
                        29.95, 107.4)
    assert r["envelope_distance"] == pytest.approx(0.23771120065037107, rel=1e-9)
