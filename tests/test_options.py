"""The table of per-sample options (acbb_sim.dataset.options.OPTIONS) and everything derived from it agree."""

import dataclasses

import pytest

from acbb_sim.dataset import grid as grid_module
from acbb_sim.dataset.grid import OPTION_SECTIONS, grid_from_dict
from acbb_sim.dataset.options import OPTIONS, SECTIONS, column_options, option, section_options
from acbb_sim.dataset.shards import COLUMN_DOCS, shard_schema
from acbb_sim.dataset.simulate import ROW_COLUMNS, SimulationConfig

BASE = {
    "schema_version": 1, "dataset_id": "t", "seed": 1, "bearing": "skf6205", "model": "high_speed",
    "signal": {"fs_hz": 12000, "duration_s": 0.02},
    "grid": {"speed_rpm": [1797], "radial_load_n": [300], "axial_load_n": [0], "fault": ["healthy", "outer_race"],
             "defect_length_mm": [0.178]},
    "samples_per_condition": 2,
}
_SECTION_CLASSES = {"defect": grid_module.DefectOptions, "noise": grid_module.NoiseOptions,
                    "interference": grid_module.InterferenceOptions,
                    "transfer_path": grid_module.TransferPathOptions, "variation": grid_module.VariationOptions,
                    "solver": grid_module.SolverOptions}


def test_every_option_section_of_the_grid_is_the_table():
    assert OPTION_SECTIONS == tuple(_SECTION_CLASSES) and SECTIONS == (*OPTION_SECTIONS, "background")
    for section, cls in _SECTION_CLASSES.items():
        assert cls.__module__ == "acbb_sim.dataset.sections" and cls.__dataclass_params__.frozen, section
        fields = {f.name: f.default for f in dataclasses.fields(cls)}
        assert list(fields) == [o.key for o in section_options(section)], section
        assert fields == {o.key: o.default for o in section_options(section)}, section


def test_simulation_config_fields_row_columns_and_docs_agree_with_the_table():
    fields = {f.name: f for f in dataclasses.fields(SimulationConfig)}
    owners = column_options()
    for o in owners:
        assert o.attr in fields, o.name
        assert fields[o.attr].default == o.off, o.name  # the default is the table's, not a copy
        assert o.column in ROW_COLUMNS and COLUMN_DOCS[o.column] == o.column_doc and o.column_doc, o.name
    # the option columns stand together in ROW_COLUMNS, in table order; the other fields are the base columns
    cols = [o.column for o in owners]
    start = ROW_COLUMNS.index(cols[0])
    assert list(ROW_COLUMNS[start:start + len(cols)]) == cols
    base = set(fields) - {o.attr for o in owners} - {"extra", "channels"}  # channels: the signal columns made
    assert base == {"bearing", "speed_rpm", "radial_load_n", "axial_load_n", "fault", "defect_length_mm", "model",
                    "duration_s", "fs_hz", "seed"}
    assert base <= set(ROW_COLUMNS)
    assert len({o.column for o in owners}) == len(owners) and len({o.flag for o in owners}) == len(owners)


def test_records_made_from_the_table_pickle_and_stay_frozen():
    """The process pool pickles configs and grids; the table-made classes must round-trip and refuse assignment."""
    import pickle

    from acbb_sim.physics.bearing import load_bearing

    cfg = SimulationConfig(load_bearing("skf6205"), 1797.0, 300.0, 0.0, "ball", 0.178, slip_std=0.02)
    again = pickle.loads(pickle.dumps(cfg))
    assert again == cfg and again.slip_std == 0.02 and hash(again) == hash(cfg)
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.slip_std = 0.0
    grid = grid_from_dict(BASE | {"variation": {"slip_std": [0.0, 0.01]}})
    assert pickle.loads(pickle.dumps(grid)) == grid


def test_stream_keys_are_unique_and_every_drawn_option_has_one():
    keys = [o.stream for o in OPTIONS if o.stream is not None]
    assert len(keys) == len(set(keys))
    for o in OPTIONS:
        # the transfer path's ranges share the stream of transfer_path.enabled (one draw of sensor.random_modes); a
        # background's level is drawn with its recording and segment, from the sample's background stream
        if o.draw not in ("fixed", "list") and o.section not in ("transfer_path", "background"):
            assert o.stream is not None, o.name
        if o.draw == "fixed" and o.stream is not None:
            assert o.name == "transfer_path.enabled"


def test_arrow_types_follow_the_column_kinds():
    schema = shard_schema(grid_from_dict(BASE))
    want = {"str": "string", "tones": "string", "modes": "string", "int": "int64", "bool": "bool",
            "float": "double", "float_or_null": "double"}
    for o in column_options():
        assert str(schema.field(o.column).type) == want[o.column_kind], o.name


