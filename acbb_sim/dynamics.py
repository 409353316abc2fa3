"""Inner-ring dynamics of a faulty ball bearing and its integrators.

Models (``MODELS``):

``high_speed`` (default)
    The corrected model of the shared physics reference §3.5: inner ring with three translational DOF
    (x, y radial, z axial), outer ring fixed. Ball k, at cage-prescribed azimuth psi_k(t), sees the groove-
    centre separation A1k = BD sin(a0) + z, A2k = BD cos(a0) - c_r + x cos(psi_k) + y sin(psi_k) (Eq. (4)),
    reduced by the defect drop h_k along the line of centres. Its force on the ring is the *quasi-static
    ball equilibrium* F1(A1, A2), F2(A1, A2) at the running speed (Eqs. (1)-(13) with centrifugal force and
    gyroscopic moment, corrected), so time-varying contact angles enter exactly::

        m x'' + c x' + sum_k F2k cos(psi_k) = W_x
        m y'' + c y' + sum_k F2k sin(psi_k) = W_y
        m z'' + c z' + sum_k F1k            = W_z

    F comes from two approximations of the quasi-static ball force at the running speed. Near the operating
    point, where every ball outside a defect is, a polynomial fit (``_force_fit``: u = K_i^(2/3) delta_i,
    sin(alpha_i), cos(alpha_i) in A1, A2; F = u^1.5 (sin, cos)) that matches the ball equilibrium to 1e-6 of the
    largest force or is not used. Elsewhere, a table over (A1, A2) interpolated linearly in A1 and with a C1
    Catmull-Rom cubic in A2 (bilinear interpolation of a correction to the static law left a ripple of
    ~0.6 m/s^2 rms in a healthy 30 krpm signal). The 97 x 97 table alone puts 1.2-1.6 % of rms error into a
    30 krpm, 0.1 mm defect signal (against the same simulation with a 769 x 769 table); with the fit it is
    3e-5 (tests/test_dynamics.py::test_force_fit_converged_signal).
``original``
    The same ring model with the static Hertz law only (no centrifugal or gyroscopic effect): the paper's
    "original model", and the omega -> 0 limit of ``high_speed``.
``qin2020_as_printed``
    Eqs. (17)-(19) of Qin et al. 2020 literally: 2 DOF (x, y), K = K_i (inner contact only) applied to the
    total approach delta_k = (x cos psi_k + y sin psi_k - h_k - c_r) cos alpha_ik, F_c added to the ring force
    of every loaded ball, no axial DOF (the axial preload loads no ball), alpha_ik(psi) taken from the quasi-
    static solution. Physically flawed (reference §0 item 2); kept to reproduce the paper.

Integration: classical RK4 on a non-uniform grid of step boundaries. The coarse grid is uniform at the
internal rate ``fs_int`` (an integer multiple of the output rate, so output samples cost nothing); the
analytically known defect entry/exit times of every ball are inserted as step boundaries and the windows
are filled with fine steps (``dt_fine``). A uniform grid is the paper's fixed-step RK4. Ball angles are
prescribed, so the windows are known before integrating (shared physics PERFORMANCE.md). With
``step_rule="long"`` (what the simulator uses) the steps between windows span several recording intervals once an
impact's ringing has died away (``long_step_rule``), and the recorded states inside them come from the step's
quintic Hermite interpolant; the error stays below 1e-3 of the signal against a fine-step reference
(scripts/bench_simulator.py).

The recorded acceleration is the mean over each coarse interval, (v(t_j+1) - v(t_j))/dt: exact whatever
the sub-steps, and a box-car anti-alias pre-filter before resampling to the output rate.

Failures are values: a non-finite or diverging state ends that simulation with a status code.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass, field

import numba
import numpy as np

from .bearing import Bearing
from .defects import DefectSpec, contact_radii, excitation_table
from .hertz import bearing_hertz_constants
from .quasi_static import QuasiStaticSolution, ball_force_table, static_rigid_ring

__all__ = [
    "MODELS",
    "RingParams",
    "SimulationSetup",
    "build_setup",
    "integrate",
    "integrate_batch",
    "ReferenceRHS",
    "ButcherTableau",
    "RK4",
    "explicit_rk_step",
    "solve_ivp_reference",
    "STATUS_OK",
    "STATUS_NON_FINITE",
    "STATUS_DIVERGED",
]

MODELS = ("high_speed", "original", "qin2020_as_printed")
_MODEL_CODE = {"high_speed": 0, "original": 1, "qin2020_as_printed": 2}
_DEFECT_CODE = {"none": 0, "outer_race": 1, "inner_race": 2, "ball": 3}
STATUS_OK, STATUS_NON_FINITE, STATUS_DIVERGED = 0, 2, 3
STATUS_NAMES = {STATUS_OK: "ok", STATUS_NON_FINITE: "non_finite", STATUS_DIVERGED: "diverged"}
# Fine RK4 steps per defect transit (``steps_per_transit_for``): 20 for the paper's uncapped drop (reference §3.5(c):
# >= 20), 10 with a geometric cap. With a step boundary on the defect's centre line, 6-80 steps give the same error
# against a fine-step reference for capped profiles (30 krpm, 0.1 mm: 1.4e-5 at 6, 1.9e-5 at 10 and 20; the coarse
# steps' floor), whose drop grows as s^2 / 2R from each edge; the uncapped spline of the paper needs more (10 krpm,
# 0.1 mm: 3.0e-3 at 20, 1.3e-2 at 10; measured 2026-12-22, data format 7, docs/experiments.md).
DEFAULT_STEPS_PER_TRANSIT = 20
CAPPED_STEPS_PER_TRANSIT = 10
AUTO_STEPS_PER_TRANSIT = 0  # the option's value for "by the cap": CAPPED_STEPS_PER_TRANSIT, or the default without
_DIVERGENCE_LIMIT = 1e-3  # [m] a ring displacement of 1 mm means the integration has blown up
STEP_RULES = ("fixed", "long")
# The long-step rule (``long_step_rule``), chosen by measurement (scripts/bench_simulator.py): the largest |lambda| h
# of a long RK4 step with impacts in the signal and without (a healthy bearing, whose smooth rolling vibration is all
# there is, so the same absolute error is a larger share), and the ringing that must have died away after an impact
# before long steps resume [time constants]. RK4 is stable up to |lambda| h = 2.78 on the negative real axis and 2.83
# on the imaginary one.
LONG_STEP_LAMBDA_H = 1.2
HEALTHY_LAMBDA_H = 0.6
RING_DOWN_TIME_CONSTANTS = 5.0
# Inside the ring-down, once this many time constants have passed, steps of two recording intervals (where the rule
# allows m >= 2): worst error 4.6e-4 against 2.8e-4 without, at 0.5 time constants 6.7e-4, at 0 1.0e-3 (qin2020,
# 10 krpm, 0.1 mm OR); it is what makes 30 krpm faster, whose impacts come every 3.2 time constants (2026-12-22,
# data format 7, docs/experiments.md).
RING_PAIR_TIME_CONSTANTS = 1.0
# The ball-force tolerance of the speed lattice the simulator uses (``force_speed_lattice``): worst signal change
# 2.7e-5 with a defect, 5.7e-4 for a healthy 30 krpm bearing (scripts/bench_simulator.py).
FORCE_TOLERANCE = 1e-5

# Degrees (+1) of the polynomial force fit in A1 and A2 (``_force_fit``); fixed, so the kernel's Horner is unrolled.
FIT_N1, FIT_N2 = 4, 12
_FIT_NC = 3 * FIT_N2  # coefficients per A1 power: u, sin(alpha_i), cos(alpha_i), each a polynomial in A2
# LLVM may reassociate sums and contract a*b+c into FMAs in the kernel, which lets it vectorise the loops over
# balls; no flag that assumes finite values ('nnan', 'ninf'), so the non-finite checks stay.
_FASTMATH = {"reassoc", "contract"}

# Slots of the float64 vector the compiled kernel reads (``RingParams.to_vector``): private to this module, which
# alone reads it by position; everything else uses the names of ``RingParams``.
(_I_M, _I_C, _I_WX, _I_WY, _I_WZ, _I_A10, _I_A20, _I_BD, _I_K, _I_Z, _I_MODEL, _I_DKIND, _I_PHOFF, _I_PHRATE, _I_THD,
 _I_BALL, _I_SPIN, _I_SPIN0, _I_COUPLE, _I_T1MIN, _I_T1D, _I_T2MIN, _I_T2D, _I_CR, _I_FC, _I_X0, _I_Y0, _I_Z0, _I_VX0,
 _I_VY0, _I_VZ0, _I_NTAB, _I_N1, _I_N2, _I_FIT, _I_FC1, _I_FH1, _I_FC2, _I_FH2, _I_FOFF) = range(40)
_N_PARAMS = 40


@dataclass(frozen=True)
class RingParams:
    """The scalar parameters of one ring simulation, by name (what the compiled kernel reads as a vector).

    ``to_vector`` packs them into the (40,) float64 vector of the kernel (``from_vector`` unpacks one); the slot of
    each field is a private constant of this module. Change a field with ``dataclasses.replace``, e.g.
    ``replace(setup.params, y0=(0.0, y + 2e-7, z, 0.0, 0.0, 0.0))``.

    Attributes
    ----------
    ring_mass : float  m, inner ring and shaft [kg]
    damping : float  c, ring support damping, the same for each DOF [N s/m]
    load_x, load_y, load_z : float  external load W on the ring [N] (y: radial load, z: axial load)
    groove_separation_axial, groove_separation_radial : float  A10 = BD sin(a0), A20 = BD cos(a0) - c_r, the
        unloaded groove-centre separation at zero ring displacement [m] (Eq. (4))
    groove_centre_distance : float  BD = (f_i + f_o - 1) D, their distance with both contacts just touching [m]
    contact_stiffness : float  K of the ring's Hertz law: K_i (``qin2020_as_printed``) or the series K [N/m^1.5]
    n_balls : int  z
    model : str  one of MODELS
    defect_kind : str  ``"none"``, ``"outer_race"``, ``"inner_race"`` or ``"ball"``
    defect_phase_offset : float  race defect: the ball phase of the defect entry relative to the cage angle [rad]
    defect_phase_rate : float  race defect: its rate, -omega on the inner race, 0 on the outer [rad/s] (Eq. (16))
    defect_arc : float  angular extent of the defect on its track (race) or on the ball [rad]
    defect_ball : int  ball defect: the index of the faulty ball
    spin_rate : float  ball defect: ball spin rate [rad/s]
    spin_angle0 : float  ball defect: spin angle of the defect entry at t = 0 [rad]
    coupling : bool  the paper's coupling of the drops of neighbouring balls (Eq. (16), second line)
    radial_clearance : float  c_r [m] (``qin2020_as_printed``)
    centrifugal_force : float  F_c added to every loaded ball's force (``qin2020_as_printed``) [N]
    y0 : (6,) tuple of float  initial state x, y, z [m], vx, vy, vz [m/s]
    n_table : int  points of each defect drop table (``SimulationSetup.defect_tables``)
    table_a1_start, table_a1_step, table_a2_start, table_a2_step : float  the force table's (A1, A2) grid [m]
    table_shape : (2,) tuple of int  (n1, n2), the force table's shape
    fit_used : bool  ``high_speed``: the polynomial force fit serves inside its box (``_force_fit``)
    fit_a1_centre, fit_a2_centre : float  centre of the fit's box [m]
    fit_a1_inv_half_width, fit_a2_inv_half_width : float  1 / its half-widths [1/m]
    fit_offset : int  where the fit's coefficients start in ``SimulationSetup.force_poly``
    """

    ring_mass: float
    damping: float
    load_x: float
    load_y: float
    load_z: float
    groove_separation_axial: float
    groove_separation_radial: float
    groove_centre_distance: float
    contact_stiffness: float
    n_balls: int
    model: str
    radial_clearance: float
    y0: tuple[float, float, float, float, float, float]
    n_table: int
    defect_kind: str = "none"
    defect_phase_offset: float = 0.0
    defect_phase_rate: float = 0.0
    defect_arc: float = 0.0
    defect_ball: int = 0
    spin_rate: float = 0.0
    spin_angle0: float = 0.0
    coupling: bool = False
    centrifugal_force: float = 0.0
    table_a1_start: float = 0.0
    table_a1_step: float = 1.0
    table_a2_start: float = 0.0
    table_a2_step: float = 1.0
    table_shape: tuple[int, int] = (2, 2)
    fit_used: bool = False
    fit_a1_centre: float = 0.0
    fit_a1_inv_half_width: float = 0.0
    fit_a2_centre: float = 0.0
    fit_a2_inv_half_width: float = 0.0
    fit_offset: int = 0

    def __post_init__(self):
        if self.model not in _MODEL_CODE:
            raise ValueError(f"model: must be one of {MODELS}, got {self.model!r}")
        if self.defect_kind not in _DEFECT_CODE:
            raise ValueError(f"defect_kind: must be one of {tuple(_DEFECT_CODE)}, got {self.defect_kind!r}")
        if len(self.y0) != 6:
            raise ValueError(f"y0: must hold 6 numbers (x, y, z, vx, vy, vz), got {len(self.y0)}")

    def to_vector(self) -> np.ndarray:
        """The kernel's parameter vector: (40,) float64."""
        p = np.zeros(_N_PARAMS)
        p[_I_M], p[_I_C] = self.ring_mass, self.damping
        p[_I_WX], p[_I_WY], p[_I_WZ] = self.load_x, self.load_y, self.load_z
        p[_I_A10], p[_I_A20], p[_I_BD] = (self.groove_separation_axial, self.groove_separation_radial,
                                          self.groove_centre_distance)
        p[_I_K], p[_I_Z], p[_I_MODEL] = self.contact_stiffness, self.n_balls, _MODEL_CODE[self.model]
        p[_I_DKIND] = _DEFECT_CODE[self.defect_kind]
        p[_I_PHOFF], p[_I_PHRATE], p[_I_THD] = self.defect_phase_offset, self.defect_phase_rate, self.defect_arc
        p[_I_BALL], p[_I_SPIN], p[_I_SPIN0] = self.defect_ball, self.spin_rate, self.spin_angle0
        p[_I_COUPLE] = 1.0 if self.coupling else 0.0
        p[_I_T1MIN], p[_I_T1D] = self.table_a1_start, self.table_a1_step
        p[_I_T2MIN], p[_I_T2D] = self.table_a2_start, self.table_a2_step
        p[_I_CR], p[_I_FC] = self.radial_clearance, self.centrifugal_force
        p[_I_X0:_I_VZ0 + 1] = self.y0
        p[_I_NTAB], (p[_I_N1], p[_I_N2]) = self.n_table, self.table_shape
        p[_I_FIT] = 1.0 if self.fit_used else 0.0
        p[_I_FC1], p[_I_FH1] = self.fit_a1_centre, self.fit_a1_inv_half_width
        p[_I_FC2], p[_I_FH2] = self.fit_a2_centre, self.fit_a2_inv_half_width
        p[_I_FOFF] = self.fit_offset
        return p

    @classmethod
    def from_vector(cls, p: np.ndarray) -> RingParams:
        """The record of a kernel parameter vector p (40,) (the inverse of ``to_vector``)."""
        p = np.asarray(p, dtype=np.float64)
        if p.shape != (_N_PARAMS,):
            raise ValueError(f"p: must have shape ({_N_PARAMS},), got {p.shape}")
        models, kinds = {v: k for k, v in _MODEL_CODE.items()}, {v: k for k, v in _DEFECT_CODE.items()}
        f = [float(v) for v in p]
        return cls(
            ring_mass=f[_I_M], damping=f[_I_C], load_x=f[_I_WX], load_y=f[_I_WY], load_z=f[_I_WZ],
            groove_separation_axial=f[_I_A10], groove_separation_radial=f[_I_A20], groove_centre_distance=f[_I_BD],
            contact_stiffness=f[_I_K], n_balls=int(f[_I_Z]), model=models[int(f[_I_MODEL])],
            radial_clearance=f[_I_CR], y0=tuple(f[_I_X0:_I_VZ0 + 1]), n_table=int(f[_I_NTAB]),
            defect_kind=kinds[int(f[_I_DKIND])], defect_phase_offset=f[_I_PHOFF], defect_phase_rate=f[_I_PHRATE],
            defect_arc=f[_I_THD], defect_ball=int(f[_I_BALL]), spin_rate=f[_I_SPIN], spin_angle0=f[_I_SPIN0],
            coupling=f[_I_COUPLE] > 0.5, centrifugal_force=f[_I_FC], table_a1_start=f[_I_T1MIN],
            table_a1_step=f[_I_T1D], table_a2_start=f[_I_T2MIN], table_a2_step=f[_I_T2D],
            table_shape=(int(f[_I_N1]), int(f[_I_N2])), fit_used=f[_I_FIT] > 0.5, fit_a1_centre=f[_I_FC1],
            fit_a1_inv_half_width=f[_I_FH1], fit_a2_centre=f[_I_FC2], fit_a2_inv_half_width=f[_I_FH2],
            fit_offset=int(f[_I_FOFF]))


