"""Independent slow references for the compiled integrator of :mod:`acbb_sim.physics.dynamics`, for the tests.

Runge-Kutta methods as data (:class:`ButcherTableau`, :data:`RK4`, :func:`explicit_rk_step`: the kernel unrolls
RK4) and the same equations written with NumPy over balls (:class:`ReferenceRHS`, no shared code), integrated by
``scipy.integrate.solve_ivp`` (:func:`solve_ivp_reference`); the step grid as NumPy once wrote it
(:func:`time_grid_reference`), against the compiled merge of :mod:`acbb_sim.physics.time_grid`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .dynamics import _FIT_NC, FIT_N1, FIT_N2, STATUS_NON_FINITE, STATUS_OK, SimulationSetup, Trajectory
from .time_grid import coarse_points

__all__ = [
    "ReferenceRHS",
    "ButcherTableau",
    "RK4",
    "explicit_rk_step",
    "solve_ivp_reference",
    "time_grid_reference",
]


@dataclass(frozen=True)
class ButcherTableau:
    """An explicit Runge-Kutta method as data: stage i at t + c_i h from y + h sum_j a_ij k_j, then
    y + h sum_i b_i k_i (Hairer, Norsett & Wanner, Solving ODEs I, 2nd ed. 1993, Sec. II.1).

    Attributes
    ----------
    a : tuple of tuples  the strictly lower triangle, row i holding a_i0 .. a_i(i-1)
    b : tuple  weights;  c : tuple  nodes (fractions of the step)
    order : int  the declared order (tests/test_dynamics.py measures it)
    """

    a: tuple[tuple[float, ...], ...]
    b: tuple[float, ...]
    c: tuple[float, ...]
    order: int

    def __post_init__(self):
        s = len(self.b)
        if len(self.c) != s or len(self.a) != s or any(len(row) != i for i, row in enumerate(self.a)):
            raise ValueError("a tableau of s stages needs s weights, s nodes and rows a_i of length i")


RK4 = ButcherTableau(a=((), (0.5,), (0.0, 0.5), (0.0, 0.0, 1.0)), b=(1 / 6, 1 / 3, 1 / 3, 1 / 6),
                     c=(0.0, 0.5, 0.5, 1.0), order=4)
"""The classical fourth-order Runge-Kutta method (Hairer et al. 1993, Table II.1.1): the integrator of the kernel
(``_integrate_one`` unrolls it, with its stage times c = 1/2 shared by stages 2 and 3 and its end stage reused as the
next step's first)."""


def explicit_rk_step(rhs, t: float, y: np.ndarray, h: float, tableau: ButcherTableau = RK4,
                     eps: float = 0.0) -> np.ndarray:
    """One step of an explicit Runge-Kutta method, read off its tableau: the reference the kernel's unrolled RK4 is
    tested against.

    Parameters
    ----------
    rhs : callable  f(t, y) -> dy/dt, y (n,)
    t : float  [s];  y : (n,) state at t;  h : float  step [s]
    tableau : ButcherTableau
    eps : float  the stage times are t + min(max(c_i, eps), 1 - eps) h: with the kernel's 1e-7, the one-sided
        evaluation at step ends that sit on a defect edge (``_integrate_one``); 0: the tableau's nodes

    Returns
    -------
    (n,) the state at t + h
    """
    k = []
    for c_i, a_i in zip(tableau.c, tableau.a, strict=True):
        yi = y + h * sum((a * kj for a, kj in zip(a_i, k, strict=True) if a != 0.0), np.zeros_like(y))
        k.append(np.asarray(rhs(t + min(max(c_i, eps), 1.0 - eps) * h, yi)))
    return y + h * sum(b * ki for b, ki in zip(tableau.b, k, strict=True))


# ----------------------------------------------------------------------------------------------
# Independent slow reference (NumPy), for tests and for solve_ivp.

class ReferenceRHS:
    """The same equations as the compiled kernel, written with NumPy over balls (no shared code).

    Built once per setup (the table interpolators are prepared here), then called as ``rhs(t, state)``.

    Parameters
    ----------
    setup : SimulationSetup

    Notes
    -----
    ``rhs(t, state)``: t [s]; state (6,) x, y, z [m], vx, vy, vz [m/s]; returns the (6,) time derivative.
    """

    def __init__(self, setup: SimulationSetup):
        self.setup = setup
        p = self.p = setup.params
        self.z = p.n_balls
        self.offsets = 2 * np.pi * np.arange(self.z) / self.z
        self.s_axis = np.linspace(0.0, 1.0, setup.defect_tables.shape[1])
        if p.model == "high_speed":
            n1, n2 = p.table_shape
            self.g1 = p.table_a1_start + p.table_a1_step * np.arange(n1)
            self.g2 = p.table_a2_start + p.table_a2_step * np.arange(n2)
        self.alpha_axis = np.linspace(0, 2 * np.pi, len(setup.alpha_table))
        self.fit = None
        if p.model == "high_speed" and p.fit_used:
            fo = p.fit_offset
            self.fit = setup.force_poly[fo:fo + FIT_N1 * _FIT_NC].reshape(FIT_N1, 3, FIT_N2)

    def _fit(self, t1, t2):
        """The force fit at scaled (t1, t2) in [-1, 1]: (n, 2) [N] (``_force_fit``)."""
        u, sa, ca = np.einsum("ni,imj,nj->mn", t1[:, None] ** np.arange(FIT_N1), self.fit,
                              t2[:, None] ** np.arange(FIT_N2))
        q = u * np.sqrt(np.maximum(u, 0.0))
        return np.stack([q * sa, q * ca], axis=-1)

    def _table(self, pts):
        """The force table at pts (n, 2) [m], linear in A1 and Catmull-Rom cubic in A2 (as the kernel): (n, 2) [N]."""
        ft = self.setup.force_table
        u = np.clip((pts[:, 0] - self.g1[0]) / (self.g1[1] - self.g1[0]), 0.0, ft.shape[0] - 1.000001)
        v = np.clip((pts[:, 1] - self.g2[0]) / (self.g2[1] - self.g2[0]), 1.0, ft.shape[1] - 2.000001)
        i, j = u.astype(int), v.astype(int)
        wu, q = (u - i)[:, None], (v - j)[:, None]
        w = [0.5 * (-q**3 + 2 * q**2 - q), 0.5 * (3 * q**3 - 5 * q**2 + 2), 0.5 * (-3 * q**3 + 4 * q**2 + q),
             0.5 * (q**3 - q**2)]
        lo = sum(w[m] * ft[i, j - 1 + m] for m in range(4))
        hi = sum(w[m] * ft[i + 1, j - 1 + m] for m in range(4))
        return lo + wu * (hi - lo)

    def __call__(self, t: float, state: np.ndarray) -> np.ndarray:
        p, setup, z = self.p, self.setup, self.z
        psi = np.interp(t, setup.cage_t, setup.cage_psi) + self.offsets
        h = np.zeros(z)
        thd = p.defect_arc
        if p.defect_kind in ("outer_race", "inner_race"):  # phase of each ball relative to the defect entry, Eq. (16)
            th = np.mod(psi + p.defect_phase_offset + p.defect_phase_rate * t, 2 * np.pi)
            inside = th < thd
            h[inside] = np.interp(th[inside] / thd, self.s_axis, setup.defect_tables[0])
        elif p.defect_kind == "ball":  # meets the outer and the inner race once per spin revolution each
            th = p.spin_angle0 + p.spin_rate * t
            ph = np.mod(th, np.pi)
            if ph < thd:
                n_half = int(np.floor(th / np.pi))
                g = setup.ball_gate[min(max(n_half, 0), len(setup.ball_gate) - 1)] if len(setup.ball_gate) else 1.0
                h[p.defect_ball] = g * np.interp(ph / thd, self.s_axis, setup.defect_tables[n_half % 2])
        if p.coupling and h.max() > 0:
            i = int(np.argmax(h))
            hk = h[i] * np.cos(2 * np.pi * (i - np.arange(z)) / z)
            hk[i] = h[i]
            h = hk
        x, y, zz, vx, vy, vz = state
        cp, sp = np.cos(psi), np.sin(psi)
        m, c, K = p.ring_mass, p.damping, p.contact_stiffness
        if p.model == "qin2020_as_printed":  # Qin 2020 Eqs. (17), (19) as printed
            ang = np.mod(psi - np.pi / 2, 2 * np.pi)
            ca = np.cos(np.interp(ang, self.alpha_axis, setup.alpha_table))
            d = (x * cp + y * sp - h - p.radial_clearance) * ca
            f = np.where(d > 0, K * np.clip(d, 0, None) ** 1.5 * ca + p.centrifugal_force, 0.0)
            fx, fy = np.sum(f * cp), np.sum(f * sp)
            return np.array([vx, vy, 0.0, (p.load_x - c * vx - fx) / m, (p.load_y - c * vy - fy) / m, 0.0])
        A1 = np.full(z, p.groove_separation_axial + zz)
        A2 = p.groove_separation_radial + x * cp + y * sp
        A = np.hypot(A1, A2)
        rho = A - p.groove_centre_distance - h
        F = K * np.clip(rho, 0, None) ** 1.5 * (p.model == "original")  # static series Hertz, line of centres
        F1, F2 = F * A1 / A, F * A2 / A
        if p.model == "high_speed":  # high-speed ball-force table (not gated on rho > 0)
            sc = (A - h) / A
            b1, b2 = A1 * sc, A2 * sc
            inside = np.zeros(z, bool)
            if self.fit is not None:  # inside the fit's box the fit, elsewhere the table (as the kernel)
                t1 = (b1 - p.fit_a1_centre) * p.fit_a1_inv_half_width
                t2 = (b2 - p.fit_a2_centre) * p.fit_a2_inv_half_width
                inside = (np.abs(t1) <= 1.0) & (np.abs(t2) <= 1.0)
            dF = np.empty((z, 2))
            if np.any(inside):
                dF[inside] = self._fit(t1[inside], t2[inside])
            if not np.all(inside):
                out = ~inside
                dF[out] = self._table(np.stack([np.clip(b1[out], self.g1[0], self.g1[-1]),
                                                np.clip(b2[out], self.g2[0], self.g2[-1])], axis=-1))
            F1, F2 = F1 + dF[:, 0], F2 + dF[:, 1]
        fx, fy, fz = np.sum(F2 * cp), np.sum(F2 * sp), np.sum(F1)
        return np.array([vx, vy, vz, (p.load_x - c * vx - fx) / m, (p.load_y - c * vy - fy) / m,
                         (p.load_z - c * vz - fz) / m])


def solve_ivp_reference(setup: SimulationSetup, rtol: float = 1e-6, max_step: float | None = None,
                        method: str = "RK45") -> Trajectory:
    """The same simulation with ``scipy.integrate.solve_ivp`` (adaptive), sampled at the coarse boundaries."""
    from scipy.integrate import solve_ivp

    y0 = np.array(setup.params.y0)
    t_rec = setup.grid[setup.record]
    sol = solve_ivp(ReferenceRHS(setup), (0.0, t_rec[-1]), y0, method=method, t_eval=t_rec, rtol=rtol,
                    atol=1e-12, max_step=max_step if max_step is not None else np.inf)
    states = sol.y.T[int(round(setup.settle_time / setup.dt_coarse)) - 1:]
    status = STATUS_OK if sol.success else STATUS_NON_FINITE
    return Trajectory(state=states, dt=setup.dt_coarse, status=status)


def time_grid_reference(t_end, dt_coarse, windows, dt_fine, substeps=1, knots=(), long_step=1, ring_down=0.0,
                        ring_steps=()):
    """The NumPy formulation of :func:`acbb_sim.physics.time_grid.time_grid` (all points sorted by ``np.lexsort``,
    the long steps marked by fancy indexing), which the compiled one must match bit for bit: the same arguments
    and returns, documented there."""
    coarse = coarse_points(t_end, dt_coarse)
    windows = np.asarray(windows, dtype=float).reshape(-1, 2)
    a, b = windows[:, 0], windows[:, 1]
    # points per window, as linspace(a, b, m); the 1e-9 keeps a window of exactly k dt_fine at k steps, not k + 1
    m = np.maximum(2, np.ceil((b - a) / dt_fine - 1e-9).astype(np.int64) + 1)
    win = np.repeat(np.arange(len(a)), m)
    j = np.arange(len(win)) - np.repeat(np.cumsum(m) - m, m)
    frac = j / (m[win] - 1)
    extra_pts = a[win] + frac * (b - a)[win]
    extra_pts[j == m[win] - 1] = b[win][j == m[win] - 1]  # exact end points, as linspace
    extras = [extra_pts]
    edges = [(j == 0) | (j == m[win] - 1)]
    if substeps > 1:
        extras.append(((np.arange((len(coarse) - 1) * substeps) / substeps) + 0.5) * dt_coarse)
        edges.append(np.zeros(len(extras[-1]), bool))
    extras.append(np.asarray(knots, dtype=float))
    edges.append(np.zeros(len(extras[-1]), bool))
    pts = np.concatenate([[0.0], coarse] + extras)
    flag = np.concatenate([[False], np.ones(len(coarse), bool), np.zeros(len(pts) - len(coarse) - 1, bool)])
    edge = np.concatenate([np.zeros(len(coarse) + 1, bool)] + edges)
    keep = (pts >= 0) & (pts <= coarse[-1])
    pts, flag, edge = pts[keep], flag[keep], edge[keep]
    order = np.lexsort((~flag, pts))
    pts, flag, edge = pts[order], flag[order], edge[order]
    eps = 1e-3 * dt_fine
    drop = np.zeros(len(pts), bool)
    close = np.nonzero(np.diff(pts) < eps)[0]
    for i in close:  # keep coarse points; among extras keep the first; an edge stays an edge
        if flag[i + 1]:
            drop[i] = True
            edge[i + 1] |= edge[i]
        else:
            drop[i + 1] = True
            edge[i] |= edge[i + 1]
    pts, flag, edge = pts[~drop], flag[~drop], edge[~drop]
    dense = np.zeros(len(pts), bool)
    m = int(long_step)
    if m > 1:
        idx = np.nonzero(flag)[0]  # positions of the recorded (coarse) points
        w_end = np.sort(windows[:, 1])
        # the longest steps first, each level only where no longer step lies: (recording intervals, quiet time)
        levels = [(m, ring_down)] + [(min(int(k), m), float(q)) for k, q in ring_steps if 1 < min(int(k), m)]
        for k, q in levels:
            starts = idx[:len(idx) - 1 - (len(idx) - 1) % k:k]
            ends = idx[k::k]
            ok = (ends - starts == k) & ~edge[starts] & ~edge[ends] & ~dense[starts] & ~dense[ends]
            ok &= ~np.any(dense[starts[:, None] + np.arange(1, k)], axis=1)  # no longer step inside
            if len(w_end) and q > 0:
                last = np.searchsorted(w_end, pts[starts], side="right") - 1  # the last window ended before the start
                quiet = np.where(last >= 0, pts[starts] - w_end[np.maximum(last, 0)], np.inf)
                ok &= quiet >= q
            inner = (starts[ok][:, None] + np.arange(1, k)).ravel()
            dense[inner] = True
    return pts, flag, edge, dense
