"""Shaft-rate and mains amplitude modulation (reference §5 item 5): the lines they put into the envelope spectrum."""

import numpy as np
import pytest

from acbb_sim.bearing import get_preset
from acbb_sim.simulate import SimulationConfig, simulate
from acbb_sim.spectra import squared_envelope_spectrum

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
