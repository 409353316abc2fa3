"""The records of a grid's option sections, made from the option table (:data:`acbb_sim.dataset.options.OPTIONS`).

One frozen dataclass per section (``DefectOptions`` ... ``SolverOptions``, ``BackgroundOptions``), one field per
entry of the section in table order with the entry's default; :func:`_section_dict` writes a section back in the grid
file's form. The records are made at import, so the ``TYPE_CHECKING`` block declares them statically for editors and
type checkers (:func:`record_stubs`; ``tests/test_options.py`` fails when the declaration is stale).
:mod:`acbb_sim.dataset.grid` parses the sections into them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from .options import Range, make_record, option, record_stub, section_fields, section_options

__all__ = ["DefectOptions", "NoiseOptions", "InterferenceOptions", "TransferPathOptions", "VariationOptions",
           "SolverOptions", "BackgroundOptions", "SECTION_RECORDS", "record_stubs"]


def _section_dict(obj, section: str) -> dict:
    """An option section in the grid file's form: every key, except those the table writes only when set (so that
    a grid without them keeps its fingerprint)."""
    out = {}
    for o in section_options(section):
        v = getattr(obj, o.key)
        if o.write == "if_set" and v == o.default:
            continue
        if o.qualifies is not None and getattr(obj, o.qualifies) == option(f"{section}.{o.qualifies}").default:
            continue
        if isinstance(v, Range):
            v = [v.low, v.high] if o.given == "pair" else v.to_plain()
        elif isinstance(v, tuple):
            v = list(v)
        out[o.key] = v
    return out


# The sections of per-sample options are made from acbb_sim.dataset.options.OPTIONS: one field per entry of the section,
# in table order, with its default (a new option is one table entry; tests/test_options.py checks the agreement).


def _section(name: str, section: str) -> type:
    return make_record(name, __name__, f"The grid's ``{section}:`` section: one field per ``{section}.*`` entry of "
                       "``acbb_sim.dataset.options.OPTIONS`` (its default, bounds and docs there).",
                       section_fields(section))


SECTION_RECORDS = {"DefectOptions": "defect", "NoiseOptions": "noise", "InterferenceOptions": "interference",
                   "TransferPathOptions": "transfer_path", "VariationOptions": "variation", "SolverOptions": "solver"}
"""The grid's option sections: record name -> section (each made from the table by :func:`_section`)."""
BACKGROUND_FIELDS = [("manifest", "str"), ("recordings", "tuple")]
"""The ``background:`` fields the grid resolves itself (before the table's): the manifest's absolute path and the
recordings it lists (:class:`acbb_sim.dataset.background.BackgroundRecording`)."""


def record_stubs() -> str:
    """The static declarations of the records the table makes here, as the ``TYPE_CHECKING`` block below holds
    them (``tests/test_options.py`` fails when they differ)."""
    stubs = [record_stub(name, section_fields(section)) for name, section in SECTION_RECORDS.items()]
    stubs.append(record_stub("BackgroundOptions", [*BACKGROUND_FIELDS, *section_fields("background")],
                             base="_Background"))
    return "\n\n".join(stubs)


class _Background:
    """What a ``background:`` section does besides holding its keys."""

    @property
    def units_scale(self) -> float:
        """Factor from the recordings' unit to m/s^2."""
        from .recordings import G

        return G if self.units == "g" else 1.0

    def to_dict(self) -> dict:
        return {"manifest": self.manifest, **_section_dict(self, "background"),
                "recordings": [r.to_dict() for r in self.recordings]}


if TYPE_CHECKING:  # the records above, declared for editors and type checkers: record_stubs(), kept fresh by a test
    @dataclass(frozen=True)
    class DefectOptions:
        width_mm: float = ...
        depth_mm: float = ...
        excitation: str = ...
        cap: str = ...
        coupling: bool = ...
        angle_deg: Range = ...

    @dataclass(frozen=True)
    class NoiseOptions:
        snr_db: Range | None = ...
        rms_m_s2: Range | None = ...
        color: str = ...
        floor_rel: Range | None = ...
        floor_reference: str = ...
        structural: Range | None = ...
        gain_error: Range = ...

    @dataclass(frozen=True)
    class InterferenceOptions:
        shaft_am: Range = ...
        shaft_power: Range | None = ...
        random_am: Range | None = ...
        random_am_hz: float = ...
        line_hz: float = ...
        line_am: Range = ...
        tone_count: tuple[int, int] | None = ...
        tone_hz: Range = ...
        tone_am: Range = ...
        line_harmonics: tuple[int, ...] = ...
        line_harmonic_am: Range = ...
        shaft_harmonics: tuple[int, ...] = ...
        shaft_harmonic_am: Range = ...
        clear_orders: float = ...

    @dataclass(frozen=True)
    class TransferPathOptions:
        enabled: bool = ...
        n_modes: tuple[int, int] = ...
        frequency_hz: Range = ...
        damping_ratio: Range = ...

    @dataclass(frozen=True)
    class VariationOptions:
        slip_std: Range = ...
        speed_jitter_rpm: float = ...
        defect_length_fill: float = ...
        ball_track_fraction: Range | None = ...
        ball_track_memory: Range = ...

    @dataclass(frozen=True)
    class SolverOptions:
        race_control: str = ...
        gyro_sign: str = ...
        steps_per_transit: int = ...
        settle_s: float = ...

    @dataclass(frozen=True)
    class BackgroundOptions(_Background):
        manifest: str
        recordings: tuple
        units: str = ...
        floor_rel: Range = ...
        speed_tolerance: float = ...
        order_resample: bool = ...
        healthy_bearing: bool = ...
else:
    DefectOptions = _section("DefectOptions", "defect")
    NoiseOptions = _section("NoiseOptions", "noise")
    InterferenceOptions = _section("InterferenceOptions", "interference")
    TransferPathOptions = _section("TransferPathOptions", "transfer_path")
    VariationOptions = _section("VariationOptions", "variation")
    SolverOptions = _section("SolverOptions", "solver")
    BackgroundOptions = make_record(
        "BackgroundOptions", __name__, "The grid's ``background:`` section: ``manifest`` (the absolute path of the "
        "manifest the grid named), ``recordings`` (the :class:`acbb_sim.dataset.background.BackgroundRecording` "
        "it lists), then one field per ``background.*`` entry of ``acbb_sim.dataset.options.OPTIONS``.",
        [*BACKGROUND_FIELDS, *section_fields("background")], bases=(_Background,))