@dataclass(frozen=True)
class SimulationSetup:
    """Everything one simulation needs: its named parameters and the arrays of the compiled kernel's input.

    Attributes
    ----------
    params : RingParams  the scalar parameters, by name
    vector : (40,) float64  ``params.to_vector()``, what the kernel reads (packed once, derived: not an argument)
    grid : (n_steps + 1,) float64  step boundaries [s], starting at 0
    record : (n_steps + 1,) bool  True at the coarse (uniform, internal-rate) boundaries
    edge : (n_steps + 1,) bool  True at defect-window entries and exits (where the drop may jump)
    dense : (n_steps + 1,) bool  True at recorded points inside a long step (not step boundaries; ``_time_grid``)
    cage_t, cage_psi : (n_knots,) piecewise-linear cage angle psi_c(t) [s], [rad] (slip jitter)
    defect_tables : (2, n_table) float64  h_eff(s) on linspace(0, L, n_table) [m]; row 0 is used on the
        outer race (and for race defects), row 1 when a ball defect meets the inner race
    ball_gate : (n_gate,) float64  share of the ball defect's drop at each of its race contacts, indexed by the spin
        half-turn ``n = floor(theta / pi)`` (``_ball_gate``); empty: the full drop at every contact
    force_table : (n1, n2, 2) float64  high-speed ball force (F1, F2) [N] on the (A1, A2) grid
    force_poly : (n1 n2 16 [+ FIT_N1 3 FIT_N2],) float64  ``_force_poly(force_table)``, the kernel's per-cell
        interpolation coefficients, followed by the coefficients of ``_force_fit`` where the fit is used
        (``params.fit_used``; they start at ``params.fit_offset``)
    alpha_table : (n_alpha,) float64  alpha_i(psi) over one revolution for ``qin2020_as_printed`` [rad]
    dt_coarse : float  [s];  settle_time : float  [s] (dropped from the output)
    model : str;  windows : (n_w, 2) defect windows [s] (for plots and tests)
    """

    params: RingParams
    grid: np.ndarray
    record: np.ndarray
    edge: np.ndarray
    dense: np.ndarray
    cage_t: np.ndarray
    cage_psi: np.ndarray
    defect_tables: np.ndarray
    ball_gate: np.ndarray
    force_table: np.ndarray
    force_poly: np.ndarray
    alpha_table: np.ndarray
    dt_coarse: float
    settle_time: float
    model: str
    windows: np.ndarray
    vector: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        object.__setattr__(self, "vector", self.params.to_vector())

    @property
    def n_steps(self) -> int:
        """Grid intervals (the recorded points inside long steps count as boundaries here)."""
        return len(self.grid) - 1

    @property
    def n_rk_steps(self) -> int:
        """RK4 steps the kernel takes."""
        return len(self.grid) - 1 - int(np.count_nonzero(self.dense))


