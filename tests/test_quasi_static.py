import json
import math

import numpy as np
import pytest
from conftest import one_error_line
from numpy.testing import assert_allclose
from scipy import optimize

from acbb_sim.cli.acbb import main
from acbb_sim.physics.hertz import bearing_hertz_constants
from acbb_sim.physics.quasi_static import (
    ball_equilibrium,
    ball_force_table,
    gyroscopic_torque_balance,
    solve_quasi_static,
)


@pytest.fixture(scope="module")
def qs(qin):
    return {rpm: solve_quasi_static(qin, rpm, 500.0, 500.0) for rpm in (0, 10000, 30000)}


def _range_deg(x):
    return np.degrees(x.min()), np.degrees(x.max())


def test_static_row(qs):
    # Table 1, Fa = Fr = 500 N, 1 rpm (independent Jones-Harris solve, cross-checked by a rigid-ring static solve
    # to 1 nm): delta_a 17.232 um, delta_r 1.950 um, 19 balls loaded,
    # Q 42.6-151.5 N, alpha 16.24-16.32 deg.
    s = qs[0]
    assert s.axial_displacement == pytest.approx(17.232e-6, rel=1e-2)
    assert s.radial_displacement == pytest.approx(1.950e-6, rel=1e-2)
    assert np.all(s.balls.Q_i > 0)
    assert_allclose([s.balls.Q_i.min(), s.balls.Q_i.max()], [42.6, 151.5], atol=0.1)
    assert_allclose(_range_deg(s.balls.alpha_i), [16.24, 16.32], atol=0.1)


@pytest.mark.parametrize(("rpm", "da", "dr", "ai", "ao", "cage", "bpfo", "fc"), [
    # Table 1, Fa = Fr = 500 N, outer raceway control, signed M_g (Harris & Kotzalas 2007 vol. 2 ch. 3;
    # independent solve).
    (10000, 16.77e-6, 2.08e-6, (16.61, 17.67), (14.31, 15.61), 0.43058, 1363.5, 6.91),
    (30000, 4.68e-6, 4.91e-6, (18.01, 22.05), (6.04, 11.32), 0.43634, 4145.2, 63.85),
])
def test_high_speed_rows(qs, rpm, da, dr, ai, ao, cage, bpfo, fc):
    s = qs[rpm]
    assert s.axial_displacement == pytest.approx(da, rel=1e-2)
    assert s.radial_displacement == pytest.approx(dr, rel=1e-2)
    assert_allclose(_range_deg(s.balls.alpha_i), ai, atol=0.1)
    assert_allclose(_range_deg(s.balls.alpha_o), ao, atol=0.1)
    assert s.cage_speed_ratio == pytest.approx(cage, abs=1e-4)
    assert s.frequencies_hz["bpfo"] == pytest.approx(bpfo, abs=0.5)
    assert s.balls.F_c.mean() == pytest.approx(fc, rel=2e-3)
    assert np.all(s.balls.Q_i > 0)  # all 19 balls stay loaded
    assert np.all(s.race_control_ratio > 1)  # outer control holds at every ball (ratio 1.2-4.3)
    assert set(s.ball_status) == {"converged"}


def test_other_frequencies_10krpm(qs):
    # Same solve: FTF 71.76, BPFI 1803.1, BSF 562.8 Hz at 10 000 rpm.
    f = qs[10000].frequencies_hz
    assert f["ftf"] == pytest.approx(71.76, abs=0.02)
    assert f["bpfi"] == pytest.approx(1803.1, abs=0.3)
    assert f["bsf"] == pytest.approx(562.8, abs=0.3)


@pytest.mark.parametrize(("rpm", "ai", "ao", "cage", "bpfo"), [
    # Same solve with |M_g| (the convention the paper probably used).
    (10000, (16.42, 16.96), (15.43, 15.99), 0.43032, 1362.7),
    (30000, (17.44, 20.31), (10.21, 13.97), 0.43274, 4111.0),
])
def test_absolute_gyro_convention(qin, rpm, ai, ao, cage, bpfo):
    s = solve_quasi_static(qin, rpm, 500, 500, gyro_sign="absolute")
    assert_allclose(_range_deg(s.balls.alpha_i), ai, atol=0.1)
    assert_allclose(_range_deg(s.balls.alpha_o), ao, atol=0.1)
    assert s.cage_speed_ratio == pytest.approx(cage, abs=1e-4)
    assert s.frequencies_hz["bpfo"] == pytest.approx(bpfo, abs=0.5)
    if rpm == 30000:  # independent solve: delta_a 14.49 um with |M_g|
        assert s.axial_displacement == pytest.approx(14.49e-6, rel=1e-2)


