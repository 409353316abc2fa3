"""Jones-Harris high-speed quasi-static solution of a ball bearing (Qin et al. 2020, Eqs. (1)-(14), corrected).

Each ball k sits between an inner groove curvature centre that has moved with the inner ring and a
fixed outer groove curvature centre. Their separation (A1k axial, A2k radial), Eq. (4), fixes the
ball's equilibrium (Eqs. (1)-(13)); the inner ring's equilibrium, Eq. (14), fixes the ring
displacements. Corrections to the paper as printed (docs/physics.md, "Quasi-static model"):

* Eq. (2) uses f_i (not f_o) in the inner-contact lines;
* Eq. (11) has cos(alpha_i - alpha_o) in the denominator; Eq. (13) gives tan(beta), not beta;
* the radial line of Eq. (14) reads "+ lambda_i M_g/D (A1 - X1)";
* the ball mass m_b = rho pi D^3/6 enters F_c and M_g (Table 1's "m" is the ring mass);
* M_g is Harris' *signed* value (Eqs. (9), (12) taken literally; negative for a rotating inner
  ring). ``gyro_sign="absolute"`` reproduces the |M_g| convention the paper probably used.

Procedure (reference §3.3): per-ball unknowns reduced to (X1, X2) by eliminating delta_i, delta_o
with the geometry lines of Eq. (7); a vectorised damped 2x2 Newton over all balls; an outer damped
Newton on the ring unknowns (delta_a, delta_r[, theta]); speed continuation from the exact static
(rigid-ring) solution in steps of <= 2500 rpm.

Frame: x radial outward at the ball, z axial in the direction of the axial load on the inner ring,
y = z x x the orbit direction. Ball k sits at azimuth psi_k = psi_0 + 2 pi k / z measured from the
radial-load direction. All quantities SI.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .bearing import Bearing
from .hertz import bearing_hertz_constants, contact_ellipse

__all__ = [
    "BallState",
    "QuasiStaticSolution",
    "RACE_CONTROLS",
    "GYRO_SIGNS",
    "ball_equilibrium",
    "solve_quasi_static",
    "quasi_static_result",
    "QuasiStaticResult",
    "RING_STATUSES",
    "static_rigid_ring",
    "ball_force_table",
    "gyroscopic_torque_balance",
    "QuasiStaticError",
    "MAX_NDM",
    "speed_limit_error",
]

RACE_CONTROLS = ("outer", "equal")
GYRO_SIGNS = ("harris", "absolute")

# Per-ball status codes (failures are values, not exceptions).
CONVERGED, MAX_ITER, NON_FINITE = 0, 1, 2
STATUS_NAMES = {CONVERGED: "converged", MAX_ITER: "max_iterations", NON_FINITE: "non_finite"}

_Q_REF = 100.0  # residual scale [N] (reference §3.3)
MAX_NDM = 1e7
"""Largest speed factor n dm [rev/min x mm] solved: about 3x the fastest ball bearings (hybrid spindle and jet-engine
bearings reach 3.5e6); beyond it F_c is so large that the continuation (steps of 2500 rpm) takes minutes and the
quasi-static model no longer describes a bearing."""


# Ring-equilibrium status of ``quasi_static_result`` (the outer Newton on the ring unknowns).
RING_STATUSES = ("converged", "max_iterations", "singular_jacobian", "non_finite")


class QuasiStaticError(RuntimeError):
    """The ring equilibrium could not be found; the message says where it stopped."""


@dataclass(frozen=True)
class _Constants:
    D: float
    dm: float
    gp: float  # gamma' = D/dm
    ci: float  # (f_i - 0.5) D
    co: float  # (f_o - 0.5) D
    Ki: float
    Ko: float
    mb: float
    J: float
    lam_i: float
    lam_o: float
    absolute_gyro: bool


def _constants(bearing: Bearing, race_control: str, gyro_sign: str) -> _Constants:
    if race_control not in RACE_CONTROLS:
        raise ValueError(f"race_control: must be one of {RACE_CONTROLS}, got {race_control!r}")
    if gyro_sign not in GYRO_SIGNS:
        raise ValueError(f"gyro_sign: must be one of {GYRO_SIGNS}, got {gyro_sign!r}")
    h = bearing_hertz_constants(bearing)
    D = bearing.ball_diameter
    lam_i, lam_o = (0.0, 2.0) if race_control == "outer" else (1.0, 1.0)
    return _Constants(D, bearing.pitch_diameter, bearing.gamma_prime, (bearing.f_i - 0.5) * D,
                      (bearing.f_o - 0.5) * D, h.k_inner, h.k_outer, bearing.ball_mass, bearing.ball_inertia,
                      lam_i, lam_o, gyro_sign == "absolute")


@dataclass(frozen=True)
class BallState:
    """Equilibrium of a set of balls; every array has the broadcast shape of (A1, A2).

    Attributes (SI): X1, X2 [m] ball centre relative to the outer groove centre; delta_i, delta_o [m]
    Hertz approaches; alpha_i, alpha_o [rad]; Q_i, Q_o [N]; F_c [N]; M_g [N m] (signed per
    ``gyro_sign``); orbit_ratio = omega_m/omega [-]; spin_ratio = omega_R/omega [-] (negative:
    Harris' sign); beta [rad] spin-axis attitude; F1, F2 [N] axial/radial force of the ball on the
    inner ring (reference §3.5(a)); status: 0 converged, 1 max iterations, 2 non-finite.
    """

    X1: np.ndarray
    X2: np.ndarray
    delta_i: np.ndarray
    delta_o: np.ndarray
    alpha_i: np.ndarray
    alpha_o: np.ndarray
    Q_i: np.ndarray
    Q_o: np.ndarray
    F_c: np.ndarray
    M_g: np.ndarray
    orbit_ratio: np.ndarray
    spin_ratio: np.ndarray
    beta: np.ndarray
    F1: np.ndarray
    F2: np.ndarray
    status: np.ndarray


def _ball_terms(c: _Constants, A1, A2, X1, X2, omega, full: bool = True):
    """Eqs. (2), (3), (6), (8)-(13) for given ball positions; returns the scaled residuals and terms.

    ``full=False`` (Newton iterations) skips the terms dict (returns None for it).
    """
    dxi, dzi = A2 - X2, A1 - X1
    Delta_o = np.hypot(X1, X2)
    Delta_i = np.hypot(dzi, dxi)
    d_o = Delta_o - c.co  # Eq. (3)
    d_i = Delta_i - c.ci
    Q_o = c.Ko * np.maximum(d_o, 0.0) ** 1.5  # Eq. (6), max(delta, 0)^1.5 keeps it C1 at 0
    Q_i = c.Ki * np.maximum(d_i, 0.0) ** 1.5
    sao, cao = X1 / Delta_o, X2 / Delta_o  # Eq. (2), outer
    sai, cai = dzi / Delta_i, dxi / Delta_i  # Eq. (2), inner with f_i (typo corrected)
    # Eq. (13): tan(beta) = sin(alpha_o)/(cos(alpha_o) + gamma')  (the paper prints "beta =")
    tb = sao / (cao + c.gp)
    cb = 1.0 / np.sqrt(1.0 + tb * tb)
    sb = tb * cb
    # General-beta orbital speed (reference (10)); equals Eq. (10) with beta from Eq. (13).
    gi, go = 1.0 - c.gp * cai, 1.0 + c.gp * cao
    cos_o_b = cao * cb + sao * sb  # cos(alpha_o - beta)
    cos_i_b = cai * cb + sai * sb
    orbit = gi * cos_o_b / (gi * cos_o_b + go * cos_i_b)
    # Eq. (12), inner ring rotating: minus sign (Harris)
    spin = -1.0 / (c.gp * cb * ((cao + tb * sao) / go + (cai + tb * sai) / gi))
    w2 = omega * omega
    F_c = 0.5 * c.mb * c.dm * w2 * orbit**2  # Eq. (8), ball mass
    M_g = c.J * spin * orbit * w2 * sb  # Eq. (9), signed
    if c.absolute_gyro:
        M_g = np.abs(M_g)
    mi, mo = c.lam_i * M_g / c.D, c.lam_o * M_g / c.D
    # Eq. (7), lines 3-4 (ball axial and radial equilibrium, Eq. (5))
    r1 = mo * cao - Q_o * sao + Q_i * sai - mi * cai
    r2 = Q_o * cao + mo * sao - Q_i * cai - mi * sai - F_c
    if not full:
        return r1 / _Q_REF, r2 / _Q_REF, None
    terms = dict(delta_i=d_i, delta_o=d_o, alpha_i=np.arctan2(sai, cai), alpha_o=np.arctan2(sao, cao),
                 Q_i=Q_i, Q_o=Q_o, F_c=F_c, M_g=M_g, orbit_ratio=orbit, spin_ratio=spin,
                 beta=np.arctan(tb), F1=Q_i * sai - mi * cai, F2=Q_i * cai + mi * sai)
    return r1 / _Q_REF, r2 / _Q_REF, terms


def _static_guess(c: _Constants, A1, A2, omega):
    """Both contacts on the line of centres; delta split so that K_i d_i^1.5 = K_o d_o^1.5 (ref §3.3)."""
    A = np.hypot(A1, A2)
    delta = A - (c.ci + c.co)
    share_o = 1.0 / (1.0 + (c.Ko / c.Ki) ** (2 / 3))  # d_o / (d_i + d_o)
    d_o = delta * share_o
    # A ball off the inner race is still pressed on the outer race by F_c: start it there.
    fc_est = 0.5 * c.mb * c.dm * omega**2 * 0.25
    d_o = np.maximum(d_o, (max(fc_est, 1e-3) / c.Ko) ** (2 / 3)) if omega > 0 else d_o
    return (c.co + d_o) * A1 / A, (c.co + d_o) * A2 / A


def _newton_balls(c: _Constants, A1, A2, omega, X1, X2, tol=1e-13, max_iter=60):
    """Damped 2x2 Newton on (X1, X2)/D for every ball at once; forward-difference Jacobian.

    Only the balls not yet converged are iterated (an active set), so a few slow points do not make the
    whole array pay for every iteration.
    """
    D = c.D
    shape = np.broadcast_shapes(np.shape(A1), np.shape(A2), np.shape(X1), np.shape(X2))
    A1f, A2f = np.broadcast_to(A1, shape).ravel(), np.broadcast_to(A2, shape).ravel()
    u1 = np.broadcast_to(X1, shape).ravel() / D
    u2 = np.broadcast_to(X2, shape).ravel() / D
    status = np.full(u1.shape, MAX_ITER, dtype=np.int8)
    h = 1e-9
    max_step = 3e-6 / D  # limit each step to 3 um
    act = np.arange(u1.size)
    r1, r2, _ = _ball_terms(c, A1f, A2f, u1 * D, u2 * D, omega, full=False)
    for _ in range(max_iter):
        if act.size == 0:
            break
        a1_, a2_, x1, x2, q1, q2 = A1f[act], A2f[act], u1[act], u2[act], r1[act], r2[act]
        a1, a2, _ = _ball_terms(c, a1_, a2_, (x1 + h) * D, x2 * D, omega, full=False)
        b1, b2, _ = _ball_terms(c, a1_, a2_, x1 * D, (x2 + h) * D, omega, full=False)
        j11, j21 = (a1 - q1) / h, (a2 - q2) / h
        j12, j22 = (b1 - q1) / h, (b2 - q2) / h
        det = j11 * j22 - j12 * j21
        with np.errstate(divide="ignore", invalid="ignore"):
            s1 = -(j22 * q1 - j12 * q2) / det
            s2 = -(-j21 * q1 + j11 * q2) / det
        singular = ~np.isfinite(s1) | ~np.isfinite(s2)
        s1 = np.where(singular, 0.0, s1)
        s2 = np.where(singular, 0.0, s2)
        norm = np.hypot(s1, s2)
        scale = np.minimum(1.0, max_step / np.maximum(norm, 1e-300))
        s1, s2 = s1 * scale, s2 * scale
        rn0 = np.hypot(q1, q2)
        # Backtracking: halve the step where the residual grew (at most 8 times).
        t = np.ones_like(s1)
        for _ in range(8):
            n1, n2, _ = _ball_terms(c, a1_, a2_, (x1 + t * s1) * D, (x2 + t * s2) * D, omega, full=False)
            worse = np.hypot(n1, n2) > rn0 * (1 + 1e-12) + 1e-14
            if not np.any(worse):
                break
            t = np.where(worse, 0.5 * t, t)
        u1[act], u2[act], r1[act], r2[act] = x1 + t * s1, x2 + t * s2, n1, n2
        done = (np.hypot(t * s1, t * s2) < tol) | (np.hypot(n1, n2) < 1e-12) | (singular & (rn0 < 1e-12))
        status[act[done]] = CONVERGED
        act = act[~done]
    X1o, X2o = (u1 * D).reshape(shape), (u2 * D).reshape(shape)
    _, _, terms = _ball_terms(c, np.broadcast_to(A1, shape), np.broadcast_to(A2, shape), X1o, X2o, omega)
    bad = ~(np.isfinite(X1o) & np.isfinite(X2o))
    status = np.where(bad, NON_FINITE, status.reshape(shape)).astype(np.int8)
    return X1o, X2o, terms, status


def _continuation_speeds(omega: float, step_rpm: float = 2500.0) -> np.ndarray:
    rpm = omega * 60 / (2 * math.pi)
    n = max(1, math.ceil(rpm / step_rpm))
    return np.linspace(0, omega, n + 1)[1:]


def ball_equilibrium(bearing: Bearing, A1, A2, speed_rpm: float, *, race_control: str = "outer",
                     gyro_sign: str = "harris", X0=None) -> BallState:
    """Equilibrium of balls for given groove-centre separations (Eqs. (1)-(13), reduced form Eq. (7)).

    Parameters
    ----------
    bearing : Bearing
    A1, A2 : array_like (...)
        Axial and radial distance between the inner and outer groove curvature centres [m], Eq. (4).
    speed_rpm : float
        Inner-ring speed [rev/min], outer ring fixed.
    race_control : {"outer", "equal"}
        Outer-raceway control (lambda_i = 0, lambda_o = 2) or equal share (1, 1).
    gyro_sign : {"harris", "absolute"}
        Signed M_g (default, reference §3.2) or |M_g|.
    X0 : tuple of arrays, optional
        Initial (X1, X2) [m]; default: continuation in speed from the static guess.

    Returns
    -------
    BallState with arrays of the broadcast shape of (A1, A2).
    """
    c = _constants(bearing, race_control, gyro_sign)
    A1, A2 = np.broadcast_arrays(np.asarray(A1, float), np.asarray(A2, float))
    omega = speed_rpm * 2 * math.pi / 60
    if X0 is not None:
        X1, X2, terms, status = _newton_balls(c, A1, A2, omega, *X0)
    else:
        X1, X2 = _static_guess(c, A1, A2, 0.0)
        X1, X2, terms, status = _newton_balls(c, A1, A2, 0.0, X1, X2)
        for w in (_continuation_speeds(omega) if omega > 0 else []):
            if np.any(terms["delta_o"] <= 0):  # balls free at rest: put them on the outer race
                g1, g2 = _static_guess(c, A1, A2, w)
                free = terms["delta_o"] <= 0
                X1, X2 = np.where(free, g1, X1), np.where(free, g2, X2)
            X1, X2, terms, status = _newton_balls(c, A1, A2, w, X1, X2)
    return BallState(X1=X1, X2=X2, status=status, **terms)


@dataclass(frozen=True)
class QuasiStaticSolution:
    """Quasi-static state of the bearing at one operating point.

    Attributes
    ----------
    speed_rpm, axial_load, radial_load : float  [rev/min], [N], [N]
    axial_displacement, radial_displacement : float  inner-ring delta_a, delta_r [m]
    tilt : float  inner-ring tilt theta [rad] (0 unless a moment was given)
    moment : float  moment on the inner ring [N m] (the reaction moment when theta is held at 0)
    azimuth : (z,) ball azimuths psi_k [rad]
    balls : BallState with arrays of shape (z,)
    cage_speed_ratio : float  mean omega_m/omega over balls (reference §3.1)
    frequencies_hz : dict  shaft, ftf, bpfo, bpfi, bsf, two_bsf from the quasi-static state
    race_control_ratio : (z,)  Harris' criterion Q_o a_o E_o cos(a_i - a_o) / (Q_i a_i E_i); > 1 means
        outer-raceway control holds
    gyro_slip_ratio : (z,)  2|M_g|/(D Q_o), to compare with a traction coefficient (~0.05)
    residual_n : float  largest ring force residual [N]
    iterations : int  total outer Newton iterations
    """

    bearing: Bearing
    speed_rpm: float
    axial_load: float
    radial_load: float
    race_control: str
    gyro_sign: str
    axial_displacement: float
    radial_displacement: float
    tilt: float
    moment: float
    azimuth: np.ndarray
    balls: BallState
    cage_speed_ratio: float
    frequencies_hz: dict
    race_control_ratio: np.ndarray
    gyro_slip_ratio: np.ndarray
    residual_n: float
    iterations: int
    notes: tuple[str, ...] = field(default=())

    @property
    def groove_separation(self) -> tuple[float, float]:
        """Unloaded groove-centre separation (A10, A20) [m]."""
        b = self.bearing
        return b.BD * math.sin(b.contact_angle), b.BD * math.cos(b.contact_angle) - b.radial_clearance

    @property
    def ball_status(self) -> list[str]:
        return [STATUS_NAMES[int(s)] for s in self.balls.status]


@dataclass(frozen=True)
class QuasiStaticResult:
    """What ``quasi_static_result`` found: a status, and the solution where it converged.

    Attributes
    ----------
    status : str  one of RING_STATUSES: ``"converged"``; ``"max_iterations"`` (the ring Newton ran out of
        iterations at a step of the speed continuation); ``"singular_jacobian"`` (its Jacobian was singular with a
        ball in inner contact); ``"non_finite"`` (a ring residual was not finite)
    message : str  where it stopped and what was asked for ("" when converged): the ``QuasiStaticError`` message
    iterations : int  outer Newton iterations taken
    solution : QuasiStaticSolution or None  None unless converged
    """

    status: str
    message: str
    iterations: int
    solution: QuasiStaticSolution | None = None

    @property
    def converged(self) -> bool:
        return self.status == "converged"

    def unwrap(self) -> QuasiStaticSolution:
        """The solution; raises QuasiStaticError with ``message`` unless converged."""
        if not self.converged:
            raise QuasiStaticError(self.message)
        return self.solution


def _groove_separation(bearing: Bearing, psi, q):
    delta_a, delta_r, theta = q
    A1 = bearing.BD * math.sin(bearing.contact_angle) + delta_a + bearing.inner_centre_radius * theta * np.cos(psi)
    A2 = bearing.BD * math.cos(bearing.contact_angle) - bearing.radial_clearance + delta_r * np.cos(psi)
    return A1, A2  # Eq. (4) (the printed "i theta cos theta_k" is R_i theta cos psi_k)


def static_rigid_ring(bearing: Bearing, axial_load: float, radial_load: float, n_balls_azimuth=None,
                      tol: float = 1e-10) -> tuple[float, float]:
    """Static rigid-ring solution with the series Hertz constant (total approach), theta = 0.

    delta_k = |A_k| - BD, Q_k = K delta_k^1.5 along A_k (Harris & Kotzalas 2007 Vol. 1 ch. 7; the omega -> 0
    limit of Eqs. (1)-(14), reference §3.4 and §3.5(b)). Used as the start of the continuation.

    Returns
    -------
    (delta_a, delta_r) [m]
    """
    K = bearing_hertz_constants(bearing).k_total
    psi = _azimuths(bearing, 0.0) if n_balls_azimuth is None else n_balls_azimuth
    a0 = bearing.contact_angle
    if axial_load > 0:
        Qa = axial_load / (bearing.n_balls * max(math.sin(a0), 0.05))
        q = np.array([(Qa / K) ** (2 / 3) / max(math.sin(a0), 0.05), 0.0])
    else:
        Qr = 5 * radial_load / bearing.n_balls
        q = np.array([0.0, (Qr / K) ** (2 / 3) + bearing.radial_clearance])

    def residual(q):
        A1, A2 = _groove_separation(bearing, psi, (q[0], q[1], 0.0))
        A = np.hypot(A1, A2)
        Q = K * np.maximum(A - bearing.BD, 0.0) ** 1.5
        return np.array([axial_load - np.sum(Q * A1 / A), radial_load - np.sum(Q * A2 / A * np.cos(psi))])

    scale = max(axial_load, radial_load, 1.0)
    r = residual(q)
    for _ in range(200):
        if np.max(np.abs(r)) < tol * scale:
            break
        J = np.empty((2, 2))
        for j in range(2):
            dq = np.zeros(2)
            dq[j] = 1e-10
            J[:, j] = (residual(q + dq) - r) / 1e-10
        try:
            step = -np.linalg.solve(J, r)
        except np.linalg.LinAlgError:
            step = np.array([1e-6 if axial_load > 0 else 0.0, 1e-6 if radial_load > 0 else 0.0])
        step *= min(1.0, 5e-6 / max(np.max(np.abs(step)), 1e-300))
        t = 1.0
        while t > 1e-4:
            rn = residual(q + t * step)
            if np.linalg.norm(rn) < np.linalg.norm(r):
                break
            t *= 0.5
        q, r = q + t * step, rn
    return float(q[0]), float(q[1])


def speed_limit_error(bearing: Bearing, speed_rpm: float) -> str | None:
    """The error message for a speed beyond ``MAX_NDM`` (n dm, [rev/min mm]), else None."""
    ndm = speed_rpm * bearing.pitch_diameter * 1e3
    if ndm <= MAX_NDM:
        return None
    return (f"speed_rpm: {speed_rpm:g} rpm is n dm = {ndm:.3g} mm rpm for {bearing.name}, beyond the {MAX_NDM:.0e} "
            f"the quasi-static solver represents (the fastest bearings run at ~3.5e6); at most "
            f"{MAX_NDM / (bearing.pitch_diameter * 1e3):.0f} rpm")


def _azimuths(bearing: Bearing, first_ball_azimuth: float) -> np.ndarray:
    return first_ball_azimuth + 2 * math.pi * np.arange(bearing.n_balls) / bearing.n_balls


def solve_quasi_static(bearing: Bearing, speed_rpm: float, axial_load: float, radial_load: float, *,
                       moment: float | None = None, race_control: str = "outer", gyro_sign: str = "harris",
                       first_ball_azimuth: float = 0.0, tol: float = 1e-9, max_iter: int = 50,
                       ) -> QuasiStaticSolution:
    """The converged high-speed quasi-static state: ``quasi_static_result(...).unwrap()``.

    Parameters as ``quasi_static_result``. Returns the QuasiStaticSolution; raises QuasiStaticError (with the
    result's message) if the ring equilibrium was not found.
    """
    return quasi_static_result(bearing, speed_rpm, axial_load, radial_load, moment=moment, race_control=race_control,
                               gyro_sign=gyro_sign, first_ball_azimuth=first_ball_azimuth, tol=tol,
                               max_iter=max_iter).unwrap()


def quasi_static_result(bearing: Bearing, speed_rpm: float, axial_load: float, radial_load: float, *,
                        moment: float | None = None, race_control: str = "outer", gyro_sign: str = "harris",
                        first_ball_azimuth: float = 0.0, tol: float = 1e-9, max_iter: int = 50,
                        ) -> QuasiStaticResult:
    """Solve the high-speed quasi-static state (Qin 2020 Eqs. (1)-(14), corrected; reference §3.3).

    Parameters
    ----------
    bearing : Bearing
    speed_rpm : float
        Inner-ring speed [rev/min], >= 0; outer ring fixed.
    axial_load, radial_load : float
        F_a (along +z) and F_r (towards psi = 0) on the inner ring [N], >= 0, not both zero.
    moment : float, optional
        Moment on the inner ring [N m]. If given, the tilt theta is solved (Eq. (14), third line);
        otherwise theta = 0 is held (a restrained mounting) and the reaction moment is reported.
    race_control : {"outer", "equal"}
    gyro_sign : {"harris", "absolute"}
    first_ball_azimuth : float  psi_0 [rad]
    tol : float
        Stop when every ring residual is below tol * max(F_a, F_r) [N].
    max_iter : int
        Outer Newton iterations per step of the speed continuation.

    Returns
    -------
    QuasiStaticResult
        Its status says whether the ring equilibrium was found (failures are values: nothing is raised for them;
        invalid arguments raise ValueError).
    """
    for name, v in (("speed_rpm", speed_rpm), ("axial_load", axial_load), ("radial_load", radial_load)):
        if not (isinstance(v, int | float) and math.isfinite(v) and v >= 0):
            raise ValueError(f"{name}: must be a finite number >= 0, got {v!r}")
    if axial_load == 0 and radial_load == 0:
        raise ValueError("axial_load, radial_load: at least one load must be > 0")
    msg = speed_limit_error(bearing, speed_rpm)
    if msg:
        raise ValueError(msg)
    c = _constants(bearing, race_control, gyro_sign)
    psi = _azimuths(bearing, first_ball_azimuth)
    free_tilt = moment is not None
    omega_target = speed_rpm * 2 * math.pi / 60
    scale = max(axial_load, radial_load)
    # The balls' equilibria are solved to ~1e-12 N each (_newton_balls, less at speed), so the ring residual cannot
    # reliably go below ~n_balls x 1e-11 N: a floor that only binds for loads under ~0.1 N (a vanishing load).
    res_tol = max(tol * scale, bearing.n_balls * 1e-11)

    da, dr = static_rigid_ring(bearing, axial_load, radial_load, psi)
    q = np.array([da, dr, 0.0])
    A1, A2 = _groove_separation(bearing, psi, q)
    X1, X2 = _static_guess(c, A1, A2, 0.0)
    active = [0, 1, 2] if free_tilt else [0, 1]
    fd = np.array([1e-9, 1e-9, 1e-7])
    Ri, lam_i, f_i = bearing.inner_centre_radius, c.lam_i, bearing.f_i
    target_moment = moment if free_tilt else 0.0

    def ring_residual(q, omega, X1, X2):
        A1, A2 = _groove_separation(bearing, psi, q)
        X1n, X2n, t, st = _newton_balls(c, A1, A2, omega, X1, X2)
        cp = np.cos(psi)
        r = np.array([
            axial_load - np.sum(t["F1"]),  # Eq. (14), axial line
            radial_load - np.sum(t["F2"] * cp),  # Eq. (14), radial line, sign corrected
            target_moment - np.sum((t["F1"] * Ri + lam_i * f_i * t["M_g"]) * cp),  # Eq. (14), moment line
        ])
        return r, X1n, X2n, t, st

    speeds = [0.0] + (list(_continuation_speeds(omega_target)) if omega_target > 0 else [])

    def where(omega):  # the step of the continuation and what was asked for
        step = f"{omega * 60 / (2 * math.pi):.0f} rpm" if omega > 0 else "the static (0 rpm) start"
        return (f"{step} on the way to {speed_rpm:g} rpm (Fa = {axial_load:g} N, Fr = {radial_load:g} N, "
                f"{bearing.name})")

    iterations = 0
    failure = None  # (status, message): where the ring Newton stopped short
    for omega in speeds:
        if omega > 0:
            A1, A2 = _groove_separation(bearing, psi, q)
            g1, g2 = _static_guess(c, A1, A2, omega)
            _, _, t0 = _ball_terms(c, A1, A2, X1, X2, omega)
            free = t0["delta_o"] <= 0
            X1, X2 = np.where(free, g1, X1), np.where(free, g2, X2)
        r, X1, X2, terms, status = ring_residual(q, omega, X1, X2)
        for _ in range(max_iter):
            if not np.all(np.isfinite(r[active])):
                failure = ("non_finite", f"non-finite ring residual at {where(omega)}")
                break
            if np.max(np.abs(r[active[:2]])) < res_tol and (not free_tilt or abs(r[2]) < res_tol * 1e-2):
                break
            iterations += 1
            J = np.zeros((3, 3))
            for j in active:
                dq = np.zeros(3)
                dq[j] = fd[j]
                rj = ring_residual(q + dq, omega, X1, X2)[0]
                J[:, j] = (rj - r) / fd[j]
            Ja = J[np.ix_(active, active)]
            try:
                step_a = -np.linalg.solve(Ja, r[active])
            except np.linalg.LinAlgError:
                if np.any(np.asarray(terms["Q_i"]) > 0):
                    failure = ("singular_jacobian", f"singular ring Jacobian at {where(omega)}")
                    break
                # No ball touches the inner ring: a small load that F_c has lifted off. Move the ring towards the
                # load by 1 um and look again (the Newton step above is undefined without a contact).
                q = q + np.array([1e-6 if axial_load > 0 else 0.0, 1e-6 if radial_load > 0 else 0.0, 0.0])
                r, X1, X2, terms, status = ring_residual(q, omega, X1, X2)
                continue
            step = np.zeros(3)
            step[active] = step_a
            # Damping (reference §3.3): at most 5 um and 1 mrad, then backtrack until |r| decreases.
            lim = max(np.max(np.abs(step[:2])) / 5e-6, abs(step[2]) / 1e-3, 1.0)
            step /= lim
            t = 1.0
            rn0 = np.linalg.norm(r[active] / np.array([1, 1, 1e-2])[active])
            while True:
                rn, X1n, X2n, tn, stn = ring_residual(q + t * step, omega, X1, X2)
                if np.linalg.norm(rn[active] / np.array([1, 1, 1e-2])[active]) < rn0 or t < 1e-3:
                    break
                t *= 0.5
            q, r, X1, X2, terms, status = q + t * step, rn, X1n, X2n, tn, stn
        else:
            failure = ("max_iterations", f"ring equilibrium not found at {where(omega)} after {max_iter} iterations "
                                         f"(residual {np.max(np.abs(r[active])):.3g} N)")
        if failure is not None:
            return QuasiStaticResult(status=failure[0], message=failure[1], iterations=iterations)
    balls = BallState(X1=X1, X2=X2, status=status, **terms)
    cp = np.cos(psi)
    reaction_moment = float(np.sum((balls.F1 * Ri + lam_i * f_i * balls.M_g) * cp))
    cage = float(np.mean(balls.orbit_ratio))
    fr = speed_rpm / 60
    ftf = fr * cage
    bsf = fr * float(np.mean(np.abs(balls.spin_ratio)))
    freqs = {"shaft": fr, "ftf": ftf, "bpfo": bearing.n_balls * ftf, "bpfi": bearing.n_balls * (fr - ftf),
             "bsf": bsf, "two_bsf": 2 * bsf}
    hz = bearing_hertz_constants(bearing)
    ei = contact_ellipse(balls.Q_i, hz.inner, hz.e_prime)
    eo = contact_ellipse(balls.Q_o, hz.outer, hz.e_prime)
    with np.errstate(divide="ignore", invalid="ignore"):
        rc = (balls.Q_o * eo["a"] * eo["second_kind"] * np.cos(balls.alpha_i - balls.alpha_o)
              / (balls.Q_i * ei["a"] * ei["second_kind"]))
        slip = 2 * np.abs(balls.M_g) / (bearing.ball_diameter * balls.Q_o)
    notes = []
    if race_control == "outer" and speed_rpm > 0 and np.any(rc[balls.Q_i > 0] <= 1):
        notes.append("Harris' criterion does not support outer-raceway control at every loaded ball; "
                     "consider race_control='equal'")
    return QuasiStaticResult(status="converged", message="", iterations=iterations, solution=QuasiStaticSolution(
        bearing=bearing, speed_rpm=float(speed_rpm), axial_load=float(axial_load), radial_load=float(radial_load),
        race_control=race_control, gyro_sign=gyro_sign, axial_displacement=float(q[0]),
        radial_displacement=float(q[1]), tilt=float(q[2]), moment=float(moment) if free_tilt else reaction_moment,
        azimuth=psi, balls=balls, cage_speed_ratio=cage, frequencies_hz=freqs, race_control_ratio=rc,
        gyro_slip_ratio=slip, residual_n=float(np.max(np.abs(r[active[:2]]))), iterations=iterations,
        notes=tuple(notes),
    ))


def ball_force_table(bearing: Bearing, speed_rpm: float, A1_grid, A2_grid, *, race_control: str = "outer",
                     gyro_sign: str = "harris") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Tabulate the ball-equilibrium forces on the inner ring over a grid of groove-centre separations.

    F1(A1, A2) = Q_i sin(a_i) - (lambda_i M_g/D) cos(a_i) (axial), F2 = Q_i cos(a_i) + (lambda_i M_g/D)
    sin(a_i) (radial): the ball's contribution to Eq. (14), which the 3-DOF ring model of reference
    §3.5 interpolates in its right-hand side. At speed 0 it is the static Hertz law.

    Parameters
    ----------
    A1_grid : (n1,) [m], A2_grid : (n2,) [m]  increasing

    Returns
    -------
    F1, F2 : (n1, n2) [N]; status : (n1, n2) int8 (0 converged)
    """
    a1g, a2g = np.asarray(A1_grid, float), np.asarray(A2_grid, float)
    A1, A2 = np.meshgrid(a1g, a2g, indexing="ij")
    kw = dict(race_control=race_control, gyro_sign=gyro_sign)
    # Speed continuation for the centre point only, then Newton at full speed for the whole grid from its ball
    # position (the ball centre barely moves across a table of a few tens of um): ~8x faster than continuing
    # every point, and it also converges where continuation stalls near contact loss. Points that still fail are
    # retried with continuation.
    centre = ball_equilibrium(bearing, a1g[len(a1g) // 2:len(a1g) // 2 + 1], a2g[len(a2g) // 2:len(a2g) // 2 + 1],
                              speed_rpm, **kw)
    s = ball_equilibrium(bearing, A1, A2, speed_rpm, X0=(np.full(A1.shape, centre.X1[0]),
                                                         np.full(A1.shape, centre.X2[0])), **kw)
    F1, F2, status = s.F1.copy(), s.F2.copy(), s.status.copy()
    bad = status != CONVERGED
    if np.any(bad):
        r = ball_equilibrium(bearing, A1[bad], A2[bad], speed_rpm, **kw)
        F1[bad], F2[bad], status[bad] = r.F1, r.F2, r.status
    return F1, F2, status


def gyroscopic_torque_balance(bearing: Bearing, solution: QuasiStaticSolution) -> tuple[np.ndarray, np.ndarray]:
    """y-components of the friction-couple torque on each ball and of the torque steady precession requires.

    Friction forces of Eq. (5) at the contact points give -M_g y (reference §3.2); Euler's equation for a
    ball spinning at omega_R e, e = cos(beta) z - sin(beta) x, carried round at omega_m z, needs
    Omega_m x J omega_b = -J omega_m omega_R sin(beta) y. They agree only with the signed M_g.

    Returns
    -------
    friction_torque, required_torque : (z,) [N m]
    """
    b = solution.balls
    omega = solution.speed_rpm * 2 * math.pi / 60
    D = bearing.ball_diameter
    lam_i, lam_o = (0.0, 2.0) if solution.race_control == "outer" else (1.0, 1.0)
    # r x F at each contact, written out from the force directions of Eq. (5).
    ao, ai = b.alpha_o, b.alpha_i
    ro = np.stack([D / 2 * np.cos(ao), np.zeros_like(ao), D / 2 * np.sin(ao)])  # (x, y, z)
    ri = -np.stack([D / 2 * np.cos(ai), np.zeros_like(ai), D / 2 * np.sin(ai)])
    Fo = lam_o * b.M_g / D * np.stack([-np.sin(ao), np.zeros_like(ao), np.cos(ao)])
    Fi = lam_i * b.M_g / D * np.stack([np.sin(ai), np.zeros_like(ai), -np.cos(ai)])
    torque = np.cross(ro, Fo, axis=0) + np.cross(ri, Fi, axis=0)
    e = np.stack([-np.sin(b.beta), np.zeros_like(b.beta), np.cos(b.beta)])
    w_ball = b.spin_ratio * omega * e
    Om = np.stack([np.zeros_like(ao), np.zeros_like(ao), b.orbit_ratio * omega])
    required = np.cross(Om, bearing.ball_inertia * w_ball, axis=0)
    return torque[1], required[1]
