"""Hertz point contact of a ball on a raceway.

Sources: Hamrock & Dowson, *Ball Bearing Lubrication* (1981); Brewe & Hamrock, J. Lubr. Technol. 99
(1977) 485 (BH fits); Hamrock & Brewe, J. Lubr. Technol. 105 (1983) 171 (HB83 fits); Harris & Kotzalas,
*Rolling Bearing Analysis* 5th ed. (2007), Vol. 1, ch. 6. Cleaned formulas and reference numbers in
docs/physics.md, "Hertz constants".

Conventions: a is the semi-axis across the groove (transverse), b along the rolling direction,
kappa = a/b; Q = K delta^1.5 with delta the elastic approach.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import optimize, special

from .bearing import Bearing, Material

__all__ = [
    "ContactGeometry",
    "effective_modulus",
    "contact_geometry",
    "ellipticity_exact",
    "hertz_constant",
    "series_constant",
    "contact_ellipse",
    "bearing_hertz_constants",
    "HertzConstants",
]

METHODS = ("exact", "brewe_hamrock", "hamrock_brewe")


def effective_modulus(ball: Material, race: Material) -> float:
    """E' = 2 / [(1 - nu_b^2)/E_b + (1 - nu_r^2)/E_r] [Pa] (Hamrock & Dowson 1981, Eq. 3.x)."""
    return 2.0 / ((1 - ball.poisson_ratio**2) / ball.youngs_modulus + (1 - race.poisson_ratio**2) / race.youngs_modulus)


@dataclass(frozen=True)
class ContactGeometry:
    """Curvature of one ball-race contact.

    Attributes
    ----------
    Rx, Ry : float
        Effective radii in the rolling and transverse directions [m].
    R : float
        Curvature sum radius, 1/R = 1/Rx + 1/Ry [m].
    alpha_r : float
        Radius ratio Ry/Rx [-].
    """

    Rx: float
    Ry: float

    @property
    def R(self) -> float:
        return 1.0 / (1.0 / self.Rx + 1.0 / self.Ry)

    @property
    def alpha_r(self) -> float:
        return self.Ry / self.Rx


def contact_geometry(ball_diameter: float, pitch_diameter: float, contact_angle: float,
                     groove_radius: float, race: str) -> ContactGeometry:
    """Effective radii of a ball-race contact (Hamrock & Dowson 1981; reference §2.1).

    Parameters
    ----------
    ball_diameter, pitch_diameter : float  [m]
    contact_angle : float  [rad]
    groove_radius : float  [m]
    race : {"inner", "outer"}

    Returns
    -------
    ContactGeometry with R_x = D(1 -+ gamma)/2, gamma = D cos(alpha)/dm, and R_y = f D/(2f - 1).
    """
    D, dm = ball_diameter, pitch_diameter
    gamma = D * math.cos(contact_angle) / dm
    f = groove_radius / D
    if race == "inner":
        Rx = D * (1 - gamma) / 2
    elif race == "outer":
        Rx = D * (1 + gamma) / 2
    else:
        raise ValueError(f"race: must be 'inner' or 'outer', got {race!r}")
    return ContactGeometry(Rx=Rx, Ry=f * D / (2 * f - 1))


def ellipticity_exact(alpha_r: float) -> tuple[float, float, float]:
    """Exact ellipticity kappa and complete elliptic integrals (F, E) for radius ratio alpha_r = Ry/Rx.

    Solves F(rho) = [(kappa^2+1) E(e) - 2 K(e)] / [(kappa^2-1) E(e)] with e^2 = 1 - 1/kappa^2, where
    F(rho) = (alpha_r - 1)/(alpha_r + 1) is the curvature difference (Hamrock & Dowson 1981, ch. 3).

    Returns
    -------
    kappa, first_kind, second_kind : float
    """
    if alpha_r <= 1.0:
        raise ValueError(f"alpha_r: exact solver needs Ry/Rx > 1, got {alpha_r}")
    f_rho = (alpha_r - 1) / (alpha_r + 1)

    def residual(kappa):
        m = 1 - 1 / kappa**2
        ek, ee = special.ellipk(m), special.ellipe(m)
        return ((kappa**2 + 1) * ee - 2 * ek) / ((kappa**2 - 1) * ee) - f_rho

    kappa = optimize.brentq(residual, 1.0 + 1e-9, 100.0, xtol=1e-14, rtol=1e-14)
    m = 1 - 1 / kappa**2
    return kappa, float(special.ellipk(m)), float(special.ellipe(m))