def test_equal_share_control(qin):
    # Same solve at 30 krpm, lambda = 1/1, signed: alpha_i 17.6-21.7, alpha_o 7.0-12.3 deg, BPFO 4134 Hz.
    s = solve_quasi_static(qin, 30000, 500, 500, race_control="equal")
    assert_allclose(_range_deg(s.balls.alpha_i), (17.6, 21.7), atol=0.1)
    assert_allclose(_range_deg(s.balls.alpha_o), (7.0, 12.3), atol=0.1)
    assert s.frequencies_hz["bpfo"] == pytest.approx(4134, abs=1.0)


def test_gyroscopic_sign_cross_product(qin, qs):
    # Gyroscopic sign (Euler's equation for steady precession): at 30 krpm, ball 1, friction torque +21.48 mN m
    # equals Omega_m x J omega_b; with |M_g|
    # the friction torque has the opposite sign.
    fr, req = gyroscopic_torque_balance(qin, qs[30000])
    assert fr[0] == pytest.approx(21.48e-3, rel=1e-3)
    assert_allclose(fr, req, rtol=1e-10)
    s_abs = solve_quasi_static(qin, 30000, 500, 500, gyro_sign="absolute")
    fa, ra = gyroscopic_torque_balance(qin, s_abs)
    assert np.all(np.sign(fa) == -np.sign(ra))


def _rigid_ring_reference(bearing, fa, fr):
    """Independent static solve: total approach along the groove-centre line with series K (Harris ch. 7)."""
    K = bearing_hertz_constants(bearing).k_total
    psi = 2 * np.pi * np.arange(bearing.n_balls) / bearing.n_balls
    a10, a20 = bearing.BD * math.sin(bearing.contact_angle), bearing.BD * math.cos(bearing.contact_angle)

    def res(q):
        A1 = a10 + q[0] * 1e-6
        A2 = a20 + q[1] * 1e-6 * np.cos(psi)
        A = np.hypot(A1, A2)
        Q = K * np.clip(A - bearing.BD, 0, None) ** 1.5
        return [fa - np.sum(Q * A1 / A), fr - np.sum(Q * A2 / A * np.cos(psi))]

    q = optimize.fsolve(res, [15.0, 2.0], xtol=1e-13)
    return q[0] * 1e-6, q[1] * 1e-6


@pytest.mark.parametrize("rpm", [0.0, 0.5])
def test_speed_to_zero_is_static_hertz(qin, rpm):
    s = solve_quasi_static(qin, rpm, 500, 300)
    da, dr = _rigid_ring_reference(qin, 500, 300)
    assert s.axial_displacement == pytest.approx(da, rel=1e-5)
    assert s.radial_displacement == pytest.approx(dr, rel=1e-5)
    assert_allclose(s.balls.Q_i, s.balls.Q_o, rtol=1e-5, atol=1e-6)  # no F_c, no M_g: Q_i = Q_o
    assert_allclose(s.balls.alpha_i, s.balls.alpha_o, atol=1e-6)


@pytest.mark.parametrize("rpm", [0, 20000])
def test_pure_axial_load_equal_balls(qin, rpm):
    s = solve_quasi_static(qin, rpm, 800, 0)
    assert_allclose(s.balls.Q_i, s.balls.Q_i[0], rtol=1e-9)
    assert_allclose(s.balls.alpha_i, s.balls.alpha_i[0], atol=1e-12)
    assert_allclose(s.balls.alpha_o, s.balls.alpha_o[0], atol=1e-12)
    assert abs(s.radial_displacement) < 1e-12
    # Axial balance: z Q_i sin(alpha_i) = F_a under outer control.
    assert np.sum(s.balls.Q_i * np.sin(s.balls.alpha_i)) == pytest.approx(800, rel=1e-9)


def test_force_balance_residuals(qin, qs):
    for s in qs.values():
        b = s.balls
        # Inner-ring equilibrium, Eq. (14).
        assert abs(500 - np.sum(b.F1)) < 1e-6
        assert abs(500 - np.sum(b.F2 * np.cos(s.azimuth))) < 1e-6
        # Ball equilibrium, Eq. (5), outer control (lambda_i = 0, lambda_o = 2).
        mo = 2 * b.M_g / qin.ball_diameter
        r_ax = b.Q_i * np.sin(b.alpha_i) - b.Q_o * np.sin(b.alpha_o) + mo * np.cos(b.alpha_o)
        r_rad = b.Q_i * np.cos(b.alpha_i) - b.Q_o * np.cos(b.alpha_o) - mo * np.sin(b.alpha_o) + b.F_c
        assert np.max(np.abs(r_ax)) < 1e-8
        assert np.max(np.abs(r_rad)) < 1e-8


