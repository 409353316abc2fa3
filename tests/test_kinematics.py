import pytest

from acbb_sim.physics.kinematics import kinematic_frequencies


def test_cwru_ratios(skf):
    # CWRU Bearing Data Center / shared/realdata/README.md: BPFO 3.5848, BPFI 5.4152, FTF 0.39828 x shaft.
    f = kinematic_frequencies(skf, 60.0)
    assert f["bpfo"] == pytest.approx(3.5848, abs=1e-4)
    assert f["bpfi"] == pytest.approx(5.4152, abs=1e-4)
    assert f["ftf"] == pytest.approx(0.39828, abs=1e-4)
    assert f["bsf"] == pytest.approx(2.357, abs=1e-3)
    assert f["two_bsf"] == pytest.approx(4.7135, abs=1e-3)


def test_qin_10krpm(qin):
    # Table 1 bearing at 10 000 rpm, textbook kinematics (Harris & Kotzalas 2007 vol. 1 ch. 8).
    f = kinematic_frequencies(qin, 10000)
    assert f["ftf"] == pytest.approx(71.62, abs=0.01)
    assert f["bpfo"] == pytest.approx(1360.8, abs=0.1)
    assert f["bpfi"] == pytest.approx(1805.9, abs=0.1)
    assert f["bsf"] == pytest.approx(561.4, abs=0.1)
    f30 = kinematic_frequencies(qin, 30000)
    assert f30["bpfo"] == pytest.approx(4082.3, abs=0.1)


def test_negative_speed(qin):
    with pytest.raises(ValueError, match="speed_rpm"):
        kinematic_frequencies(qin, -1)