# ----------------------------------------------------------------------------------------------
# Compiled kernel. One definition of the right-hand side; ``ReferenceRHS`` is an independent NumPy
# transcription used by the tests and by solve_ivp.

@numba.njit(cache=True, inline="always", fastmath=_FASTMATH)
def _cage_angle(t, ct, cp, ptr):
    n = ct.shape[0]
    while ptr < n - 2 and t > ct[ptr + 1]:
        ptr += 1
    w = (t - ct[ptr]) / (ct[ptr + 1] - ct[ptr])
    return cp[ptr] + w * (cp[ptr + 1] - cp[ptr]), ptr


@numba.njit(cache=True, inline="always", fastmath=_FASTMATH)
def _interp_table(tab, pos):
    # linear interpolation of tab at fractional index pos in [0, n-1]
    n = tab.shape[0]
    i = int(pos)
    if i >= n - 1:
        return tab[n - 1]
    if i < 0:
        return tab[0]
    w = pos - i
    return tab[i] * (1.0 - w) + tab[i + 1] * w


@numba.njit(cache=True, inline="always", fastmath=_FASTMATH)
def _kinematics(t, p, ct, cp, ptr, dtab, gate, ck, sk, cb, sb, hb):
    """Ball positions and defect drops at time t: cos/sin(psi_k) into cb, sb and h_k into hb; returns ptr.

    They depend on t only, so an RK4 step needs them three times (start, middle, end), not four.
    """
    psi_c, ptr = _cage_angle(t, ct, cp, ptr)
    zb = int(p[_I_Z])
    kind = int(p[_I_DKIND])
    dpsi = 2.0 * math.pi / zb
    two_pi = 2.0 * math.pi
    ntab = int(p[_I_NTAB])
    for k in range(zb):
        hb[k] = 0.0
    # Defect drop of every ball, Eq. (16) (phase of ball k relative to the defect entry).
    if kind == 1 or kind == 2:
        thd = p[_I_THD]
        th0 = psi_c + p[_I_PHOFF] + p[_I_PHRATE] * t
        if thd < dpsi:
            # At most one ball is inside the defect: the first ball at or past the entry, k = ceil(r / dpsi) with
            # r = mod(-th0, 2 pi) the angle ball 0 still has to travel to the entry.
            r = -th0 - two_pi * math.floor(-th0 / two_pi)
            k = int(math.ceil(r / dpsi))
            th = k * dpsi - r
            if k >= zb:
                k = 0
                th = two_pi - r
            if th < thd:
                hb[k] = _interp_table(dtab[0], th / thd * (ntab - 1))
        else:
            for k in range(zb):
                th = th0 + k * dpsi
                th = th - two_pi * math.floor(th / two_pi)
                if th < thd:
                    hb[k] = _interp_table(dtab[0], th / thd * (ntab - 1))
    elif kind == 3:
        thd = p[_I_THD]
        th = p[_I_SPIN0] + p[_I_SPIN] * t
        n_half = math.floor(th / math.pi)
        ph = th - math.pi * n_half
        if ph < thd:
            row = int(n_half - 2.0 * math.floor(n_half / 2.0))  # 0: outer race, 1: inner race
            g = 1.0  # the defect's share of this contact (spin-axis wander, ``_ball_gate``); none: every contact
            if gate.shape[0] > 0:
                g = gate[min(max(int(n_half), 0), gate.shape[0] - 1)]
            hb[int(p[_I_BALL])] = g * _interp_table(dtab[row], ph / thd * (ntab - 1))
    if p[_I_COUPLE] > 0.5:  # the paper's doubtful coupling term, Eq. (16) second line
        hi, ii = 0.0, -1
        for k in range(zb):
            if hb[k] > hi:
                hi, ii = hb[k], k
        if ii >= 0:
            for k in range(zb):
                if k != ii:
                    hb[k] = hi * math.cos(dpsi * (ii - k))
    c0, s0 = math.cos(psi_c), math.sin(psi_c)
    for k in range(zb):  # psi_k = psi_c + k dpsi by angle addition (ck, sk = cos, sin of k dpsi)
        cb[k] = c0 * ck[k] - s0 * sk[k]
        sb[k] = s0 * ck[k] + c0 * sk[k]
    return ptr


