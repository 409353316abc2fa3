"""The compiled step grid (acbb_sim.physics.time_grid) against the NumPy formulation it replaced
(acbb_sim.physics.dynamics_reference.time_grid_reference), bit for bit, on the cases the merge and the long-step
marking must get right: ties between recorded and extra points, extras closer than the drop distance, windows
overlapping each other or the ends of the run, sub-steps, knots, long steps with ring-down levels."""

import numpy as np
import pytest

from acbb_sim.physics.dynamics_reference import time_grid_reference
from acbb_sim.physics.time_grid import coarse_points, time_grid


def _same(a, b):
    assert len(a) == len(b) == 4
    for x, y in zip(a, b, strict=True):
        assert x.dtype == y.dtype and x.shape == y.shape
        assert x.tobytes() == y.tobytes()


def _windows(rng, t_end, n, width):
    a = np.sort(rng.uniform(-0.1 * t_end, 1.05 * t_end, n))
    return np.stack([a, a + rng.uniform(0.2, 1.0, n) * width], axis=-1)


@pytest.mark.parametrize("seed", range(12))
def test_random_grids_match_the_numpy_formulation(seed):
    rng = np.random.default_rng(seed)
    dt = 1 / rng.choice([48e3, 204e3, 102.4e3])
    t_end = rng.uniform(200, 3000) * dt
    width = rng.uniform(2, 40) * dt
    windows = _windows(rng, t_end, int(rng.integers(0, 30)), width)
    dt_fine = width / rng.uniform(4, 20)
    knots = np.sort(rng.uniform(0, t_end, int(rng.integers(0, 5))))
    substeps = int(rng.choice([1, 1, 2, 3]))
    long_step = int(rng.choice([1, 2, 4, 8]))
    ring = rng.uniform(0, 40) * dt
    ring_steps = ((2, rng.uniform(0, 10) * dt),) if rng.random() < 0.7 else ()
    args = (t_end, dt, windows, dt_fine, substeps, knots, long_step, ring, ring_steps)
    _same(time_grid(*args), time_grid_reference(*args))


def test_ties_and_near_ties_with_recorded_points():
    """Extras exactly on a recorded point, and within the drop distance of one or of each other: the recorded
    point stays, the first extra stays, an edge stays an edge."""
    dt = 1e-4
    coarse = coarse_points(20 * dt, dt)
    # a window from one recorded point to another (both ends edges on recorded points), a window ending a hair
    # after a recorded point, a window starting a hair before one, two windows sharing an end
    windows = np.array([[coarse[2], coarse[4]], [coarse[6] - 0.7 * dt, coarse[7] + 1e-9 * dt],
                        [coarse[9] - 1e-9 * dt, coarse[10]], [coarse[12], coarse[13]], [coarse[13], coarse[14]]])
    knots = np.array([coarse[3], coarse[16] + 1e-10 * dt, coarse[16] + 2e-10 * dt])
    for long_step, rings in ((1, ()), (4, ((2, 0.0),)), (4, ((2, 3 * dt),))):
        args = (20 * dt, dt, windows, dt / 5, 1, knots, long_step, 2 * dt, rings)
        got = time_grid(*args)
        _same(got, time_grid_reference(*args))
        pts, flag, edge, dense = got
        assert np.all(np.diff(pts) >= 1e-3 * dt / 5)  # no two boundaries closer than the drop distance
        assert np.count_nonzero(flag) == len(coarse)  # every recorded point kept
        assert edge[np.searchsorted(pts, coarse[2])] and flag[np.searchsorted(pts, coarse[2])]


def test_no_window_long_steps_cover_the_run():
    dt = 1e-4
    pts, flag, edge, dense = time_grid(16 * dt, dt, np.zeros((0, 2)), dt, long_step=4)
    assert pts[0] == 0.0 and np.array_equal(pts[1:], coarse_points(16 * dt, dt))
    assert not edge.any()
    # 17 recorded points, grouped 4 at a time from the first: 4 steps, 3 dense points each
    assert np.count_nonzero(dense) == 12 and not dense[flag][::4].any()
    _same((pts, flag, edge, dense), time_grid_reference(16 * dt, dt, np.zeros((0, 2)), dt, long_step=4))
