"""Inner-ring dynamics of a faulty ball bearing and its integrators.

Models (``MODELS``):

``high_speed`` (default)
    The corrected model (docs/physics.md, "Dynamics"): inner ring with three translational DOF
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
prescribed, so the windows are known before integrating (docs/physics.md, "How a signal is made"). With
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
from dataclasses import dataclass, field

import numba
import numpy as np

from .trajectory import STATUS_DIVERGED, STATUS_NAMES, STATUS_NON_FINITE, STATUS_OK, Trajectory

__all__ = [
    "MODELS",
    "RingParams",
    "SimulationSetup",
    "Trajectory",
    "STATUS_NAMES",
    "integrate",
    "integrate_batch",
    "STATUS_OK",
    "STATUS_NON_FINITE",
    "STATUS_DIVERGED",
]

MODELS = ("high_speed", "original", "qin2020_as_printed")
_MODEL_CODE = {"high_speed": 0, "original": 1, "qin2020_as_printed": 2}
_DEFECT_CODE = {"none": 0, "outer_race": 1, "inner_race": 2, "ball": 3}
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
    dense : (n_steps + 1,) bool  True at recorded points inside a long step (not step boundaries; ``time_grid``)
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
        boundary but a recorded point inside a long step (``time_grid``'s ``long_step``): its state is the quintic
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
        # One call site each of _kinematics and _forces, in a loop over the stages (k1 unless a long step left it, k2,
        # k3, k4, then a long step's end slope): numba inlines one copy of each, not four and five (cold compile 108 ->
        # 34 s, the same operations; docs/experiments.md, "Numba's inlining and the cold compile").
        dense = m > n + 1
        stage = 1 if have_k1 else 0  # have_k1: the last step was long, so it did not end on an edge (have_start)
        x, out, kc, ks, kh = s, k1, ca, sa, ha
        while stage < 5:
            tk = t
            kin = stage == 1 or stage == 3 or (stage == 0 and not have_start)
            if stage == 0:
                tk = t + eps * h
                x, out, kc, ks, kh = s, k1, ca, sa, ha
            elif stage == 1:
                tk = t + 0.5 * h
                for q in range(6):
                    tmp[q] = s[q] + 0.5 * h * k1[q]
                x, out, kc, ks, kh = tmp, k2, cm, sm, hm
            elif stage == 2:
                for q in range(6):
                    tmp[q] = s[q] + 0.5 * h * k2[q]
                x, out, kc, ks, kh = tmp, k3, cm, sm, hm
            elif stage == 3:
                have_start = (flags[m] & 2) == 0
                tk = grid[m] if have_start else t + (1.0 - eps) * h
                for q in range(6):
                    tmp[q] = s[q] + h * k3[q]
                x, out, kc, ks, kh = tmp, k4, ca, sa, ha
            else:  # stage 4: the update, then (a long step) the right-hand side at its end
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
                if not dense:
                    break
                # a long step's end (never on an edge): the next step's k1, the interpolant's end slope
                x, out, kc, ks, kh = s, k1, ca, sa, ha
            if kin:
                ptr = _kinematics(tk, p, ct, cp, ptr, dtab, gate, ck, sk, kc, ks, kh)
            _forces(x, p, fpoly, atab, kc, ks, kh, cf, cf2, a2s, out)
            stage += 1
        have_k1 = dense
        if dense:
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
        # boundaries at (j + 1/2) dt, from half a step before settling: accel[0] is the mean over settle +- dt/2
        states = states[int(round(s.settle_time / s.dt_coarse)) - 1:]
        out.append(Trajectory(state=states, dt=s.dt_coarse, status=int(status[b])))
    return out


def integrate(setup: SimulationSetup) -> Trajectory:
    """Integrate one simulation (a batch of one, in the calling thread: the parallel kernel has nothing to share out
    over one member, and a process that only ever integrates one at a time never compiles or loads it)."""
    return integrate_batch([setup], parallel=False)[0]