def test_deep_groove_zero_axial(skf):
    # A 0-deg deep-groove bearing under radial load only must work; CWRU BPFO ratio 3.5848 at low speed.
    s = solve_quasi_static(skf, 1797, 0, 1000)
    assert abs(s.axial_displacement) < 1e-12
    assert s.radial_displacement > 0
    assert np.sum(s.balls.Q_i > 0) < skf.n_balls  # only the load zone is loaded
    assert np.sum(s.balls.Q_i * np.cos(s.azimuth)) == pytest.approx(1000, rel=1e-6)
    assert s.frequencies_hz["bpfo"] / s.frequencies_hz["shaft"] == pytest.approx(3.5848, abs=2e-3)
    assert set(s.ball_status) == {"converged"}


def test_free_tilt_balances_moment(qin):
    s = solve_quasi_static(qin, 10000, 500, 500, moment=0.0)
    b = s.balls
    m = np.sum(b.F1 * qin.inner_centre_radius * np.cos(s.azimuth))
    assert abs(m) < 1e-3
    assert s.tilt != 0.0
    held = solve_quasi_static(qin, 10000, 500, 500)
    assert held.tilt == 0.0 and abs(held.moment) > 0.1  # the restrained mounting carries a moment


def test_ball_table_static_limit(qin):
    # At speed 0 the ball-equilibrium force is the static Hertz law along the line of centres (the omega -> 0
    # limit of the Jones-Harris ball equilibrium).
    K = bearing_hertz_constants(qin).k_total
    a1 = qin.BD * math.sin(qin.contact_angle) + np.linspace(5e-6, 30e-6, 6)
    a2 = qin.BD * math.cos(qin.contact_angle) + np.linspace(-5e-6, 10e-6, 5)
    F1, F2, st = ball_force_table(qin, 0.0, a1, a2)
    A1, A2 = np.meshgrid(a1, a2, indexing="ij")
    A = np.hypot(A1, A2)
    Q = K * np.clip(A - qin.BD, 0, None) ** 1.5
    assert_allclose(F1, Q * A1 / A, rtol=1e-6, atol=1e-6)
    assert_allclose(F2, Q * A2 / A, rtol=1e-6, atol=1e-6)
    assert np.all(st == 0)


@pytest.mark.parametrize("rpm", [1797.0, 10000.0, 30000.0])
def test_ball_table_warm_start_matches_continuation(qin, rpm):
    # The table is solved at full speed from the centre point's ball position; the same points solved each by
    # speed continuation must agree wherever continuation converged, and the table must converge everywhere.
    qs = solve_quasi_static(qin, rpm, 500, 400)
    a10, a20 = qs.groove_separation
    a1 = a10 + qs.axial_displacement + np.linspace(-20e-6, 20e-6, 9)
    a2 = a20 + np.linspace(-abs(qs.radial_displacement) - 20e-6, abs(qs.radial_displacement) + 20e-6, 11)
    F1, F2, st = ball_force_table(qin, rpm, a1, a2)
    A1, A2 = np.meshgrid(a1, a2, indexing="ij")
    ref = ball_equilibrium(qin, A1, A2, rpm)
    ok = ref.status == 0
    assert np.all(st == 0)
    assert ok.sum() > 0.5 * ok.size
    assert_allclose(F1[ok], ref.F1[ok], rtol=0, atol=1e-7)
    assert_allclose(F2[ok], ref.F2[ok], rtol=0, atol=1e-7)


def test_ball_equilibrium_vectorised_matches_single(qin):
    a1 = qin.BD * math.sin(qin.contact_angle) + np.array([10e-6, 17e-6, 25e-6])
    a2 = qin.BD * math.cos(qin.contact_angle) + np.array([0.0, 2e-6, -3e-6])
    many = ball_equilibrium(qin, a1, a2, 20000)
    for k in range(3):
        one = ball_equilibrium(qin, a1[k], a2[k], 20000)
        assert one.Q_i == pytest.approx(many.Q_i[k], rel=1e-9)


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"speed_rpm": -5}, "speed_rpm"),
    ({"axial_load": float("nan")}, "axial_load"),
    ({"axial_load": 0, "radial_load": 0}, "at least one"),
    ({"race_control": "inner"}, "race_control"),
    ({"gyro_sign": "plus"}, "gyro_sign"),
])
def test_bad_arguments(qin, kwargs, match):
    args = {"speed_rpm": 1000, "axial_load": 500, "radial_load": 500}
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        solve_quasi_static(qin, args.pop("speed_rpm"), args.pop("axial_load"), args.pop("radial_load"), **args)


