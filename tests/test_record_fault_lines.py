"""scripts/experiments/record_fault_lines.py: which fault family a whole recording shows, against its own null."""

import numpy as np
import pytest
from conftest import REALDATA

from acbb_sim.physics.bearing import get_preset
from acbb_sim.physics.kinematics import kinematic_frequencies

CWRU = REALDATA / "cwru"


@pytest.fixture(scope="module")
def mod(load_script):
    return load_script("experiments/record_fault_lines")


def _shows(mod, x, fs, rpm, freqs):
    fund = mod.family_orders(freqs)
    orders, ses = mod.record_ses(x, fs, rpm)
    return mod.shown_family(mod.family_scores(orders, ses, fund), mod.null_threshold(orders, ses, fund))


@pytest.mark.parametrize("fault, key", [("outer_race", "bpfo"), ("inner_race", "bpfi")])
def test_pulsed_noise_shows_its_family_and_white_noise_shows_none(mod, fault, key):
    fs, rpm, rng = 12000.0, 1797.0, np.random.default_rng(1)
    freqs = kinematic_frequencies(get_preset("skf6205"), rpm)
    t = np.arange(int(5 * fs)) / fs
    carrier = rng.standard_normal(t.size)
    pulses = (0.5 * (1 + np.cos(2 * np.pi * freqs[key] * t))) ** 16  # impacts at the fault rate
    assert _shows(mod, pulses * carrier + 0.3 * rng.standard_normal(t.size), fs, rpm, freqs) == fault
    assert _shows(mod, carrier, fs, rpm, freqs) == "healthy"


def test_identify_names_kinematic_lines(mod):
    fund = mod.family_orders(kinematic_frequencies(get_preset("skf6205"), 1797.0))
    assert mod.identify(3.0, fund) == "3x"
    assert mod.identify(fund["inner_race"] - 1, fund) == "BPFI-1x"
    assert mod.identify(2 * fund["outer_race"], fund) == "2BPFO"
    assert mod.identify(fund["ftf"], fund) == "1FTF"
    assert mod.identify(0.7 * fund["ftf"] + 0.001, fund) == "?"


def test_size_trends_rank_each_quantity_against_size(mod):
    rows = [("inner_race", 0.178, 1.0, 5.0, 30.0), ("inner_race", 0.178, 1.2, 4.0, 31.0),
            ("inner_race", 0.533, 3.0, 2.0, 20.0), ("inner_race", 0.533, 3.5, 1.0, 22.0),
            ("outer_race", 0.356, 2.0, 1.0, 10.0),  # one size only: no trend
            ("ball", None, 1.0, 1.0, 1.0), ("healthy", None, 0.5, 0.0, 0.0)]
    t = mod.size_trends(rows)
    assert set(t) == {"inner_race"}
    np.testing.assert_allclose(t["inner_race"]["sizes_mm"], [0.178, 0.533])
    np.testing.assert_allclose(t["inner_race"]["rms_m_s2"]["mean"], [1.1, 3.25])
    assert t["inner_race"]["rms_m_s2"]["tau"] > 0.6  # rises with size
    assert t["inner_race"]["kurtosis"]["tau"] < -0.6 and t["inner_race"]["own_db"]["tau"] < -0.6


def test_bad_arguments_are_one_usage_error(mod):
    for argv in (["/no/such/dir"], ["--segment", "10"]):
        with pytest.raises(SystemExit) as exc:
            mod.main(argv)
        assert exc.value.code == 2


@pytest.mark.skipif(not (CWRU / "12k_DE").is_dir(), reason=f"real CWRU data not found at {CWRU}")
def test_cwru_b021_carries_an_inner_race_comb(mod):
    """The finding the sim-to-real note rests on: CWRU's 0.021-in ball-fault records show BPFI, not 2xBSF."""
    from acbb_sim.dataset.recordings import _cwru_file

    bearing = get_preset("skf6205")
    for path in sorted((CWRU / "12k_DE").glob("12k_Drive_End_B021_*.mat")):
        rec = _cwru_file(path, bearing)
        assert _shows(mod, rec.signal, rec.fs_hz, rec.speed_rpm, rec.frequencies_hz) == "inner_race", rec.name


@pytest.mark.skipif(not (CWRU / "12k_DE").is_dir(), reason=f"real CWRU data not found at {CWRU}")
def test_cwru_outer_race_lines_do_not_grow_with_defect_size(mod):
    """Why a size regressor that reads levels cannot carry to CWRU: its 0.007-in outer-race records show stronger
    BPFO lines and as much RMS as its 0.021-in ones (and the 0.014-in ones the least of all)."""
    from acbb_sim.dataset.recordings import _cwru_file

    bearing = get_preset("skf6205")
    rows = []
    for size in ("007", "014", "021"):
        for path in sorted((CWRU / "12k_DE").glob(f"12k_Drive_End_OR{size}@6_*.mat")):
            rec = _cwru_file(path, bearing)
            fund = mod.family_orders(rec.frequencies_hz)
            orders, ses = mod.record_ses(rec.signal, rec.fs_hz, rec.speed_rpm)
            rows.append(("outer_race", rec.defect_size_mm, float(np.std(rec.signal)), 0.0,
                         mod.family_scores(orders, ses, fund)["outer_race"][0]))
    t = mod.size_trends(rows)["outer_race"]
    own, rms = t["own_db"]["mean"], t["rms_m_s2"]["mean"]  # per size: 0.178, 0.356, 0.533 mm
    assert own[0] > own[2] > own[1]
    assert rms[0] > rms[1] and rms[2] > rms[1]