def _ellipticity(alpha_r: float, method: str) -> tuple[float, float, float]:
    if method == "exact":
        return ellipticity_exact(alpha_r)
    if method == "brewe_hamrock":  # Brewe & Hamrock 1977
        return 1.0339 * alpha_r**0.6360, 1.5277 + 0.6023 * math.log(alpha_r), 1.0003 + 0.5968 / alpha_r
    if method == "hamrock_brewe":  # Hamrock & Brewe 1983
        return alpha_r ** (2 / math.pi), math.pi / 2 + (math.pi / 2 - 1) * math.log(alpha_r), \
            1 + (math.pi / 2 - 1) / alpha_r
    raise ValueError(f"method: must be one of {METHODS}, got {method!r}")


def hertz_constant(geometry: ContactGeometry, e_prime: float, method: str = "exact") -> float:
    """Load-deflection constant of a point contact, Q = K delta^1.5.

    K = pi kappa E' sqrt(2 E R / (9 F^3)) (Harris & Kotzalas 2007, Vol. 1, Eq. 6.x; reference §2.1),
    with F, E the complete elliptic integrals of the first and second kind.

    Parameters
    ----------
    geometry : ContactGeometry
    e_prime : float  effective modulus [Pa]
    method : {"exact", "brewe_hamrock", "hamrock_brewe"}

    Returns
    -------
    K : float  [N/m^1.5]
    """
    kappa, F, E = _ellipticity(geometry.alpha_r, method)
    return math.pi * kappa * e_prime * math.sqrt(2 * E * geometry.R / (9 * F**3))


def series_constant(k_inner, k_outer):
    """Series Hertz constant for the total approach delta_i + delta_o: K = [K_i^-2/3 + K_o^-2/3]^-3/2.

    Parameters
    ----------
    k_inner, k_outer : float or array  [N/m^1.5]

    Returns
    -------
    K : same shape  [N/m^1.5]
    """
    return (np.asarray(k_inner, float) ** (-2 / 3) + np.asarray(k_outer, float) ** (-2 / 3)) ** (-1.5)


def contact_ellipse(load, geometry: ContactGeometry, e_prime: float, method: str = "exact") -> dict:
    """Contact-ellipse semi-axes, approach and peak pressure under a normal load.

    a = (6 kappa^2 E Q R/(pi E'))^(1/3), b = (6 E Q R/(pi kappa E'))^(1/3), p_max = 3Q/(2 pi a b),
    delta = F [9/(2 E R) (Q/(pi kappa E'))^2]^(1/3) (Hamrock & Dowson 1981; reference §2.1).

    Parameters
    ----------
    load : float or array (...)  normal load Q [N], >= 0
    geometry : ContactGeometry
    e_prime : float  [Pa]

    Returns
    -------
    dict with arrays of the shape of ``load``: ``a`` [m] (transverse), ``b`` [m] (rolling),
    ``p_max`` [Pa], ``delta`` [m], and scalars ``kappa``, ``first_kind``, ``second_kind``.
    """
    Q = np.asarray(load, dtype=float)
    if np.any(Q < 0):
        raise ValueError("load: must be >= 0 N")
    kappa, F, E = _ellipticity(geometry.alpha_r, method)
    R = geometry.R
    a = (6 * kappa**2 * E * Q * R / (math.pi * e_prime)) ** (1 / 3)
    b = (6 * E * Q * R / (math.pi * kappa * e_prime)) ** (1 / 3)
    with np.errstate(invalid="ignore", divide="ignore"):
        p_max = np.where(Q > 0, 3 * Q / (2 * math.pi * a * b), 0.0)
    delta = F * (9 / (2 * E * R) * (Q / (math.pi * kappa * e_prime)) ** 2) ** (1 / 3)
    return {"a": a, "b": b, "p_max": p_max, "delta": delta, "kappa": kappa, "first_kind": F, "second_kind": E}


@dataclass(frozen=True)
class HertzConstants:
    """Hertz constants of a bearing at one contact angle [N/m^1.5], with the contact geometries."""

    k_inner: float
    k_outer: float
    k_total: float
    inner: ContactGeometry
    outer: ContactGeometry
    e_prime: float


def bearing_hertz_constants(bearing: Bearing, contact_angle: float | None = None,
                            method: str = "exact") -> HertzConstants:
    """K_i, K_o and the series K of a bearing, evaluated at ``contact_angle`` (default: the free angle).

    K depends only weakly on the contact angle (0.03 % between 10 and 25 deg for Qin's Table 1
    bearing, reference §2.2), so the solvers evaluate it once at alpha0.
    """
    alpha = bearing.contact_angle if contact_angle is None else contact_angle
    e_prime = effective_modulus(bearing.ball_material, bearing.race_material)
    gi = contact_geometry(bearing.ball_diameter, bearing.pitch_diameter, alpha, bearing.inner_groove_radius, "inner")
    go = contact_geometry(bearing.ball_diameter, bearing.pitch_diameter, alpha, bearing.outer_groove_radius, "outer")
    ki = hertz_constant(gi, e_prime, method)
    ko = hertz_constant(go, e_prime, method)
    return HertzConstants(ki, ko, float(series_constant(ki, ko)), gi, go, e_prime)
