"""Benchmark the fast simulator against scipy's solve_ivp on the same model.

What is measured
----------------
On the Table 1 bearing (preset ``qin2020``, 500 N axial and 500 N radial load), for 0.1 mm and 0.5 mm
outer-race defects (spline excitation, 0.1 mm deep, centred at 90 deg, the load direction) at 10 000 and
30 000 rpm, in one process:

* **fast s/s** -- wall seconds per simulated signal-second of the fixed-step fast path (data format 3), ``integrate``
  on its setup (RK4, ``steps_per_transit=20``, ``substeps=1``, coarse step 1/(4 fs)), on
  ``--t-fast`` seconds of signal. numba is warmed up (a tiny ``integrate``) before any timing.
* **solve_ivp s/s** -- the same for ``solve_ivp_reference`` (scipy ``solve_ivp``, RK45, rtol 1e-6,
  atol 1e-12, ``max_step`` = defect transit time), on ``--t-ivp`` seconds (it is slow).
* Three rounds per case, each timing the fast path, the batch and solve_ivp one after the other, so that a
  round's ratio compares runs made within seconds of each other (this machine's speed drifts by tens of
  percent within minutes). The table gives medians over the rounds and the range of the ratio.
* **ratio** -- solve_ivp s/s divided by fast s/s. Every run also integrates 100/fs (1.95 ms) of settling
  before the recorded signal; that is a larger share of the short solve_ivp window, so the summary also
  gives the minimum (median) ratio per *integrated* second (settling included), the like-for-like comparison.
* **fast err / ivp err** -- relative RMS error ``rms(y - y_ref) / rms(y_ref)`` of the y acceleration,
  resampled to fs = 51.2 kHz, against a fine-step RK4 reference (``steps_per_transit=320``,
  ``substeps=32``), all three computed on the ``--t-ivp`` window, over the common length, skipping 50
  output samples at each end (resampling edge effects).
* **batch s/s** -- wall seconds per signal-second *per simulation* when ``integrate_batch`` runs
  2 x (numba threads) copies of the fast setup at once (parallel over simulations, as the dataset
  generator does); **ratio(b)** compares solve_ivp with it.
* **ref s/s** -- wall seconds per signal-second of the fine-step reference (one run, ``--t-ivp`` window).

Then the **step-rule table**: for the same four cases and the CWRU case (SKF 6205, 1797 rpm, 600 N radial, 12 kHz,
0.178 mm flat-bottomed outer-race pit), each rule's s/s (median of three interleaved rounds on ``--t-fast``), its
speed-up over the fixed rule, its ratio to solve_ivp (the first table's figure; for CWRU solve_ivp is timed on
0.01 s, max_step 0.1 ms), its relative RMS error against the fine-step reference on 5 x ``--t-ivp`` (at least 300
output samples), and RK4 steps per recording interval (fine steps in the defect windows included). Rules:
``fixed (format 3)`` (one step per recording interval, 20 fine steps per transit), ``long + lattice (format 6)``
(``build_setup(step_rule="long", ring_steps=())``: long steps between impacts and none inside the ring-down, the ball
forces on the speed lattice of ``FORCE_TOLERANCE``), ``+ pairs`` (also steps of two recording intervals inside the
ring-down once ``RING_PAIR_TIME_CONSTANTS`` have passed) and ``+ pairs + cap steps (7)`` (also the fine steps per
transit by the defect's cap, ``steps_per_transit_for``: what ``acbb simulate`` and the generator use from data format
7), all at a speed half a lattice cell off a lattice point, the lattice's worst case. ``--table-only`` prints only
this table.

Between the two tables, the **plain-peer table**: the simulator's rule (``+ pairs + cap steps (7)``) against
``PlainPeer``, the speed yardstick: ``solve_ivp`` RK45 (max_step = transit) of a plain 2-DOF model of
the same bearing with a lean NumPy right-hand side, at this script's tolerances (rtol 1e-6, atol 1e-12) and at
scipy's defaults (rtol 1e-3, atol 1e-6), timed in the same rounds as the first table, per integrated second (settling
included), with the rule's error against the fine-step reference and each peer setting's error against the peer's
own solution at rtol 1e-10, atol 1e-16 (so the ratio can be read at equal accuracy).

Only the integration is timed (``integrate`` / ``solve_ivp_reference``); building the setup, the
quasi-static solution and the resampling are common to both and excluded. All setups of one case draw
the spline profile from the same seed, so they simulate the same defect.

``--process``: instead of the tables, **the whole process** a user runs, ``acbb simulate --preset qin2020
--speed-rpm 30000 --fault outer_race --defect-length-mm 0.1 --duration-s 3 --fs-hz 51200`` (the same loads), timed
as a fresh Python process from start to the written Parquet file (import, quasi-static solution, setup,
integration, resampling, writing; the numba cache warmed by one untimed run first), per simulated second, against
``PlainPeer`` (``solve_ivp`` RK45, rtol 1e-6, atol 1e-12, max_step = transit) on ``--t-ivp`` seconds of the same
case, in three interleaved rounds: the ratio of the two s/s per round, and its median; beside it the same
simulation called in a warm process (``acbb_sim.dataset.simulate.simulate``: no start-up, imports or cache
loading). The peer's s/s is per integrated second (its settling counted), the process's per recorded second (its
settling, start-up and writing not subtracted), so the ratio is the user's, not flattered. Two lower bounds are
timed in the same rounds: a fresh process that imports numpy and numba and calls one trivial cached ``njit`` function
(numba's import and its first dispatch, which any numba-based process pays), and one that imports what ``acbb
simulate`` imports and simulates nothing; each is printed as the highest ratio a process costing that much could
reach.

Run from the repository root::

    python scripts/bench_simulator.py              # defaults: --t-fast 0.1 --t-ivp 0.01 (a few minutes)
    python scripts/bench_simulator.py --quick      # smoke test (tiny durations)
    python scripts/bench_simulator.py --process    # acbb simulate as a whole process against the plain peer

The numbers are wall times of this machine; no assertion is made on them.
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import time

import numba
import numpy as np
from _yardstick import machine_speed_s  # scripts/ is on sys.path when a script is run

from acbb_sim.dataset.simulate import oversample_factor
from acbb_sim.physics.bearing import get_preset
from acbb_sim.physics.defects import DefectSpec
from acbb_sim.physics.dynamics import FORCE_TOLERANCE, STATUS_NAMES, integrate, integrate_batch
from acbb_sim.physics.dynamics_reference import solve_ivp_reference
from acbb_sim.physics.dynamics_setup import build_setup, force_model_speed, force_speed_lattice
from acbb_sim.physics.quasi_static import solve_quasi_static
from acbb_sim.physics.sensor import resample

FS = 51200.0
LOADS = (500.0, 500.0)  # axial, radial [N]
CASES = [(rpm, length) for rpm in (10000.0, 30000.0) for length in (0.1e-3, 0.5e-3)]
# The CWRU case: SKF 6205 at 1797 rpm, 600 N radial, 12 kHz, a 0.178 mm flat-bottomed outer-race pit (cwru.yaml)
CWRU = dict(preset="skf6205", rpm=1797.0, loads=(0.0, 600.0), fs=12000.0, length=0.178e-3, width=0.178e-3,
            depth=0.279e-3, excitation="rectangular")
EDGE = 50  # output samples skipped at each end
SEED = 1
RULES = {  # step rule: build_setup keywords; the last is what ``acbb simulate`` and the generator use
    "fixed (format 3)": {"steps_per_transit": 20},
    "long + lattice (format 6)": {"step_rule": "long", "ring_steps": (), "force_tolerance": FORCE_TOLERANCE,
                                  "steps_per_transit": 20},
    "+ pairs": {"step_rule": "long", "force_tolerance": FORCE_TOLERANCE, "steps_per_transit": 20},
    "+ pairs + cap steps (7)": {"step_rule": "long", "force_tolerance": FORCE_TOLERANCE},
}
SIMULATOR = "+ pairs + cap steps (7)"


class PlainPeer:
    """The speed yardstick: a plain 2-DOF model of the same bearing for ``solve_ivp`` (NumPy over balls).

    Ring displacement (x, y) [m] only; ball k at psi_k = psi_c(0) + omega_c t + 2 pi k / z (no slip), a Hertz point
    contact along the radial line with the constant mean contact angle of the quasi-static solution,
    f_k = K_i (delta_k cos a)^1.5 cos a + F_c for delta_k > 0, delta_k = x cos psi_k + y sin psi_k - h_k - c_r (Qin
    2020 Eqs. (17), (19) as printed, the model ``qin2020_as_printed``), h_k the defect drop from the same table as the
    kernel's (linear in the ball's phase over the defect arc, 0 outside). Built from a ``qin2020_as_printed`` setup.

    ``rhs(t, s)``: s (4,) x, y [m], vx, vy [m/s]; returns the (4,) time derivative.
    """

    def __init__(self, setup):
        p = self.p = setup.params
        self.offsets = 2 * np.pi * np.arange(p.n_balls) / p.n_balls
        self.omega = (setup.cage_psi[-1] - setup.cage_psi[0]) / (setup.cage_t[-1] - setup.cage_t[0])
        self.psi0 = setup.cage_psi[0]
        self.cos_a = math.cos(float(np.mean(setup.alpha_table)))
        self.arc = np.linspace(0.0, p.defect_arc, setup.defect_tables.shape[1])
        self.drop = setup.defect_tables[0]
        self.y0 = np.array(setup.params.y0)[[0, 1, 3, 4]]

    def __call__(self, t, s):
        p = self.p
        psi = self.psi0 + self.omega * t + self.offsets
        c, sn = np.cos(psi), np.sin(psi)
        h = np.interp(np.mod(psi + p.defect_phase_offset, 2 * np.pi), self.arc, self.drop, left=0.0, right=0.0)
        d = (s[0] * c + s[1] * sn - h - p.radial_clearance) * self.cos_a
        f = np.where(d > 0, p.contact_stiffness * self.cos_a * np.maximum(d, 0.0) ** 1.5 + p.centrifugal_force, 0.0)
        return np.array([s[2], s[3], (p.load_x - p.damping * s[2] - f @ c) / p.ring_mass,
                         (p.load_y - p.damping * s[3] - f @ sn) / p.ring_mass])


PLAIN_TOLERANCES = {"tight": (1e-6, 1e-12), "default": (1e-3, 1e-6)}  # (rtol, atol): this script's, scipy's defaults
PLAIN_REFERENCE = (1e-10, 1e-16)  # the peer's own reference solution


def plain_peer_run(bearing, qs, defect, duration: float, max_step: float, tol: tuple) -> tuple:
    """``solve_ivp`` RK45 on ``PlainPeer`` over the span of the fast path's setup of ``duration`` (settling
    included): (wall seconds, the y acceleration [m/s^2] at the recording points of the last ``duration``).

    tol : (rtol, atol);  max_step [s]
    """
    from scipy.integrate import solve_ivp

    st = build_setup(bearing, qs, defect, model="qin2020_as_printed", duration=duration, dt_coarse=1 / (4 * FS),
                     settle_time=100 / FS, rng=np.random.default_rng(SEED))
    rhs = PlainPeer(st)
    t_rec = (np.arange(int(round(duration * 4 * FS))) + 0.5) / (4 * FS) + st.settle_time
    t0 = time.perf_counter()
    sol = solve_ivp(rhs, (0.0, t_rec[-1]), rhs.y0, method="RK45", rtol=tol[0], atol=tol[1], max_step=max_step,
                    t_eval=t_rec)
    dt = time.perf_counter() - t0
    if not sol.success:
        print(f"    warning: plain peer: {sol.message}")
    ay = np.array([rhs(t, y)[3] for t, y in zip(sol.t, sol.y.T, strict=True)])
    return dt, ay


def _setup(bearing, qs, defect, duration: float, fine: bool, fs: float = FS, **rule):
    """The fast-path setup (``fine=False``, with a step rule's keywords) or the fine-step reference (``fine=True``).

    The recording interval is the simulator's, 1 / (oversample_factor(fs) fs): 1/(4 fs) at 51.2 kHz, 1/(17 fs) at 12
    kHz. The lattice keyword is applied at a speed half a lattice cell off a lattice point (its worst case; see
    ``_worst_speed``), the other rules at the same speed.
    """
    kw = dict(steps_per_transit=320, substeps=32) if fine else rule
    return build_setup(bearing, qs, defect, duration=duration, dt_coarse=1 / (oversample_factor(fs) * fs),
                       settle_time=100 / fs, rng=np.random.default_rng(SEED), **kw)


def _worst_speed(bearing, rpm: float, loads) -> float:
    """The speed near ``rpm`` at which the force lattice is furthest from a lattice point (half a cell)."""
    lattice = force_speed_lattice(solve_quasi_static(bearing, rpm, *loads), FORCE_TOLERANCE)
    return force_model_speed(rpm, lattice) * math.exp(0.4999 * lattice)


def _signal(traj, fs: float = FS) -> np.ndarray:
    if traj.status != 0:
        print(f"    warning: integration status {STATUS_NAMES.get(traj.status, traj.status)}")
    return resample(traj.accel[:, 1], traj.fs, fs)


def _rel_rms(y: np.ndarray, y_ref: np.ndarray) -> float:
    n = min(len(y), len(y_ref))
    a, r = y[EDGE:n - EDGE], y_ref[EDGE:n - EDGE]
    return float(np.sqrt(np.mean((a - r) ** 2)) / np.sqrt(np.mean(r ** 2)))


def _timed(fn, *args):
    t0 = time.perf_counter()
    out = fn(*args)
    return out, time.perf_counter() - t0


def _transit(bearing, qs, length: float, rpm: float) -> float:
    """Time [s] a ball takes to cross an outer-race defect of ``length`` [m] at ``rpm``: the arc over the outer-race
    track radius, over the cage's angular speed (Harris & Kotzalas 2007, Vol. 1 ch. 8)."""
    r_track = (bearing.pitch_diameter + bearing.ball_diameter * math.cos(float(np.mean(qs.balls.alpha_o)))) / 2
    return (length / r_track) / (qs.cage_speed_ratio * rpm * 2 * math.pi / 60)


def run_case(bearing, rpm: float, length: float, t_fast: float, t_ivp: float, n_rep: int = 3) -> dict:
    qs = solve_quasi_static(bearing, rpm, *LOADS)
    defect = DefectSpec("outer_race", length, 0.1e-3, 0.1e-3, excitation="spline", angle=math.pi / 2)
    transit = _transit(bearing, qs, length, rpm)

    integrate(_setup(bearing, qs, defect, 20 / FS, fine=False))  # numba warm-up

    fast = _setup(bearing, qs, defect, t_fast, fine=False, **RULES["fixed (format 3)"])
    fast_w = _setup(bearing, qs, defect, t_ivp, fine=False, **RULES["fixed (format 3)"])
    n_batch = 2 * numba.get_num_threads()
    # Rounds interleave the fast path, the batch and solve_ivp, so that each round's ratio compares runs made in the
    # same few seconds (this machine's speed drifts by tens of percent within minutes); medians over the rounds.
    sim = _setup(bearing, qs, defect, t_fast, fine=False, **RULES[SIMULATOR])
    fast_t, batch_t, ivp_t, sim_t = [], [], [], []
    plain_t = {k: [] for k in PLAIN_TOLERANCES}
    plain_y = {}
    for _ in range(n_rep):
        fast_t.append(_timed(integrate, fast)[1])
        # a batch of 2 x threads simulations on numba's threads: wall seconds per signal-second per simulation
        batch_t.append(_timed(integrate_batch, [fast] * n_batch)[1] / n_batch)
        ivp_traj, t = _timed(solve_ivp_reference, fast_w, 1e-6, transit)
        ivp_t.append(t)
        sim_t.append(_timed(integrate, sim)[1])
        for k, tol in PLAIN_TOLERANCES.items():
            t, plain_y[k] = plain_peer_run(bearing, qs, defect, t_ivp, transit, tol)
            plain_t[k].append(t)
    ratios = [(i / t_ivp) / (f / t_fast) for f, i in zip(fast_t, ivp_t, strict=True)]
    ratios_b = [(i / t_ivp) / (b / t_fast) for b, i in zip(batch_t, ivp_t, strict=True)]
    fast_span = fast.settle_time + t_fast  # integrated span, settling included
    ivp_span = fast_w.settle_time + t_ivp
    ratios_span = [(i / ivp_span) / (f / fast_span) for f, i in zip(fast_t, ivp_t, strict=True)]
    # the simulator's own rule against the plain 2-DOF peer, both per integrated second (settling included)
    sim_span = sim.settle_time + t_fast
    ratios_plain = {k: [(q / ivp_span) / (f / sim_span) for f, q in zip(sim_t, v, strict=True)]
                    for k, v in plain_t.items()}
    # each peer setting's own accuracy: against the peer at PLAIN_REFERENCE tolerances (same model, same grid)
    y_pref = plain_peer_run(bearing, qs, defect, t_ivp, transit / 4, PLAIN_REFERENCE)[1]
    plain_err = {k: float(np.sqrt(np.mean((y - y_pref) ** 2)) / np.sqrt(np.mean(y_pref ** 2)))
                 for k, y in plain_y.items()}

    ref_w = _setup(bearing, qs, defect, t_ivp, fine=True)
    y_fast = _signal(integrate(fast_w))
    ref_traj, t_ref = _timed(integrate, ref_w)
    y_ref = _signal(ref_traj)
    y_ivp = _signal(ivp_traj)
    med = statistics.median
    return dict(case=f"L={length * 1e3:.1f}mm {rpm:.0f}rpm", transit=transit, fast_sps=med(fast_t) / t_fast,
                batch_sps=med(batch_t) / t_fast, ivp_sps=med(ivp_t) / t_ivp, ratio=med(ratios),
                ratio_lo=min(ratios), ratio_hi=max(ratios), ratio_batch=med(ratios_b), ratio_batch_lo=min(ratios_b),
                ratio_span=med(ratios_span), fast_err=_rel_rms(y_fast, y_ref), ivp_err=_rel_rms(y_ivp, y_ref),
                ref_sps=t_ref / t_ivp, sim_sps=med(sim_t) / sim_span,
                plain_sps={k: med(v) / ivp_span for k, v in plain_t.items()}, plain_err=plain_err,
                ratio_plain={k: med(v) for k, v in ratios_plain.items()},
                ratio_plain_lo={k: min(v) for k, v in ratios_plain.items()},
                sim_err=_rel_rms(_signal(integrate(_setup(bearing, qs, defect, t_ivp, False,
                                                          **RULES[SIMULATOR]))), y_ref))


def rule_table(bearing, case: dict, t_fast: float, t_err: float, ivp_sps: float | None, n_rep: int = 3) -> list:
    """Speed-error trade-off of the step rules for one case: rows (rule, s/s, speed-up, ratio to solve_ivp, error).

    s/s: median of ``n_rep`` interleaved timings of ``integrate`` on ``t_fast`` s; error: relative RMS of the y
    acceleration against the fine-step reference on ``t_err`` s, both at the case's output rate.
    """
    fs, loads = case["fs"], case["loads"]
    rpm = _worst_speed(bearing, case["rpm"], loads)
    qs = solve_quasi_static(bearing, rpm, *loads)
    d = DefectSpec(case.get("fault", "outer_race"), case["length"], case["width"], case["depth"],
                   excitation=case["excitation"], angle=math.pi / 2)
    integrate(_setup(bearing, qs, d, 20 / fs, False, fs, **RULES[SIMULATOR]))  # warm-up
    t_err = max(t_err, 300 / fs)  # at least 300 output samples (EDGE are skipped at each end)
    y_ref = _signal(integrate(_setup(bearing, qs, d, t_err, True, fs)), fs)
    setups = {name: _setup(bearing, qs, d, t_fast, False, fs, **kw) for name, kw in RULES.items()}
    times = {name: [] for name in RULES}
    for _ in range(n_rep):
        for name, st in setups.items():
            times[name].append(_timed(integrate, st)[1] / t_fast)
    rows = []
    for name, kw in RULES.items():
        err = _rel_rms(_signal(integrate(_setup(bearing, qs, d, t_err, False, fs, **kw)), fs), y_ref)
        sps = statistics.median(times[name])
        fixed = statistics.median(times["fixed (format 3)"])
        rows.append((name, sps, fixed / sps, ivp_sps / sps if ivp_sps else None, err,
                     setups[name].n_rk_steps / int(np.count_nonzero(setups[name].record))))
    return rows


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--t-fast", type=float, default=0.1, help="signal length timed on the fast path [s]")
    ap.add_argument("--t-ivp", type=float, default=0.01, help="signal length for solve_ivp and the errors [s]")
    ap.add_argument("--quick", action="store_true", help="tiny durations for a smoke test (0.01 s / 0.002 s)")
    ap.add_argument("--table-only", action="store_true", help="only the step-rule table (no solve_ivp column)")
    ap.add_argument("--process", action="store_true",
                    help="time acbb simulate as a whole process (3 s, 30 000 rpm, 0.1 mm outer race) against the "
                         "plain solve_ivp peer, instead of the tables")
    args = ap.parse_args(argv)
    t_fast, t_ivp = (0.01, 0.002) if args.quick else (args.t_fast, args.t_ivp)
    if args.process:
        _print_process(t_ivp, duration=0.3 if args.quick else 3.0)
        return
    if args.table_only:
        _print_rule_table(t_fast, max(t_ivp, 5 * t_ivp if not args.quick else t_ivp), {})
        return

    print(f"numba threads: {numba.get_num_threads()}; machine has {os.cpu_count()} cores; yardstick (30 M-step "
          f"Python loop): {machine_speed_s():.2f} s")
    print(f"bearing qin2020, loads axial/radial {LOADS[0]:.0f}/{LOADS[1]:.0f} N, fs {FS:.0f} Hz, "
          f"T_fast {t_fast} s, T_ivp {t_ivp} s, 3 interleaved rounds (medians; ratio range in brackets); errors vs "
          f"fine-step RK4 reference")
    bearing = get_preset("qin2020")
    t0 = time.perf_counter()
    integrate(_setup(bearing, solve_quasi_static(bearing, 10000.0, *LOADS),
                     DefectSpec("outer_race", 0.1e-3, 0.1e-3, 0.1e-3, angle=math.pi / 2), 20 / FS, fine=False))
    print(f"numba compile + first call: {time.perf_counter() - t0:.1f} s")

    head = (f"{'case':<20}{'transit[us]':>12}{'fast s/s':>11}{'batch s/s':>11}{'ivp s/s':>11}{'ratio':>9}"
            f"{'[min-max]':>12}{'ratio(b)':>9}{'[min]':>7}"
            f"{'fast err':>11}{'ivp err':>11}{'ref s/s':>11}")
    print(head)
    print("-" * len(head))
    rows = []
    for rpm, length in CASES:
        r = run_case(bearing, rpm, length, t_fast, t_ivp)
        rows.append(r)
        span = f"[{r['ratio_lo']:.0f}-{r['ratio_hi']:.0f}]"
        span_b = f"[{r['ratio_batch_lo']:.0f}]"
        print(f"{r['case']:<20}{r['transit'] * 1e6:>12.2f}{r['fast_sps']:>11.3f}{r['batch_sps']:>11.3f}"
              f"{r['ivp_sps']:>11.1f}{r['ratio']:>9.0f}{span:>12}{r['ratio_batch']:>9.0f}{span_b:>7}"
              f"{r['fast_err']:>11.2e}{r['ivp_err']:>11.2e}{r['ref_sps']:>11.2f}", flush=True)
    worst = max(rows, key=lambda r: r["fast_err"])
    slow = min(rows, key=lambda r: r["ratio"])
    print(f"  batch s/s: {2 * numba.get_num_threads()} simulations at once on {numba.get_num_threads()} numba "
          f"threads (how datasets run); ratio(b) = solve_ivp s/s / batch s/s. Minimum ratio(b) "
          f"{min(r['ratio_batch'] for r in rows):.0f}.")
    print(f"summary: worst fast-path rel-RMS error {worst['fast_err']:.2e} ({worst['case']}); "
          f"minimum ratio solve_ivp/fast {slow['ratio']:.0f} ({slow['case']}); "
          f"total {time.perf_counter() - t0:.0f} s")
    print(f"  (s/s count recorded signal only; every run also integrates {100 / FS * 1e3:.2f} ms of settling, a "
          f"larger share of T_ivp than of T_fast. Per integrated second the minimum ratio is "
          f"{min(r['ratio_span'] for r in rows):.0f}.)")
    print()
    print(f"the simulator's rule ({SIMULATOR}, at the case's speed) against the plain 2-DOF peer "
          "(PlainPeer: solve_ivp RK45, max_step = transit), per integrated second, same rounds")
    head2 = f"{'case':<20}{'sim s/s':>10}{'sim err':>10}"
    for _ in PLAIN_TOLERANCES:
        head2 += f"{'plain s/s':>11}{'its err':>10}{'x plain':>9}{'[min]':>7}  "
    print("  plain peer at " + "; ".join(f"{k}: rtol {r:g}, atol {a:g}" for k, (r, a) in PLAIN_TOLERANCES.items())
          + f" (its err: against itself at rtol {PLAIN_REFERENCE[0]:g}, atol {PLAIN_REFERENCE[1]:g})")
    print(head2)
    print("-" * len(head2))
    for r in rows:
        line = f"{r['case']:<20}{r['sim_sps']:>10.3f}{r['sim_err']:>10.1e}"
        for k in PLAIN_TOLERANCES:
            line += (f"{r['plain_sps'][k]:>11.1f}{r['plain_err'][k]:>10.1e}{r['ratio_plain'][k]:>9.0f}"
                     f"{r['ratio_plain_lo'][k]:>7.0f}  ")
        print(line, flush=True)
    for k in PLAIN_TOLERANCES:
        worst_p = min(rows, key=lambda r, k=k: r["ratio_plain"][k])
        print(f"summary: minimum x plain 2-DOF peer ({k} tolerances) {worst_p['ratio_plain'][k]:.0f} "
              f"({worst_p['case']}); worst error of the simulator's rule {max(r['sim_err'] for r in rows):.2e}")
    print()
    _print_rule_table(t_fast, 5 * t_ivp if not args.quick else t_ivp,
                      {r["case"]: r["ivp_sps"] for r in rows})


PROCESS_RPM, PROCESS_LENGTH = 30000.0, 0.1e-3  # the case of the whole-process figure [rpm], [m]


def _print_process(t_ivp: float, duration: float, n_rep: int = 3) -> None:
    """``acbb simulate`` as a fresh process against ``PlainPeer``, per simulated second, ``n_rep`` interleaved
    rounds (module docstring, ``--process``)."""
    import shutil
    import subprocess
    import sys
    import tempfile
    from pathlib import Path

    out = Path(tempfile.mkdtemp(prefix="acbb-bench-process-"))
    cmd = [sys.executable, "-m", "acbb_sim.cli", "simulate", "--preset", "qin2020", "--speed-rpm",
           f"{PROCESS_RPM:.0f}", "--axial-load-n", f"{LOADS[0]:.0f}", "--radial-load-n", f"{LOADS[1]:.0f}",
           "--fault", "outer_race", "--defect-length-mm", f"{PROCESS_LENGTH * 1e3:g}", "--duration-s",
           f"{duration:g}", "--fs-hz", f"{FS:.0f}", "--seed", str(SEED), "--out", str(out / "row.parquet")]

    # Two lower bounds in the same rounds: a process that starts Python, imports numpy and numba and calls one
    # trivial cached njit function (the least any numba-based process costs), and one that also imports what
    # ``acbb simulate`` imports (the simulator, its scipy parts, pyarrow) and simulates nothing.
    (out / "numba_floor.py").write_text("import numba\nimport numpy as np\n\n\n@numba.njit(cache=True)\n"
                                        "def f(x):\n    return x.sum()\n\n\nf(np.zeros(3))\n")
    floor_cmd = [sys.executable, str(out / "numba_floor.py")]
    import_cmd = [sys.executable, "-c", "import acbb_sim.cli.acbb, acbb_sim.dataset.simulate, pyarrow.parquet, "
                  "pandas"]

    def process_s(command=cmd) -> float:
        t0 = time.perf_counter()
        subprocess.run(command, check=True, capture_output=True)
        return time.perf_counter() - t0

    bearing = get_preset("qin2020")
    qs = solve_quasi_static(bearing, PROCESS_RPM, *LOADS)
    defect = DefectSpec("outer_race", PROCESS_LENGTH, 0.1e-3, 0.1e-3, excitation="spline", angle=math.pi / 2)
    transit = _transit(bearing, qs, PROCESS_LENGTH, PROCESS_RPM)
    peer_span = 100 / FS + t_ivp  # the peer's integrated span, settling included [s]
    print(f"machine yardstick: {machine_speed_s():.2f} s; numba threads {numba.get_num_threads()}")
    print(f"acbb simulate, whole process: qin2020, {PROCESS_RPM:.0f} rpm, {PROCESS_LENGTH * 1e3:g} mm outer race, "
          f"{duration:g} s at {FS:.0f} Hz; plain peer (solve_ivp RK45, rtol 1e-6, atol 1e-12, max_step = transit "
          f"{transit * 1e6:.1f} us) on {t_ivp:g} s + {100 / FS * 1e3:.2f} ms settling")
    from acbb_sim.dataset.simulate import SimulationConfig, simulate

    cfg = SimulationConfig(bearing=bearing, speed_rpm=PROCESS_RPM, radial_load_n=LOADS[1], axial_load_n=LOADS[0],
                           fault="outer_race", defect_length_mm=PROCESS_LENGTH * 1e3, duration_s=duration, fs_hz=FS,
                           seed=SEED)
    ratios, procs, peers, inproc, floors, imports = [], [], [], [], [], []
    try:
        warm = process_s()  # compiles on a cold cache, loads it on a warm one: not timed
        process_s(floor_cmd)  # compiles the trivial function into its cache: not timed
        simulate(cfg)  # loads the kernel into this process: not timed
        for r in range(n_rep):
            floors.append(process_s(floor_cmd))
            imports.append(process_s(import_cmd))
            proc = process_s() / duration
            peer = plain_peer_run(bearing, qs, defect, t_ivp, transit, PLAIN_TOLERANCES["tight"])[0] / peer_span
            inproc.append(_timed(simulate, cfg)[1] / duration)
            procs.append(proc)
            peers.append(peer)
            ratios.append(peer / proc)
            print(f"  round {r + 1}: acbb simulate {proc:.3f} s/s, plain peer {peer:.1f} s/s, ratio "
                  f"{peer / proc:.0f}; the same simulation in a warm process (dataset.simulate.simulate) "
                  f"{inproc[-1]:.3f} s/s, ratio {peer / inproc[-1]:.0f}")
    finally:
        shutil.rmtree(out, ignore_errors=True)
    print(f"untimed first run {warm:.1f} s; medians: acbb simulate {statistics.median(procs):.3f} s/s, plain peer "
          f"{statistics.median(peers):.1f} s/s, ratio {statistics.median(ratios):.0f} (range {min(ratios):.0f}-"
          f"{max(ratios):.0f}); in a warm process {statistics.median(inproc):.3f} s/s, ratio "
          f"{statistics.median(p / i for p, i in zip(peers, inproc, strict=True)):.0f}; yardstick after "
          f"{machine_speed_s():.2f} s")
    floor, imported, peer = statistics.median(floors), statistics.median(imports), statistics.median(peers)
    print(f"lower bounds of a fresh process, medians: Python + numpy + numba calling one trivial cached function "
          f"{floor:.3f} s ({floor / duration:.3f} s/s over {duration:g} s: a numba-based process reaches at most "
          f"ratio {peer / (floor / duration):.0f}); with acbb simulate's imports and no simulation {imported:.3f} s "
          f"(at most ratio {peer / (max(imported, floor) / duration):.0f}); the whole process "
          f"{statistics.median(procs) * duration:.3f} s")


def _print_rule_table(t_fast: float, t_err: float, ivp: dict) -> None:
    """The step-rule trade-off table: every rule on every case, and the CWRU case (solve_ivp timed here for it)."""
    print(f"step rules (fixed: one RK4 step per recording interval; long: long steps between impacts; pairs: steps "
          f"of two intervals in the ring-down; cap steps: fine steps per transit by the cap; lattice: "
          f"ball forces on a speed lattice within {FORCE_TOLERANCE:g}, at its worst speed offset); s/s on "
          f"{t_fast} s, errors vs the fine-step reference on {t_err} s")
    head = (f"{'case':<28}{'rule':<24}{'s/s':>8}{'speed-up':>10}{'x solve_ivp':>13}{'worst rel err':>15}"
            f"{'RK steps':>10}")
    print(head)
    print("-" * len(head))
    qin, skf = get_preset("qin2020"), get_preset(CWRU["preset"])
    cases = [(f"L={length * 1e3:.1f}mm {rpm:.0f}rpm", qin, dict(rpm=rpm, loads=LOADS, fs=FS, length=length,
              width=0.1e-3, depth=0.1e-3, excitation="spline")) for rpm, length in CASES]
    cases.append((f"CWRU 6205 {CWRU['rpm']:.0f}rpm 12kHz OR", skf, CWRU))
    for name, bearing, case in cases:
        ivp_sps = ivp.get(name)
        if ivp_sps is None and name.startswith("CWRU") and ivp:
            qs = solve_quasi_static(bearing, case["rpm"], *case["loads"])
            d = DefectSpec("outer_race", case["length"], case["width"], case["depth"],
                           excitation=case["excitation"], angle=math.pi / 2)
            st = _setup(bearing, qs, d, 0.01, False, case["fs"])
            ivp_sps = _timed(solve_ivp_reference, st, 1e-6, 1e-4)[1] / 0.01
        for rule, sps, up, ratio, err, share in rule_table(bearing, case, t_fast, t_err, ivp_sps):
            r = f"{ratio:.0f}" if ratio else "-"
            print(f"{name:<28}{rule:<24}{sps:>8.3f}{up:>9.2f}x{r:>13}{err:>15.2e}{share:>10.2f}", flush=True)
    print("  speed-up: against the fixed rule in the same rounds; x solve_ivp: the solve_ivp s/s of the first table "
          "(for CWRU timed here, max_step 0.1 ms) over this rule's; RK steps: RK4 steps per recording interval")


if __name__ == "__main__":
    main()
