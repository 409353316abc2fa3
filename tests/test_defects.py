"""Tests for acbb_sim.physics.defects: defect profiles, geometric cap and the excitation table."""

import dataclasses
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.interpolate import CubicSpline
from scipy.stats import truncnorm

from acbb_sim.physics.defects import (
    CAP_MODES,
    DEFECT_LOCATIONS,
    EXCITATIONS,
    DefectSpec,
    contact_radii,
    depth_profile,
    excitation_table,
    geometric_cap,
    max_drop,
    spline_knots,
)

# Table 1 bearing, Qin et al. 2020.
D = 8.731e-3
DM = 60e-3
ALPHA = math.radians(15.0)
R_I = 4.802e-3
R_O = 4.671e-3

# Table 2 defects: B = H = 0.1 mm.
B = 0.1e-3
H = 0.1e-3


@pytest.fixture(scope="module")
def outer_radii():
    return contact_radii(D, DM, ALPHA, R_O, "outer")


def spec(**kw):
    base = dict(location="outer_race", length=0.3e-3, width=B, depth=H)
    base.update(kw)
    return DefectSpec(**base)


# --- contact radii -----------------------------------------------------------------------------


def test_contact_radii_table1():
    # Contact ellipse of Table 1 (Hamrock & Dowson 1981, exact elliptic integrals; Harris & Kotzalas 2007 vol. 1 ch. 6).
    rx_i, ry_i = contact_radii(D, DM, ALPHA, R_I, "inner")
    rx_o, ry_o = contact_radii(D, DM, ALPHA, R_O, "outer")
    assert_allclose([rx_i, ry_i], [3.7519e-3, 48.026e-3], rtol=5e-4)
    assert_allclose([rx_o, ry_o], [4.9791e-3, 66.747e-3], rtol=5e-4)


def test_contact_radii_validation():
    with pytest.raises(ValueError, match="race: must be one of"):
        contact_radii(D, DM, ALPHA, R_O, "middle")
    with pytest.raises(ValueError, match="groove_radius"):
        contact_radii(D, DM, ALPHA, 0.4 * D, "outer")
    with pytest.raises(ValueError, match="ball_diameter"):
        contact_radii(-D, DM, ALPHA, R_O, "outer")


# --- geometric cap -----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("length", "expected_um"),
    # Rigid-ball drop over a gap of length L: (L/2)^2/(2 R_x), outer race, R_x = D (1 + gamma)/2 = 4.98 mm.
    [(0.1e-3, 0.25), (0.3e-3, 2.26), (0.5e-3, 6.28)],
)
def test_rolling_cap_maximum(outer_radii, length, expected_um):
    rx, _ = outer_radii
    s = np.linspace(0.0, length, 257)
    cap = geometric_cap(s, length, rx)
    assert_allclose(cap.max() * 1e6, expected_um, rtol=0.01)
    assert_allclose(cap[128], (length / 2) ** 2 / (2 * rx), rtol=1e-12)
    assert cap[0] == 0.0 and cap[-1] == 0.0
    # A rectangular H = 0.1 mm defect is limited to the same values.
    table = excitation_table(
        spec(length=length, excitation="rectangular"), rx, None, np.random.default_rng(0)
    )
    assert_allclose(table.max() * 1e6, expected_um, rtol=0.01)
    assert_allclose(table, cap, rtol=0, atol=0)


def test_rolling_cap_is_parabolic_and_symmetric(outer_radii):
    rx, _ = outer_radii
    L = 0.5e-3
    s = np.linspace(0.0, L, 101)
    cap = geometric_cap(s, L, rx)
    assert_allclose(cap, cap[::-1], rtol=1e-12, atol=1e-24)
    assert_allclose(cap[:51], s[:51] ** 2 / (2 * rx), rtol=1e-12)
    # Zero outside the defect.
    assert_allclose(geometric_cap(np.array([-1e-4, L + 1e-4]), L, rx), 0.0)


def test_transverse_cap(outer_radii):
    # Drop limited by the width B: (B/2)^2/(2 R_y) ~ 0.02 um for B = 0.1 mm, R_y = f D/(2f - 1) = 66.7 mm.
    rx, ry = outer_radii
    L = 0.5e-3
    s = np.linspace(0.0, L, 257)
    cap = geometric_cap(s, L, rx, width=B, transverse_radius=ry)
    expected = (B / 2) ** 2 / (2 * ry)
    assert_allclose(cap.max(), expected, rtol=1e-12)
    assert round(cap.max() * 1e6, 2) == 0.02
    table = excitation_table(spec(length=L, cap="full"), rx, ry, np.random.default_rng(1))
    assert table.max() <= expected * (1 + 1e-12)
    assert_allclose(max_drop(spec(length=L, cap="full"), rx, ry), expected, rtol=1e-12)


def test_transverse_cap_needs_both_arguments(outer_radii):
    rx, ry = outer_radii
    with pytest.raises(ValueError, match="give both"):
        geometric_cap(0.0, 1e-4, rx, width=B)
    with pytest.raises(ValueError, match="transverse_radius: required"):
        excitation_table(spec(cap="full"), rx, None, np.random.default_rng(0))


