"""Ring dynamics and integrators: physics checks (fault lines, equilibrium, trends) and solver checks."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from acbb_sim.dataset.simulate import SimulationConfig, simulate
from acbb_sim.physics.defects import DefectSpec
from acbb_sim.physics.dynamics import _hermite_state, integrate, integrate_batch
from acbb_sim.physics.dynamics_reference import solve_ivp_reference
from acbb_sim.physics.dynamics_setup import build_setup
from acbb_sim.physics.quasi_static import solve_quasi_static
from acbb_sim.physics.sensor import resample
from acbb_sim.physics.spectra import amplitude_spectrum, kurtosis, rms, spectral_peak, squared_envelope_spectrum

FS = 51200.0


def _rel_rms(a, b, skip=50):
    n = min(len(a), len(b)) - skip
    return float(np.sqrt(np.mean((a[skip:n] - b[skip:n]) ** 2)) / np.sqrt(np.mean(b[skip:n] ** 2)))


@pytest.fixture(scope="module")
def qs10(qin):
    return solve_quasi_static(qin, 10000, 500, 500)


@pytest.fixture(scope="module")
def qs30(qin):
    return solve_quasi_static(qin, 30000, 500, 500)


def _outer(L=0.5e-3, excitation="spline"):
    return DefectSpec("outer_race", L, 0.1e-3, 0.1e-3, excitation=excitation, angle=math.pi / 2)


def _setup(bearing, qs, defect, duration=0.02, **kw):
    kw.setdefault("rng", np.random.default_rng(1))
    kw.setdefault("settle_time", 100 / FS)
    return build_setup(bearing, qs, defect, duration=duration, dt_coarse=1 / (4 * FS), **kw)


def _y(traj):
    return resample(traj.accel[:, 1], traj.fs, FS)


# --- physics ----------------------------------------------------------------------------------------------

@pytest.mark.parametrize("rpm", [10000, 30000])
def test_healthy_mean_displacement_equals_quasi_static(qin, rpm):
    # Consistency of the two models: the ring's mean displacement equals the quasi-static (delta_r, delta_a) within 1 %.
    qs = solve_quasi_static(qin, rpm, 500, 500)
    tr = integrate(_setup(qin, qs, DefectSpec("none", 0, 0, 0)))
    assert tr.status == 0
    assert tr.state[:, 1].mean() == pytest.approx(qs.radial_displacement, rel=1e-2)
    assert tr.state[:, 2].mean() == pytest.approx(qs.axial_displacement, rel=1e-2)
    assert abs(tr.state[:, 0].mean()) < 1e-2 * qs.radial_displacement


def test_trajectory_acceleration_is_the_velocity_difference_over_dt(qin, qs10):
    """``Trajectory.acceleration(axis)`` is ``accel[:, axis]`` to the last bit, before and after ``accel`` is made,
    and both are the velocity difference over an interval divided by dt; ``t`` and ``fs`` follow dt."""
    tr = integrate(_setup(qin, qs10, DefectSpec("outer_race", 0.1e-3, 0.1e-3, 0.1e-3, angle=math.pi / 2)))
    alone = [tr.acceleration(k) for k in range(3)]
    assert "accel" not in tr.__dict__  # one column made without the other two
    for k in range(3):
        assert np.array_equal(alone[k], tr.accel[:, k]) and np.array_equal(tr.acceleration(k), alone[k])
        assert np.array_equal(alone[k], np.diff(tr.state[:, 3 + k]) / tr.dt)
    assert tr.accel.shape == (len(tr.state) - 1, 3) and tr.t.shape == (len(tr.state) - 1,)
    assert tr.t[1] == tr.dt and tr.fs == 1.0 / tr.dt


def test_zero_defect_length_is_exactly_healthy(qin, qs10):
    a = integrate(_setup(qin, qs10, DefectSpec("none", 0, 0, 0)))
    b = integrate(_setup(qin, qs10, DefectSpec("outer_race", 0.0, 0.1e-3, 0.1e-3, angle=math.pi / 2)))
    assert np.array_equal(a.accel, b.accel)


def test_original_model_static_limit(qin, qs10):
    # The 'original' model is the static Hertz law: its equilibrium is the rigid-ring static solution (delta_a
    # 17.232 um, delta_r 1.950 um for Table 1 at Fa = Fr = 500 N).
    tr = integrate(_setup(qin, qs10, DefectSpec("none", 0, 0, 0), model="original"))
    assert tr.state[:, 2].mean() == pytest.approx(17.232e-6, rel=2e-3)
    assert tr.state[:, 1].mean() == pytest.approx(1.950e-6, rel=2e-3)


def test_as_printed_model_spurious_centrifugal_force(qin, qs30):
    # Qin 2020 Eq. (17) as printed (an error of the paper: F_c acts on the ball, the outer race carries it) adds
    # sum F_c sin(psi) (~385 N at 30 krpm) to the ring balance and
    # cuts the static radial deflection; the corrected model does not.
    tr = integrate(_setup(qin, qs30, DefectSpec("none", 0, 0, 0), model="qin2020_as_printed", duration=0.01,
                          settle_time=0.01))
    ok = integrate(_setup(qin, qs30, DefectSpec("none", 0, 0, 0), duration=0.01))
    assert tr.status == 0
    assert tr.state[:, 1].mean() < 0.7 * ok.state[:, 1].mean()
    assert np.all(tr.state[:, 2] == 0)  # no axial DOF


def _envelope_peak_case(bearing, rpm, fault, fs, duration, fr_load=500.0, fa_load=500.0):
    cfg = SimulationConfig(bearing=bearing, speed_rpm=rpm, radial_load_n=fr_load, axial_load_n=fa_load,
                           fault=fault, defect_length_mm=0.5 if bearing.name == "qin2020" else 0.533,
                           excitation="rectangular", duration_s=duration, fs_hz=fs, seed=3)
    row = simulate(cfg)
    x = np.asarray(row["accel_y_m_s2"], float)
    f, S = squared_envelope_spectrum(x, fs)
    expected = {"outer_race": row["bpfo_hz"], "inner_race": row["bpfi_hz"], "ball": 2 * row["bsf_hz"]}[fault]
    return row, f, S, expected


@pytest.mark.parametrize(("preset", "rpm", "fs", "duration"), [
    ("qin2020", 10000, 51200.0, 0.1),
    ("qin2020", 30000, 51200.0, 0.1),
    ("qin2020", 1797, 12000.0, 0.5),
    ("skf6205", 1797, 12000.0, 0.5),
    ("skf6205", 10000, 51200.0, 0.1),
    ("skf6205", 30000, 51200.0, 0.1),
])
@pytest.mark.parametrize("fault", ["outer_race", "inner_race", "ball"])
def test_envelope_peaks_at_fault_frequency(qin, skf, preset, rpm, fs, duration, fault):
    # CONVENTIONS / issue: the squared envelope spectrum of a simulated fault peaks at BPFO / BPFI / 2xBSF of the
    # quasi-static solution, within one frequency bin.
    bearing = qin if preset == "qin2020" else skf
    # The deep-groove bearing runs under radial load only at the CWRU condition. At high speed it gets a light
    # axial load: under pure radial load only half the balls are loaded, a ball defect is 100 % modulated at the
    # cage rate, and the sideband 2xBSF - FTF can outgrow the carrier (it does at 10 000 rpm: 720 vs 786 Hz).
    fa = 500.0 if preset == "qin2020" else (0.0 if rpm < 5000 else 200.0)
    row, f, S, expected = _envelope_peak_case(bearing, rpm, fault, fs, duration, fa_load=fa)
    df = f[1] - f[0]
    lo = 0.6 * expected
    peak = spectral_peak(f, S, lo, 1.4 * expected)
    assert abs(peak - expected) <= df, (peak, expected, df)
    if fault != "inner_race":  # inner race: the shaft-rate load-zone modulation line may be stronger
        band = (f > 0.5 * row["shaft_hz"]) & (f < 1.4 * expected)
        assert abs(f[band][np.argmax(S[band])] - expected) <= df
    if fault == "inner_race":
        # Inner-race defect: amplitude modulation by the load zone at the shaft rate -> sidebands BPFI +- f_r.
        fr = row["shaft_hz"]
        side = max(S[np.argmin(np.abs(f - (expected - fr)))], S[np.argmin(np.abs(f - (expected + fr)))])
        floor = np.median(S[(f > expected - 3 * fr) & (f < expected + 3 * fr)])
        assert side > 5 * floor


def _impulse_duration(y, fs, frac=0.2):
    """Mean length of the bursts where the envelope exceeds frac of its peak [s]."""
    from scipy.signal import hilbert

    env = np.abs(hilbert(y - y.mean()))
    above = env > frac * env.max()
    edges = np.diff(above.astype(int))
    n_bursts = max(1, int(np.sum(edges == 1)))
    return above.sum() / n_bursts / fs


def _row(qin, rpm, L, excitation="spline", seed=5):
    cfg = SimulationConfig(bearing=qin, speed_rpm=rpm, radial_load_n=500, axial_load_n=500, fault="outer_race",
                           defect_length_mm=L, excitation=excitation, duration_s=0.05, fs_hz=FS, seed=seed)
    r = simulate(cfg)
    return np.asarray(r["accel_y_m_s2"], float)


def test_trends_with_defect_length_and_speed(qin):
    # Qin 2020, Section 3: impulse duration grows with defect length and shrinks with speed; RMS and kurtosis grow
    # with defect length. The impulse is measured on the raw ring force response (no transfer path).
    ys = {L: _row(qin, 10000, L) for L in (0.1, 0.3, 0.5)}
    r = [rms(ys[L]) for L in (0.1, 0.3, 0.5)]
    assert r[0] < r[1] < r[2]
    # Kurtosis: without any background the capped drop makes self-similar impacts (drop ~ L^2, same impulse shape),
    # so kurtosis is scale-free and stays flat (11.97 at 0.1 mm vs 11.40 at 0.5 mm): see the next test.
    fast = _row(qin, 30000, 0.5)
    # duration of the low-frequency (quasi-static) dip that the defect causes: low-pass below the ring resonance
    from scipy.signal import butter, sosfiltfilt

    sos = butter(4, 4000, fs=FS, output="sos")

    def dip(y):
        return _impulse_duration(sosfiltfilt(sos, y), FS, 0.5)

    d = {L: dip(ys[L]) for L in (0.1, 0.5)}
    assert d[0.1] < d[0.5]
    sos30 = butter(4, 12000, fs=FS, output="sos")
    assert _impulse_duration(sosfiltfilt(sos30, fast), FS, 0.5) < _impulse_duration(sosfiltfilt(sos30, ys[0.5]),
                                                                                     FS, 0.5)


@pytest.mark.parametrize("rpm", [10000, 20000, 30000])
def test_kurtosis_grows_with_defect_length_over_a_background(qin, rpm):
    # "The impulsive feature is more obvious as the fault size increases" (Qin 2020, Sec. 5): kurtosis measures the
    # impacts against the rest of the signal. Over a fixed sensor/background floor (2 m/s^2 rms, white) it grows
    # from the 0.1 mm to the 0.3 mm defect at every speed; beyond that the impacts dominate and it saturates at the
    # noise-free value (it then falls a little as the longer transit widens the impulse).
    def k(L):
        vals = []
        for seed in (1, 2):
            cfg = SimulationConfig(bearing=qin, speed_rpm=rpm, radial_load_n=500, axial_load_n=500, fault="outer_race",
                                   defect_length_mm=L, duration_s=0.05, fs_hz=FS, seed=seed, noise_rms_m_s2=2.0)
            vals.append(kurtosis(np.asarray(simulate(cfg)["accel_y_m_s2"], float)))
        return float(np.mean(vals))

    k1, k3, k5 = k(0.1), k(0.3), k(0.5)
    assert k1 < k3
    assert k5 > 0.9 * k3  # saturated, not collapsing
    clean = [kurtosis(_row(qin, rpm, L, seed=1)) for L in (0.1, 0.5)]  # no noise, no structural path
    assert abs(clean[1] - clean[0]) < 0.15 * clean[0]  # scale-free without a background


# --- solver -------------------------------------------------------------------------------------------------

@pytest.mark.parametrize(("rpm_fixture", "L"), [("qs10", 0.1e-3), ("qs30", 0.1e-3), ("qs30", 0.5e-3)])
def test_fine_step_halving(qin, request, rpm_fixture, L):
    # Issue: results unchanged (relative RMS < 1e-3) when the fine step is halved.
    qs = request.getfixturevalue(rpm_fixture)
    a = _y(integrate(_setup(qin, qs, _outer(L), steps_per_transit=40)))
    b = _y(integrate(_setup(qin, qs, _outer(L), steps_per_transit=80)))
    assert _rel_rms(a, b) < 1e-3


def test_fast_path_equals_fixed_step_rk4(qin, qs30):
    # The defect-aligned grid against the paper's fixed-step RK4 with a small uniform step (1/32 of the interval).
    d = _outer(0.1e-3)
    fast = _y(integrate(_setup(qin, qs30, d)))
    rk4 = _y(integrate(_setup(qin, qs30, d, uniform_dt=1 / (4 * FS) / 64)))  # 28 steps per 2.1 us transit
    assert _rel_rms(fast, rk4) < 1e-3


def test_observed_order_of_fixed_step_rk4(qin, qs10):
    # Smooth case (healthy, a free transient from a 0.2 um offset): the error of fixed-step RK4 falls at least
    # like dt^3 (declared order 4; contact non-smoothness limits it, PERFORMANCE.md), measured against dt/16.
    from dataclasses import replace

    d = DefectSpec("none", 0, 0, 0)
    dt = 1 / (4 * FS)

    def run(m):
        s = _setup(qin, qs10, d, duration=0.002, uniform_dt=dt / m, settle_time=dt)
        x, y, *rest = s.params.y0
        return integrate(replace(s, params=replace(s.params, y0=(x, y + 0.2e-6, *rest)))).state[:, 1]  # off equilibrium

    sol = {m: run(m) for m in (1, 2, 16)}
    e1 = np.max(np.abs(sol[1] - sol[16]))
    e2 = np.max(np.abs(sol[2] - sol[16]))
    assert e2 < e1 / 8


def test_agrees_with_solve_ivp(qin, qs10):
    d = _outer(0.5e-3, "rectangular")
    s = _setup(qin, qs10, d, duration=0.003, settle_time=40 / FS)
    fast = _y(integrate(s))
    ref = _y(solve_ivp_reference(s, rtol=1e-8, max_step=1e-6))
    assert _rel_rms(fast, ref, skip=10) < 2e-3


def test_batch_equals_loop(qin, qs10, qs30):
    setups = [_setup(qin, qs10, _outer(0.3e-3), duration=0.005),
              _setup(qin, qs30, DefectSpec("inner_race", 0.2e-3, 0.1e-3, 0.1e-3), duration=0.005),
              _setup(qin, qs10, DefectSpec("ball", 0.3e-3, 0.1e-3, 0.1e-3), duration=0.005, model="original")]
    batch = integrate_batch(setups)
    for s, b in zip(setups, batch, strict=True):
        one = integrate(s)
        assert np.array_equal(one.accel, b.accel)


def test_rectangular_without_cap_repeats_exactly(qin, qs10):
    # A profile that jumps at the defect edges (rectangular, no cap) gives the same impact at every pass (no slip):
    # the edge steps evaluate the drop one-sidedly (kernel stage times t + eps h, t + h - eps h).
    d = DefectSpec("outer_race", 0.3e-3, 0.1e-3, 0.002e-3, excitation="rectangular", angle=math.pi / 2, cap="none")
    tr = integrate(_setup(qin, qs10, d, duration=0.03))
    y = tr.state[:, 1]
    n = tr.fs / qs10.frequencies_hz["bpfo"]
    starts = (np.arange(2, int(len(y) / n) - 2) * n).astype(int)
    dips = np.array([np.min(y[i:i + int(n)]) for i in starts])
    assert np.std(dips) / np.ptp(y) < 0.02


def test_ring_params_pack_every_slot_once(qin, qs10):
    # The named record packs into the kernel's vector: one slot per number, every slot used, and back.
    from dataclasses import fields, replace

    from acbb_sim.physics.dynamics import RingParams

    s = _setup(qin, qs10, DefectSpec("ball", 0.3e-3, 0.1e-3, 0.1e-3, coupling=True), duration=0.001)
    base = s.params.to_vector()
    assert base.shape == (40,) and np.array_equal(base, s.vector)
    assert RingParams.from_vector(base) == s.params
    used = []
    for f in fields(RingParams):
        v = getattr(s.params, f.name)
        if f.name == "model":
            new = "original" if v != "original" else "high_speed"
        elif f.name == "defect_kind":
            new = "outer_race"
        elif isinstance(v, tuple):
            new = tuple(x + 1 for x in v)
        elif isinstance(v, bool):
            new = not v
        else:
            new = v + 1
        changed = np.flatnonzero(replace(s.params, **{f.name: new}).to_vector() != base)
        assert len(changed) == (len(v) if isinstance(v, tuple) else 1), f.name
        used.extend(changed)
    assert sorted(used) == list(range(40))
    # a setup repacks its vector from the record it is given
    moved = replace(s, params=replace(s.params, ring_mass=2.0))
    assert moved.vector[np.flatnonzero(moved.vector != s.vector)].tolist() == [2.0]
    with pytest.raises(ValueError, match="model: must be one of"):
        replace(s.params, model="paper")


def test_divergence_is_a_status(qin, qs10):
    s = _setup(qin, qs10, DefectSpec("none", 0, 0, 0), duration=0.001)
    from dataclasses import replace

    tr = integrate(replace(s, params=replace(s.params, ring_mass=-1.0)))  # negative mass: the state blows up
    assert tr.status in (2, 3)


def test_output_rate_and_dtype(qin):
    cfg = SimulationConfig(bearing=qin, speed_rpm=10000, radial_load_n=500, axial_load_n=500, fault="ball",
                           defect_length_mm=0.3, duration_s=0.01, fs_hz=25600.0, snr_db=10.0, seed=1,
                           transfer_modes=None, slip_std=0.01)
    row = simulate(cfg)
    assert row["accel_y_m_s2"].dtype == np.float32 and len(row["accel_y_m_s2"]) == 256
    assert row["status"] == "ok"
    again = simulate(cfg)
    assert np.array_equal(row["accel_y_m_s2"], again["accel_y_m_s2"])  # same seed, same signal
    f, a = amplitude_spectrum(row["accel_y_m_s2"], 25600.0)
    assert np.all(np.isfinite(a))


def test_reference_table_interpolation(qin, qs30):
    # The NumPy reference interpolates the force table exactly at the nodes, and the Catmull-Rom cubic along A2
    # reproduces a quadratic in A2 exactly (linear in A1) - an independent check of the scheme the kernel uses.
    from dataclasses import replace

    from acbb_sim.physics.dynamics_reference import ReferenceRHS

    s = _setup(qin, qs30, DefectSpec("none", 0, 0, 0), duration=0.001)
    r = ReferenceRHS(s)
    i, j = np.meshgrid(np.arange(3, 40), np.arange(3, 40), indexing="ij")
    nodes = np.stack([r.g1[i.ravel()], r.g2[j.ravel()]], axis=-1)
    assert_allclose(r._table(nodes), s.force_table[i.ravel(), j.ravel()], rtol=1e-12, atol=1e-9)
    G1, G2 = np.meshgrid(r.g1, r.g2, indexing="ij")
    quad = np.stack([1e6 * G1 + 1e12 * G2**2, 3.0 + 5e11 * G2**2 + 0 * G1], axis=-1)
    r2 = ReferenceRHS(replace(s, force_table=quad))
    rng = np.random.default_rng(0)
    pts = np.stack([rng.uniform(r.g1[2], r.g1[-3], 50), rng.uniform(r.g2[2], r.g2[-3], 50)], axis=-1)
    exact = np.stack([1e6 * pts[:, 0] + 1e12 * pts[:, 1] ** 2, 3.0 + 5e11 * pts[:, 1] ** 2], axis=-1)
    assert_allclose(r2._table(pts), exact, rtol=1e-9)


def _reference_rk4(s):
    """The tableau-driven RK4 step (``explicit_rk_step(RK4)``) over the setup's step grid on the independent NumPy
    RHS: final state (6,)."""
    from acbb_sim.physics.dynamics_reference import RK4, ReferenceRHS, explicit_rk_step

    rhs, y, g = ReferenceRHS(s), np.array(s.params.y0), s.grid
    for n in range(len(g) - 1):  # eps: the kernel's one-sided stage times at the step ends
        y = explicit_rk_step(rhs, g[n], y, g[n + 1] - g[n], RK4, eps=1e-7)
    return y


def test_kernel_rhs_matches_reference_rhs(qin, qs30):
    # The compiled kernel's unrolled RK4 steps against the tableau-driven steps on the independent NumPy RHS.
    for d in (_outer(0.5e-3, "rectangular"), DefectSpec("inner_race", 0.3e-3, 0.1e-3, 0.1e-3),
              DefectSpec("ball", 0.3e-3, 0.1e-3, 0.1e-3)):
        for model, use_fit in (("high_speed", True), ("high_speed", False), ("original", True),
                               ("qin2020_as_printed", True)):
            s = _setup(qin, qs30, d, duration=0.001, model=model, settle_time=1 / (4 * FS), use_fit=use_fit)
            tr = integrate(s)
            assert_allclose(_reference_rk4(s)[:3], tr.state[-1, :3], rtol=1e-9, atol=1e-15)


def test_ball_gate_share_and_memory():
    from acbb_sim.physics.dynamics_setup import _ball_gate

    def mean_run(g):  # mean length of the runs of contacts that meet the defect
        edges = np.flatnonzero(np.diff(np.concatenate([[0], g, [0]])))
        return float(np.mean(edges[1::2] - edges[::2]))

    rng = np.random.default_rng(0)
    short, long = _ball_gate(200_000, 0.4, 0.5, rng), _ball_gate(200_000, 0.4, 10.0, rng)
    assert set(np.unique(short)) == {0.0, 1.0}
    assert abs(short.mean() - 0.4) < 0.01 and abs(long.mean() - 0.4) < 0.03
    assert abs(mean_run(short) - 1 / (1 - 0.4)) < 0.1  # nearly independent contacts: geometric runs
    assert mean_run(long) > 1.8 * mean_run(short)  # a slower wander: longer runs of impacts and of silences


def test_ball_gate_limits_in_the_kernel(qin, qs10):
    # A gate of ones is the ungated ball defect, bit for bit; a gate of zeros is the healthy bearing on the same
    # step grid; a 0/1 gate gives the ungated response up to the first skipped contact and differs after it.
    from dataclasses import replace

    d = DefectSpec("ball", 0.3e-3, 0.1e-3, 0.1e-3)
    s = _setup(qin, qs10, d, duration=0.01, ball_track_fraction=0.5, ball_track_memory=0.5)
    n = len(s.ball_gate)
    assert n >= 10 and 0 < s.ball_gate.sum() < n
    full = integrate(replace(s, ball_gate=np.zeros(0))).accel
    assert np.array_equal(integrate(replace(s, ball_gate=np.ones(n))).accel, full)
    healthy = _setup(qin, qs10, DefectSpec("none", 0.0, 0.0, 0.0), duration=0.01)
    off = integrate(replace(s, ball_gate=np.zeros(n))).accel
    assert np.array_equal(off, integrate(replace(healthy, grid=s.grid, record=s.record, edge=s.edge,
                                                 dense=s.dense)).accel)
    assert not np.allclose(full, off)
    # One skipped contact, the first half-turn k that starts 3 ms into the recording (theta = SPIN0 + SPIN t from
    # t = 0, settling included; the gate is indexed from the half-turn the run starts in): the response is the
    # ungated one before it and differs after it.
    t_k = (np.arange(n) * np.pi - s.params.spin_angle0) / s.params.spin_rate - s.settle_time
    k = int(np.flatnonzero(t_k > 3e-3)[0])
    assert k < n - 1
    one_skip = np.ones(n)
    one_skip[k] = 0.0
    skipped = integrate(replace(s, ball_gate=one_skip))
    before = skipped.t < t_k[k] - 1e-5
    assert before.sum() > 10
    assert np.array_equal(skipped.accel[before], full[before])
    assert not np.allclose(skipped.accel, full)
    # The independent NumPy right-hand side applies the setup's own random gate: one RK4 replica over the whole run.
    gated = integrate(s)
    assert_allclose(_reference_rk4(s)[:3], gated.state[-1, :3], rtol=1e-9, atol=1e-15)


def test_ball_track_fraction_scales_impact_energy_and_blurs_the_2bsf_line():
    # SKF 6205 at the CWRU speed: when the defect meets the races at 30 % of its contacts, the impact energy
    # (rms^2 over a small floor) falls to about 30 % and the 2xBSF line stands out far less above its floor.
    # The share is a random draw per contact, in runs: one record's energy ratio scatters widely (seeds 1-4 of
    # data format 5: 0.41, 0.10, 0.40, 0.34), so the ratio is taken over eight records (seeds 1-8) pooled (0.29).
    from acbb_sim.physics.bearing import get_preset

    skf = get_preset("skf6205")
    energy, line = {1.0: 0.0, 0.3: 0.0}, {1.0: 0.0, 0.3: 0.0}
    for seed in range(1, 9):
        for frac in (1.0, 0.3):
            r = simulate(SimulationConfig(bearing=skf, speed_rpm=1797.0, radial_load_n=300.0, axial_load_n=0.0,
                                          fault="ball", defect_length_mm=0.356, duration_s=1.0, fs_hz=12000.0,
                                          noise_rms_m_s2=0.5, seed=seed, ball_track_fraction=frac,
                                          ball_track_memory=3.0))
            y = np.asarray(r["accel_y_m_s2"], float)
            f, ses = squared_envelope_spectrum(y, 12000.0, band=(1800.0, 5400.0))
            near = np.abs(f - 2 * r["bsf_hz"]) <= 2 * (f[1] - f[0])
            energy[frac] += y.var() - 0.5**2
            line[frac] += ses[near].max() / np.median(ses[1:]) / 8
            assert r["ball_track_fraction"] == frac
    assert 0.2 < energy[0.3] / energy[1.0] < 0.4
    assert line[0.3] < line[1.0] / 3


# --- the polynomial force fit -------------------------------------------------------------------------------

@pytest.mark.parametrize("rpm", [1797, 10000, 30000])
def test_force_fit_matches_ball_equilibrium(qin, rpm):
    # At points of its box it never saw (neither fitted nor checked), the fit gives the quasi-static ball force
    # to 1e-6 of the largest force; the 97 x 97 table, for comparison, is good to ~1e-5 there.
    from acbb_sim.physics.dynamics import FIT_N1, FIT_N2
    from acbb_sim.physics.dynamics_setup import _force_fit
    from acbb_sim.physics.quasi_static import ball_equilibrium

    qs = solve_quasi_static(qin, rpm, 500, 500)
    fit = _force_fit(qin, qs)
    assert fit is not None
    coef, c1, ih1, c2, ih2, err = fit
    assert err < 1e-6
    rng = np.random.default_rng(99)
    t1, t2 = rng.uniform(-1, 1, 300), rng.uniform(-1, 1, 300)
    ref = ball_equilibrium(qin, c1 + t1 / ih1, c2 + t2 / ih2, rpm)
    assert np.all(ref.status == 0)
    c = coef.reshape(FIT_N1, 3, FIT_N2)
    u, sa, ca = np.einsum("ni,imj,nj->mn", t1[:, None] ** np.arange(FIT_N1), c, t2[:, None] ** np.arange(FIT_N2))
    q = u * np.sqrt(np.maximum(u, 0))
    scale = np.abs(ref.F2).max()
    assert np.abs(q * sa - ref.F1).max() < 1.5e-6 * scale
    assert np.abs(q * ca - ref.F2).max() < 1.5e-6 * scale
    # the box covers the ring's whole radial excursion plus a margin
    assert 1 / ih2 > abs(qs.radial_displacement)


def test_force_fit_refused_where_contact_is_lost(qin):
    # Radial load four times the axial one at 10 krpm: the unloaded balls lose inner contact inside the box,
    # where no polynomial is accurate; no fit, and the simulation uses the table alone.
    from acbb_sim.physics.dynamics_setup import _force_fit

    qs = solve_quasi_static(qin, 10000, 200, 2000)
    assert _force_fit(qin, qs) is None
    s = _setup(qin, qs, _outer(0.3e-3), duration=0.002)
    assert not s.params.fit_used
    assert integrate(s).status == 0


def test_force_fit_converged_signal(qin, qs30, monkeypatch):
    # The 97 x 97 table's interpolation error is visible in a 30 krpm, 0.1 mm outer-race signal (about 1 % rms);
    # the fit removes it. Reference: the same simulation with the table alone at 385 x 385.
    import functools

    from acbb_sim.physics import dynamics_setup

    d = _outer(0.1e-3)
    fit = integrate(_setup(qin, qs30, d)).accel[:, 1]
    table97 = integrate(_setup(qin, qs30, d, use_fit=False)).accel[:, 1]
    monkeypatch.setattr(dynamics_setup, "_force_table", functools.partial(dynamics_setup._force_table, n=385))
    table385 = integrate(_setup(qin, qs30, d, use_fit=False)).accel[:, 1]
    ref = table385 - table385.mean()
    e_fit = _rel_rms(fit - fit.mean(), ref)
    e_97 = _rel_rms(table97 - table97.mean(), ref)
    assert e_fit < 5e-4
    assert e_97 > 10 * e_fit


def test_healthy_all_balls_loaded_has_no_varying_compliance_line(qin, qs10):
    # With every ball loaded (500 N axial preload), sum_k F(psi_c + 2 pi k / z) of a smooth F is constant to
    # exponential accuracy in z = 19: no varying-compliance vibration to speak of. The 97 x 97 table's cell-wise
    # cubics put a ripple of ~1e-3 m/s^2 there, four orders of magnitude above what the fit leaves.
    healthy = DefectSpec("none", 0, 0, 0)
    fit = integrate(_setup(qin, qs10, healthy, duration=0.02)).accel[:, 1]
    table = integrate(_setup(qin, qs10, healthy, duration=0.02, use_fit=False)).accel[:, 1]
    assert np.std(fit) < 1e-6
    assert np.std(table) > 1e4 * np.std(fit)


@pytest.mark.parametrize("spt", [11, 20])
def test_cage_slip_and_odd_step_counts_keep_the_coarse_error_floor(qin, qs10, spt):
    # The capped drop min(s, L - s)^2 / (2 R) has a kink on the defect's centre line. Without a step boundary there,
    # an odd number of fine steps (which cage slip produces) put a step across it: 8e-3 rms error at 11 steps,
    # 1.6e-3 at 20 under 1 % slip. With the boundary the error is the coarse steps' 5e-5 floor.
    d = DefectSpec("outer_race", 0.3e-3, 0.1e-3, 0.1e-3, excitation="rectangular", angle=math.pi / 2)
    fast = integrate(_setup(qin, qs10, d, duration=0.01, steps_per_transit=spt, slip_std=0.01)).accel[:, 1]
    ref = integrate(_setup(qin, qs10, d, duration=0.01, steps_per_transit=320, substeps=32, slip_std=0.01)).accel[:, 1]
    assert _rel_rms(fast, ref) < 2e-4


def test_varying_compliance_force_from_the_ball_equilibrium(qin):
    # Independent of the fit and the table: the exact ball equilibrium of 19 balls at the quasi-static ring position,
    # summed, as the cage turns through one ball spacing. All balls loaded (500 N axial): constant to 1e-9 N; radial
    # load alone (balls leave the load zone): a real varying-compliance force of ~16 N peak to peak.
    from acbb_sim.physics.quasi_static import ball_equilibrium

    def ptp(axial, radial):
        qs = solve_quasi_static(qin, 10000, axial, radial)
        a10, a20 = qs.groove_separation
        z = qin.n_balls
        psi = np.linspace(0, 2 * np.pi / z, 21)[:-1, None] + 2 * np.pi * np.arange(z) / z
        s = ball_equilibrium(qin, np.full(psi.shape, a10 + qs.axial_displacement),
                             a20 + qs.radial_displacement * np.sin(psi), 10000)
        assert np.all(s.status == 0)
        return np.ptp((s.F2 * np.sin(psi)).sum(axis=1))

    assert ptp(500, 500) < 1e-6
    assert ptp(0, 500) > 1.0


# --- the setup's named steps ----------------------------------------------------------------------------------

def test_defect_kinematics_windows_halves_and_transit(qin, qs10):
    # Race defect: the windows are where a ball is over the defect, the halves split each on its centre line, and
    # a window lasts one transit (no slip: the cage turns uniformly).
    from acbb_sim.physics.dynamics_setup import _run_length, defect_kinematics

    kw = dict(model="high_speed", slip_std=0.0, cage_angle0=0.4, n_table=65, ball_track_fraction=1.0,
              ball_track_memory=2.0)
    _, t_end = _run_length("high_speed", 0.01, 1 / (4 * FS), None)
    k = defect_kinematics(qin, qs10, _outer(0.3e-3), t_end=t_end, rng=np.random.default_rng(0), **kw)
    w, hv = k.windows, k.halves
    assert len(w) > 10 and np.all((w[:, 0] >= 0) & (w[:, 1] <= t_end))
    inner = (w[:, 0] > 0) & (w[:, 1] < t_end)  # whole windows, not cut by the run's ends
    assert_allclose(w[inner, 1] - w[inner, 0], k.transit, rtol=1e-9)
    assert len(hv) == 2 * len(w) and np.sum(hv[:, 1] - hv[:, 0]) == pytest.approx(np.sum(w[:, 1] - w[:, 0]))
    omega_c = qs10.speed_rpm * 2 * np.pi / 60 * qs10.cage_speed_ratio
    assert k.transit == pytest.approx(k.fields["defect_arc"] / omega_c, rel=1e-12)
    assert k.fields["defect_kind"] == "outer_race" and k.defect_tables[0].max() > 0
    healthy = defect_kinematics(qin, qs10, DefectSpec("none", 0, 0, 0), t_end=t_end, rng=np.random.default_rng(0),
                                **kw)
    assert len(healthy.windows) == 0 and healthy.transit == np.inf and not healthy.defect_tables.any()


def test_force_model_per_model(qin, qs30):
    from acbb_sim.physics.dynamics_setup import _force_poly, force_model
    from acbb_sim.physics.hertz import bearing_hertz_constants

    hz = bearing_hertz_constants(qin)
    hs = force_model(qin, qs30, model="high_speed")
    assert hs.fields["fit_used"] and hs.fields["fit_offset"] == len(_force_poly(hs.force_table))
    assert hs.fields["contact_stiffness"] == hz.k_total
    table_only = force_model(qin, qs30, model="high_speed", use_fit=False)
    assert "fit_used" not in table_only.fields and len(table_only.force_poly) == hs.fields["fit_offset"]
    printed = force_model(qin, qs30, model="qin2020_as_printed")
    assert printed.fields["contact_stiffness"] == hz.k_inner and len(printed.alpha_table) == 361
    assert printed.fields["centrifugal_force"] == pytest.approx(np.mean(qs30.balls.F_c))
    assert not force_model(qin, qs30, model="original").force_table.any()


@pytest.mark.parametrize("model", ["high_speed", "original"])
def test_initial_state_is_the_equilibrium(qin, qs10, model):
    # The ring starts at rest at its model's equilibrium: the accelerations there are a vanishing share of W / m.
    from acbb_sim.physics.dynamics_reference import ReferenceRHS
    from acbb_sim.physics.dynamics_setup import initial_state

    s = _setup(qin, qs10, DefectSpec("none", 0, 0, 0), duration=0.001, model=model)
    assert s.params.y0 == initial_state(qin, qs10, model)
    acc = ReferenceRHS(s)(0.0, np.array(s.params.y0))[3:]
    assert np.max(np.abs(acc)) < 1e-5 * 500.0 / qin.ring_mass


def test_step_grid_refuses_a_uniform_step_that_does_not_divide():
    import acbb_sim.physics.dynamics_setup as setup

    with pytest.raises(ValueError, match="uniform_dt must divide dt_coarse"):
        setup.step_grid(None, None, None, t_end=1e-3, dt_coarse=1e-5, uniform_dt=0.3e-5)


# --- the integrator as data ---------------------------------------------------------------------------------

def _observed_order(tableau, n_steps=(20, 40, 80)):
    """log2 of the error ratios of ``explicit_rk_step`` with ``tableau`` on a damped oscillator (exact solution)."""
    from acbb_sim.physics.dynamics_reference import explicit_rk_step

    w, zeta, t_end = 2 * np.pi, 0.1, 1.0
    wd = w * np.sqrt(1 - zeta**2)

    def exact(t):  # x(0) = 1, v(0) = 0
        x = np.exp(-zeta * w * t) * (np.cos(wd * t) + zeta * w / wd * np.sin(wd * t))
        v = -np.exp(-zeta * w * t) * (w**2 / wd) * np.sin(wd * t)
        return np.array([x, v])

    def rhs(t, y):
        return np.array([y[1], -w**2 * y[0] - 2 * zeta * w * y[1]])

    err = []
    for n in n_steps:
        y, h = np.array([1.0, 0.0]), t_end / n
        for i in range(n):
            y = explicit_rk_step(rhs, i * h, y, h, tableau)
        err.append(np.max(np.abs(y - exact(t_end))))
    return np.log2(np.array(err[:-1]) / np.array(err[1:]))


def test_tableau_observed_order_matches_declared():
    # The error of a tableau's step on a smooth problem falls like h^order; the measurement tells RK4 from a
    # second-order method (Heun's), so it checks the declared order, not just convergence.
    from acbb_sim.physics.dynamics_reference import RK4, ButcherTableau

    assert RK4.order == 4 and sum(RK4.b) == pytest.approx(1.0)
    assert_allclose(_observed_order(RK4), RK4.order, atol=0.1)
    heun = ButcherTableau(a=((), (1.0,)), b=(0.5, 0.5), c=(0.0, 1.0), order=2)
    assert_allclose(_observed_order(heun), heun.order, atol=0.1)
    with pytest.raises(ValueError, match="s stages"):
        ButcherTableau(a=((), (1.0,)), b=(0.5, 0.5), c=(0.0,), order=2)



@pytest.mark.parametrize("model", ["high_speed", "original"])
def test_kernel_observed_order_is_the_declared_order(qin, qs10, model):
    # The compiled kernel on a smooth problem (healthy, every ball loaded, the force fit or the static Hertz law, a
    # free transient from a 0.2 um offset), fixed steps dt, dt/2, dt/4 against dt/64: the error falls like dt^4,
    # RK4's declared order (measured 4.02-4.04).
    from dataclasses import replace

    from acbb_sim.physics.dynamics_reference import RK4

    dt = 1 / (4 * FS)

    def run(m):
        s = _setup(qin, qs10, DefectSpec("none", 0, 0, 0), duration=0.002, uniform_dt=dt / m, settle_time=dt,
                   model=model)
        x, y, *rest = s.params.y0
        return integrate(replace(s, params=replace(s.params, y0=(x, y + 0.2e-6, *rest)))).state[:, 1]

    sol = {m: run(m) for m in (1, 2, 4, 64)}
    err = np.array([np.max(np.abs(sol[m] - sol[64])) for m in (1, 2, 4)])
    assert_allclose(np.log2(err[:-1] / err[1:]), RK4.order, atol=0.15)


# --- the long steps' interpolant ---------------------------------------------------------------------------

def test_hermite_interpolant_is_exact_for_a_quintic():
    # Quintic Hermite through x, v, a at both ends reproduces any polynomial of degree <= 5 and its derivative.
    c = np.array([[0.3, -1.0, 2.0, 0.5, -0.7, 1.1], [1.0, 0.2, -0.4, 0.9, 0.0, -2.0], [-0.5, 0.0, 0.0, 1.0, 3.0, 0.4]])

    def state(t):  # (x, y, z, vx, vy, vz) and the right-hand side (v, a) of x(t) = sum c_k t^k
        k = np.arange(6)
        x = c @ t ** k
        v = c[:, 1:] @ (k[1:] * t ** (k[1:] - 1))
        a = c[:, 2:] @ (k[2:] * (k[2:] - 1) * t ** (k[2:] - 2))
        return np.concatenate([x, v]), np.concatenate([v, a])

    t0, h = 0.2, 0.7
    s0, a0 = state(t0)
    s1, a1 = state(t0 + h)
    out = np.empty(6)
    for th in (0.1, 0.37, 0.5, 0.93):
        _hermite_state(s0, a0, s1, a1, h, th, out)
        np.testing.assert_allclose(out, state(t0 + th * h)[0], rtol=1e-12, atol=1e-12)
