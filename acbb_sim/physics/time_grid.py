"""The kernel's step boundaries (:func:`time_grid`): the recording grid, the defect windows' fine steps, the cage
knots, and the long steps between impacts, used by :func:`acbb_sim.physics.dynamics_setup.step_grid`.

The grid has one point per recording interval (~2 x 10^5 a simulated second at 204 kHz) and a few thousand more
inside the defect windows. Sorting them all (``np.lexsort``) and marking the long steps with fancy indexing took
~8 ms of a CWRU sample's ~60 ms; here the extra points alone are sorted and merged into the recording grid, which is
sorted by construction, and the long steps are marked in one compiled pass (without the GIL, as the kernel: the
generator's worker threads run them side by side). Only comparisons, copies and the same
subtractions are done, so the points and flags are those of the NumPy formulation bit for bit
(:func:`acbb_sim.physics.dynamics_reference.time_grid_reference`, ``tests/test_time_grid.py``).
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["coarse_points", "time_grid"]


def coarse_points(t_end, dt_coarse):
    """Recorded boundaries at (j + 1/2) dt, so the mean acceleration of interval j is centred on j dt.

    t_end, dt_coarse : float [s];  returns (round(t_end / dt_coarse) + 1,) float64 [s]
    """
    n_c = int(round(t_end / dt_coarse))
    return (np.arange(n_c + 1) + 0.5) * dt_coarse


def extra_points(n_c, dt_coarse, windows, dt_fine, substeps=1, knots=()):
    """The boundaries besides the recording grid, in the order the grid's ties are broken, and their edge flags.

    Returns ``(pts, edge)``: (n_x,) float64 [s] and bool. First t = 0, then every defect window filled as
    ``linspace(a, b, m)`` with m - 1 = ceil((b - a) / dt_fine) steps (at least one; its end points are edges), then
    ``substeps - 1`` sub-steps per recording interval, then the knots. A point before 0 or after the last recorded
    boundary (of the ``n_c`` of ``coarse_points``) is left out.
    """
    windows = np.asarray(windows, dtype=float).reshape(-1, 2)
    a, b = windows[:, 0], windows[:, 1]
    # points per window, as linspace(a, b, m); the 1e-9 keeps a window of exactly k dt_fine at k steps, not k + 1
    m = np.maximum(2, np.ceil((b - a) / dt_fine - 1e-9).astype(np.int64) + 1)
    win = np.repeat(np.arange(len(a)), m)
    j = np.arange(len(win)) - np.repeat(np.cumsum(m) - m, m)
    frac = j / (m[win] - 1)
    extra_pts = a[win] + frac * (b - a)[win]
    extra_pts[j == m[win] - 1] = b[win][j == m[win] - 1]  # exact end points, as linspace
    pts = [np.zeros(1), extra_pts]
    edges = [np.zeros(1, bool), (j == 0) | (j == m[win] - 1)]
    if substeps > 1:
        pts.append(((np.arange((n_c - 1) * substeps) / substeps) + 0.5) * dt_coarse)
        edges.append(np.zeros(len(pts[-1]), bool))
    pts.append(np.asarray(knots, dtype=float))
    edges.append(np.zeros(len(pts[-1]), bool))
    pts, edge = np.concatenate(pts), np.concatenate(edges)
    keep = (pts >= 0) & (pts <= (n_c - 1 + 0.5) * dt_coarse)  # coarse_points' last, the same arithmetic
    return pts[keep], edge[keep]


@numba.njit(cache=True, nogil=True)
def _merge(n_c, dt_coarse, extra, extra_edge, eps):  # pragma: no cover - compiled
    """The recording grid (``coarse_points``: (i + 1/2) dt_coarse, i < n_c, made here, not read) and the sorted
    extra points as one sorted grid, a recorded point before an extra one at the same time; then, for each pair of
    neighbours closer than ``eps`` (in order), the recorded point kept over an extra one and the first of two
    extras, an edge staying an edge. Returns (pts, flag, edge), views of one allocation each."""
    n_x = len(extra)
    n = n_c + n_x
    pts = np.empty(n)
    flag = np.zeros(n, np.bool_)
    edge = np.zeros(n, np.bool_)
    i = j = 0
    c = 0.5 * dt_coarse
    for k in range(n):
        if j >= n_x or (i < n_c and c <= extra[j]):
            pts[k] = c
            flag[k] = True
            i += 1
            c = (np.float64(i) + 0.5) * dt_coarse
        else:
            pts[k] = extra[j]
            edge[k] = extra_edge[j]
            j += 1
    drop = np.zeros(n, np.bool_)
    for k in range(n - 1):
        if pts[k + 1] - pts[k] < eps:
            if flag[k + 1]:
                drop[k] = True
                edge[k + 1] |= edge[k]
            else:
                drop[k + 1] = True
                edge[k] |= edge[k + 1]
    w = 0
    for k in range(n):  # compacted in place: w <= k
        if not drop[k]:
            pts[w], flag[w], edge[w] = pts[k], flag[k], edge[k]
            w += 1
    return pts[:w], flag[:w], edge[:w]


@numba.njit(cache=True, nogil=True)
def _mark_long_steps(pts, flag, edge, w_end, levels_k, levels_q):  # pragma: no cover - compiled
    """The dense flags of the long steps (see :func:`time_grid`), level by level: at level (k, q) the recorded
    points are grouped k at a time from the first; a group becomes one step when its k intervals hold no other
    boundary, neither end is an edge or inside a longer step, and it starts at least q after the last window end
    before it (``w_end`` sorted; q <= 0 or no windows: no such condition). Returns (n,) bool."""
    n = len(pts)
    dense = np.zeros(n, np.bool_)
    idx = np.nonzero(flag)[0]
    n_r = len(idx)
    for level in range(len(levels_k)):
        k, q = levels_k[level], levels_q[level]
        for g in range((n_r - 1) // k):
            s, e = idx[g * k], idx[(g + 1) * k]
            if e - s != k or edge[s] or edge[e] or dense[s] or dense[e]:
                continue
            inside = False
            for p in range(s + 1, e):
                if dense[p]:
                    inside = True
                    break
            if inside:
                continue
            if len(w_end) > 0 and q > 0:
                last = np.searchsorted(w_end, pts[s], side="right") - 1
                if last >= 0 and not pts[s] - w_end[last] >= q:
                    continue
            for p in range(s + 1, e):
                dense[p] = True
    return dense


def time_grid(t_end, dt_coarse, windows, dt_fine, substeps=1, knots=(), long_step=1, ring_down=0.0, ring_steps=()):
    """Step boundaries, their record flags, their edge flags (True on a defect-window entry or exit) and their
    dense flags (True on a recorded point inside a long step, which is not a step boundary).

    windows : (n_w, 2) [s]; each is filled with ceil(length / dt_fine) equal steps (at least one).
    knots : (n_k,) [s] extra boundaries, neither recorded nor edges: the kinks of the piecewise-linear cage angle
        (slip), where the ball speeds jump; a step across one would lose RK4's order there.
    long_step : int  recording intervals per RK4 step where the ring moves smoothly: the coarse intervals are
        grouped m at a time from the first recorded point, and a group that holds no other boundary (no window, no
        knot, no sub-step) and does not end on an edge becomes one step; its m - 1 inner recorded points are
        marked dense (filled by the kernel's interpolant). 1: every recording interval is a step.
    ring_down : float  [s] no long step starts less than this after the end of a window (the impact's ringing)
    ring_steps : ((k, quiet), ...)  shorter steps inside the ring-down, tried in turn where no longer step lies:
        steps of k <= long_step recording intervals (grouped k at a time, as above) that start at least quiet [s]
        after the end of a window

    Returns ``(pts, flag, edge, dense)``: (n + 1,) float64 [s] from 0, and three (n + 1,) bool.
    """
    n_c = int(round(t_end / dt_coarse)) + 1  # as coarse_points
    windows = np.asarray(windows, dtype=float).reshape(-1, 2)
    extra, extra_edge = extra_points(n_c, dt_coarse, windows, dt_fine, substeps, knots)
    order = np.argsort(extra, kind="stable")  # ties in the order extra_points gives them
    pts, flag, edge = _merge(n_c, float(dt_coarse), extra[order], extra_edge[order], 1e-3 * dt_fine)
    m = int(long_step)
    if m <= 1:
        return pts, flag, edge, np.zeros(len(pts), bool)
    # the longest steps first, each level only where no longer step lies: (recording intervals, quiet time)
    levels = [(m, ring_down)] + [(min(int(k), m), float(q)) for k, q in ring_steps if 1 < min(int(k), m)]
    dense = _mark_long_steps(pts, flag, edge, np.sort(windows[:, 1]), np.array([k for k, _ in levels], np.int64),
                             np.array([q for _, q in levels], float))
    return pts, flag, edge, dense