# --- spline knots (Eq. 15) ---------------------------------------------------------------------


def test_spline_knots_reproducible_and_bounded():
    L = 0.5e-3
    l1, f1 = spline_knots(L, H, np.random.default_rng(42))
    l2, f2 = spline_knots(L, H, np.random.default_rng(42))
    _, f3 = spline_knots(L, H, np.random.default_rng(43))
    assert_allclose(l1, np.linspace(0.0, L, 9))
    np.testing.assert_array_equal(f1, f2)
    assert np.all(l1 == l2)
    assert not np.allclose(f1, f3)
    assert f1[0] == H and f1[-1] == H
    assert np.all((f1 >= 0.0) & (f1 <= H))


def test_spline_knots_moments():
    # Interior heights: N(H/2, (H/6)^2) truncated to [0, H] = +-3 sigma.
    rng = np.random.default_rng(7)
    f = spline_knots(0.3e-3, H, rng, n_intervals=20_001)[1][1:-1]  # 20 000 interior draws
    assert f.min() >= 0.0 and f.max() <= H
    mean, var = truncnorm.stats(-3.0, 3.0, moments="mv")
    sigma = H / 6
    expected_mean = H / 2 + sigma * float(mean)
    expected_std = sigma * math.sqrt(float(var))
    stderr = expected_std / math.sqrt(f.size)
    assert abs(f.mean() - expected_mean) < 4 * stderr
    assert abs(f.std() / expected_std - 1.0) < 0.03
    assert expected_std < sigma  # the truncation narrows the distribution a little (0.986 sigma)


def test_spline_passes_through_knots():
    L = 0.5e-3
    l, f = spline_knots(L, H, np.random.default_rng(3), n_intervals=6)
    h = depth_profile("spline", l, L, H, knots=(l, f))
    assert_allclose(h, H - f, rtol=0, atol=1e-18)  # Eq. (16): h = H_max - f(l)
    # Between knots: the natural cubic spline, clipped to [0, H].
    s = np.linspace(0.0, L, 1001)
    ref = np.clip(H - CubicSpline(l, f, bc_type="natural")(s), 0.0, H)
    assert_allclose(depth_profile("spline", s, L, H, knots=(l, f)), ref, rtol=0, atol=1e-18)
    assert CubicSpline(l, f, bc_type="natural")(np.array([0.0, L]), 2) == pytest.approx([0.0, 0.0], abs=1e-3)


def test_spline_table_uses_knots_from_rng():
    # The table draws only the knots from rng, so the same seed reproduces it.
    L = 0.4e-3
    sp = spec(length=L, cap="none", n_intervals=8)
    table = excitation_table(sp, 4.98e-3, None, np.random.default_rng(11), n_points=257)
    l, f = spline_knots(L, H, np.random.default_rng(11), n_intervals=8)
    s = np.linspace(0.0, L, 257)
    assert_allclose(table, depth_profile("spline", s, L, H, knots=(l, f)), rtol=0, atol=0)
    assert_allclose(table[::32], H - f, rtol=0, atol=1e-18)  # 256/8 = 32 samples per interval
    other = excitation_table(sp, 4.98e-3, None, np.random.default_rng(12), n_points=257)
    assert not np.allclose(table, other)


def test_spline_knots_validation():
    with pytest.raises(ValueError, match="n_intervals: must be an integer >= 2"):
        spline_knots(1e-4, H, np.random.default_rng(0), n_intervals=1)
    with pytest.raises(ValueError, match="defect_length"):
        spline_knots(0.0, H, np.random.default_rng(0))
    l, f = spline_knots(1e-4, 0.0, np.random.default_rng(0))
    assert np.all(f == 0.0)


# --- depth profiles ----------------------------------------------------------------------------


def test_half_sine_and_triangular_shapes():
    L = 0.3e-3
    s = np.linspace(0.0, L, 257)
    hs = depth_profile("half_sine", s, L, H)
    assert hs.argmax() == 128 and hs[128] == pytest.approx(H, rel=1e-12)
    assert_allclose(hs, H * np.sin(np.pi * s / L), rtol=1e-12, atol=1e-19)
    tri = depth_profile("triangular", s, L, H)
    assert tri[128] == pytest.approx(H, rel=1e-12)
    assert_allclose(tri[:129], 2 * H * s[:129] / L, rtol=1e-12, atol=1e-20)  # rising linearly
    assert_allclose(np.diff(tri[:129], 2), 0.0, atol=1e-18)  # linear on each half
    assert_allclose(np.diff(tri[128:], 2), 0.0, atol=1e-18)
    assert_allclose(tri, tri[::-1], atol=1e-18)


