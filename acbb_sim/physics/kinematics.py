"""Textbook (rigid, no-slip) characteristic frequencies of a ball bearing, outer ring fixed.

Harris & Kotzalas, *Rolling Bearing Analysis* 5th ed. (2007), Vol. 1, ch. 8; Randall & Antoni,
MSSP 25 (2011) 485, Eq. (1)-(4)::

    FTF  = f_r/2 (1 - D cos(a)/dm)
    BPFO = z FTF
    BPFI = z f_r/2 (1 + D cos(a)/dm)
    BSF  = dm f_r/(2 D) (1 - (D cos(a)/dm)^2)
"""

from __future__ import annotations

import math

from .bearing import Bearing

__all__ = ["kinematic_frequencies"]


def kinematic_frequencies(bearing: Bearing, speed_rpm: float, contact_angle: float | None = None) -> dict:
    """Shaft, cage (FTF), BPFO, BPFI, BSF and 2xBSF [Hz] from the textbook formulas.

    Parameters
    ----------
    bearing : Bearing
    speed_rpm : float
        Inner-ring (shaft) speed [rev/min], >= 0.
    contact_angle : float, optional
        Contact angle [rad]; default the free contact angle.

    Returns
    -------
    dict with keys ``shaft``, ``ftf``, ``bpfo``, ``bpfi``, ``bsf``, ``two_bsf`` [Hz].
    """
    if not math.isfinite(speed_rpm) or speed_rpm < 0:
        raise ValueError(f"speed_rpm: must be >= 0, got {speed_rpm}")
    alpha = bearing.contact_angle if contact_angle is None else contact_angle
    fr = speed_rpm / 60.0
    g = bearing.ball_diameter * math.cos(alpha) / bearing.pitch_diameter
    ftf = fr / 2 * (1 - g)
    bsf = bearing.pitch_diameter * fr / (2 * bearing.ball_diameter) * (1 - g**2)
    return {
        "shaft": fr,
        "ftf": ftf,
        "bpfo": bearing.n_balls * ftf,
        "bpfi": bearing.n_balls * fr / 2 * (1 + g),
        "bsf": bsf,
        "two_bsf": 2 * bsf,
    }