@numba.njit(cache=True, inline="always", fastmath=_FASTMATH)
def _h12(c, o, t):
    # Horner, degree 11, coefficients c[o:o+12] (unrolled: FIT_N2 = 12)
    return c[o] + t * (c[o + 1] + t * (c[o + 2] + t * (c[o + 3] + t * (c[o + 4] + t * (c[o + 5] + t * (
        c[o + 6] + t * (c[o + 7] + t * (c[o + 8] + t * (c[o + 9] + t * (c[o + 10] + t * c[o + 11]))))))))))


@numba.njit(cache=True, inline="always", fastmath=_FASTMATH)
def _table_ball(fpoly, p, a1, a2, inv1, inv2):
    """(F1, F2) [N] of one ball from the interpolated force table at (A1, A2) [m] (``_force_poly``).

    inv1, inv2 : 1 / (table steps in A1, A2) [1/m], computed once per force evaluation by the caller
    """
    n1, n2 = int(p[_I_N1]), int(p[_I_N2])
    u = min(max((a1 - p[_I_T1MIN]) * inv1, 0.0), n1 - 1.000001)
    v = min(max((a2 - p[_I_T2MIN]) * inv2, 1.0), n2 - 2.000001)
    i = int(u)
    j = int(v)
    wu = u - i
    q = v - j
    # Cell (i, j): Catmull-Rom cubics in q along A2 for row i (F1, F2) and for the row difference i+1 - i (F1, F2),
    # 4 coefficients each (``_force_poly``); linear along A1.
    b = (i * n2 + j) * 16
    f1 = fpoly[b] + q * (fpoly[b + 1] + q * (fpoly[b + 2] + q * fpoly[b + 3]))
    f2 = fpoly[b + 4] + q * (fpoly[b + 5] + q * (fpoly[b + 6] + q * fpoly[b + 7]))
    d1 = fpoly[b + 8] + q * (fpoly[b + 9] + q * (fpoly[b + 10] + q * fpoly[b + 11]))
    d2 = fpoly[b + 12] + q * (fpoly[b + 13] + q * (fpoly[b + 14] + q * fpoly[b + 15]))
    return f1 + wu * d1, f2 + wu * d2


