"""Numbers that the layer refactor (one envelope-order spectrum, 2026-12-17) must not change, computed by the code
before it (main at fd94123: ``acbb_sim.realdata.envelope_diagnosis``, ``training.features.represent``,
``acbb_sim.compare``).

The trainer's model input and the envelope baseline's scores were compared bit for bit before and after on one
machine; here they are pinned to float32 / float64 rounding so that another FFT build still passes.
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
    w = np.stack([_signal(2048, 12000.0, 107.4, s, 1.0) for s in range(3)]
                 + [_signal(2048, 25600.0, 170.0, 9, 1.0)])[:, None, :]  # (4, 1, 2048), two sample rates
    x = represent(w, "envelope_order", np.array([12000.0] * 3 + [25600.0]), np.array([1797.0, 1750.0, 1730.0, 3000.0]),
                  **options)
    assert x.dtype == np.float32
    np.testing.assert_allclose(x[[0, 3], -1, [5, 200]], before, rtol=1e-6)


def test_envelope_distance_is_unchanged():
    r = compare_signals(_signal(12000, 12000.0, 107.4, 1), 12000.0, _signal(24000, 24000.0, 107.4, 2), 24000.0,
                        29.95, 107.4)
    assert r["envelope_distance"] == pytest.approx(0.23771120065037107, rel=1e-9)
