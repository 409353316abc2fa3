"""The ring's trajectory as the integrator returns it, and its status codes (``acbb_sim.physics.dynamics``)."""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

STATUS_OK, STATUS_NON_FINITE, STATUS_DIVERGED = 0, 2, 3
STATUS_NAMES = {STATUS_OK: "ok", STATUS_NON_FINITE: "non_finite", STATUS_DIVERGED: "diverged"}


@dataclass(frozen=True)
class Trajectory:
    """Ring state at the coarse boundaries after the settle time.

    Attributes
    ----------
    state : (n + 1, 6) x, y, z [m], vx, vy, vz [m/s] at the interval boundaries t - dt/2
    dt : float  coarse interval [s];  status : int (0 ok);  fs : float  internal sample rate 1/dt [Hz]
    t : (n,) centres of the coarse intervals [s] (0 at the end of settling)
    accel : (n, 3) mean ring acceleration over each coarse interval [m/s^2] (x, y, z), the velocity difference / dt;
        computed on first use, and ``acceleration(axis)`` gives one column alone (the same values, a third the work)
    """

    state: np.ndarray
    dt: float
    status: int

    @property
    def fs(self) -> float:
        return 1.0 / self.dt

    @functools.cached_property
    def t(self) -> np.ndarray:
        return np.arange(len(self.state) - 1) * self.dt

    @functools.cached_property
    def accel(self) -> np.ndarray:
        accel = np.diff(self.state[:, 3:6], axis=0)
        accel /= self.dt  # in place: the same quotients, one (n, 3) array fewer
        return accel

    def acceleration(self, axis: int) -> np.ndarray:
        """``accel[:, axis]`` (0 x, 1 y, 2 z) [m/s^2], shape (n,), without the other two columns."""
        if "accel" in self.__dict__:
            return self.accel[:, axis]
        v = self.state[:, 3 + axis]
        return (v[1:] - v[:-1]) / self.dt

    @property
    def status_name(self) -> str:
        return STATUS_NAMES[self.status]