@numba.njit(cache=True, inline="always", fastmath=_FASTMATH)
def _fit_collapse(fpoly, fo, t1, cf):
    # the fit's coefficients at scaled A1 = t1: cf[m] = sum_i c[i, m] t1^i, a polynomial in t2 per quantity
    for m in range(_FIT_NC):
        cf[m] = fpoly[fo + m] + t1 * (fpoly[fo + _FIT_NC + m] + t1 * (
            fpoly[fo + 2 * _FIT_NC + m] + t1 * fpoly[fo + 3 * _FIT_NC + m]))


@numba.njit(cache=True, inline="always", fastmath=_FASTMATH)
def _fit_ball(fpoly, p, a1, a2, cf):
    """(F1, F2, inside) of one ball from the polynomial force fit (``_force_fit``); inside False off its box.

    cf : (_FIT_NC,) scratch (overwritten)
    """
    t1 = (a1 - p[_I_FC1]) * p[_I_FH1]
    t2 = (a2 - p[_I_FC2]) * p[_I_FH2]
    if not (abs(t1) <= 1.0 and abs(t2) <= 1.0):
        return 0.0, 0.0, False
    _fit_collapse(fpoly, int(p[_I_FOFF]), t1, cf)
    uu = _h12(cf, 0, t2)
    q = uu * math.sqrt(max(uu, 0.0))
    return q * _h12(cf, FIT_N2, t2), q * _h12(cf, 2 * FIT_N2, t2), True


