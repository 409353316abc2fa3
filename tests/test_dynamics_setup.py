"""``acbb_sim.physics.dynamics_setup``: the long-step rule of the integrator (``build_setup(step_rule="long")``,
what ``simulate`` uses) and the speed lattice of the ball-force tables: the error bound against a fine-step
reference, the grid rule, bit-identity where nothing is long, and that the lattice keeps the forces within its
tolerance (the long steps' interpolant is the kernel's: tests/test_dynamics.py)."""

import math

import numpy as np
import pytest

from acbb_sim.dataset.simulate import oversample_factor
from acbb_sim.physics.defects import DefectSpec
from acbb_sim.physics.dynamics import FORCE_TOLERANCE, integrate, integrate_batch
from acbb_sim.physics.dynamics_reference import solve_ivp_reference
from acbb_sim.physics.dynamics_setup import (
    _force_table,
    build_setup,
    force_model_speed,
    force_speed_lattice,
    long_step_rule,
    steps_per_transit_for,
)
from acbb_sim.physics.quasi_static import solve_quasi_static
from acbb_sim.physics.sensor import resample

CWRU_FS = 12000.0


def _rel_rms(a, b, skip=50):
    n = min(len(a), len(b)) - skip
    return float(np.sqrt(np.mean((a[skip:n] - b[skip:n]) ** 2)) / np.sqrt(np.mean(b[skip:n] ** 2)))


def _setup(bearing, qs, defect, fs, duration=0.03, **kw):
    kw.setdefault("rng", np.random.default_rng(1))
    return build_setup(bearing, qs, defect, duration=duration, dt_coarse=1 / (oversample_factor(fs) * fs),
                       settle_time=100 / fs, slip_std=0.01, **kw)


def _y(traj, fs):
    return resample(traj.accel[:, 1], traj.fs, fs)


CASES = [  # (preset, rpm, axial N, radial N, fs, defect)
    ("qin2020", 10000, 500, 500, 51200.0, DefectSpec("outer_race", 0.1e-3, 0.1e-3, 0.1e-3, angle=math.pi / 2)),
    ("skf6205", 1797, 0, 600, CWRU_FS, DefectSpec("outer_race", 0.178e-3, 0.178e-3, 0.279e-3,
                                                  excitation="rectangular", angle=math.pi / 2)),
    ("skf6205", 1730, 0, 200, CWRU_FS, DefectSpec("ball", 0.533e-3, 0.178e-3, 0.279e-3, excitation="rectangular")),
    ("skf6205", 1730, 0, 200, CWRU_FS, DefectSpec("none", 0, 0, 0)),
]


@pytest.mark.parametrize(("preset", "rpm", "fa", "fr", "fs", "defect"), CASES,
                         ids=["qin-10k-OR", "6205-1797-OR", "6205-1730-ball", "6205-1730-healthy"])
def test_long_steps_keep_the_error_bound(request, preset, rpm, fa, fr, fs, defect):
    # The project's accuracy promise, 1e-3 relative RMS against the fine-step reference (320 steps per transit,
    # 32 sub-steps per recording interval), with far fewer RK4 steps than one per recording interval.
    bearing = request.getfixturevalue({"qin2020": "qin", "skf6205": "skf"}[preset])
    qs = solve_quasi_static(bearing, rpm, fa, fr)
    ref = _y(integrate(_setup(bearing, qs, defect, fs, steps_per_transit=320, substeps=32)), fs)
    s = _setup(bearing, qs, defect, fs, step_rule="long")
    assert _rel_rms(_y(integrate(s), fs), ref) < 1e-3
    share = s.n_rk_steps / s.n_steps
    assert share < (0.8 if preset == "qin2020" else 0.3)


def test_long_steps_agree_with_solve_ivp(skf):
    qs = solve_quasi_static(skf, 1797, 0, 600)
    s = _setup(skf, qs, CASES[1][5], CWRU_FS, duration=0.012, step_rule="long")
    assert s.n_rk_steps < 0.3 * s.n_steps
    ref = _y(solve_ivp_reference(s, rtol=1e-8, max_step=2e-6), CWRU_FS)
    assert _rel_rms(_y(integrate(s), CWRU_FS), ref, skip=10) < 2e-3