def test_every_option_column_has_an_acbb_simulate_flag():
    from acbb_sim.cli.acbb import _Parser, _register_simulate

    parser = _Parser(prog="acbb")
    _register_simulate(parser.add_subparsers())
    sim = parser._subparsers._group_actions[0].choices["simulate"]
    flags = {a.option_strings[0]: a for a in sim._actions if a.option_strings}
    for o in column_options():
        assert o.flag in flags and flags[o.flag].dest == o.attr, o.name
        if o.column_kind != "bool":
            assert flags[o.flag].default == o.off, o.name


@pytest.mark.parametrize(("field", "value", "match"), [
    ("slip_std", 0.5, r"slip_std: must be a relative std in \[0, 0.5\), got 0.5"),
    ("shaft_power", -1.0, r"shaft_power: must be a number in \[0, 32"),
    ("shaft_am", 0.7, r"shaft_am: must be a modulation depth in \[0, 0.6\] \(the envelope stays >= 0\)"),
    ("steps_per_transit", 3, r"steps_per_transit: must be an integer >= 4"),
    ("noise_color", "blue", r"noise_color: must be one of white, pink"),
    ("random_am_hz", 7000.0, r"random_am_hz: must be a bandwidth in \(0, fs_hz / 2\) \[Hz\]"),
])
def test_a_simulation_config_is_checked_by_the_table(field, value, match):
    from acbb_sim.physics.bearing import load_bearing

    kw = {"bearing": load_bearing("skf6205"), "speed_rpm": 1797, "radial_load_n": 300, "axial_load_n": 0,
          "fs_hz": 12000}
    SimulationConfig(**kw)  # the defaults pass
    with pytest.raises(ValueError, match=match):
        SimulationConfig(**kw, **{field: value})


def test_grid_errors_keep_the_dotted_key_style():
    from acbb_sim.dataset.validate import GridError

    with pytest.raises(GridError, match=r"^variation\.slip_std\[1\]: must be < 0.5, got 0.6$"):
        grid_from_dict(BASE | {"variation": {"slip_std": [0, 0.6]}})
    with pytest.raises(GridError, match=r"^solver\.steps_per_transit: must be >= 4, got 2$"):
        grid_from_dict(BASE | {"solver": {"steps_per_transit": 2}})
    # 0 is the option's own "by the cap" value (a written-back grid carries it), not a step count below the bound
    assert grid_from_dict(BASE | {"solver": {"steps_per_transit": 0}}).solver.steps_per_transit == 0
    with pytest.raises(GridError, match=r"^noise\.snr: unknown key \(did you mean 'snr_db'\?\)|^noise\.snr: unknown"):
        grid_from_dict(BASE | {"noise": {"snr": 3}})


def _configs(d: dict) -> list:
    from acbb_sim.dataset.plan import make_plan
    from acbb_sim.dataset.sampling import sample_config

    g = grid_from_dict(d)
    plan = make_plan(g)
    return [sample_config(g, plan.conditions, i)[0] for i in range(plan.n_samples)]


@pytest.mark.parametrize(("section", "extra", "changed"), [
    ("interference", {"random_am": [0.1, 0.8]}, {"random_am"}),
    ("interference", {"tone_count": [1, 3]}, {"tones"}),
    ("interference", {"line_harmonics": [1, 3], "line_harmonic_am": [0, 0.1]}, {"tones"}),
    ("noise", {"structural": [0.2, 0.9]}, {"noise_structural"}),
    ("variation", {"ball_track_fraction": [0.3, 0.9]}, {"ball_track_fraction"}),
    ("variation", {"speed_jitter_rpm": 9.0}, {"speed_rpm"}),
    ("variation", {"defect_length_fill": 1.0}, {"defect_length_mm"}),
    ("transfer_path", {"enabled": True}, {"transfer_modes"}),
])
def test_adding_an_option_does_not_shift_any_other_draw(section, extra, changed):
    """Each option draws from its own stream: a grid with one more option draws every other column as before."""
    d = BASE | {"samples_per_condition": 4, "grid": BASE["grid"] | {"defect_length_mm": [0.178, 0.356]},
                "defect": {"angle_deg": [0, 360]}, "noise": {"snr_db": [0, 20], "rms_m_s2": [0.5, 2.0]},
                "interference": {"shaft_am": [0, 0.5], "line_am": [0, 0.5], "shaft_power": [0.5, 8]},
                "variation": {"slip_std": [0, 0.02], "ball_track_memory": [0.5, 4]}}
    plain = _configs(d)
    more = _configs(d | {section: d.get(section, {}) | extra})
    fields = [f.name for f in dataclasses.fields(SimulationConfig) if f.name not in ("bearing", "extra")]
    for a, b in zip(plain, more, strict=True):
        assert {f for f in fields if getattr(a, f) != getattr(b, f)} <= changed
    assert any(getattr(a, f) != getattr(b, f) for a, b in zip(plain, more, strict=True) for f in changed)
    if section != "transfer_path":  # the draws are draws: they differ between the samples
        assert len({c.slip_std for c in more}) == len(more)


