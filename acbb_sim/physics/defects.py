"""Localised defects: depth profile, geometric cap and the sampled excitation table.

A defect is a pit of length ``L`` (rolling direction), width ``B`` (across the groove) and
maximum depth ``H`` on the outer race, the inner race or a ball. While a ball rolls over it,
the contact loses an approach ``h_eff(s)`` that depends on the arc position ``s`` in ``[0, L]``
measured along the contact track from the defect entry point (``s = R_track (psi - phi_1)``,
see docs/physics.md, "Defects", and Eq. (16)). The dynamic integrator does not call these
functions in its hot loop: it receives a table of ``h_eff`` sampled on ``linspace(0, L, n)``
from :func:`excitation_table` and interpolates it linearly.

Paper model (Qin et al. 2020, Eqs. (15)-(16)) and where this module departs from it:

- Eq. (15): a cubic interpolating spline through random "peak points" of the defect floor,
  with natural end conditions; the heights are normal, truncated to ``[0, H_max]``
  (``mu = H_max/2``, ``sigma = H_max/6``, edges flush: ``f_0 = f_n = H_max``). The paper gives
  only "normal distribution, given the maximum height"; the moments are the reference's choice.
- Eq. (16): ``h = H_max - f(s)``. Three deterministic shapes (rectangular, half-sine, triangular)
  are offered besides the spline.
- Not in the paper: a *geometric cap*. A rigid ball cannot follow the floor of a pit narrower
  than itself; it sags into the gap by at most ``min(s, L - s)^2 / (2 R_x)`` along the rolling
  direction and ``(B/2)^2 / (2 R_y)`` across the groove. For the Table 2 defects
  (L = 0.1-0.5 mm, B = H = 0.1 mm) this is 0.25-6.3 um (0.02 um across the groove), far below
  the paper's H = 0.1 mm, which used as a displacement is unphysical (docs/physics.md,
  "Defects: Eqs. (15)-(16)"). ``cap="none"`` reproduces the paper.
- The paper's coupling term ``h_k = h_i cos(2 pi (i - k)/z)`` for the balls outside the defect
  counts the ring motion twice in a model that solves for the ring displacement; it is kept as
  the flag :attr:`DefectSpec.coupling`, off by default, for the integrator to honour.

All quantities are SI: lengths in [m], angles in [rad].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.stats import truncnorm

__all__ = [
    "CAP_MODES",
    "DEFECT_LOCATIONS",
    "EXCITATIONS",
    "DefectSpec",
    "contact_radii",
    "depth_profile",
    "excitation_table",
    "geometric_cap",
    "max_drop",
    "spline_knots",
]

#: Depth-profile shapes understood by :func:`depth_profile`. "spline" is the paper's Eq. (15).
EXCITATIONS = ("spline", "rectangular", "half_sine", "triangular")

#: Where a defect can sit. "none" is a healthy bearing.
DEFECT_LOCATIONS = ("none", "outer_race", "inner_race", "ball")

#: Geometric cap modes: "rolling" (rolling direction only), "full" (rolling and transverse),
#: "none" (no cap: the paper's model).
CAP_MODES = ("rolling", "full", "none")

_RACES = ("inner", "outer")


def _check_nonnegative(name: str, value: float) -> float:
    value = float(value)
    if not math.isfinite(value) or value < 0.0:
        raise ValueError(f"{name}: must be finite and >= 0, got {value!r}")
    return value


def _check_positive(name: str, value: float) -> float:
    value = float(value)
    if not math.isfinite(value) or value <= 0.0:
        raise ValueError(f"{name}: must be finite and > 0, got {value!r}")
    return value


def _is_int(value: object) -> bool:
    return isinstance(value, int | np.integer) and not isinstance(value, bool)


def _check_choice(name: str, value: object, allowed: tuple[str, ...]) -> str:
    if value not in allowed:
        raise ValueError(f"{name}: must be one of {allowed}, got {value!r}")
    return value  # type: ignore[return-value]


def spline_knots(
    defect_length: float,
    max_depth: float,
    rng: np.random.Generator,
    n_intervals: int = 8,
) -> tuple[np.ndarray, np.ndarray]:
    """Draw the random peak points of the defect floor, Eq. (15) in Qin et al. 2020.

    Parameters
    ----------
    defect_length : float
        Defect length ``L`` along the rolling direction [m], > 0.
    max_depth : float
        Maximum depth ``H_max`` [m], >= 0.
    rng : numpy.random.Generator
        Source of randomness; the interior heights are drawn from it.
    n_intervals : int, default 8
        Number of spline intervals ``n`` (>= 2); there are ``n + 1`` knots.

    Returns
    -------
    l : numpy.ndarray, shape (n_intervals + 1,)
        Knot positions ``l_j = j L / n`` [m], ``l_0 = 0``, ``l_n = L``.
    f : numpy.ndarray, shape (n_intervals + 1,)
        Knot heights ``f_j`` [m] measured up from the defect bottom. ``f_0 = f_n = H_max`` (edges
        flush with the raceway); interior ``f_j ~ N(H_max/2, (H_max/6)^2)`` truncated to
        ``[0, H_max]``, i.e. at +-3 sigma (Eq. (15) of the paper).

    Notes
    -----
    The paper states only "normal distribution, given the maximum height"; ``mu = H_max/2`` and
    ``sigma = H_max/6`` are the shared reference's choice. With ``max_depth == 0`` all heights are
    zero and ``rng`` is not used.
    """
    L = _check_positive("defect_length", defect_length)
    H = _check_nonnegative("max_depth", max_depth)
    if not _is_int(n_intervals) or n_intervals < 2:
        raise ValueError(f"n_intervals: must be an integer >= 2, got {n_intervals!r}")
    n = int(n_intervals)

    l = np.linspace(0.0, L, n + 1)
    f = np.full(n + 1, H)
    if H > 0.0:
        mu, sigma = H / 2.0, H / 6.0
        a, b = (0.0 - mu) / sigma, (H - mu) / sigma  # standardised truncation bounds, -3 and +3
        f[1:-1] = truncnorm.rvs(a, b, loc=mu, scale=sigma, size=n - 1, random_state=rng)
        f[1:-1] = np.clip(f[1:-1], 0.0, H)  # guard against round-off at the bounds
    return l, f


def depth_profile(
    kind: str,
    s: np.ndarray | float,
    defect_length: float,
    max_depth: float,
    knots: tuple[np.ndarray, np.ndarray] | None = None,
) -> np.ndarray:
    """Raw depth ``h(s)`` the ball would drop if it followed the defect floor.

    Parameters
    ----------
    kind : str
        One of :data:`EXCITATIONS`:

        - ``"spline"``: ``h = H_max - f(s)``, ``f`` the natural cubic spline through ``knots``,
          clipped to ``[0, H_max]`` (Eqs. (15)-(16) in Qin et al. 2020);
        - ``"rectangular"``: ``h = H`` on the closed interval ``[0, L]``;
        - ``"half_sine"``: ``h = H sin(pi s / L)``;
        - ``"triangular"``: ``h = H (1 - |2 s / L - 1|)``.
    s : array_like, shape (...)
        Arc position along the contact track from the defect entry point [m].
    defect_length : float
        Defect length ``L`` [m], >= 0.
    max_depth : float
        Maximum depth ``H`` [m], >= 0.
    knots : tuple of numpy.ndarray, optional
        ``(l, f)`` from :func:`spline_knots`; required for ``kind="spline"``, ignored otherwise.

    Returns
    -------
    h : numpy.ndarray, shape (...)
        Depth [m], in ``[0, H]``; zero outside ``[0, L]`` and everywhere when ``L == 0``.

    Notes
    -----
    This is the paper's displacement excitation without the geometric cap; see
    :func:`geometric_cap` and :func:`excitation_table` for why it must usually be capped.
    """
    _check_choice("kind", kind, EXCITATIONS)
    L = _check_nonnegative("defect_length", defect_length)
    H = _check_nonnegative("max_depth", max_depth)
    s = np.asarray(s, dtype=np.float64)
    inside = (s >= 0.0) & (s <= L)
    if L == 0.0 or H == 0.0:
        return np.zeros_like(s)

    if kind == "spline":
        if knots is None:
            raise ValueError("knots: required for kind='spline' (use spline_knots), got None")
        l, f = (np.asarray(k, dtype=np.float64) for k in knots)
        spline = CubicSpline(l, f, bc_type="natural")  # Eq. (15), natural end conditions
        h = np.clip(H - spline(np.clip(s, 0.0, L)), 0.0, H)  # Eq. (16): h = H_max - f(l)
    elif kind == "rectangular":
        h = np.full_like(s, H)
    elif kind == "half_sine":
        u = np.clip(s, 0.0, L) / L
        h = H * np.sin(np.pi * np.minimum(u, 1.0 - u))  # symmetric form: exactly 0 at both edges
    else:  # triangular
        h = H * (1.0 - np.abs(2.0 * np.clip(s, 0.0, L) / L - 1.0))
    return np.where(inside, np.clip(h, 0.0, H), 0.0)


def geometric_cap(
    s: np.ndarray | float,
    defect_length: float,
    rolling_radius: float,
    width: float | None = None,
    transverse_radius: float | None = None,
) -> np.ndarray:
    """Largest drop a rigid ball can make into a gap, at arc position ``s`` (not in the paper).

    Parameters
    ----------
    s : array_like, shape (...)
        Arc position along the contact track from the defect entry point [m].
    defect_length : float
        Defect length ``L`` along the rolling direction [m], >= 0.
    rolling_radius : float
        Effective radius of relative curvature ``R_x`` of the ball-race contact in the rolling
        direction [m], > 0 (see :func:`contact_radii`).
    width : float, optional
        Defect width ``B`` across the groove [m], >= 0. Give it together with
        ``transverse_radius`` to add the transverse cap.
    transverse_radius : float, optional
        Effective radius ``R_y`` of the contact across the groove [m], > 0.

    Returns
    -------
    cap : numpy.ndarray, shape (...)
        Upper bound on the drop [m]: ``min(s, L - s)^2 / (2 R_x)`` inside ``[0, L]`` and zero
        outside; if ``width`` and ``transverse_radius`` are given, also at most
        ``(B/2)^2 / (2 R_y)``.

    Notes
    -----
    Derivation: a surface of radius ``R`` resting on the two edges of a gap, at distance ``d``
    from the nearer edge, can sink below the edge plane by at most the sagitta
    ``R - sqrt(R^2 - d^2) ~ d^2 / (2R)`` (``d << R``). In the rolling direction ``d`` is the
    distance ``min(s, L - s)`` to the nearer edge, so the bound vanishes at entry and exit and
    peaks at ``(L/2)^2 / (2 R_x)`` in the middle; across the groove the ball is centred on a slot
    of width ``B``, so ``d = B/2``. For a ball on a curved race the relative radii ``R_x``, ``R_y``
    take the place of ``R``: by their definition the undeformed gap between ball and race at
    distance ``x`` from the contact point is ``x^2 / (2 R_x)`` (rolling) or ``x^2 / (2 R_y)``
    (across), so an approach ``h`` larger than ``d^2 / (2 R)`` would push the ball through the
    defect edge.

    The cap is not in Qin et al. 2020. It is needed because the paper feeds the full pit depth
    (H = 0.1 mm) in as a displacement, while the ball of a Table 2 defect (L = 0.1-0.5 mm,
    B = 0.1 mm) can drop only 0.25-6.3 um along the rolling direction and about 0.02 um across
    the groove (docs/physics.md, "Defects: Eqs. (15)-(16)").
    """
    L = _check_nonnegative("defect_length", defect_length)
    Rx = _check_positive("rolling_radius", rolling_radius)
    s = np.asarray(s, dtype=np.float64)
    d = np.clip(np.minimum(s, L - s), 0.0, None)  # distance to the nearer edge; 0 outside
    cap = d**2 / (2.0 * Rx)  # sagitta, rolling direction
    if (width is None) != (transverse_radius is None):
        raise ValueError(
            "width, transverse_radius: give both for the transverse cap or neither, "
            f"got width={width!r}, transverse_radius={transverse_radius!r}"
        )
    if width is not None:
        B = _check_nonnegative("width", width)
        Ry = _check_positive("transverse_radius", transverse_radius)
        cap = np.minimum(cap, (B / 2.0) ** 2 / (2.0 * Ry))  # sagitta, across the groove
    return cap


@dataclass(frozen=True)
class DefectSpec:
    """A single localised defect, or none.

    Parameters
    ----------
    location : str
        One of :data:`DEFECT_LOCATIONS`: ``"none"``, ``"outer_race"``, ``"inner_race"``, ``"ball"``.
    length : float
        Length ``L`` along the rolling direction [m], >= 0.
    width : float
        Width ``B`` across the groove [m], >= 0. Used only by ``cap="full"``.
    depth : float
        Maximum depth ``H`` [m], >= 0.
    excitation : str, default "spline"
        Depth-profile shape, one of :data:`EXCITATIONS`.
    angle : float, default 0.0
        Defect centre azimuth for a race defect, initial angular position on the ball for a ball
        defect [rad].
    cap : str, default "rolling"
        Geometric cap, one of :data:`CAP_MODES`: ``"rolling"`` caps along the rolling direction,
        ``"full"`` adds the transverse cap (which, for a slot much narrower than the contact
        ellipse, makes the drop almost vanish), ``"none"`` reproduces the paper.
    n_intervals : int, default 8
        Number of spline intervals of Eq. (15) (>= 2).
    coupling : bool, default False
        Apply the paper's coupling ``h_k = h_i cos(2 pi (i - k)/z)`` to the balls outside the
        defect (Eq. (16)). Off by default: it double-counts the ring motion (docs/physics.md,
        "Defects: Eqs. (15)-(16)"). This module only carries the flag; the integrator applies it.
    """

    location: str
    length: float
    width: float
    depth: float
    excitation: str = "spline"
    angle: float = 0.0
    cap: str = "rolling"
    n_intervals: int = 8
    coupling: bool = False

    def __post_init__(self) -> None:
        _check_choice("DefectSpec.location", self.location, DEFECT_LOCATIONS)
        for name in ("length", "width", "depth"):
            object.__setattr__(self, name, _check_nonnegative(f"DefectSpec.{name}", getattr(self, name)))
        _check_choice("DefectSpec.excitation", self.excitation, EXCITATIONS)
        angle = float(self.angle)
        if not math.isfinite(angle):
            raise ValueError(f"DefectSpec.angle: must be finite, got {self.angle!r}")
        object.__setattr__(self, "angle", angle)
        _check_choice("DefectSpec.cap", self.cap, CAP_MODES)
        n = self.n_intervals
        if not _is_int(n) or n < 2:
            raise ValueError(f"DefectSpec.n_intervals: must be an integer >= 2, got {n!r}")
        object.__setattr__(self, "n_intervals", int(n))
        if not isinstance(self.coupling, bool | np.bool_):
            raise ValueError(f"DefectSpec.coupling: must be True or False, got {self.coupling!r}")
        object.__setattr__(self, "coupling", bool(self.coupling))

    @property
    def is_healthy(self) -> bool:
        """True when there is no defect to excite: no location, zero length or zero depth."""
        return self.location == "none" or self.length == 0.0 or self.depth == 0.0


def _cap_for(
    spec: DefectSpec, s: np.ndarray, rolling_radius: float, transverse_radius: float | None
) -> np.ndarray | None:
    """The geometric cap that ``spec.cap`` asks for on ``s``, or None for ``cap="none"``."""
    if spec.cap == "none":
        return None
    if spec.cap == "full":
        if transverse_radius is None:
            raise ValueError("transverse_radius: required when DefectSpec.cap == 'full', got None")
        return geometric_cap(s, spec.length, rolling_radius, spec.width, transverse_radius)
    return geometric_cap(s, spec.length, rolling_radius)


def excitation_table(
    spec: DefectSpec,
    rolling_radius: float,
    transverse_radius: float | None,
    rng: np.random.Generator,
    n_points: int = 257,
) -> np.ndarray:
    """Effective drop ``h_eff(s)`` sampled over the defect, for the integrator to interpolate.

    Parameters
    ----------
    spec : DefectSpec
        The defect.
    rolling_radius : float
        Rolling-direction radius ``R_x`` of the contact the defect sits in [m], > 0: the outer
        contact for an outer-race defect, the inner contact for an inner-race defect; for a ball
        defect, the contact it strikes (see :func:`contact_radii`).
    transverse_radius : float or None
        Transverse radius ``R_y`` of that contact [m]; required only for ``spec.cap == "full"``.
    rng : numpy.random.Generator
        Draws the spline knots when ``spec.excitation == "spline"``; unused otherwise and for a
        healthy spec.
    n_points : int, default 257
        Number of samples (>= 2).

    Returns
    -------
    h_eff : numpy.ndarray, shape (n_points,), float64
        ``min(depth_profile(s), geometric_cap(s))`` [m] on ``s = linspace(0, spec.length, n_points)``
        (Eqs. (15)-(16) in Qin et al. 2020 plus the cap of docs/physics.md,
        "Defects: Eqs. (15)-(16)"). Always >= 0. Zero at both ends for every excitation unless
        ``spec.cap == "none"`` and ``spec.excitation == "rectangular"`` (then ``H`` throughout, as
        in the paper). All zeros for a healthy spec, and for ``cap="full"`` with zero width.

    Notes
    -----
    The table is indexed by arc length along the contact track, uniformly:
    ``s_k = k L / (n_points - 1)``. Converting a ball's azimuth to ``s`` (track radius, the inner
    ring's rotation for an inner-race defect, the ball spin for a ball defect) is the
    integrator's job. Outside ``[0, L]`` the drop is zero.
    """
    if not _is_int(n_points) or n_points < 2:
        raise ValueError(f"n_points: must be an integer >= 2, got {n_points!r}")
    if not isinstance(spec, DefectSpec):
        raise ValueError(f"spec: must be a DefectSpec, got {type(spec).__name__}")
    _check_positive("rolling_radius", rolling_radius)
    n_points = int(n_points)
    if spec.is_healthy:
        return np.zeros(n_points)

    s = np.linspace(0.0, spec.length, n_points)
    knots = None
    if spec.excitation == "spline":
        knots = spline_knots(spec.length, spec.depth, rng, spec.n_intervals)
    h = depth_profile(spec.excitation, s, spec.length, spec.depth, knots)
    cap = _cap_for(spec, s, rolling_radius, transverse_radius)
    if cap is not None:
        h = np.minimum(h, cap)
    return np.ascontiguousarray(h, dtype=np.float64)


def max_drop(spec: DefectSpec, rolling_radius: float, transverse_radius: float | None) -> float:
    """Largest effective drop ``h_eff`` the defect can produce, without randomness.

    Parameters
    ----------
    spec : DefectSpec
        The defect.
    rolling_radius : float
        Rolling-direction radius ``R_x`` of the contact [m], > 0.
    transverse_radius : float or None
        Transverse radius ``R_y`` of the contact [m]; required only for ``spec.cap == "full"``.

    Returns
    -------
    drop : float
        ``min(H, cap(L/2))`` [m]: ``H`` for ``cap="none"``, else also at most ``(L/2)^2/(2 R_x)``
        (and ``(B/2)^2/(2 R_y)`` for ``cap="full"``); 0 for a healthy spec.

    Notes
    -----
    The profile is replaced by its bound ``H`` (the knots are not drawn). For the rectangular,
    half-sine and triangular shapes the value is exact, because their profiles and the cap all
    rise monotonically towards ``s = L/2``. For the spline it is an upper bound: the drawn floor
    need not reach the full depth.
    """
    _check_positive("rolling_radius", rolling_radius)
    if spec.is_healthy:
        return 0.0
    cap = _cap_for(spec, np.array(spec.length / 2.0), rolling_radius, transverse_radius)
    return float(spec.depth if cap is None else min(spec.depth, float(cap)))


def contact_radii(
    ball_diameter: float,
    pitch_diameter: float,
    contact_angle: float,
    groove_radius: float,
    race: str,
) -> tuple[float, float]:
    """Effective radii of relative curvature of a ball-race contact.

    Parameters
    ----------
    ball_diameter : float
        Ball diameter ``D`` [m], > 0.
    pitch_diameter : float
        Pitch diameter ``dm`` [m], > ``D cos(alpha)``.
    contact_angle : float
        Contact angle ``alpha`` [rad].
    groove_radius : float
        Groove radius ``r`` of that race [m], > ``D/2``.
    race : str
        ``"inner"`` or ``"outer"``.

    Returns
    -------
    R_x : float
        Rolling-direction radius [m]: ``D (dm - D cos alpha) / (2 dm)`` for the inner race,
        ``D (dm + D cos alpha) / (2 dm)`` for the outer race.
    R_y : float
        Transverse radius [m]: ``f D / (2 f - 1)`` with ``f = r / D``.

    Notes
    -----
    Hamrock & Dowson (1981); Harris & Kotzalas (2007), Vol. 1, ch. 6; docs/physics.md,
    "Hertz constants". For Table 1 of Qin et al. 2020 (D = 8.731 mm, dm = 60 mm, alpha = 15 deg):
    inner R_x = 3.7519 mm, R_y = 48.026 mm (r_i = 4.802 mm); outer R_x = 4.9791 mm,
    R_y = 66.747 mm (r_o = 4.671 mm).
    """
    D = _check_positive("ball_diameter", ball_diameter)
    dm = _check_positive("pitch_diameter", pitch_diameter)
    alpha = float(contact_angle)
    if not math.isfinite(alpha):
        raise ValueError(f"contact_angle: must be finite, got {contact_angle!r}")
    r = _check_positive("groove_radius", groove_radius)
    _check_choice("race", race, _RACES)
    if dm <= D * math.cos(alpha):
        raise ValueError(f"pitch_diameter: must be > ball_diameter*cos(contact_angle), got {dm!r}")
    f = r / D
    if f <= 0.5:
        raise ValueError(f"groove_radius: must be > ball_diameter/2 = {D / 2!r}, got {r!r}")

    gamma = D * math.cos(alpha) / dm
    Rx = D * (1.0 - gamma) / 2.0 if race == "inner" else D * (1.0 + gamma) / 2.0
    Ry = f * D / (2.0 * f - 1.0)
    return Rx, Ry