def test_profiles_zero_outside_and_rectangular_flat():
    L = 0.3e-3
    outside = np.array([-1e-6, L + 1e-6])
    for kind in ("rectangular", "half_sine", "triangular"):
        assert_allclose(depth_profile(kind, outside, L, H), 0.0)
    assert_allclose(depth_profile("rectangular", np.linspace(0, L, 11), L, H), H)
    # Broadcasting over any shape.
    assert depth_profile("half_sine", np.zeros((3, 4)), L, H).shape == (3, 4)


def test_depth_profile_validation():
    with pytest.raises(ValueError, match=r"kind: must be one of \('spline', 'rectangular'"):
        depth_profile("square", 0.0, 1e-4, H)
    with pytest.raises(ValueError, match="knots: required"):
        depth_profile("spline", 0.0, 1e-4, H)


# --- excitation table --------------------------------------------------------------------------


def test_cap_none_rectangular_is_paper_model():
    table = excitation_table(
        spec(excitation="rectangular", cap="none"), 4.98e-3, None, np.random.default_rng(0)
    )
    assert table.shape == (257,)
    assert_allclose(table, H)


@pytest.mark.parametrize("excitation", EXCITATIONS)
@pytest.mark.parametrize("cap", CAP_MODES)
def test_table_nonnegative_and_zero_at_ends(outer_radii, excitation, cap):
    rx, ry = outer_radii
    table = excitation_table(
        spec(excitation=excitation, cap=cap), rx, ry, np.random.default_rng(5), n_points=65
    )
    assert table.shape == (65,) and table.dtype == np.float64
    assert np.all(table >= 0.0)
    assert table.max() <= max_drop(spec(excitation=excitation, cap=cap), rx, ry) * (1 + 1e-12)
    if not (cap == "none" and excitation == "rectangular"):
        assert table[0] == 0.0 and table[-1] == 0.0


def test_max_drop_exact_for_deterministic_shapes(outer_radii):
    rx, _ = outer_radii
    for excitation in ("rectangular", "half_sine", "triangular"):
        sp = spec(length=0.5e-3, excitation=excitation)
        table = excitation_table(sp, rx, None, np.random.default_rng(0))  # L/2 is sampled (odd n_points)
        assert_allclose(table.max(), max_drop(sp, rx, None), rtol=1e-12)
        assert_allclose(max_drop(sp, rx, None), (0.25e-3) ** 2 / (2 * rx), rtol=1e-12)
    assert max_drop(spec(cap="none"), rx, None) == H
    assert max_drop(spec(depth=0.0), rx, None) == 0.0


@pytest.mark.parametrize(
    "kw",
    [dict(length=0.0), dict(depth=0.0), dict(location="none")],
)
def test_healthy_is_all_zeros(kw):
    sp = spec(**kw)
    assert sp.is_healthy
    table = excitation_table(sp, 4.98e-3, None, np.random.default_rng(0), n_points=33)
    assert table.shape == (33,)
    assert np.all(table == 0.0)
    assert not spec().is_healthy


def test_rng_untouched_without_spline():
    rng = np.random.default_rng(9)
    before = rng.bit_generator.state
    excitation_table(spec(excitation="half_sine"), 4.98e-3, None, rng)
    assert rng.bit_generator.state == before


# --- DefectSpec validation ---------------------------------------------------------------------


def test_defect_spec_defaults_and_frozen():
    sp = spec()
    assert (sp.excitation, sp.angle, sp.cap, sp.n_intervals, sp.coupling) == (
        "spline",
        0.0,
        "rolling",
        8,
        False,
    )
    assert sp.location in DEFECT_LOCATIONS
    with pytest.raises(dataclasses.FrozenInstanceError):
        sp.length = 1.0


@pytest.mark.parametrize(
    ("kw", "match"),
    [
        (dict(length=-1e-4), r"DefectSpec.length: must be finite and >= 0, got -0.0001"),
        (dict(width=-1e-4), r"DefectSpec.width"),
        (dict(depth=float("nan")), r"DefectSpec.depth"),
        (dict(location="cage"), r"DefectSpec.location: must be one of \('none', 'outer_race'"),
        (dict(excitation="square"), r"DefectSpec.excitation: must be one of \('spline'"),
        (dict(cap="partial"), r"DefectSpec.cap: must be one of \('rolling', 'full', 'none'\)"),
        (dict(n_intervals=1), r"DefectSpec.n_intervals: must be an integer >= 2, got 1"),
        (dict(n_intervals=2.5), r"DefectSpec.n_intervals"),
        (dict(coupling="yes"), r"DefectSpec.coupling"),
        (dict(angle=float("inf")), r"DefectSpec.angle"),
    ],
)
def test_defect_spec_validation(kw, match):
    with pytest.raises(ValueError, match=match):
        spec(**kw)


def test_excitation_table_validation():
    with pytest.raises(ValueError, match="n_points: must be an integer >= 2"):
        excitation_table(spec(), 4.98e-3, None, np.random.default_rng(0), n_points=1)
    with pytest.raises(ValueError, match="rolling_radius"):
        excitation_table(spec(), 0.0, None, np.random.default_rng(0))