def test_a_sensor_gain_error_scales_the_recorded_signal_and_is_drawn_per_sample():
    """noise.gain_error, added through the table alone: drawn per sample, in the row, exact for 0."""
    import numpy as np

    from acbb_sim.dataset.simulate import config_from_row, simulate
    from acbb_sim.physics.bearing import load_bearing

    cfgs = _configs(BASE | {"noise": {"gain_error": [-0.05, 0.05]}})
    assert all(-0.05 <= c.gain_error <= 0.05 for c in cfgs) and len({c.gain_error for c in cfgs}) == len(cfgs)
    assert "gain_error" not in grid_from_dict(BASE).to_dict()["noise"]  # grids without it keep their fingerprint
    kw = {"bearing": load_bearing("skf6205"), "speed_rpm": 1797, "radial_load_n": 300, "axial_load_n": 0,
          "fault": "outer_race", "defect_length_mm": 0.178, "duration_s": 0.01, "fs_hz": 12000, "seed": 3}
    plain, scaled = simulate(SimulationConfig(**kw)), simulate(SimulationConfig(**kw, gain_error=0.1))
    np.testing.assert_allclose(scaled["accel_y_m_s2"], 1.1 * np.asarray(plain["accel_y_m_s2"], np.float64),
                               rtol=1e-6)
    assert scaled["gain_error"] == 0.1 and config_from_row(scaled, kw["bearing"]).gain_error == 0.1
    with pytest.raises(ValueError, match=r"gain_error: must be a relative gain error in \(-0.5, 0.5\)"):
        SimulationConfig(**kw, gain_error=0.5)


def test_the_background_section_is_the_table_but_its_manifest_and_recordings():
    from acbb_sim.dataset.options import FLOOR_REL

    fields = [f.name for f in dataclasses.fields(grid_module.BackgroundOptions)]
    assert fields == ["manifest", "recordings", *(o.key for o in section_options("background"))]
    defaults = {f.name: f.default for f in dataclasses.fields(grid_module.BackgroundOptions)}
    assert defaults["floor_rel"] is FLOOR_REL  # one value: the standard profile's floor, declared once
    assert option("noise.floor_rel").standard is FLOOR_REL


def test_the_static_declarations_of_the_table_made_records_are_fresh():
    """sections.py and simulate.py declare the records the table makes under TYPE_CHECKING, for editors and type
    checkers: the declarations must be what the table gives now (paste ``record_stubs()`` there when this fails)."""
    from pathlib import Path

    from acbb_sim.dataset import sections, simulate

    for module in (sections, simulate):
        text = Path(module.__file__).read_text()
        block = text.split("if TYPE_CHECKING:", 1)[1].split("\nelse:\n", 1)[0].split("\n", 1)[1].rstrip("\n")
        assert block == module.record_stubs(), f"{module.__name__}: the TYPE_CHECKING block is stale:\n" \
                                               f"{module.record_stubs()}"


def test_the_realism_profile_is_the_table_s_standard_values():
    """``realism: standard`` sets exactly the entries with a ``standard`` value, scaled rules evaluated."""
    from acbb_sim.dataset.options import Scaled, option, profile_values
    from acbb_sim.dataset.realism import realism_sections

    given = {o.name for o in OPTIONS if o.standard is not None}
    for fs, speeds in ((12000.0, [1797.0, 1772.0]), (51200.0, [600.0, 700.0])):
        sections = realism_sections("standard", fs, speeds)
        assert {f"{s}.{k}" for s, keys in sections.items() if s != "training" for k in keys} == given
        assert sections["transfer_path"]["frequency_hz"] == [0.125 * fs, 0.458 * fs]
        assert isinstance(option("transfer_path.frequency_hz").standard, Scaled)
        g = grid_from_dict(BASE | {"signal": {"fs_hz": fs, "duration_s": 0.02}, "realism": "standard",
                                   "grid": BASE["grid"] | {"speed_rpm": speeds}})
        for name in given:  # what the grid resolves is the profile's value, through the table's parser
            section, key = name.split(".")
            v = getattr(getattr(g, section), key)
            want = sections[section][key]
            got = [v.low, v.high] if hasattr(v, "low") else list(v) if isinstance(v, tuple) else v
            assert got == (want if isinstance(want, list) or not hasattr(v, "low") else [want, want]), name
    assert profile_values("none", 12000.0, [1797.0]) == {}
