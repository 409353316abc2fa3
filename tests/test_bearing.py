import math
from pathlib import Path

import pytest
import yaml

from acbb_sim.physics.bearing import PRESETS, BearingError, bearing_from_dict, get_preset, load_bearing
from acbb_sim.physics.kinematics import kinematic_frequencies


def test_qin2020_table1_as_printed(qin):
    # Qin et al. 2020, Table 1.
    assert qin.n_balls == 19
    assert qin.ball_diameter == pytest.approx(8.731e-3)
    assert qin.pitch_diameter == pytest.approx(60e-3)
    assert qin.inner_groove_radius == pytest.approx(4.802e-3)
    assert qin.outer_groove_radius == pytest.approx(4.671e-3)
    assert math.degrees(qin.contact_angle) == pytest.approx(15.0)
    # Derived values of Qin et al. 2020 Table 1: ball mass and inertia from D and the Si3N4 density (the paper's
    # m = 0.1011 kg is the ring's), gamma = D cos(alpha)/dm, Harris & Kotzalas 2007 vol. 1 ch. 2.
    assert qin.f_i == pytest.approx(0.5500, abs=1e-4)
    assert qin.f_o == pytest.approx(0.5350, abs=1e-4)
    assert qin.BD == pytest.approx(0.7420e-3, rel=1e-3)
    assert qin.inner_centre_radius == pytest.approx(30.422e-3, rel=1e-4)
    assert qin.ball_mass == pytest.approx(1.1326e-3, rel=1e-3)
    assert qin.ball_inertia == pytest.approx(8.634e-9, rel=1e-3)
    assert any("swapped" in n for n in qin.notes)


def test_unknown_preset_lists_valid():
    with pytest.raises(BearingError, match="qin2020.*skf6205"):
        get_preset("nope")


def test_yaml_roundtrip(tmp_path, qin):
    path = tmp_path / "b.yaml"
    path.write_text(yaml.safe_dump(qin.to_dict()))
    b = load_bearing(path)
    assert b.n_balls == qin.n_balls
    assert b.ball_diameter == pytest.approx(qin.ball_diameter)
    assert b.inner_groove_radius == pytest.approx(qin.inner_groove_radius)
    assert b.ball_material.youngs_modulus == qin.ball_material.youngs_modulus


def test_yaml_groove_ratios(tmp_path):
    d = {"n_balls": 9, "ball_diameter_mm": 7.94, "pitch_diameter_mm": 39.04, "inner_groove_ratio": 0.52,
         "outer_groove_ratio": 0.52, "contact_angle_deg": 0}
    b = bearing_from_dict(d)
    assert b.f_i == pytest.approx(0.52)


BASE = {"n_balls": 9, "ball_diameter_mm": 7.94, "pitch_diameter_mm": 39.04, "inner_groove_ratio": 0.52,
        "outer_groove_ratio": 0.52, "contact_angle_deg": 0}


@pytest.mark.parametrize(
    ("change", "match"),
    [
        ({"ball_diameter_mm": -1.0}, "ball_diameter"),
        ({"ball_diameter_mm": 0.0}, "ball_diameter"),
        ({"pitch_diameter_mm": 0.0}, "pitch_diameter"),
        ({"inner_groove_ratio": 0.5}, "inner_groove_radius.*> 0.5"),
        ({"outer_groove_ratio": 0.45}, "outer_groove_radius"),
        ({"n_balls": 30}, "do not fit"),
        ({"n_balls": 2}, "n_balls"),
        ({"n_balls": 9.5}, "n_balls"),
        ({"contact_angle_deg": 95}, "contact_angle"),
        ({"ball_diameter_mm": 25.0}, "ball_diameter"),
        ({"radial_clearance_mm": -0.01}, "radial_clearance"),
        ({"colour": "red"}, "colour: unknown key"),
        ({"ball_material": {"youngs_modulus_pa": -1, "poisson_ratio": 0.3, "density_kg_m3": 7800}},
         "ball_material.*youngs_modulus"),
        ({"ball_material": "unobtainium"}, "ball_material"),
    ],
)
def test_invalid_geometry_names_field(change, match):
    d = dict(BASE)
    d.update(change)
    with pytest.raises(BearingError, match=match):
        bearing_from_dict(d)


def test_missing_required_and_both_radius_forms():
    d = dict(BASE)
    del d["n_balls"]
    with pytest.raises(BearingError, match="n_balls: required"):
        bearing_from_dict(d)
    d = dict(BASE, inner_groove_radius_mm=4.1)
    with pytest.raises(BearingError, match="exactly one"):
        bearing_from_dict(d)


def test_missing_file():
    with pytest.raises(BearingError, match="not found"):
        load_bearing("does/not/exist.yaml")


def test_presets_are_valid_and_frozen():
    for b in PRESETS.values():
        with pytest.raises(AttributeError):
            b.n_balls = 3  # frozen dataclass


# The bearing files of the committed real-data sets (datasets/real/)
REPO = Path(__file__).resolve().parents[1]
REAL_SETS = REPO / "datasets" / "real"
CWRU48_BEARING = REAL_SETS / "skf6205_cwru.yaml"
MFPT_BEARING = REAL_SETS / "mfpt_nice.yaml"


def test_cwru_bearing_yaml_kinematic_ratios():
    # CWRU bearing page, quoted in shared/realdata/README.md: multiples of shaft speed for the SKF 6205-2RS JEM.
    b = load_bearing(CWRU48_BEARING)
    f = {k: v / 30.0 for k, v in kinematic_frequencies(b, 1800.0).items()}  # 1800 rpm = 30 Hz shaft
    assert f["bpfo"] == pytest.approx(3.5848, rel=1e-4)
    assert f["bpfi"] == pytest.approx(5.4152, rel=1e-4)
    assert f["ftf"] == pytest.approx(0.39828, rel=2e-4)  # 0.39831 from z, D, dm as printed
    assert f["two_bsf"] == pytest.approx(4.7135, rel=1e-4)  # the page's "BSF" is 2 x BSF
    # The fields CWRU does not publish come from the skf6205 preset.
    p = get_preset("skf6205")
    assert b.name == "skf6205_cwru" and (b.n_balls, b.contact_angle) == (p.n_balls, p.contact_angle)
    for key in ("ball_diameter", "pitch_diameter", "inner_groove_radius", "outer_groove_radius", "radial_clearance",
                "ring_mass", "damping"):
        assert getattr(b, key) == pytest.approx(getattr(p, key), rel=1e-12), key
    assert (b.ball_material, b.race_material) == (p.ball_material, p.race_material)


def test_mfpt_bearing_yaml_defect_frequencies():
    # shared/realdata/README.md: the NICE bearing at 25 Hz shaft rate: BPFO 81.1, BPFI 118.9, BSF 63.9, FTF 10.1 Hz.
    f = kinematic_frequencies(load_bearing(MFPT_BEARING), 1500.0)
    assert (f["bpfo"], f["bpfi"], f["bsf"], f["ftf"]) == pytest.approx((81.1, 118.9, 63.9, 10.1), abs=0.05)
    b = load_bearing(MFPT_BEARING)
    assert (b.name, b.n_balls, b.contact_angle) == ("mfpt_nice", 8, 0.0)
    assert (b.f_i, b.f_o) == pytest.approx((0.52, 0.52))
