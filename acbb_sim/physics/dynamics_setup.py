"""The setup of one ring-dynamics simulation (:func:`build_setup`), integrated by :mod:`acbb_sim.physics.dynamics`.

The ball-force model at the running speed (the table over (A1, A2) and its polynomial fit, cached per bearing and
operating point), the cage and defect kinematics (ball angles, defect windows, the ball-track gate), the grid of
step boundaries (defect-aligned fine steps, the long steps between impacts from the ring's eigenvalues) and the
ring's parameters, packed into a :class:`~acbb_sim.physics.dynamics.SimulationSetup`.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass

import numba
import numpy as np

from .bearing import Bearing
from .defects import DefectSpec, contact_radii, excitation_table
from .dynamics import (
    _FIT_NC,
    _I_COUPLE,
    _I_DKIND,
    _I_Z,
    AUTO_STEPS_PER_TRANSIT,
    CAPPED_STEPS_PER_TRANSIT,
    DEFAULT_STEPS_PER_TRANSIT,
    FIT_N1,
    FIT_N2,
    HEALTHY_LAMBDA_H,
    LONG_STEP_LAMBDA_H,
    MODELS,
    RING_DOWN_TIME_CONSTANTS,
    RING_PAIR_TIME_CONSTANTS,
    STEP_RULES,
    RingParams,
    SimulationSetup,
    _forces,
    _kinematics,
)
from .hertz import bearing_hertz_constants
from .quasi_static import QuasiStaticSolution, ball_force_table, static_rigid_ring
from .time_grid import coarse_points, time_grid

__all__ = [
    "build_setup",
]


# ----------------------------------------------------------------------------------------------
# Building a setup

_TABLE_CACHE: dict = {}
# Striped locks: two threads that need the same operating point compute it once (the other waits for the cache)
# instead of twice under the GIL; a fixed pool, so the lock set does not grow with the number of operating points.
_KEY_LOCKS = tuple(threading.Lock() for _ in range(32))


def key_lock(key) -> threading.Lock:
    """The lock of a cache key (also used by ``simulate``'s quasi-static cache); never held while taking another."""
    return _KEY_LOCKS[hash(key) % len(_KEY_LOCKS)]


def _force_poly(table: np.ndarray) -> np.ndarray:
    """Per-cell interpolation coefficients of the force table, flattened for the kernel.

    For cell (i, j) of a (n1, n2, 2) table F (rows: A1, columns: A2), the 16 numbers at (i n2 + j) 16 are
    the Catmull-Rom cubic in q = fractional A2 index (coefficients of 1, q, q^2, q^3) through F[i, j-1..j+2]
    for F1, then for F2, then the same for the row difference F[i+1] - F[i]. The kernel evaluates them by Horner
    and interpolates linearly in A1. Catmull-Rom (C1) along A2, the direction each ball sweeps as the ring and the
    balls move, keeps the interpolated force free of kinks at cell edges. Cells j = 0 and j >= n2 - 2 and row
    n1 - 1 are zero (the kernel clamps to 1 <= j <= n2 - 3, i <= n1 - 2).

    Returns
    -------
    (n1 n2 16,) float64
    """
    n1, n2, _ = table.shape
    out = np.zeros((n1, n2, 4, 4))
    if n1 >= 2 and n2 >= 4:
        rows = np.concatenate([table[:-1], table[1:] - table[:-1]], axis=-1)  # (n1-1, n2, 4): F1, F2, dF1, dF2
        pm, p0, p1, p2 = rows[:, :-3], rows[:, 1:-2], rows[:, 2:-1], rows[:, 3:]
        coef = np.stack([p0, 0.5 * (p1 - pm), pm - 2.5 * p0 + 2.0 * p1 - 0.5 * p2,
                         0.5 * (-pm + 3.0 * p0 - 3.0 * p1 + p2)], axis=-1)  # (n1-1, n2-3, 4 series, 4 coeffs)
        out[:-1, 1:-2] = coef
    return out.ravel()


def force_model_speed(speed_rpm: float, lattice: float) -> float:
    """The speed [rpm] at which the ball-force model is tabulated: ``speed_rpm`` itself (``lattice`` 0), or the
    nearest point of the geometric lattice exp(k lattice) rpm, k integer (relative spacing ``lattice``)."""
    if lattice <= 0:
        return float(speed_rpm)
    return float(math.exp(round(math.log(speed_rpm) / lattice) * lattice))


def force_speed_lattice(qs: QuasiStaticSolution, tolerance: float) -> float:
    """The relative lattice spacing for ``force_model_speed`` that keeps the ball forces within ``tolerance``
    (relative) of those at the true speed: 0 (none) for tolerance 0.

    The speed enters the ball force through the centrifugal force and the gyroscopic moment, both ~ omega^2
    (Eqs. (8), (9)), so a relative speed error e changes the forces by about s e with s = 2 max F_c / max Q_o; the
    worst offset is half the spacing, so the spacing is 2 tolerance / s, rounded down to a power of 2 (so that
    samples at nearby speeds find the same lattice) and capped at 1/16.
    """
    if tolerance <= 0:
        return 0.0
    s = 2.0 * float(np.max(qs.balls.F_c)) / max(float(np.max(qs.balls.Q_o)), 1e-12)
    return min(2.0 ** math.floor(math.log2(2.0 * tolerance / max(s, 1e-12))), 1.0 / 16)


def _force_table(bearing: Bearing, qs: QuasiStaticSolution, n: int = 97, half_width: float = 20e-6,
                 lattice: float = 0.0):
    """(F1, F2): the quasi-static ball force on the inner ring over an (A1, A2) box [N] (reference §3.5(a)).

    The table holds the force itself, not a correction to the static Hertz law: the static law has a kink at
    |A| = BD inside the operating range at high speed (the ball centre is off the line of centres), which made a
    tabulated correction rough. Below the box the ball is unloaded (F = 0 at the lower A2 edge); points outside
    are clamped to the edge.

    The box is centred on the quasi-static operating point: A1 in A10 + delta_a +- half_width, A2 in
    A20 +- (delta_r + half_width) (reference §3.5(a) used 0.5 um spacing over a similar box).

    ``lattice`` > 0: the table and the fit are made at ``force_model_speed(qs.speed_rpm, lattice)`` (from the
    quasi-static solution there), so that samples whose speeds differ by a jitter share them; the ball forces then
    carry the centrifugal and gyroscopic terms of a speed within lattice / 2 of the true one (relative).

    Returns (table (n, n, 2) [N], its ``_force_poly``, A1 start [m], A1 step [m], A2 start [m], A2 step [m],
    ``_force_fit`` or None), cached per bearing and operating point.
    """
    if lattice > 0:
        speed = force_model_speed(qs.speed_rpm, lattice)
        key = (bearing, speed, qs.race_control, qs.gyro_sign, qs.axial_load, qs.radial_load, n, half_width, lattice)
    else:
        key = (bearing, round(qs.speed_rpm, 6), qs.race_control, qs.gyro_sign, round(qs.axial_displacement, 12),
               round(qs.radial_displacement, 12), n, half_width)
    if key in _TABLE_CACHE:
        return _TABLE_CACHE[key]
    with key_lock(key):
        if key in _TABLE_CACHE:  # another thread computed it while this one waited
            return _TABLE_CACHE[key]
        if lattice > 0:
            from .quasi_static import solve_quasi_static

            qs = solve_quasi_static(bearing, speed, qs.axial_load, qs.radial_load, race_control=qs.race_control,
                                    gyro_sign=qs.gyro_sign)
        a10, a20 = qs.groove_separation
        a1 = np.linspace(a10 + qs.axial_displacement - half_width, a10 + qs.axial_displacement + half_width, n)
        w2 = abs(qs.radial_displacement) + half_width
        a2 = np.linspace(a20 - w2, a20 + w2, n)
        F1, F2, _ = ball_force_table(bearing, qs.speed_rpm, a1, a2, race_control=qs.race_control,
                                     gyro_sign=qs.gyro_sign)
        table = np.stack([F1, F2], axis=-1)
        result = (table, _force_poly(table), a1[0], a1[1] - a1[0], a2[0], a2[1] - a2[0], _force_fit(bearing, qs))
        if len(_TABLE_CACHE) > 256:
            _TABLE_CACHE.clear()
        _TABLE_CACHE[key] = result
        return result


FIT_TOL = 1e-6  # largest fit error accepted, relative to the largest ball force in the box
FIT_MARGINS = (2e-6, 1e-6, 0.5e-6)  # [m] box half-widths beyond the operating point tried, widest first


def _force_fit(bearing: Bearing, qs: QuasiStaticSolution):
    """A polynomial fit of the quasi-static ball force over a small box around the operating point.

    Inside the box it replaces the table for speed and accuracy: the kernel evaluates it for all balls at once
    (SIMD), and it is about 100 times closer to the ball-equilibrium solution than the table's interpolant
    (1e-7 against 1e-5 of the largest force on the Table 1 bearing).

    What is fitted are the smooth parts of F = Q_i (sin a_i, cos a_i), Q_i = K_i delta_i^1.5 (Hertz, reference
    §3.5(a) with outer-raceway control, lambda_i = 0): u = K_i^(2/3) delta_i, sin(a_i) and cos(a_i), each a
    tensor polynomial of degree FIT_N1 - 1 in A1 and FIT_N2 - 1 in A2 (least squares on 2 FIT_N1 x 2 FIT_N2
    Chebyshev points of ``ball_equilibrium``); F = u sqrt(max(u, 0)) (sin, cos). The box is A1 = A10 + delta_a
    +- w, A2 = A20 +- (|delta_r| + w), with w the widest of FIT_MARGINS whose fit passes the check: at 256 random
    points and the corners the error in F1 and F2 must be below FIT_TOL times the largest force. Where no margin
    passes (contact loss inside the box, e.g. a radial load far above the axial one, or equal raceway control,
    whose gyroscopic term is not of this form) there is no fit and the table serves alone.

    Returns
    -------
    None, or (coef (FIT_N1 * 3 * FIT_N2,) in powers of the scaled t1, t2 in [-1, 1], laid out
    [i (A1 power)][u, sin, cos][j (A2 power)], c1 [m], 1/h1 [1/m], c2 [m], 1/h2 [1/m], max relative error)
    """
    from numpy.polynomial import chebyshev as cheb

    from .quasi_static import ball_equilibrium

    k23 = bearing_hertz_constants(bearing).k_inner ** (2.0 / 3.0)
    a10, a20 = qs.groove_separation
    kw = dict(race_control=qs.race_control, gyro_sign=qs.gyro_sign)
    c1, c2 = a10 + qs.axial_displacement, a20
    centre = ball_equilibrium(bearing, np.array([c1]), np.array([c2]), qs.speed_rpm, **kw)
    if centre.status[0] != 0:
        return None
    # the change of basis Chebyshev -> powers, one matrix per axis: column n holds T_n in powers
    to_pow = [np.array([np.pad(cheb.cheb2poly(np.eye(n)[i]), (0, n - i - 1)) for i in range(n)]).T
              for n in (FIT_N1, FIT_N2)]
    rng = np.random.default_rng(12345)
    t_chk = np.concatenate([rng.uniform(-1, 1, (256, 2)), [[-1, -1], [-1, 1], [1, -1], [1, 1]]])
    x1 = np.cos(np.pi * (np.arange(2 * FIT_N1) + 0.5) / (2 * FIT_N1))  # Chebyshev points, twice the degree
    x2 = np.cos(np.pi * (np.arange(2 * FIT_N2) + 0.5) / (2 * FIT_N2))
    X1, X2 = np.meshgrid(x1, x2, indexing="ij")
    V = cheb.chebvander2d(X1.ravel(), X2.ravel(), [FIT_N1 - 1, FIT_N2 - 1])
    for w in FIT_MARGINS:
        h1, h2 = w, abs(qs.radial_displacement) + w
        # Contact lost at the box's low-A2 corners: F is not smooth inside, no polynomial will pass; cheap to see.
        corners = ball_equilibrium(bearing, c1 + h1 * np.array([-1.0, 1.0]), np.full(2, c2 - h2), qs.speed_rpm,
                                   X0=(np.full(2, centre.X1[0]), np.full(2, centre.X2[0])), **kw)
        if np.any(corners.status != 0) or np.any(corners.delta_i <= 0):
            continue
        guess = (np.full(X1.shape, centre.X1[0]), np.full(X1.shape, centre.X2[0]))
        s = ball_equilibrium(bearing, c1 + h1 * X1, c2 + h2 * X2, qs.speed_rpm, X0=guess, **kw)
        if np.any(s.status != 0):
            continue
        ys = np.stack([k23 * s.delta_i.ravel(), np.sin(s.alpha_i).ravel(), np.cos(s.alpha_i).ravel()], axis=1)
        co = np.linalg.lstsq(V, ys, rcond=None)[0].reshape(FIT_N1, FIT_N2, 3)
        guess = (np.full(len(t_chk), centre.X1[0]), np.full(len(t_chk), centre.X2[0]))
        chk = ball_equilibrium(bearing, c1 + h1 * t_chk[:, 0], c2 + h2 * t_chk[:, 1], qs.speed_rpm, X0=guess, **kw)
        if np.any(chk.status != 0):
            continue
        u, sa, ca = (cheb.chebval2d(t_chk[:, 0], t_chk[:, 1], co[..., m]) for m in range(3))
        q = u * np.sqrt(np.maximum(u, 0.0))
        err = max(np.abs(q * sa - chk.F1).max(), np.abs(q * ca - chk.F2).max())
        scale = max(np.abs(chk.F1).max(), np.abs(chk.F2).max())
        if not err <= FIT_TOL * scale:
            continue
        power = np.einsum("ai,ijm,bj->amb", to_pow[0], co, to_pow[1])  # (FIT_N1, 3, FIT_N2)
        return (np.ascontiguousarray(power).ravel(), c1, 1.0 / h1, c2, 1.0 / h2, err / scale)
    return None


def _cage_knots(omega_c: float, t_end: float, psi0: float, slip_std: float, n_balls: int, rng):
    """Piecewise-linear cage angle: each ball pass (2 pi/z of cage rotation) lasts T(1 + slip_std e_j).

    Independent per-pass jitter of the inter-impact period (Buzzoni et al. 2020 'varianceFactor'; Ho & Randall,
    MSSP 14 (2000) 763); the mean cage speed is kept.
    """
    if slip_std <= 0 or omega_c == 0:
        return np.array([0.0, t_end + 1.0]), np.array([psi0, psi0 + omega_c * (t_end + 1.0)])
    T = 2 * math.pi / n_balls / omega_c
    n = int(math.ceil((t_end + 1e-3) / T)) + 2
    durations = T * np.clip(1 + slip_std * rng.standard_normal(n), 0.2, None)
    t = np.concatenate([[0.0], np.cumsum(durations)])
    return t, psi0 + 2 * math.pi / n_balls * np.arange(n + 1)


def _windows_linear(t_a, t_b, th_a, th_b, thd, period):
    """Intervals within [t_a, t_b] where mod(theta, period) < thd, theta linear from th_a to th_b.

    Vectorised over segments: t_a, t_b, th_a, th_b are arrays of equal shape (n_seg,) (scalars work too).

    Returns
    -------
    (n_w, 2) float64  window start and end times [s]
    """
    t_a, t_b, th_a, th_b = (np.atleast_1d(np.asarray(v, dtype=float)) for v in (t_a, t_b, th_a, th_b))
    moving = th_b != th_a
    t_a, t_b, th_a, th_b = t_a[moving], t_b[moving], th_a[moving], th_b[moving]
    lo, hi = np.minimum(th_a, th_b), np.maximum(th_a, th_b)
    rate = (th_b - th_a) / (t_b - t_a)
    n0 = np.ceil((lo - thd) / period).astype(np.int64)
    count = np.maximum(np.floor(hi / period).astype(np.int64) - n0 + 1, 0)
    seg = np.repeat(np.arange(len(t_a)), count)
    nper = n0[seg] + (np.arange(len(seg)) - np.repeat(np.cumsum(count) - count, count))
    e0 = nper * period
    ta = t_a[seg] + (e0 - th_a[seg]) / rate[seg]
    tb = t_a[seg] + (e0 + thd - th_a[seg]) / rate[seg]
    a = np.maximum(np.minimum(ta, tb), t_a[seg])
    b = np.minimum(np.maximum(ta, tb), t_b[seg])
    ok = b > a
    return np.stack([a[ok], b[ok]], axis=-1)


@dataclass(frozen=True)
class DefectKinematics:
    """Where the balls are and what the defect does to them (``defect_kinematics``).

    Attributes
    ----------
    cage_t, cage_psi : (n_knots,) piecewise-linear cage angle psi_c(t) [s], [rad]
    defect_tables : (2, n_table) float64  drop h_eff(s) [m] (as ``SimulationSetup``)
    ball_gate : (n_gate,) float64  share of a ball defect's drop per spin half-turn; empty: every contact
    windows : (n_w, 2) float64  defect windows [s], the intervals a ball spends over the defect
    halves : (n_h, 2) float64  the windows split on the defect's centre line, each half one window [s]
    transit : float  time a ball takes over the defect [s]; inf without a defect
    fields : dict  the ``RingParams`` fields of the defect (``defect_kind``, ``defect_arc``, phases, spin, coupling)
    """

    cage_t: np.ndarray
    cage_psi: np.ndarray
    defect_tables: np.ndarray
    ball_gate: np.ndarray
    windows: np.ndarray
    halves: np.ndarray
    transit: float
    fields: dict


@dataclass(frozen=True)
class ForceModel:
    """The ball forces on the ring as the kernel evaluates them (``force_model``).

    Attributes
    ----------
    force_table : (n1, n2, 2) float64  high-speed ball force (F1, F2) [N] on the (A1, A2) grid ((2, 2, 2) zeros for the
        other models)
    force_poly : (n1 n2 16 [+ FIT_N1 3 FIT_N2],) float64  the table's per-cell coefficients, then the fit's if used
    alpha_table : (n_alpha,) float64  alpha_i(psi) over a revolution [rad] (``qin2020_as_printed``; else zeros(2))
    fields : dict  the ``RingParams`` fields of the force model (stiffness, F_c, table grid, fit box)
    """

    force_table: np.ndarray
    force_poly: np.ndarray
    alpha_table: np.ndarray
    fields: dict


@dataclass(frozen=True)
class StepGrid:
    """The kernel's step boundaries and their flags (``step_grid``).

    Attributes
    ----------
    grid : (n + 1,) float64  step boundaries [s], from 0
    record, edge, dense : (n + 1,) bool  recorded points, defect-window edges, recorded points inside a long step
    """

    grid: np.ndarray
    record: np.ndarray
    edge: np.ndarray
    dense: np.ndarray


def _run_length(model: str, duration: float, dt_coarse: float, settle_time: float | None) -> tuple[float, float]:
    """(settle time, end of the run) [s], both whole recording intervals; the default settle time is 2 ms, 5 ms for
    ``qin2020_as_printed``."""
    settle = (0.005 if model == "qin2020_as_printed" else 0.002) if settle_time is None else settle_time
    settle = max(1, round(settle / dt_coarse)) * dt_coarse
    return settle, settle + round(duration / dt_coarse) * dt_coarse


def _mean_contact_angle(bearing: Bearing, qs: QuasiStaticSolution, model: str) -> float:
    """The contact angle the defect geometry uses [rad]: the mean outer one of ``qs``, the nominal one (original)."""
    return float(np.mean(qs.balls.alpha_o)) if model != "original" else bearing.contact_angle


def defect_kinematics(bearing: Bearing, qs: QuasiStaticSolution, defect: DefectSpec, *, model: str, t_end: float,
                      slip_std: float, cage_angle0: float, n_table: int, ball_track_fraction: float,
                      ball_track_memory: float, rng: np.random.Generator) -> DefectKinematics:
    """The cage angle, the defect's drop tables, its windows and its phase parameters (first step of ``build_setup``).

    Parameters
    ----------
    bearing, qs, defect, model : as ``build_setup``
    t_end : float  end of the run, settling included [s]
    slip_std, cage_angle0, n_table, ball_track_fraction, ball_track_memory : as ``build_setup``
    rng : Generator  the stage's generator: four children of it (``rng.spawn(4)``) draw the cage slip, the drop
        profile of the outer (race defect: the race's) contact, that of the inner contact (ball defect) and the ball
        gate, each from its own stream, so that none of them depends on whether or how much another draws

    Returns
    -------
    DefectKinematics

    Notes
    -----
    Ball k is at psi_k = psi_c(t) + 2 pi k / z; a race defect sees the phase theta = psi_k + offset + rate t relative
    to its entry (Eq. (16) in Qin et al. 2020), a ball defect the spin angle theta = spin0 + spin t, which meets a race
    once per half-turn. The windows are where theta lies over the defect, solved exactly on each linear piece of the
    cage angle.
    """
    z = bearing.n_balls
    omega = qs.speed_rpm * 2 * math.pi / 60
    cage_ratio = qs.cage_speed_ratio if model != "original" else _static_cage_ratio(bearing)
    omega_c = omega * cage_ratio
    D, dm = bearing.ball_diameter, bearing.pitch_diameter
    alpha_mean = _mean_contact_angle(bearing, qs, model)
    if model == "original":  # kinematic ball spin, 2 pi BSF = omega dm/(2D) (1 - (D cos a0/dm)^2)
        spin = omega * dm / (2 * D) * (1 - (D * math.cos(bearing.contact_angle) / dm) ** 2)
    else:
        spin = abs(float(np.mean(qs.balls.spin_ratio))) * omega

    kind = "none" if defect.is_healthy else defect.location
    fields = {"defect_kind": kind}
    tables = np.zeros((2, n_table))
    slip_rng, outer_rng, inner_rng, gate_rng = rng.spawn(4)
    cage_t, cage_psi = _cage_knots(omega_c, t_end, cage_angle0, slip_std, z, slip_rng)
    windows = np.zeros((0, 2))
    halves = windows
    transit = math.inf
    if kind in ("outer_race", "inner_race"):
        race = "outer" if kind == "outer_race" else "inner"
        groove = bearing.outer_groove_radius if race == "outer" else bearing.inner_groove_radius
        r_track = (dm + D * math.cos(alpha_mean)) / 2 if race == "outer" else (dm - D * math.cos(alpha_mean)) / 2
        thd = defect.length / r_track  # defect angle; reference (16): track radius, not R_m
        rx, ry = contact_radii(D, dm, alpha_mean, groove, race)
        tables[0] = excitation_table(defect, rx, ry, outer_rng, n_table)
        phase_offset = -defect.angle + thd / 2
        phase_rate = -omega if kind == "inner_race" else 0.0
        fields.update(defect_arc=thd, defect_phase_offset=phase_offset, defect_phase_rate=phase_rate)
        rate = omega_c + phase_rate
        transit = thd / abs(rate) if rate != 0 else math.inf
        # Every ball k over every linear piece i of the cage angle: theta = psi_c + 2 pi k / z + offset + rate t.
        n_seg = min(int(np.searchsorted(cage_t, t_end)), len(cage_t) - 1)  # pieces starting before t_end
        ta = cage_t[:n_seg]
        tb = np.minimum(cage_t[1:n_seg + 1], t_end)
        slope = (cage_psi[1:n_seg + 1] - cage_psi[:n_seg]) / (cage_t[1:n_seg + 1] - ta)
        off = (2 * math.pi * np.arange(z) / z + phase_offset)[:, None]
        tha = cage_psi[:n_seg] + off + phase_rate * ta
        thb = cage_psi[:n_seg] + slope * (tb - ta) + off + phase_rate * tb
        seg_a, seg_b = np.broadcast_to(ta, tha.shape).ravel(), np.broadcast_to(tb, tha.shape).ravel()
        windows = _windows_linear(seg_a, seg_b, tha.ravel(), thb.ravel(), thd, 2 * math.pi)
        halves = [_windows_linear(seg_a, seg_b, tha.ravel() - c, thb.ravel() - c, thd / 2, 2 * math.pi)
                  for c in (0.0, thd / 2)]
        halves = np.concatenate(halves) if len(windows) else windows
    elif kind == "ball":
        thd = defect.length / (D / 2)
        ro = contact_radii(D, dm, alpha_mean, bearing.outer_groove_radius, "outer")
        ri = contact_radii(D, dm, alpha_mean, bearing.inner_groove_radius, "inner")
        tables[0] = excitation_table(defect, *ro, outer_rng, n_table)
        tables[1] = excitation_table(defect, *ri, inner_rng, n_table)
        spin0 = defect.angle + thd / 2
        fields.update(defect_arc=thd, defect_ball=0, spin_rate=spin, spin_angle0=spin0)
        transit = thd / spin if spin > 0 else math.inf
        windows = _windows_linear(0.0, t_end, spin0, spin0 + spin * t_end, thd, math.pi)
        halves = [_windows_linear(0.0, t_end, spin0 - c, spin0 + spin * t_end - c, thd / 2, math.pi)
                  for c in (0.0, thd / 2)]
        halves = np.concatenate(halves) if len(windows) else windows
    fields["coupling"] = bool(defect.coupling)
    gate = np.zeros(0)
    if kind == "ball" and ball_track_fraction < 1.0:
        n_gate = int(math.floor((fields["spin_angle0"] + spin * t_end) / math.pi)) + 2
        gate = _ball_gate(n_gate, ball_track_fraction, ball_track_memory, gate_rng)
    return DefectKinematics(cage_t=cage_t, cage_psi=cage_psi, defect_tables=tables, ball_gate=gate, windows=windows,
                            halves=halves, transit=transit, fields=fields)


def force_model(bearing: Bearing, qs: QuasiStaticSolution, *, model: str, use_fit: bool = True,
                force_tolerance: float = 0.0) -> ForceModel:
    """The ball-force tables of a model (second step of ``build_setup``).

    Parameters
    ----------
    bearing, qs, model, use_fit, force_tolerance : as ``build_setup``

    Returns
    -------
    ForceModel
        ``high_speed``: the quasi-static ball force over an (A1, A2) box (``_force_table``) and, where ``use_fit``
        and one passes its check, the polynomial fit (``_force_fit``), its coefficients after the table's in
        ``force_poly``. ``qin2020_as_printed``: alpha_i(psi) of the quasi-static solution over one revolution and the
        mean centrifugal force (Qin 2020 Eqs. (17), (19)). The contact stiffness: K_i for ``qin2020_as_printed``, the
        series K of inner and outer contact otherwise (Harris & Kotzalas 2007).
    """
    hz = bearing_hertz_constants(bearing)
    fields = {"contact_stiffness": hz.k_inner if model == "qin2020_as_printed" else hz.k_total}
    fit = None
    if model == "high_speed":
        lattice = force_speed_lattice(qs, force_tolerance)
        ftab, fpoly, t1min, t1d, t2min, t2d, fit = _force_table(bearing, qs, lattice=lattice)
    else:
        ftab, t1min, t1d, t2min, t2d = np.zeros((2, 2, 2)), 0.0, 1.0, 0.0, 1.0
        fpoly = _force_poly(ftab)
    if fit is not None and use_fit:  # the fit's coefficients follow the table's in the kernel's one array
        fields.update(fit_used=True, fit_offset=len(fpoly), fit_a1_centre=fit[1], fit_a1_inv_half_width=fit[2],
                      fit_a2_centre=fit[3], fit_a2_inv_half_width=fit[4])
        fpoly = np.concatenate([fpoly, fit[0]])
    fields.update(table_a1_start=t1min, table_a1_step=t1d, table_a2_start=t2min, table_a2_step=t2d,
                  table_shape=(ftab.shape[0], ftab.shape[1]))
    if model == "qin2020_as_printed":
        # alpha_i(psi) over one revolution from the QS solution (load at psi = 0), periodic.
        psi = np.mod(qs.azimuth, 2 * math.pi)
        order = np.argsort(psi)
        grid_a = np.linspace(0, 2 * math.pi, 361)
        atab = np.interp(grid_a, psi[order], qs.balls.alpha_i[order], period=2 * math.pi)
        fields["centrifugal_force"] = float(np.mean(qs.balls.F_c))
    else:
        atab = np.zeros(2)
    return ForceModel(force_table=np.ascontiguousarray(ftab), force_poly=fpoly, alpha_table=atab, fields=fields)


def initial_state(bearing: Bearing, qs: QuasiStaticSolution, model: str) -> tuple[float, ...]:
    """The ring's state at t = 0 (third step of ``build_setup``): (x, y, z [m], vx, vy, vz [m/s]).

    The equilibrium of each model under the loads (radial along +y, axial along +z), at rest: the quasi-static
    solution (``high_speed``), the rigid-ring static solution (``original``); ``qin2020_as_printed`` starts at
    x0 = y0 = 1e-7 m as in Qin et al. 2020, Section 2.4, and settles from there.
    """
    if model == "high_speed":
        return (0.0, float(qs.radial_displacement), float(qs.axial_displacement), 0.0, 0.0, 0.0)
    if model == "original":
        da, dr = static_rigid_ring(bearing, qs.axial_load, qs.radial_load)
        return (0.0, float(dr), float(da), 0.0, 0.0, 0.0)
    return (1e-7, 1e-7, 0.0, 0.0, 0.0, 0.0)  # Qin 2020, Section 2.4: x0 = y0 = 1e-7 m


def steps_per_transit_for(cap: str, steps_per_transit: int = AUTO_STEPS_PER_TRANSIT) -> int:
    """Fine RK4 steps per defect transit: ``steps_per_transit`` when given (> 0), else CAPPED_STEPS_PER_TRANSIT for a
    capped drop (``cap`` "rolling" or "full") and DEFAULT_STEPS_PER_TRANSIT for the paper's uncapped one ("none")."""
    if steps_per_transit:
        return int(steps_per_transit)
    return DEFAULT_STEPS_PER_TRANSIT if cap == "none" else CAPPED_STEPS_PER_TRANSIT


def step_grid(params: RingParams, kinematics: DefectKinematics, forces: ForceModel, *, t_end: float,
              dt_coarse: float, dt_fine: float | None = None, steps_per_transit: int = DEFAULT_STEPS_PER_TRANSIT,
              uniform_dt: float | None = None, substeps: int = 1, step_rule: str = "fixed",
              long_step: int | None = None, ring_down: float | None = None,
              ring_steps: tuple | None = None) -> StepGrid:
    """The step boundaries and their record, edge and dense flags (last step of ``build_setup``).

    Parameters
    ----------
    params : RingParams  of the run (the long-step rule linearises the ring about ``params.y0``)
    kinematics, forces : the other steps' results (windows and cage knots; the force model for the long-step rule)
    t_end : float  end of the run [s];  the other parameters as ``build_setup``

    Returns
    -------
    StepGrid
        ``uniform_dt``: the paper's fixed-step RK4, the edges falling inside steps. Otherwise the coarse grid at the
        recording interval with every defect window, split on its centre line, filled with steps of ``dt_fine``
        (default min(dt_coarse / substeps, transit / steps_per_transit)), and the cage-slip knots as boundaries
        (``time_grid``); ``step_rule="long"`` joins recording intervals into long steps (``long_step_rule``).
    """
    if uniform_dt is not None:
        ratio = dt_coarse / uniform_dt
        if abs(ratio - round(ratio)) > 1e-9:
            raise ValueError("uniform_dt must divide dt_coarse")
        coarse = coarse_points(t_end, dt_coarse)
        n_sub = int(round(ratio))
        fine = (np.arange(n_sub * (len(coarse) - 1) + 1) / n_sub + 0.5) * dt_coarse
        grid = np.concatenate([[0.0], fine])
        record = np.zeros(len(grid), bool)
        record[1::n_sub] = True
        edge = np.zeros(len(grid), bool)  # defect edges fall inside steps
        dense = np.zeros(len(grid), bool)
        return StepGrid(grid=grid, record=record, edge=edge, dense=dense)
    transit = kinematics.transit
    if dt_fine is None:
        dt_fine = min(dt_coarse / substeps, transit / steps_per_transit) if math.isfinite(transit) else dt_coarse
    cage_t = kinematics.cage_t
    knots = cage_t[1:-1] if len(cage_t) > 2 else ()
    # Each window is filled as two halves, so a step boundary sits on the defect's centre line: the geometric cap
    # min(s, L - s)^2 / (2 R) has a kink there, and a step across it costs RK4 its order (error ~ dt_fine^2: 0.1-1 %
    # at 10-20 steps per transit whenever the step count came out odd, e.g. under cage slip).
    m_long, t_ring = 1, 0.0
    if step_rule == "long":
        rule = long_step_rule(params, cage_t, kinematics.cage_psi, forces.force_poly, forces.alpha_table, dt_coarse,
                              impacts=len(kinematics.windows) > 0)
        m_long = rule[0] if long_step is None else int(long_step)
        t_ring = rule[1] if ring_down is None else float(ring_down)
        if ring_steps is None:
            ring_steps = ((2, rule[2]),) if rule[2] > 0 and len(kinematics.windows) else ()
    grid, record, edge, dense = time_grid(t_end, dt_coarse, kinematics.halves, dt_fine, substeps, knots, m_long,
                                           t_ring, ring_steps or ())
    return StepGrid(grid=grid, record=record, edge=edge, dense=dense)


def build_setup(bearing: Bearing, qs: QuasiStaticSolution, defect: DefectSpec, *, model: str = "high_speed",
                duration: float, dt_coarse: float, settle_time: float | None = None, dt_fine: float | None = None,
                steps_per_transit: int = AUTO_STEPS_PER_TRANSIT, slip_std: float = 0.0, cage_angle0: float = 0.0,
                rng: np.random.Generator | None = None, uniform_dt: float | None = None,
                substeps: int = 1, n_table: int = 257, use_fit: bool = True, ball_track_fraction: float = 1.0,
                ball_track_memory: float = 2.0, step_rule: str = "fixed", long_step: int | None = None,
                ring_down: float | None = None, force_tolerance: float = 0.0,
                ring_steps: tuple | None = None) -> SimulationSetup:
    """Assemble the arrays of one simulation: ``defect_kinematics``, ``force_model``, ``initial_state`` and
    ``step_grid`` in turn, composed into one ``RingParams`` and its arrays.

    Parameters
    ----------
    bearing : Bearing
    qs : QuasiStaticSolution  at the running speed and loads (gives cage speed, spin, equilibrium, tables)
    defect : DefectSpec  location, size [m], profile and cap; ``angle`` is the defect centre azimuth [rad]
        (measured like psi: 90 deg = +y, the load direction) or the initial angle on the ball
    model : one of MODELS
    duration : float  recorded signal length [s]
    dt_coarse : float  recording interval [s]: the simulated sensor averages the ring acceleration over
        each interval (a box-car, part of the measurement model, not of the integrator)
    substeps : int  RK4 steps per recording interval outside defect windows (default 1)
    step_rule : ``"fixed"`` (default): one RK4 step per recording interval outside defect windows; ``"long"``: steps
        of ``long_step`` recording intervals where the ring vibrates freely and smoothly, i.e. outside the windows
        and their ``ring_down`` (``long_step_rule`` gives both from the ring's linearised dynamics); the recorded
        states inside a long step come from its quintic Hermite interpolant (``_hermite_state``)
    long_step, ring_down : int, float [s]  override ``long_step_rule`` (``step_rule="long"`` only)
    ring_steps : ((k, quiet [s]), ...), optional  override the rule's steps inside the ring-down (``time_grid``);
        default: pairs of recording intervals after its pair time, with a defect only; () for none
    force_tolerance : float  ``high_speed``: tabulate the ball forces at the nearest speed of a lattice on which
        they stay within this share of those at the running speed (``force_speed_lattice``, ``_force_table``), so
        that samples with jittered speeds share tables; 0 (default): at the running speed itself
    settle_time : float  simulated before recording [s]; default 2 ms (5 ms for qin2020_as_printed)
    dt_fine : float  step inside defect windows [s]; default transit time / steps_per_transit
    steps_per_transit : int  fine steps per defect transit; 0 (default): by the defect's cap
        (``steps_per_transit_for``: 10 capped, 20 uncapped)
    slip_std : float  relative std of each ball-pass period (cage slip jitter), e.g. 0.01-0.02
    cage_angle0 : float  cage angle at t = 0 [rad]
    uniform_dt : float, optional  fixed-step RK4 everywhere (the paper's scheme); must divide dt_coarse
    rng : Generator  its children draw the slip, the spline peaks and the ball gate (``defect_kinematics``)
    use_fit : bool  ``high_speed``: evaluate the ball force from ``_force_fit`` inside its box (default) or
        from the table everywhere
    ball_track_fraction, ball_track_memory : float  ball defect only: the share of its race contacts at which the
        defect lies in the rolling track, in (0, 1], and the memory of its wander [contacts] (``_ball_gate``);
        1 (default): every contact, as in the paper, and no draw from ``rng``

    Returns
    -------
    SimulationSetup
    """
    if model not in MODELS:
        raise ValueError(f"model: must be one of {MODELS}, got {model!r}")
    if step_rule not in STEP_RULES:
        raise ValueError(f"step_rule: must be one of {STEP_RULES}, got {step_rule!r}")
    if not (duration > 0 and dt_coarse > 0):
        raise ValueError("duration and dt_coarse must be > 0")
    rng = np.random.default_rng(0) if rng is None else rng
    settle, t_end = _run_length(model, duration, dt_coarse, settle_time)
    kin = defect_kinematics(bearing, qs, defect, model=model, t_end=t_end, slip_std=slip_std, cage_angle0=cage_angle0,
                            n_table=n_table, ball_track_fraction=ball_track_fraction,
                            ball_track_memory=ball_track_memory, rng=rng)
    forces = force_model(bearing, qs, model=model, use_fit=use_fit, force_tolerance=force_tolerance)
    a10, a20 = qs.groove_separation
    params = RingParams(ring_mass=bearing.ring_mass, damping=bearing.damping, load_x=0.0, load_y=qs.radial_load,
                        load_z=qs.axial_load, groove_separation_axial=a10, groove_separation_radial=a20,
                        groove_centre_distance=bearing.BD, n_balls=bearing.n_balls, model=model,
                        radial_clearance=bearing.radial_clearance, y0=initial_state(bearing, qs, model),
                        n_table=n_table, **kin.fields, **forces.fields)
    steps = step_grid(params, kin, forces, t_end=t_end, dt_coarse=dt_coarse, dt_fine=dt_fine,
                      steps_per_transit=steps_per_transit_for(defect.cap, steps_per_transit), uniform_dt=uniform_dt,
                      substeps=substeps,
                      step_rule=step_rule, long_step=long_step, ring_down=ring_down, ring_steps=ring_steps)
    return SimulationSetup(params=params, grid=steps.grid, record=steps.record, edge=steps.edge, dense=steps.dense,
                           cage_t=kin.cage_t, cage_psi=kin.cage_psi, defect_tables=kin.defect_tables,
                           ball_gate=kin.ball_gate, force_table=forces.force_table, force_poly=forces.force_poly,
                           alpha_table=forces.alpha_table, dt_coarse=dt_coarse, settle_time=settle, model=model,
                           windows=np.array(kin.windows).reshape(-1, 2))


@numba.njit(cache=True)
def _rhs_at_start(p, ct, cp, fpoly, atab, states, out):
    """The kernel's right-hand side at t = 0, without a defect, for each row of ``states`` (n, 6), into ``out``."""
    zb = int(p[_I_Z])
    ck, sk = np.empty(zb), np.empty(zb)
    for k in range(zb):
        ck[k] = math.cos(k * (2.0 * math.pi / zb))
        sk[k] = math.sin(k * (2.0 * math.pi / zb))
    cb, sb, hb, a2s = np.empty(zb), np.empty(zb), np.empty(zb), np.empty(zb)
    cf, cf2 = np.empty(_FIT_NC), np.empty(_FIT_NC)
    q = p.copy()
    q[_I_DKIND], q[_I_COUPLE] = 0.0, 0.0  # no defect: the kinematics read no table
    _kinematics(0.0, q, ct, cp, 0, np.zeros((2, 2)), np.zeros(0), ck, sk, cb, sb, hb)
    for i in range(states.shape[0]):
        _forces(states[i], q, fpoly, atab, cb, sb, hb, cf, cf2, a2s, out[i])


def ring_eigenvalues(params: RingParams, cage_t, cage_psi, fpoly, atab) -> np.ndarray:
    """Eigenvalues [1/s] of the ring's equations of motion linearised about the initial (quasi-static) state.

    The Jacobian of the kernel's right-hand side (without the defect) by central differences of 1 nm and 1 um/s at
    t = 0: a (6, 6) matrix [[0, I], [-K/m, -C/m]]; its eigenvalues are -sigma +- i omega_d for the underdamped modes
    and real for the overdamped ones. Arguments as in ``SimulationSetup`` (params, cage_t, cage_psi, force_poly,
    alpha_table). Returns (6,) complex128.
    """
    p = params.to_vector()
    s0 = np.array(params.y0)
    step = np.array([1e-9, 1e-9, 1e-9, 1e-6, 1e-6, 1e-6])
    states = np.concatenate([s0 + np.diag(step), s0 - np.diag(step)])
    out = np.empty_like(states)
    _rhs_at_start(p, cage_t, cage_psi, fpoly, atab, states, out)
    J = ((out[:6] - out[6:]) / (2 * step[:, None])).T
    return np.linalg.eigvals(J)


def long_step_rule(params: RingParams, cage_t, cage_psi, fpoly, atab, dt_coarse: float,
                   impacts: bool = True) -> tuple[int, float, float]:
    """The long-step rule: (recording intervals per long step, ring-down time [s], pair time [s]).

    Between impacts the ring's motion is its smooth forced response to the rolling balls, and the free vibration an
    impact starts decays as exp(-sigma t). The rule takes steps of m = floor(theta / (max|lambda| dt)) recording
    intervals (at least 1), theta = LONG_STEP_LAMBDA_H with ``impacts`` (a defect) and HEALTHY_LAMBDA_H without,
    lambda the eigenvalues of the linearised ring (``ring_eigenvalues``), once RING_DOWN_TIME_CONSTANTS / sigma has
    passed since the last defect window, sigma the slowest decay rate of an oscillating mode (c / 2m for the ring's
    uniform damping). Inside the ring-down, steps of two recording intervals (if m >= 2) once
    RING_PAIR_TIME_CONSTANTS / sigma has passed: the pair time. Without an oscillating mode: no ring-down (both 0).
    """
    lam = ring_eigenvalues(params, cage_t, cage_psi, fpoly, atab)
    lam_max = float(np.max(np.abs(lam)))
    theta = LONG_STEP_LAMBDA_H if impacts else HEALTHY_LAMBDA_H
    m = max(1, int(math.floor(theta / (lam_max * dt_coarse)))) if lam_max > 0 else 1
    osc = lam[np.abs(lam.imag) > 1e-9 * max(lam_max, 1.0)]
    tau = 1.0 / float(np.min(-osc.real)) if len(osc) and np.min(-osc.real) > 0 else 0.0
    return m, RING_DOWN_TIME_CONSTANTS * tau, RING_PAIR_TIME_CONSTANTS * tau


def _ball_gate(n: int, fraction: float, memory: float, rng: np.random.Generator) -> np.ndarray:
    """On/off share of a ball defect's drop at each of its ``n`` successive race contacts: (n,) float64 of 0 and 1.

    A ball defect strikes the races only while it lies on the ball's rolling track, the great circle normal to
    the spin axis; the axis wanders from one revolution to the next, so the impacts come and go (Randall & Antoni,
    MSSP 25 (2011) 485, Sec. 2.1: ball faults "may not contact at every revolution"; reference §5 item 3). The
    defect's offset from the track, in units of its own spread, is a stationary Gaussian AR(1) sequence over the
    contacts, ``l_n = r l_(n-1) + sqrt(1 - r^2) e_n`` with ``r = exp(-1 / memory)``; the defect meets the race
    while ``|l_n| < c``, ``c = sqrt(2) erfinv(fraction)``, so on average ``fraction`` of the contacts (memory
    [contacts] > 0, fraction in (0, 1)). Draws n + 1 normals from ``rng``.
    """
    from scipy.special import erfinv

    r = math.exp(-1.0 / memory)
    e = rng.standard_normal(n + 1)
    lam = np.empty(n)
    lam[0] = e[0]
    q = math.sqrt(1.0 - r * r)
    for i in range(1, n):
        lam[i] = r * lam[i - 1] + q * e[i]
    return (np.abs(lam) < math.sqrt(2.0) * float(erfinv(fraction))).astype(np.float64)


def _static_cage_ratio(bearing: Bearing) -> float:
    """Kinematic cage ratio (1 - D cos(a0)/dm)/2 (Harris & Kotzalas 2007 Vol. 1 ch. 8)."""
    return 0.5 * (1 - bearing.ball_diameter * math.cos(bearing.contact_angle) / bearing.pitch_diameter)