# --- failures are values ----------------------------------------------------------------------------------------

def test_result_carries_the_status_and_solve_raises_from_it(qin, skf):
    # Converged: the same solution as solve_quasi_static. An axial load far beyond the static rating (1e6 N on a
    # 6205) finds no ring equilibrium on the speed continuation: a status and a message, nothing raised.
    from acbb_sim.physics.quasi_static import QuasiStaticError, quasi_static_result

    ok = quasi_static_result(qin, 10000, 500.0, 500.0)
    assert ok.converged and ok.status == "converged" and ok.message == ""
    assert ok.solution.radial_displacement == solve_quasi_static(qin, 10000, 500.0, 500.0).radial_displacement
    bad = quasi_static_result(skf, 30000, 1e6, 0.0)
    assert not bad.converged and bad.solution is None
    assert bad.status in ("max_iterations", "singular_jacobian", "non_finite")
    assert "on the way to 30000 rpm" in bad.message and "Fa = 1e+06 N" in bad.message
    with pytest.raises(QuasiStaticError, match="on the way to 30000 rpm"):
        bad.unwrap()
    with pytest.raises(QuasiStaticError, match="on the way to 30000 rpm"):
        solve_quasi_static(skf, 30000, 1e6, 0.0)


def test_singular_jacobian_and_non_finite_residual_are_statuses(qin, monkeypatch):
    from acbb_sim.physics import quasi_static as qsm

    A0 = qsm._groove_separation(qin, qsm._azimuths(qin, 0.0), np.array([17e-6, 2e-6, 0.0]))
    # The ring's position no longer moves the balls: a zero Jacobian with every ball in contact.
    monkeypatch.setattr(qsm, "_groove_separation", lambda bearing, psi, q: A0)
    r = qsm.quasi_static_result(qin, 0, 500.0, 500.0)
    assert r.status == "singular_jacobian" and "singular ring Jacobian at the static (0 rpm) start" in r.message
    monkeypatch.undo()
    newton = qsm._newton_balls

    def nan_forces(*args, **kw):
        X1, X2, t, st = newton(*args, **kw)
        return X1, X2, dict(t, F1=t["F1"] * np.nan), st

    monkeypatch.setattr(qsm, "_newton_balls", nan_forces)
    r = qsm.quasi_static_result(qin, 10000, 500.0, 500.0)
    assert r.status == "non_finite" and r.solution is None and "non-finite ring residual" in r.message


def test_simulate_turns_a_failed_status_into_the_error(skf):
    # What ``acbb simulate`` reports (cli.main: "the quasi-static solver found no equilibrium: ..."), as before.
    from acbb_sim.dataset.simulate import SimulationConfig, simulate
    from acbb_sim.physics.quasi_static import QuasiStaticError

    cfg = SimulationConfig(bearing=skf, speed_rpm=30000, radial_load_n=0.0, axial_load_n=1e6, duration_s=0.001)
    with pytest.raises(QuasiStaticError, match="on the way to 30000 rpm"):
        simulate(cfg)


# --- a failed solve on the command line: one line naming the speed -------------------------------------------

def test_quasi_static_failure_names_the_requested_speed_and_small_loads_solve(capsys):
    assert main(["bearing", "--preset", "skf6205", "--speed-rpm", "30000", "--axial-load-n", "1e6",
                 "--radial-load-n", "0"]) == 2
    line = one_error_line(capsys, "on the way to 30000 rpm")
    assert "Fa = 1e+06 N" in line
    # a small axial load alone, lifted off by F_c at speed, used to end in a singular Jacobian
    assert main(["bearing", "--preset", "skf6205", "--speed-rpm", "30000", "--axial-load-n", "1",
                 "--radial-load-n", "0", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["frequencies_hz"]["bpfo"] > 0
    assert main(["bearing", "--preset", "qin2020", "--speed-rpm", "1e9"]) == 2  # used to never return
    one_error_line(capsys, "beyond the 1e+07")
