"""Ball-bearing definitions: materials, geometry, presets and YAML loading.

Everything inside is SI (m, rad, Pa, kg/m^3). YAML files and presets carry units in their keys
(``ball_diameter_mm``, ``contact_angle_deg``, ``youngs_modulus_pa`` ...).

Geometry follows Harris & Kotzalas, *Rolling Bearing Analysis*, 5th ed. (2007), Vol. 1, ch. 2:
groove curvature ratios f = r/D, total curvature B = f_i + f_o - 1, distance between the groove
curvature centres of an unloaded bearing BD = (f_i + f_o - 1) D.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import yaml

__all__ = [
    "Material",
    "Bearing",
    "BearingError",
    "PRESETS",
    "STEEL_52100",
    "SI3N4",
    "get_preset",
    "load_bearing",
    "bearing_from_dict",
]


class BearingError(ValueError):
    """Invalid bearing definition; the message names the offending field."""


def _require(cond: bool, message: str) -> None:
    if not cond:
        raise BearingError(message)


def _is_real(x) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)


@dataclass(frozen=True)
class Material:
    """Elastic material of a ball or a race.

    Parameters
    ----------
    youngs_modulus : float
        Young's modulus E [Pa], > 0.
    poisson_ratio : float
        Poisson's ratio nu [-], in (-1, 0.5).
    density : float
        Density rho [kg/m^3], > 0.
    name : str
        Label for reports.
    """

    youngs_modulus: float
    poisson_ratio: float
    density: float
    name: str = "custom"

    def __post_init__(self):
        _require(self.youngs_modulus > 0, f"youngs_modulus: must be > 0 Pa, got {self.youngs_modulus}")
        _require(-1 < self.poisson_ratio < 0.5, f"poisson_ratio: must be in (-1, 0.5), got {self.poisson_ratio}")
        _require(self.density > 0, f"density: must be > 0 kg/m^3, got {self.density}")


# AISI 52100 bearing steel; Harris & Kotzalas (2007) Vol. 1, Table 5.x: E = 2.075e11 Pa, nu = 0.3,
# rho = 7850 kg/m^3 (the same values as Harris' steel-only Hertz shortcut, Vol. 1, ch. 6).
STEEL_52100 = Material(2.075e11, 0.3, 7850.0, "AISI 52100 steel")
# Silicon nitride and the race steel exactly as printed in Qin et al. 2020, Table 1.
SI3N4 = Material(3.1e11, 0.26, 3250.0, "Si3N4 (Qin 2020 Table 1)")
QIN2020_RACE_STEEL = Material(2.1e11, 0.3, 7800.0, "bearing steel (Qin 2020 Table 1)")


@dataclass(frozen=True)
class Bearing:
    """A single-row ball bearing (angular contact or deep groove), outer ring fixed.

    Parameters
    ----------
    name : str
        Label stored with every signal.
    n_balls : int
        Number of balls z [-], >= 3.
    ball_diameter : float
        Ball diameter D [m].
    pitch_diameter : float
        Pitch diameter dm = 2 R_m [m].
    inner_groove_radius, outer_groove_radius : float
        Groove curvature radii r_i, r_o [m]; the curvature ratios f = r/D must exceed 0.5.
    contact_angle : float
        Free (unloaded) contact angle alpha0 [rad], in [0, pi/2). For an angular contact bearing the
        diametral clearance is encoded in alpha0 through cos(alpha0) = 1 - P_d/(2 BD) (Harris Eq. 2.x).
    radial_clearance : float
        Extra radial play c_r [m] beyond the alpha0 geometry (Qin 2020 Eq. (19) "gamma"), >= 0.
        The unloaded groove-centre separation is (BD sin alpha0, BD cos alpha0 - c_r); use it for a
        deep-groove bearing with alpha0 = 0. Must be < BD cos(alpha0).
    ball_material, race_material : Material
    ring_mass : float
        Mass of the inner ring and shaft carried by the bearing [kg] (the dynamic model's m).
    damping : float
        Viscous damping of the ring on the ball set c [N s/m].
    source : str
        Where the numbers come from.
    """

    name: str
    n_balls: int
    ball_diameter: float
    pitch_diameter: float
    inner_groove_radius: float
    outer_groove_radius: float
    contact_angle: float
    radial_clearance: float = 0.0
    ball_material: Material = STEEL_52100
    race_material: Material = STEEL_52100
    ring_mass: float = 0.1011
    damping: float = 2495.0
    source: str = ""
    notes: tuple[str, ...] = field(default=(), compare=False)

    def __post_init__(self):
        _require(
            isinstance(self.n_balls, int) and not isinstance(self.n_balls, bool) and self.n_balls >= 3,
            f"n_balls: must be an integer >= 3, got {self.n_balls!r}",
        )
        for name in ("ball_diameter", "pitch_diameter", "inner_groove_radius", "outer_groove_radius",
                     "ring_mass", "damping"):
            value = getattr(self, name)
            _require(_is_real(value) and value > 0, f"{name}: must be > 0, got {value!r}")
        _require(_is_real(self.radial_clearance) and self.radial_clearance >= 0,
                 f"radial_clearance: must be >= 0, got {self.radial_clearance!r}")
        _require(_is_real(self.contact_angle) and 0 <= self.contact_angle < math.pi / 2,
                 f"contact_angle: must be in [0, 90) degrees, got {math.degrees(self.contact_angle)!r} deg")
        _require(self.f_i > 0.5, f"inner_groove_radius: curvature ratio r_i/D must be > 0.5, got {self.f_i:.4f}")
        _require(self.f_o > 0.5, f"outer_groove_radius: curvature ratio r_o/D must be > 0.5, got {self.f_o:.4f}")
        _require(self.ball_diameter < self.pitch_diameter / 2,
                 f"ball_diameter: must be < pitch_diameter/2 ({self.pitch_diameter / 2:.6g} m), "
                 f"got {self.ball_diameter:.6g} m")
        # Balls must fit side by side on the pitch circle: chord between neighbours >= D.
        chord = self.pitch_diameter * math.sin(math.pi / self.n_balls)
        _require(chord > self.ball_diameter,
                 f"n_balls: {self.n_balls} balls of {self.ball_diameter * 1e3:.4g} mm do not fit on a "
                 f"{self.pitch_diameter * 1e3:.4g} mm pitch circle (neighbour spacing {chord * 1e3:.4g} mm)")
        _require(self.radial_clearance < self.BD * math.cos(self.contact_angle),
                 f"radial_clearance: must be < BD cos(alpha0) = {self.BD * math.cos(self.contact_angle):.3g} m")

    # Derived geometry (Harris & Kotzalas 2007, Vol. 1, ch. 2) -----------------------------------
    @property
    def f_i(self) -> float:
        """Inner groove curvature ratio r_i/D [-]."""
        return self.inner_groove_radius / self.ball_diameter

    @property
    def f_o(self) -> float:
        """Outer groove curvature ratio r_o/D [-]."""
        return self.outer_groove_radius / self.ball_diameter

    @property
    def BD(self) -> float:
        """Unloaded distance between the inner and outer groove curvature centres, (f_i+f_o-1) D [m]."""
        return (self.f_i + self.f_o - 1.0) * self.ball_diameter

    @property
    def gamma_prime(self) -> float:
        """D/dm [-] (Harris' gamma' = D/dm)."""
        return self.ball_diameter / self.pitch_diameter

    @property
    def inner_centre_radius(self) -> float:
        """Radius of the locus of inner groove curvature centres, dm/2 + (f_i-0.5) D cos(alpha0) [m]."""
        return self.pitch_diameter / 2 + (self.f_i - 0.5) * self.ball_diameter * math.cos(self.contact_angle)

    @property
    def ball_mass(self) -> float:
        """Ball mass m_b = rho pi D^3/6 [kg] (not Qin's Table 1 'm', which is the ring mass)."""
        return self.ball_material.density * math.pi * self.ball_diameter**3 / 6

    @property
    def ball_inertia(self) -> float:
        """Ball polar moment of inertia J = m_b D^2/10 [kg m^2]."""
        return self.ball_mass * self.ball_diameter**2 / 10

    @property
    def diametral_clearance(self) -> float:
        """Diametral clearance implied by alpha0 and c_r: 2 BD (1 - cos alpha0) + 2 c_r [m]."""
        return 2 * self.BD * (1 - math.cos(self.contact_angle)) + 2 * self.radial_clearance

    def to_dict(self) -> dict:
        """The YAML/JSON form, units in the keys; ``bearing_from_dict(b.to_dict()) == b``."""
        return {
            "name": self.name,
            "n_balls": self.n_balls,
            "ball_diameter_mm": self.ball_diameter * 1e3,
            "pitch_diameter_mm": self.pitch_diameter * 1e3,
            "inner_groove_radius_mm": self.inner_groove_radius * 1e3,
            "outer_groove_radius_mm": self.outer_groove_radius * 1e3,
            "contact_angle_deg": math.degrees(self.contact_angle),
            "radial_clearance_mm": self.radial_clearance * 1e3,
            "ball_material": _material_dict(self.ball_material),
            "race_material": _material_dict(self.race_material),
            "ring_mass_kg": self.ring_mass,
            "damping_n_s_m": self.damping,
            "source": self.source,
        }


def _material_dict(m: Material) -> dict:
    return {"name": m.name, "youngs_modulus_pa": m.youngs_modulus, "poisson_ratio": m.poisson_ratio,
            "density_kg_m3": m.density}


# Presets ---------------------------------------------------------------------------------------

PRESETS: dict[str, Bearing] = {
    # Qin, Li, Cao, Chen, Mech. Mach. Theory 143 (2020) 103627, Table 1, exactly as printed.
    "qin2020": Bearing(
        name="qin2020",
        n_balls=19,
        ball_diameter=8.731e-3,
        pitch_diameter=60e-3,
        inner_groove_radius=4.802e-3,
        outer_groove_radius=4.671e-3,
        contact_angle=math.radians(15.0),
        radial_clearance=0.0,
        ball_material=SI3N4,
        race_material=QIN2020_RACE_STEEL,
        ring_mass=0.1011,
        damping=2495.0,
        source="Qin et al., Mech. Mach. Theory 143 (2020) 103627, Table 1 (as printed)",
        notes=(
            "r_o = 4.671 mm < r_i = 4.802 mm is probably swapped (inner grooves are normally tighter); "
            "swapping changes the series Hertz constant by 0.3 % (docs/physics.md, Hertz constants).",
            "Table 1's 'mass of rolling element' 0.1011 kg is the ring/shaft mass; the Si3N4 ball weighs "
            "1.133 g and that is what enters F_c and M_g (Eqs. 8-9; docs/physics.md, Table 1).",
            "d_i/d_o of Table 1 imply P_d = 24 um (alpha0 = 10.3 deg); Table 1's alpha0 = 15 deg is used "
            "(Qin et al. 2020, Mechanism and Machine Theory 143, 103627, Table 1).",
        ),
    ),
    # CWRU drive-end bearing SKF 6205-2RS JEM: z, D, dm from the CWRU Bearing Data Center page
    # (engineering.case.edu/bearingdatacenter). Groove curvature ratios f_i = f_o = 0.52: the typical deep-groove
    # value of Harris & Kotzalas (2007) Vol. 1, §2.x (f = 0.515-0.53); all-steel AISI 52100.
    # Zero clearance and the 0.1011 kg / 2495 N s/m ring parameters are modelling assumptions.
    "skf6205": Bearing(
        name="skf6205",
        n_balls=9,
        ball_diameter=7.940e-3,
        pitch_diameter=39.04e-3,
        inner_groove_radius=0.52 * 7.940e-3,
        outer_groove_radius=0.52 * 7.940e-3,
        contact_angle=0.0,
        radial_clearance=0.0,
        ball_material=STEEL_52100,
        race_material=STEEL_52100,
        ring_mass=0.1011,
        damping=2495.0,
        source="CWRU Bearing Data Center (SKF 6205-2RS JEM); f = 0.52 typical, Harris & Kotzalas 2007",
    ),
}


def get_preset(name: str) -> Bearing:
    """Return a preset bearing by name; an unknown name lists the valid ones."""
    try:
        return PRESETS[name]
    except KeyError:
        raise BearingError(f"unknown bearing preset {name!r}; valid presets: {', '.join(sorted(PRESETS))}") from None


_MATERIAL_KEYS = {"name": str, "youngs_modulus_pa": float, "poisson_ratio": float, "density_kg_m3": float}
_BEARING_KEYS = {
    "name", "n_balls", "ball_diameter_mm", "pitch_diameter_mm", "inner_groove_radius_mm",
    "outer_groove_radius_mm", "inner_groove_ratio", "outer_groove_ratio", "contact_angle_deg",
    "radial_clearance_mm", "ball_material", "race_material", "ring_mass_kg", "damping_n_s_m", "source",
}


def _number(d: dict, key: str, prefix: str) -> float:
    v = d[key]
    if not _is_real(v):
        raise BearingError(f"{prefix}{key}: must be a finite number, got {v!r}")
    return float(v)


def _material_from(value, prefix: str) -> Material:
    if isinstance(value, str):
        known = {"steel": STEEL_52100, "si3n4": SI3N4}
        if value.lower() not in known:
            raise BearingError(f"{prefix}: unknown material {value!r}; use one of {sorted(known)} or a mapping")
        return known[value.lower()]
    if not isinstance(value, dict):
        raise BearingError(f"{prefix}: must be a material name or a mapping, got {type(value).__name__}")
    unknown = set(value) - set(_MATERIAL_KEYS)
    if unknown:
        raise BearingError(f"{prefix}.{sorted(unknown)[0]}: unknown key; allowed: {sorted(_MATERIAL_KEYS)}")
    for key in ("youngs_modulus_pa", "poisson_ratio", "density_kg_m3"):
        if key not in value:
            raise BearingError(f"{prefix}.{key}: required")
    try:
        return Material(_number(value, "youngs_modulus_pa", prefix + "."),
                        _number(value, "poisson_ratio", prefix + "."),
                        _number(value, "density_kg_m3", prefix + "."),
                        str(value.get("name", "custom")))
    except BearingError as exc:
        if str(exc).startswith(prefix):
            raise
        raise BearingError(f"{prefix}.{exc}") from None


def bearing_from_dict(d: dict, *, where: str = "bearing") -> Bearing:
    """Build a validated :class:`Bearing` from its YAML mapping (units in the keys).

    Groove geometry is given either as radii (``inner_groove_radius_mm``) or as curvature ratios
    (``inner_groove_ratio`` = r/D), not both. Unknown keys are errors.
    """
    if not isinstance(d, dict):
        raise BearingError(f"{where}: must be a mapping, got {type(d).__name__}")
    preset = PRESETS.get(d["name"]) if isinstance(d.get("name"), str) else None
    if preset is not None and d == preset.to_dict():  # a preset written out (a resolved grid): that preset itself,
        return preset  # not its mm and degree values converted back, which can differ in the last bit
    p = where + "."
    unknown = set(d) - _BEARING_KEYS
    if unknown:
        raise BearingError(f"{p}{sorted(unknown)[0]}: unknown key; allowed: {', '.join(sorted(_BEARING_KEYS))}")
    for key in ("n_balls", "ball_diameter_mm", "pitch_diameter_mm", "contact_angle_deg"):
        if key not in d:
            raise BearingError(f"{p}{key}: required")
    n_balls = d["n_balls"]
    if not (isinstance(n_balls, int) and not isinstance(n_balls, bool)):
        raise BearingError(f"{p}n_balls: must be an integer, got {n_balls!r}")
    D = _number(d, "ball_diameter_mm", p) * 1e-3
    radii = {}
    for race in ("inner", "outer"):
        rk, fk = f"{race}_groove_radius_mm", f"{race}_groove_ratio"
        if (rk in d) == (fk in d):
            raise BearingError(f"{p}{rk}: give exactly one of {rk} or {fk}")
        radii[race] = _number(d, rk, p) * 1e-3 if rk in d else _number(d, fk, p) * D
    kwargs = {}
    if "ring_mass_kg" in d:
        kwargs["ring_mass"] = _number(d, "ring_mass_kg", p)
    if "damping_n_s_m" in d:
        kwargs["damping"] = _number(d, "damping_n_s_m", p)
    try:
        return Bearing(
            name=str(d.get("name", "custom")),
            n_balls=n_balls,
            ball_diameter=D,
            pitch_diameter=_number(d, "pitch_diameter_mm", p) * 1e-3,
            inner_groove_radius=radii["inner"],
            outer_groove_radius=radii["outer"],
            contact_angle=math.radians(_number(d, "contact_angle_deg", p)),
            radial_clearance=_number(d, "radial_clearance_mm", p) * 1e-3 if "radial_clearance_mm" in d else 0.0,
            ball_material=_material_from(d.get("ball_material", "steel"), p + "ball_material"),
            race_material=_material_from(d.get("race_material", "steel"), p + "race_material"),
            source=str(d.get("source", "user file")),
            **kwargs,
        )
    except BearingError as exc:
        msg = str(exc)
        if msg.startswith(where):
            raise
        raise BearingError(p + msg) from None


def load_bearing(spec: str | Path | Bearing) -> Bearing:
    """Resolve a preset name, a path to a bearing YAML file, or a Bearing into a Bearing."""
    if isinstance(spec, Bearing):
        return spec
    text = str(spec)
    if text in PRESETS:
        return PRESETS[text]
    path = Path(text)
    if path.suffix.lower() in (".yaml", ".yml") or path.exists():
        if not path.is_file():
            raise BearingError(f"bearing file not found: {path}")
        try:
            data = yaml.safe_load(path.read_text())
        except yaml.YAMLError as exc:
            raise BearingError(f"bearing file {path}: not valid YAML ({exc})") from None
        if isinstance(data, dict) and set(data) == {"bearing"}:
            data = data["bearing"]
        return bearing_from_dict(data, where=f"{path.name}")
    return get_preset(text)