@numba.njit(cache=True, inline="always", fastmath=_FASTMATH)
def _forces(s, p, fpoly, atab, cb, sb, hb, cf, cf2, a2s, out):
    """State s = (x, y, z, vx, vy, vz) [m, m/s]; writes (vx, vy, vz, ax, ay, az) into out (ring EOM).

    cf, cf2 : (_FIT_NC,) scratch for the force fit's coefficients collapsed at the stage's A1 and at a defect ball's
    a2s : (z,) scratch: A2 of every ball [m]
    """
    zb = int(p[_I_Z])
    model = int(p[_I_MODEL])
    two_pi = 2.0 * math.pi
    x, y, z = s[0], s[1], s[2]
    fx = 0.0
    fy = 0.0
    fz = 0.0
    K, BD = p[_I_K], p[_I_BD]
    if model == 2:
        # Qin 2020 Eqs. (17), (19) as printed: 2 DOF, K = K_i, F_c added, alpha_ik from the QS solution.
        na = atab.shape[0]
        for k in range(zb):
            ang = math.atan2(sb[k], cb[k]) - 0.5 * math.pi  # QS load direction (psi = 0) is +y here
            ang = ang - two_pi * math.floor(ang / two_pi)
            ca = math.cos(_interp_table(atab, ang / two_pi * (na - 1)))
            d = (x * cb[k] + y * sb[k] - hb[k] - p[_I_CR]) * ca
            if d > 0.0:
                f = K * d * math.sqrt(d) * ca + p[_I_FC]
                fx += f * cb[k]
                fy += f * sb[k]
    else:
        a1 = p[_I_A10] + z
        a20 = p[_I_A20]
        if model == 1:
            for k in range(zb):
                a2 = a20 + x * cb[k] + y * sb[k]
                amag = math.sqrt(a1 * a1 + a2 * a2)
                rho = amag - BD - hb[k]  # total approach, Eq. (19) exact rigid-ring form
                if rho > 0.0:
                    f = K * rho * math.sqrt(rho) / amag
                    fx += f * a2 * cb[k]
                    fy += f * a2 * sb[k]
                    fz += f * a1
        else:
            # High-speed ball force (reference §3.5(a)). Not gated on rho > 0: with alpha_i != alpha_o the ball centre
            # is off the line of centres, and at speed the inner contact stays loaded below |A| = BD. A ball whose
            # (A1, A2) lies in the box of the polynomial fit (``_force_fit``) takes the fit, any other the table.
            # Balls outside a defect share A1, so the fit is first collapsed to a polynomial in A2 (cf) and then
            # evaluated for all of them in one branch-free loop (SIMD); the rest are redone one by one below.
            all_rest = True
            n_rest = 1.0
            if p[_I_FIT] > 0.5:
                t1 = (a1 - p[_I_FC1]) * p[_I_FH1]
                if abs(t1) <= 1.0:
                    all_rest = False
                    _fit_collapse(fpoly, int(p[_I_FOFF]), t1, cf)
                    for k in range(zb):
                        a2s[k] = a20 + x * cb[k] + y * sb[k]
                    c2, ih2 = p[_I_FC2], p[_I_FH2]
                    n_rest = 0.0
                    for k in range(zb):  # branch-free: the compiler vectorises it
                        t2 = (a2s[k] - c2) * ih2
                        bad = (hb[k] != 0.0) | (abs(t2) > 1.0)
                        t2 = min(max(t2, -1.0), 1.0)
                        uu = _h12(cf, 0, t2)
                        q = uu * math.sqrt(max(uu, 0.0))
                        q = 0.0 if bad else q
                        f2 = q * _h12(cf, 2 * FIT_N2, t2)
                        fx += f2 * cb[k]
                        fy += f2 * sb[k]
                        fz += q * _h12(cf, FIT_N2, t2)
                        n_rest += 1.0 if bad else 0.0
            if n_rest > 0.0:  # the balls the loop above left out (in a defect or off the fit's box), or all of them
                inv1, inv2 = 1.0 / p[_I_T1D], 1.0 / p[_I_T2D]
                for k in range(zb):
                    if all_rest:
                        a2 = a20 + x * cb[k] + y * sb[k]
                    else:
                        a2 = a2s[k]
                        if not (hb[k] != 0.0 or abs((a2 - p[_I_FC2]) * p[_I_FH2]) > 1.0):
                            continue
                    b1, b2 = a1, a2
                    if hb[k] != 0.0:
                        amag = math.sqrt(a1 * a1 + a2 * a2)
                        scale = (amag - hb[k]) / amag  # A' = A - h A/|A|
                        b1, b2 = a1 * scale, a2 * scale
                    inside = False
                    f1, f2 = 0.0, 0.0
                    if p[_I_FIT] > 0.5:
                        f1, f2, inside = _fit_ball(fpoly, p, b1, b2, cf2)
                    if not inside:
                        f1, f2 = _table_ball(fpoly, p, b1, b2, inv1, inv2)
                    fx += f2 * cb[k]
                    fy += f2 * sb[k]
                    fz += f1
    m, c = p[_I_M], p[_I_C]
    out[0] = s[3]
    out[1] = s[4]
    out[2] = s[5]
    out[3] = (p[_I_WX] - c * s[3] - fx) / m
    out[4] = (p[_I_WY] - c * s[4] - fy) / m
    if model == 2:
        out[2] = 0.0
        out[5] = 0.0
    else:
        out[5] = (p[_I_WZ] - c * s[5] - fz) / m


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


@numba.njit(cache=True, inline="always", fastmath=_FASTMATH)
def _hermite_state(s0, a0, s1, a1, h, th, out):
    """Ring state at t0 + th h inside a step from the step's end values: quintic Hermite interpolation of the
    position through x, v, a at both ends, and its derivative for the velocity (error O(h^6) in x, O(h^5) in v;
    de Boor, A Practical Guide to Splines, ch. 2 (osculatory interpolation)).

    s0, s1 : (6,) state (x, y, z, vx, vy, vz) at the step's start and end [m, m/s]
    a0, a1 : (6,) right-hand side there; entries 3:6 are the accelerations [m/s^2]
    h : step [s];  th : fraction of the step in (0, 1);  out : (6,) the interpolated state
    """
    t2 = th * th
    t3 = t2 * th
    t4 = t3 * th
    t5 = t4 * th
    h00 = 1.0 - 10.0 * t3 + 15.0 * t4 - 6.0 * t5  # the quintic Hermite basis on [0, 1]
    h10 = th - 6.0 * t3 + 8.0 * t4 - 3.0 * t5
    h20 = 0.5 * (t2 - 3.0 * t3 + 3.0 * t4 - t5)
    h01 = 10.0 * t3 - 15.0 * t4 + 6.0 * t5
    h11 = -4.0 * t3 + 7.0 * t4 - 3.0 * t5
    h21 = 0.5 * (t3 - 2.0 * t4 + t5)
    d00 = -30.0 * t2 + 60.0 * t3 - 30.0 * t4  # and its derivatives d/dth
    d10 = 1.0 - 18.0 * t2 + 32.0 * t3 - 15.0 * t4
    d20 = 0.5 * (2.0 * th - 9.0 * t2 + 12.0 * t3 - 5.0 * t4)
    d11 = -12.0 * t2 + 28.0 * t3 - 15.0 * t4
    d21 = 0.5 * (3.0 * t2 - 8.0 * t3 + 5.0 * t4)
    for q in range(3):
        x0, v0, x1, v1 = s0[q], s0[q + 3], s1[q], s1[q + 3]
        out[q] = h00 * x0 + h01 * x1 + h * (h10 * v0 + h11 * v1) + h * h * (h20 * a0[q + 3] + h21 * a1[q + 3])
        out[q + 3] = d00 * (x0 - x1) / h + d10 * v0 + d11 * v1 + h * (d20 * a0[q + 3] + d21 * a1[q + 3])


