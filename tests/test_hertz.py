import numpy as np
import pytest

from acbb_sim.physics.hertz import bearing_hertz_constants, contact_ellipse, effective_modulus, series_constant


def test_effective_modulus_table1(qin):
    # Hybrid pair (Si3N4 ball, steel races) of Qin 2020 Table 1: E' = 2 / sum (1 - nu^2)/E = 2.7244e11 Pa.
    assert effective_modulus(qin.ball_material, qin.race_material) == pytest.approx(2.7244e11, rel=1e-4)


def test_exact_constants_table1(qin):
    # Table 1 with exact elliptic integrals (Hamrock & Dowson 1981; Harris & Kotzalas 2007 vol. 1 ch. 6), computed
    # independently: K_i 2.3851e10, K_o 2.7914e10, series K 9.1039e9 N/m^1.5.
    h = bearing_hertz_constants(qin, method="exact")
    assert h.k_inner == pytest.approx(2.3851e10, rel=5e-3 / 10)
    assert h.k_outer == pytest.approx(2.7914e10, rel=5e-4)
    assert h.k_total == pytest.approx(9.1039e9, rel=5e-4)
    assert h.inner.Rx == pytest.approx(3.7519e-3, rel=1e-4)
    assert h.outer.Ry == pytest.approx(66.747e-3, rel=1e-4)


@pytest.mark.parametrize(("method", "ki", "ko", "k"), [
    ("brewe_hamrock", 2.3766e10, 2.7833e10, 9.0742e9),  # Brewe & Hamrock 1977 fits
    ("hamrock_brewe", 2.3423e10, 2.7448e10, 8.9459e9),  # Hamrock & Brewe 1983 fits
])
def test_approximate_constants(qin, method, ki, ko, k):
    h = bearing_hertz_constants(qin, method=method)
    assert h.k_inner == pytest.approx(ki, rel=5e-3)
    assert h.k_outer == pytest.approx(ko, rel=5e-3)
    assert h.k_total == pytest.approx(k, rel=5e-3)
    exact = bearing_hertz_constants(qin, method="exact")
    if method == "brewe_hamrock":  # BH fits within 0.4 % of exact (Brewe & Hamrock 1977)
        assert abs(h.k_total / exact.k_total - 1) < 4e-3


def test_contact_at_100n(qin):
    # Table 1, exact Hertz (Hamrock & Dowson 1981): at Q = 100 N, inner a = 0.413 mm, b = 0.079 mm, p_max = 1.47
    # GPa, delta_i = 2.60 um;
    # outer a = 0.463 mm, b = 0.086 mm, p_max = 1.20 GPa, delta_o = 2.34 um.
    h = bearing_hertz_constants(qin)
    ci = contact_ellipse(100.0, h.inner, h.e_prime)
    co = contact_ellipse(100.0, h.outer, h.e_prime)
    assert ci["a"] == pytest.approx(0.413e-3, rel=3e-3)
    assert ci["b"] == pytest.approx(0.079e-3, rel=1e-2)
    assert ci["p_max"] == pytest.approx(1.47e9, rel=5e-3)
    assert ci["delta"] == pytest.approx(2.60e-6, rel=5e-3)
    assert co["a"] == pytest.approx(0.463e-3, rel=3e-3)
    assert co["p_max"] == pytest.approx(1.20e9, rel=1e-2)
    assert co["delta"] == pytest.approx(2.34e-6, rel=5e-3)
    # Consistency: Q = K delta^1.5 with the same constant.
    assert h.k_inner * ci["delta"] ** 1.5 == pytest.approx(100.0, rel=1e-9)


def test_swapped_radii_and_steel(qin):
    # Table 1 with r_i and r_o swapped (the paper's r_o < r_i looks swapped) gives K_i 2.6728e10, K_o 2.4973e10, K
    # 9.1306e9.
    from dataclasses import replace

    sw = replace(qin, inner_groove_radius=qin.outer_groove_radius, outer_groove_radius=qin.inner_groove_radius)
    h = bearing_hertz_constants(sw)
    assert h.k_inner == pytest.approx(2.6728e10, rel=5e-4)
    assert h.k_outer == pytest.approx(2.4973e10, rel=5e-4)
    assert h.k_total == pytest.approx(9.1306e9, rel=5e-4)
    # Table 1 all-steel (E = 2.1e11 Pa, nu = 0.3: E' = 2.3077e11) gives K = 7.71e9.
    st = replace(qin, ball_material=qin.race_material)
    assert effective_modulus(st.ball_material, st.race_material) == pytest.approx(2.3077e11, rel=1e-4)
    assert bearing_hertz_constants(st).k_total == pytest.approx(7.71e9, rel=5e-3)


def test_series_constant_equal_halves():
    # Two equal springs: delta = 2 delta_1 at the same load, so K = K1 / 2^1.5.
    assert series_constant(1e10, 1e10) == pytest.approx(1e10 / 2**1.5)
    assert np.shape(series_constant(np.ones(3), np.ones(3))) == (3,)


def test_weak_angle_dependence(qin):
    # Table 1: K changes by 0.03 % between 10 and 25 deg (independent exact computation).
    k10 = bearing_hertz_constants(qin, np.radians(10)).k_total
    k25 = bearing_hertz_constants(qin, np.radians(25)).k_total
    assert abs(k25 / k10 - 1) < 1e-3


def test_negative_load_rejected(qin):
    h = bearing_hertz_constants(qin)
    with pytest.raises(ValueError, match="load"):
        contact_ellipse(-1.0, h.inner, h.e_prime)