def test_one_interval_long_steps_are_the_fixed_rule_bit_for_bit(skf):
    qs = solve_quasi_static(skf, 1797, 0, 600)
    fixed = _setup(skf, qs, CASES[1][5], CWRU_FS, duration=0.01)
    ones = _setup(skf, qs, CASES[1][5], CWRU_FS, duration=0.01, step_rule="long", long_step=1)
    assert not fixed.dense.any() and not ones.dense.any()
    assert np.array_equal(integrate(fixed).state, integrate(ones).state)


def test_grid_rule_ring_down_and_edges(skf):
    qs = solve_quasi_static(skf, 1797, 0, 600)
    s = _setup(skf, qs, CASES[1][5], CWRU_FS, step_rule="long")
    m, t_ring, t_pair = long_step_rule(s.params, s.cage_t, s.cage_psi, s.force_poly, s.alpha_table, s.dt_coarse)
    assert m >= 4 and 0 < t_pair < t_ring < 1e-3
    # the ring's damping is uniform (c / m for every DOF): every oscillating mode decays at c / 2m
    assert t_ring == pytest.approx(5 * 2 * skf.ring_mass / skf.damping, rel=1e-6)
    assert t_pair == pytest.approx(t_ring / 5, rel=1e-9)
    dense = np.nonzero(s.dense)[0]
    assert len(dense) and s.record[dense].all() and not s.edge[dense].any()
    # each long step spans m recording intervals, each ring-down step two: runs of m - 1 or 1 dense points
    bounds = np.nonzero(~s.dense)[0]
    runs = np.diff(bounds) - 1
    assert set(np.unique(runs)) == {0, 1, m - 1}
    # no dense point lies in a window or within the pair time after one, and the long steps start after the
    # ring-down: measured from the last window that ended before each step
    w_end = np.sort(s.windows[:, 1])
    t = s.grid[dense]
    for a, b in s.windows:
        assert not np.any((t > a) & (t < b + t_pair))
    for run, start in ((1, s.grid[bounds[:-1][runs == 1]]), (m - 1, s.grid[bounds[:-1][runs == m - 1]])):
        i = np.searchsorted(w_end, start, side="right") - 1
        quiet = np.where(i >= 0, start - w_end[np.maximum(i, 0)], np.inf)
        assert np.all(quiet >= (t_pair if run == 1 else t_ring) - 1e-12)
        if run == 1:  # the pairs are the ring-down's, not a leftover of the long grouping
            assert np.any(quiet < t_ring)
    # without the pairs (ring_steps=()), no dense point within the whole ring-down
    s0 = _setup(skf, qs, CASES[1][5], CWRU_FS, step_rule="long", ring_steps=())
    t0 = s0.grid[s0.dense]
    for a, b in s0.windows:
        assert not np.any((t0 > a) & (t0 < b + t_ring))
    assert s.n_rk_steps < s0.n_rk_steps
    # a healthy bearing (no impacts) takes the stricter healthy rule: shorter steps, everywhere
    h = _setup(skf, qs, DefectSpec("none", 0, 0, 0), CWRU_FS, step_rule="long")
    runs_h = np.diff(np.nonzero(~h.dense)[0]) - 1
    assert 0 < runs_h.max() < m - 1 and h.n_rk_steps < 0.35 * h.n_steps


def test_long_steps_batch_equals_loop(qin, skf):
    setups = [_setup(skf, solve_quasi_static(skf, 1797, 0, 600), CASES[1][5], CWRU_FS, duration=0.01,
                     step_rule="long"),
              _setup(qin, solve_quasi_static(qin, 10000, 500, 500), DefectSpec("inner_race", 0.2e-3, 0.1e-3, 0.1e-3),
                     51200.0, duration=0.005, step_rule="long")]
    for s, b in zip(setups, integrate_batch(setups), strict=True):
        assert np.array_equal(integrate(s).accel, b.accel)