@numba.njit(cache=True, fastmath=_FASTMATH, _nrt=False)
def _integrate_one(p, grid, flags, ct, cp, dtab, gate, fpoly, atab, rec_out, work):
    """Classical RK4 (``RK4``, unrolled: its nodes and weights are written out, 1/6 (k1 + 2 k2 + 2 k3 + k4), and the
    end stage's kinematics are the next step's first) over the step boundaries in ``grid``; stores the state where
    ``flags`` bit 0 is set.

    flags : (n + 1,) int8  bit 0: record the state at this boundary; bit 1: a defect-window edge; bit 2: not a step
        boundary but a recorded point inside a long step (``_time_grid``'s ``long_step``): its state is the quintic
        Hermite interpolant of the step (``_hermite_state``), with the right-hand side at the step's end, which is the
        next step's first stage, so a long step costs its four stages and nothing more
    work : (_work_size(z),) float64 scratch, allocated by the caller: compiled without numba's reference counting
        (``_nrt=False``), the loop makes no allocation and no reference-count update (each inlined call used to
        increment and decrement the counts of its array arguments, 1.2-1.5x of the run time)
    """
    zb = int(p[_I_Z])
    s = work[0:6]
    k1 = work[6:12]
    k2 = work[12:18]
    k3 = work[18:24]
    k4 = work[24:30]
    tmp = work[30:36]
    cf, cf2 = work[36:36 + _FIT_NC], work[36 + _FIT_NC:36 + 2 * _FIT_NC]
    o = 36 + 2 * _FIT_NC
    ca, sa, ha = work[o:o + zb], work[o + zb:o + 2 * zb], work[o + 2 * zb:o + 3 * zb]
    cm, sm, hm = work[o + 3 * zb:o + 4 * zb], work[o + 4 * zb:o + 5 * zb], work[o + 5 * zb:o + 6 * zb]
    ck, sk, a2s = work[o + 6 * zb:o + 7 * zb], work[o + 7 * zb:o + 8 * zb], work[o + 8 * zb:o + 9 * zb]
    o2 = o + 9 * zb
    s_prev, k_prev = work[o2:o2 + 6], work[o2 + 6:o2 + 12]
    for k in range(zb):
        ck[k] = math.cos(k * (2.0 * math.pi / zb))
        sk[k] = math.sin(k * (2.0 * math.pi / zb))
    s[0], s[1], s[2] = p[_I_X0], p[_I_Y0], p[_I_Z0]
    s[3], s[4], s[5] = p[_I_VX0], p[_I_VY0], p[_I_VZ0]
    ptr = 0
    # Step boundaries sit on defect entries and exits (flag bit 1), where a profile without the cap jumps. There the
    # first stage is evaluated just inside the step (t + eps h) and the last just before its end (t + h - eps h), so
    # each step sees the one-sided limit of its own side, never a value decided by rounding. Elsewhere the kinematics
    # are continuous: the end of one step is evaluated at t + h exactly and reused as the start of the next.
    eps = 1e-7
    irec = 0
    if flags[0] & 1:
        for q in range(6):
            rec_out[irec, q] = s[q]
        irec += 1
    have_start = False
    have_k1 = False  # k1 already holds f(t, s) at this step's start (computed at the end of a long step)
    n_last = grid.shape[0] - 1
    n = 0
    while n < n_last:
        m = n + 1
        while m < n_last and flags[m] & 4:  # the recorded points inside a long step are not boundaries
            m += 1
        t = grid[n]
        h = grid[m] - t
        if not have_start:
            ptr = _kinematics(t + eps * h, p, ct, cp, ptr, dtab, gate, ck, sk, ca, sa, ha)
        if not have_k1:
            _forces(s, p, fpoly, atab, ca, sa, ha, cf, cf2, a2s, k1)
        ptr = _kinematics(t + 0.5 * h, p, ct, cp, ptr, dtab, gate, ck, sk, cm, sm, hm)
        for q in range(6):
            tmp[q] = s[q] + 0.5 * h * k1[q]
        _forces(tmp, p, fpoly, atab, cm, sm, hm, cf, cf2, a2s, k2)
        for q in range(6):
            tmp[q] = s[q] + 0.5 * h * k2[q]
        _forces(tmp, p, fpoly, atab, cm, sm, hm, cf, cf2, a2s, k3)
        have_start = (flags[m] & 2) == 0
        if have_start:
            ptr = _kinematics(grid[m], p, ct, cp, ptr, dtab, gate, ck, sk, ca, sa, ha)
        else:
            ptr = _kinematics(t + (1.0 - eps) * h, p, ct, cp, ptr, dtab, gate, ck, sk, ca, sa, ha)
        for q in range(6):
            tmp[q] = s[q] + h * k3[q]
        _forces(tmp, p, fpoly, atab, ca, sa, ha, cf, cf2, a2s, k4)
        dense = m > n + 1
        if dense:
            for q in range(6):
                s_prev[q] = s[q]
                k_prev[q] = k1[q]
        for q in range(6):
            s[q] += h / 6.0 * (k1[q] + 2.0 * k2[q] + 2.0 * k3[q] + k4[q])
        if not (math.isfinite(s[0]) and math.isfinite(s[1]) and math.isfinite(s[2])
                and math.isfinite(s[3]) and math.isfinite(s[4]) and math.isfinite(s[5])):
            return STATUS_NON_FINITE
        if abs(s[0]) > _DIVERGENCE_LIMIT or abs(s[1]) > _DIVERGENCE_LIMIT or abs(s[2]) > _DIVERGENCE_LIMIT:
            return STATUS_DIVERGED
        have_k1 = False
        if dense:
            # the right-hand side at the end (a long step never ends on an edge: have_start holds): the next
            # step's k1, and the end slope of the interpolant
            _forces(s, p, fpoly, atab, ca, sa, ha, cf, cf2, a2s, k1)
            have_k1 = True
            for j in range(n + 1, m):
                _hermite_state(s_prev, k_prev, s, k1, h, (grid[j] - t) / h, tmp)
                if flags[j] & 1:
                    for q in range(6):
                        rec_out[irec, q] = tmp[q]
                    irec += 1
        if flags[m] & 1:
            for q in range(6):
                rec_out[irec, q] = s[q]
            irec += 1
        n = m
    return STATUS_OK


@numba.njit(cache=True, inline="always")
def _work_size(zb):
    return 48 + 2 * _FIT_NC + 9 * zb


@numba.njit(cache=True, inline="always")
def _integrate_member(b, P, grids, goff, flags, cts, cps, coff, dtabs, doff, ftabs, foff, atabs, aoff, rec_out, roff):
    # simulation b of a packed batch: its slices of the concatenated arrays, and its own zeroed scratch
    ntab = int(P[b, _I_NTAB])
    dt = dtabs[doff[b]:doff[b] + 2 * ntab].reshape((2, ntab))
    gate = dtabs[doff[b] + 2 * ntab:doff[b + 1]]  # the ball gate follows the defect tables (may be empty)
    return _integrate_one(P[b], grids[goff[b]:goff[b + 1]], flags[goff[b]:goff[b + 1]], cts[coff[b]:coff[b + 1]],
                          cps[coff[b]:coff[b + 1]], dt, gate, ftabs[foff[b]:foff[b + 1]], atabs[aoff[b]:aoff[b + 1]],
                          rec_out[roff[b]:roff[b + 1]], np.empty(_work_size(int(P[b, _I_Z]))))


@numba.njit(cache=True, parallel=True, nogil=True)
def _integrate_many(P, grids, goff, flags, cts, cps, coff, dtabs, doff, ftabs, foff, atabs, aoff, rec_out, roff,
                    status):
    for b in numba.prange(P.shape[0]):
        status[b] = _integrate_member(b, P, grids, goff, flags, cts, cps, coff, dtabs, doff, ftabs, foff, atabs, aoff,
                                      rec_out, roff)


@numba.njit(cache=True, nogil=True)
def _integrate_serial(P, grids, goff, flags, cts, cps, coff, dtabs, doff, ftabs, foff, atabs, aoff, rec_out, roff,
                      status):
    # ``_integrate_many`` in one thread, without the GIL: for callers that are parallel themselves (threads).
    for b in range(P.shape[0]):
        status[b] = _integrate_member(b, P, grids, goff, flags, cts, cps, coff, dtabs, doff, ftabs, foff, atabs, aoff,
                                      rec_out, roff)


def _offsets(arrays):
    off = np.zeros(len(arrays) + 1, dtype=np.int64)
    off[1:] = np.cumsum([len(a) for a in arrays])
    return off


@dataclass(frozen=True)
class Trajectory:
    """Ring state at the coarse boundaries after the settle time.

    Attributes
    ----------
    t : (n,) centres of the coarse intervals [s] (0 at the end of settling)
    state : (n + 1, 6) x, y, z [m], vx, vy, vz [m/s] at the interval boundaries t - dt/2
    accel : (n, 3) mean ring acceleration over each coarse interval [m/s^2] (x, y, z)
    fs : float  internal sample rate 1/dt_coarse [Hz];  status : int (0 ok)
    """

    t: np.ndarray
    state: np.ndarray
    accel: np.ndarray
    fs: float
    status: int

    @property
    def status_name(self) -> str:
        return STATUS_NAMES[self.status]


def integrate_batch(setups: list[SimulationSetup], parallel: bool = True) -> list[Trajectory]:
    """Integrate a batch of simulations, in parallel over numba threads (``parallel``) or in the calling thread.

    The serial path releases the GIL, so Python threads can run several batches at once. Both paths run the same
    compiled ``_integrate_one``: results are bit-identical.
    """
    if not setups:
        return []
    P = np.stack([s.vector for s in setups])
    grids = [s.grid for s in setups]
    recs = [s.record for s in setups]
    flags = [s.record.astype(np.int8) | (s.edge.astype(np.int8) << 1) | (s.dense.astype(np.int8) << 2)
             for s in setups]
    goff = _offsets(grids)
    coff = _offsets([s.cage_t for s in setups])
    dflat = [np.concatenate([s.defect_tables.ravel(), s.ball_gate]) for s in setups]
    fflat = [s.force_poly for s in setups]
    doff, foff, aoff = _offsets(dflat), _offsets(fflat), _offsets([s.alpha_table for s in setups])
    nrec = [int(r.sum()) for r in recs]
    roff = np.zeros(len(setups) + 1, dtype=np.int64)
    roff[1:] = np.cumsum(nrec)
    rec_out = np.full((roff[-1], 6), np.nan)
    status = np.zeros(len(setups), dtype=np.int64)
    kernel = _integrate_many if parallel else _integrate_serial
    kernel(P, np.concatenate(grids), goff, np.concatenate(flags), np.concatenate([s.cage_t for s in setups]),
           np.concatenate([s.cage_psi for s in setups]), coff, np.concatenate(dflat), doff, np.concatenate(fflat), foff,
           np.concatenate([s.alpha_table for s in setups]), aoff, rec_out, roff, status)
    out = []
    for b, s in enumerate(setups):
        states = rec_out[roff[b]:roff[b + 1]]
        # Boundaries sit at (j + 1/2) dt: start half a step before the end of settling, so that
        # accel[0] is the mean over [settle - dt/2, settle + dt/2], centred on t = 0.
        states = states[int(round(s.settle_time / s.dt_coarse)) - 1:]
        accel = np.diff(states[:, 3:6], axis=0) / s.dt_coarse
        t = np.arange(len(accel)) * s.dt_coarse
        out.append(Trajectory(t=t, state=states, accel=accel, fs=1.0 / s.dt_coarse, status=int(status[b])))
    return out


def integrate(setup: SimulationSetup) -> Trajectory:
    """Integrate one simulation (a batch of one)."""
    return integrate_batch([setup])[0]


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


def _coarse_points(t_end, dt_coarse):
    """Recorded boundaries at (j + 1/2) dt, so the mean acceleration of interval j is centred on j dt."""
    n_c = int(round(t_end / dt_coarse))
    return (np.arange(n_c + 1) + 0.5) * dt_coarse


def _time_grid(t_end, dt_coarse, windows, dt_fine, substeps=1, knots=(), long_step=1, ring_down=0.0, ring_steps=()):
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
    """
    coarse = _coarse_points(t_end, dt_coarse)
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
        (``_time_grid``); ``step_rule="long"`` joins recording intervals into long steps (``long_step_rule``).
    """
    if uniform_dt is not None:
        ratio = dt_coarse / uniform_dt
        if abs(ratio - round(ratio)) > 1e-9:
            raise ValueError("uniform_dt must divide dt_coarse")
        coarse = _coarse_points(t_end, dt_coarse)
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
    grid, record, edge, dense = _time_grid(t_end, dt_coarse, kinematics.halves, dt_fine, substeps, knots, m_long,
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
    ring_steps : ((k, quiet [s]), ...), optional  override the rule's steps inside the ring-down (``_time_grid``);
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
    accel = np.diff(states[:, 3:6], axis=0) / setup.dt_coarse
    return Trajectory(t=np.arange(len(accel)) * setup.dt_coarse, state=states, accel=accel,
                      fs=1 / setup.dt_coarse, status=status)