def test_force_speed_lattice_shares_tables_within_tolerance(qin, skf):
    # At 1797 rpm the speed terms are tiny (a coarse lattice); at 30 krpm they are large (a fine one).
    lat_slow = force_speed_lattice(solve_quasi_static(skf, 1797, 0, 600), FORCE_TOLERANCE)
    lat_fast = force_speed_lattice(solve_quasi_static(qin, 30000, 500, 500), FORCE_TOLERANCE)
    assert lat_slow > 50 * lat_fast > 0 and force_speed_lattice(solve_quasi_static(qin, 30000, 500, 500), 0) == 0
    assert math.log2(lat_fast) == int(math.log2(lat_fast))
    # two speeds in one lattice cell share one table, and it is the table of the lattice speed
    s0 = force_model_speed(30000.0, lat_fast)
    qa = solve_quasi_static(qin, s0 * math.exp(0.3 * lat_fast), 500, 500)
    qb = solve_quasi_static(qin, s0 * math.exp(-0.3 * lat_fast), 500, 500)
    ta, tb = _force_table(qin, qa, lattice=lat_fast), _force_table(qin, qb, lattice=lat_fast)
    assert ta is tb
    # the worst offset (half a cell) changes the ball forces by at most the tolerance (of the largest), over the box
    from acbb_sim.physics.quasi_static import ball_equilibrium

    q_edge = solve_quasi_static(qin, s0 * math.exp(0.4999 * lat_fast), 500, 500)
    a10, a20 = q_edge.groove_separation
    g = np.linspace(-1, 1, 9)
    w2 = abs(q_edge.radial_displacement) + 5e-6
    A1, A2 = np.meshgrid(a10 + q_edge.axial_displacement + 10e-6 * g, a20 + w2 * g, indexing="ij")
    at_true = ball_equilibrium(qin, A1, A2, q_edge.speed_rpm)
    at_lattice = ball_equilibrium(qin, A1, A2, s0)
    scale = max(np.abs(at_true.F1).max(), np.abs(at_true.F2).max())
    change = max(np.abs(at_lattice.F1 - at_true.F1).max(), np.abs(at_lattice.F2 - at_true.F2).max()) / scale
    assert 0.1 * FORCE_TOLERANCE < change < FORCE_TOLERANCE


def test_fine_steps_per_transit_follow_the_cap(qin):
    # A capped drop grows as s^2 / 2R from each edge: 10 fine steps per transit give the error of 20 (the coarse
    # steps' floor); the paper's uncapped drop keeps 20. An explicit value always wins.
    assert steps_per_transit_for("rolling") == steps_per_transit_for("full") == 10
    assert steps_per_transit_for("none") == 20 and steps_per_transit_for("rolling", 24) == 24
    qs = solve_quasi_static(qin, 30000, 500, 500)
    fs = 51200.0
    capped = DefectSpec("outer_race", 0.1e-3, 0.1e-3, 0.1e-3, angle=math.pi / 2)
    bare = DefectSpec("outer_race", 0.1e-3, 0.1e-3, 0.1e-3, angle=math.pi / 2, cap="none")

    def steps_in_windows(s):
        a, b = s.windows[2:-2, 0], s.windows[2:-2, 1]  # whole windows, away from the run's ends
        return np.searchsorted(s.grid, b - 1e-12) - np.searchsorted(s.grid, a + 1e-12) + 1

    for d, spt, n in ((capped, 0, 10), (bare, 0, 20), (capped, 20, 20)):
        s = _setup(qin, qs, d, fs, duration=0.005, steps_per_transit=spt)
        k = steps_in_windows(s)
        # n / 2 per half, each rounded up under slip, and at most one coarse boundary inside a window
        assert np.all((k >= n) & (k <= n + 3)), (d.cap, spt, np.unique(k))
    ref = _y(integrate(_setup(qin, qs, capped, fs, duration=0.01, steps_per_transit=320, substeps=32)), fs)
    e10 = _rel_rms(_y(integrate(_setup(qin, qs, capped, fs, duration=0.01)), fs), ref)
    e20 = _rel_rms(_y(integrate(_setup(qin, qs, capped, fs, duration=0.01, steps_per_transit=20)), fs), ref)
    assert e10 < 1e-4 and e10 < 1.3 * e20
