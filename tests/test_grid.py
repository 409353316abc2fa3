"""Grid files: the shipped grids validate; bad grids fail with one clear line naming the key and write nothing."""

import copy
import json
from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import CHEAP_GRID, one_error_line

from acbb_sim.cli.acbb import main
from acbb_sim.dataset.grid import Range, grid_from_dict, load_grid
from acbb_sim.dataset.validate import GridError

DATASETS = Path(__file__).resolve().parents[1] / "datasets"

BASE = {
    "schema_version": 1,
    "dataset_id": "t",
    "seed": 1,
    "bearing": "skf6205",
    "model": "high_speed",
    "signal": {"fs_hz": 12000, "duration_s": 0.02},
    "grid": {"speed_rpm": [1797], "radial_load_n": [300], "axial_load_n": [0],
             "fault": ["healthy", "outer_race"], "defect_length_mm": [0.178]},
    "samples_per_condition": 2,
}


@pytest.mark.parametrize("name", ["quick", "qin2020", "cwru", "qin2020_diagnosis", "qin2020_size"])
def test_shipped_grids_validate(name):
    g = load_grid(DATASETS / f"{name}.yaml")
    assert g.dataset_id == name
    assert set(g.grid.fault) == {"healthy", "outer_race", "inner_race", "ball"}
    again = grid_from_dict(yaml.safe_load((DATASETS / f"{name}.yaml").read_text()))
    assert again.fingerprint() == g.fingerprint()


@pytest.mark.parametrize("name", sorted(p.stem for p in DATASETS.glob("*.yaml")))
def test_the_resolved_form_of_every_shipped_grid_is_that_grid(name):
    """``to_dict()`` (the ``grid`` of dataset_info.json), read back as JSON, is a grid file of the same fingerprint,
    the same bearing to the last bit (a preset written out is that preset) included."""
    try:
        g = load_grid(DATASETS / f"{name}.yaml")
    except GridError as exc:  # a hybrid grid whose recordings (shared/realdata) this machine lacks
        if "not found" not in str(exc) and "is not a folder" not in str(exc):  # no file, or no real-data root
            raise
        pytest.skip(str(exc))
    again = grid_from_dict(json.loads(json.dumps(g.to_dict())))
    assert again.fingerprint() == g.fingerprint() and again.bearing == g.bearing and again.to_dict() == g.to_dict()


def test_paper_and_cwru_conditions():
    q = load_grid(DATASETS / "qin2020.yaml")
    assert q.bearing.name == "qin2020" and q.grid.speed_rpm == (10000, 20000, 30000)
    assert q.grid.defect_length_mm == (0.1, 0.3, 0.5)  # Qin 2020 Table 2
    assert (q.grid.radial_load_n, q.grid.axial_load_n) == ((500,), (500,))  # Qin 2020 Sec. 3: Wy = Wz = 500 N
    c = load_grid(DATASETS / "cwru.yaml")
    assert c.bearing.name == "skf6205" and c.signal.fs_hz == 12000
    assert min(c.grid.speed_rpm) == 1730 and max(c.grid.speed_rpm) == 1797
    assert c.grid.defect_length_mm == (0.178, 0.356, 0.533)  # 0.007 / 0.014 / 0.021 in


def test_defaults_and_resolved_form():
    g = grid_from_dict(copy.deepcopy(BASE))
    assert g.shard_size == 256 and g.noise.snr_db is None and not g.transfer_path.enabled
    assert g.defect.angle_deg == Range(90.0, 90.0) and g.splits.names == ("train", "validation", "test")
    d = g.to_dict()
    assert d["grid"]["speed_rpm"] == [1797] and d["bearing"]["name"] == "skf6205"
    assert d["defect"]["angle_deg"] == 90.0  # a fixed value stays a number
    assert g.with_shard_size(7).shard_size == 7 and g.with_shard_size(None) is g
    assert g.with_shard_size(7).fingerprint() != g.fingerprint()


def test_ranges_and_bearing_file(tmp_path):
    (tmp_path / "b.yaml").write_text(yaml.safe_dump({
        "name": "mine", "n_balls": 9, "ball_diameter_mm": 7.94, "pitch_diameter_mm": 39.04,
        "inner_groove_ratio": 0.52, "outer_groove_ratio": 0.52, "contact_angle_deg": 0}))
    d = copy.deepcopy(BASE)
    d["bearing"] = "b.yaml"  # relative to the grid file
    d["noise"] = {"snr_db": [-5, 10], "color": "pink"}
    d["defect"] = {"angle_deg": [0, 360]}
    (tmp_path / "g.yaml").write_text(yaml.safe_dump(d))
    g = load_grid(tmp_path / "g.yaml")
    assert g.bearing.name == "mine" and g.noise.snr_db == Range(-5.0, 10.0) and g.noise.color == "pink"
    assert not g.defect.angle_deg.fixed and g.defect.angle_deg.draw(0.5) == 180.0


def _set(path, value):
    def edit(d):
        *parents, last = path.split(".")
        for p in parents:
            d = d.setdefault(p, {})
        d[last] = value
    return edit


def _drop(path):
    def edit(d):
        *parents, last = path.split(".")
        for p in parents:
            d = d[p]
        del d[last]
    return edit


BAD = [  # (edit of BASE, or raw file text; expected fragment of the one-line message)
    ("id:missing-file", None, "grid file not found"),
    ("id:not-yaml", "schema_version: 1\ngrid: [1, 2\n", "not valid YAML at line"),
    ("id:empty-file", "", "empty"),
    ("id:top-level-list", "- 1\n- 2\n", "must be a mapping"),
    ("id:duplicate-key", "seed: 1\nseed: 2\n", "seed: key given twice"),
    ("id:unknown-top-key", _set("sead", 3), "sead: unknown key"),
    ("id:unknown-nested-key", _set("signal.fs", 3), "signal.fs: unknown key"),
    ("id:missing-required", _drop("seed"), "seed: required key is missing"),
    ("id:missing-grid-axis", _drop("grid.fault"), "grid.fault: required key is missing"),
    ("id:wrong-type-string", _set("grid.speed_rpm", [1797, "fast"]), "grid.speed_rpm[1]: must be a number"),
    ("id:number-as-text", _set("grid.speed_rpm", ["1e4"]), "YAML read it as text"),
    ("id:negative-speed", _set("grid.speed_rpm", [1797, 1750, -100]), "grid.speed_rpm[2]: must be > 0, got -100"),
    ("id:zero-fs", _set("signal.fs_hz", 0), "signal.fs_hz: must be > 0, got 0"),
    ("id:negative-load", _set("grid.radial_load_n", [-1]), "grid.radial_load_n[0]: must be >= 0"),
    ("id:both-loads-zero", _set("grid.radial_load_n", [0]), "at least one load"),
    ("id:unknown-preset", _set("bearing", "skf9999"), "bearing: unknown bearing preset 'skf9999'; valid presets"),
    ("id:missing-bearing-file", _set("bearing", "nope.yaml"), "bearing: bearing file not found"),
    ("id:inline-bearing", _set("bearing", {"name": "x"}), "bearing.n_balls: required"),
    ("id:bearing-type", _set("bearing", 5), "bearing: must be a preset name, a path"),
    ("id:unknown-fault", _set("grid.fault", ["healthy", "cage"]), "grid.fault[1]: must be one of healthy"),
    ("id:empty-list", _set("grid.fault", []), "grid.fault: must be a non-empty list, got []"),
    ("id:scalar-not-list", _set("grid.speed_rpm", 1797), "grid.speed_rpm: must be a non-empty list, got 1797"),
    ("id:duplicate-value", _set("grid.defect_length_mm", [0.2, 0.2]), "grid.defect_length_mm[1]: duplicate"),
    ("id:zero-defect", _set("grid.defect_length_mm", [0]), "grid.defect_length_mm[0]: must be > 0"),
    ("id:float-count", _set("samples_per_condition", 2.5), "samples_per_condition: must be an integer"),
    ("id:zero-count", _set("samples_per_condition", 0), "samples_per_condition: must be >= 1, got 0"),
    ("id:bool-seed", _set("seed", True), "seed: must be an integer, got true"),
    ("id:negative-seed", _set("seed", -3), "seed: must be >= 0"),
    ("id:schema-version", _set("schema_version", 2), "schema_version: must be 1, got 2"),
    ("id:unknown-model", _set("model", "fancy"), "model: must be one of high_speed"),
    ("id:bad-dataset-id", _set("dataset_id", "my data/set"), "dataset_id: must be"),
    ("id:shard-size-zero", _set("shard_size", 0), "shard_size: must be >= 1"),
    ("id:split-sum", _set("splits", {"fractions": {"train": 0.5, "test": 0.2}}), "splits.fractions: must sum to 1"),
    ("id:split-name", _set("splits", {"fractions": {"Train!": 1.0}}), "split names must match"),
    ("id:split-group-by", _set("splits", {"group_by": ["colour"]}), "splits.group_by[0]: must be one of"),
    ("id:range-order", _set("noise", {"snr_db": [10, 0]}), "noise.snr_db: must satisfy low <= high"),
    ("id:range-length", _set("defect", {"angle_deg": [0, 1, 2]}), "defect.angle_deg: must be a number or a pair"),
    ("id:noise-color", _set("noise", {"color": "blue"}), "noise.color: must be one of white, pink"),
    ("id:bool-flag", _set("transfer_path", {"enabled": "yes please"}), "transfer_path.enabled: must be true"),
    ("id:mode-above-nyquist", _set("transfer_path", {"frequency_hz": [2000, 1e6]}), "transfer_path.frequency_hz"),
    ("id:damping", _set("transfer_path", {"damping_ratio": [0.1, 1.5]}), "transfer_path.damping_ratio[1]: must be <"),
    ("id:jitter", _set("variation", {"speed_jitter_rpm": 5000}), "variation.speed_jitter_rpm: must be <"),
    ("id:slip", _set("variation", {"slip_std": -0.1}), "variation.slip_std: must be >= 0"),
    ("id:channel", _set("signal.channels", ["accel_z_m_s2"]), "signal.channels[0]: must be one of"),
    ("id:too-short", _set("signal.duration_s", 0.0001), "at least 16 samples"),
    ("id:section-type", _set("noise", [1]), "noise: must be a mapping"),
    ("id:excitation", _set("defect", {"excitation": "square"}), "defect.excitation: must be one of spline"),
    ("id:solver", _set("solver", {"race_control": "inner"}), "solver.race_control: must be one of outer, equal"),
    ("id:shaft-am", _set("interference", {"shaft_am": [0, 0.9]}), "interference.shaft_am[1]: must be <= 0.6, got 0.9"),
    ("id:line-am", _set("interference", {"line_am": -0.1}), "interference.line_am: must be >= 0, got -0.1"),
    ("id:shaft-power", _set("interference", {"shaft_am": 0.5, "shaft_power": [0, 4]}),
     "interference.shaft_power[0]: must be > 0, got 0"),
    ("id:shaft-am-pulse", _set("interference", {"shaft_am": [0, 1.5], "shaft_power": 4}),
     "interference.shaft_am[1]: must be <= 1, got 1.5"),
    ("id:ball-track", _set("variation", {"ball_track_fraction": [0, 0.5]}),
     "variation.ball_track_fraction[0]: must be > 0, got 0"),
    ("id:ball-track-high", _set("variation", {"ball_track_fraction": 1.5}),
     "variation.ball_track_fraction: must be <= 1, got 1.5"),
    ("id:ball-track-memory", _set("variation", {"ball_track_fraction": 0.5, "ball_track_memory": -1}),
     "variation.ball_track_memory: must be > 0, got -1"),
    ("id:structural-no-floor", _set("noise", {"structural": 0.5}),
     "noise.structural: needs noise.rms_m_s2"),
    ("id:structural-high", _set("noise", {"rms_m_s2": 1.0, "structural": [0.2, 1.5]}),
     "noise.structural[1]: must be <= 1, got 1.5"),
    ("id:shaft-harmonics-nyquist", _set("interference", {"shaft_harmonics": [1, 400]}),
     "interference.shaft_harmonics: 400 x the fastest shaft rate"),
    ("id:shaft-harmonic-am-alone", _set("interference", {"shaft_harmonic_am": [0, 0.1]}),
     "interference.shaft_harmonics: required with shaft_harmonic_am"),
    ("id:floor-both", _set("noise", {"rms_m_s2": 1.0, "floor_rel": [0.01, 0.1]}),
     "noise.floor_rel: give the floor either absolutely"),
    ("id:realism-unknown", _set("realism", "shiny"), "realism: must be one of none, standard"),
    ("id:tone-hz", _set("interference", {"tone_count": 2, "tone_hz": [5, 7000]}),
     "interference.tone_hz[1]: must be < 6000, got 7000"),
    ("id:tone-count", _set("interference", {"tone_am": [0, 0.1]}), "interference.tone_count: required with"),
    ("id:tone-count-order", _set("interference", {"tone_count": [3, 1]}),
     "interference.tone_count: must satisfy low <= high, got [3, 1]"),
    ("id:line-harmonics-nyquist", _set("interference", {"line_harmonics": [1, 200]}),
     "interference.line_harmonics: 200 x line_hz = 12000 Hz must be < fs_hz / 2"),
    ("id:line-harmonics-int", _set("interference", {"line_harmonics": [0.5]}),
     "interference.line_harmonics[0]: must be an integer"),
    ("id:line-harmonic-am-alone", _set("interference", {"line_harmonic_am": [0, 0.1]}),
     "interference.line_harmonics: required with line_harmonic_am"),
    ("id:line-hz", _set("interference", {"line_hz": 0}), "interference.line_hz: must be > 0, got 0"),
    ("id:clear-orders", _set("interference", {"clear_orders": 1.5}), "interference.clear_orders: must be < 1, got 1.5"),
    ("id:interference-key", _set("interference", {"mains": 50}), "interference.mains: unknown key"),
]


@pytest.mark.parametrize(("case", "edit", "match"), BAD, ids=[b[0] for b in BAD])
def test_bad_grid_one_line_and_nothing_written(tmp_path, capsys, case, edit, match):
    grid = tmp_path / "grid.yaml"
    if isinstance(edit, str):
        grid.write_text(edit)
    elif edit is not None:
        d = copy.deepcopy(BASE)
        edit(d)
        grid.write_text(yaml.safe_dump(d, sort_keys=False))
    out = tmp_path / "out"
    rc = main(["generate", "--grid", str(grid), "--out", str(out), "--n-jobs", "1", "--no-progress"])
    err = capsys.readouterr().err
    assert rc == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("acbb: error: "), err
    assert match in lines[0], lines[0]
    assert not out.exists()


def test_at_least_fifteen_kinds_of_bad_grid():
    assert len(BAD) >= 15


def test_exact_message_format():
    d = copy.deepcopy(BASE)
    d["grid"]["speed_rpm"] = [10000, 20000, -100]
    with pytest.raises(GridError, match=r"^grid\.speed_rpm\[2\]: must be > 0, got -100$"):
        grid_from_dict(d)


@pytest.mark.parametrize(("argv", "match"), [
    (["--shard-size", "0"], "--shard-size must be >= 1"),
    (["--n-jobs", "two"], "--n-jobs must be an integer"),
    (["--backend", "ray"], "invalid choice"),
    (["--backend", "dask"], "--scheduler: required with --backend dask"),
    (["--scheduler", "tcp://127.0.0.1:1"], "--scheduler: only used with --backend dask"),
])
def test_bad_flags(tmp_path, capsys, argv, match):
    grid = tmp_path / "grid.yaml"
    grid.write_text(yaml.safe_dump(BASE))
    out = tmp_path / "out"
    rc = main(["generate", "--grid", str(grid), "--out", str(out), "--no-progress", *argv])
    err = capsys.readouterr().err
    assert rc == 2 and len(err.strip().splitlines()) == 1 and match in err, err
    assert not out.exists()


def test_pulse_shaft_and_random_am_options_resolve_and_reach_the_samples():
    from acbb_sim.dataset.plan import make_plan
    from acbb_sim.dataset.sampling import sample_config

    d = copy.deepcopy(BASE)
    d["interference"] = {"shaft_am": [0.2, 1.0], "shaft_power": [0.5, 8], "random_am": [0, 0.8]}
    g = grid_from_dict(d)
    assert g.interference.shaft_power == Range(0.5, 8.0) and g.interference.random_am == Range(0.0, 0.8)
    itf = g.to_dict()["interference"]  # the resolved grid in dataset_info.json, and so the fingerprint, hold them
    assert itf["shaft_power"] == [0.5, 8.0] and itf["random_am"] == [0.0, 0.8]
    d["interference"]["shaft_power"] = [0.5, 4]
    assert grid_from_dict(d).fingerprint() != g.fingerprint()  # a rerun with another power is another dataset
    plan = make_plan(g)
    cfgs = [sample_config(g, plan.conditions, i)[0] for i in range(plan.n_samples)]
    assert all(0.5 <= c.shaft_power <= 8 and 0.2 <= c.shaft_am <= 1 and 0 <= c.random_am <= 0.8 for c in cfgs)
    assert len({c.shaft_power for c in cfgs}) == len(cfgs)  # drawn per sample
    # Without the new keys a grid keeps the cosine law and its earlier random stream.
    plain = grid_from_dict(copy.deepcopy(BASE))
    c0 = sample_config(plain, make_plan(plain).conditions, 0)[0]
    assert c0.shaft_power == 0.0 and c0.random_am == 0.0
    with pytest.raises(GridError, match=r"interference.random_am_hz: must be < 6000"):
        grid_from_dict(copy.deepcopy(BASE) | {"interference": {"random_am": 0.5, "random_am_hz": 7000}})


def test_ball_track_options_resolve_and_reach_the_samples():
    from acbb_sim.dataset.plan import make_plan
    from acbb_sim.dataset.sampling import sample_config

    d = copy.deepcopy(BASE)
    d["grid"]["fault"] = ["healthy", "ball"]
    d["variation"] = {"ball_track_fraction": [0.3, 0.6], "ball_track_memory": [1, 4]}
    g = grid_from_dict(d)
    assert g.variation.ball_track_fraction == Range(0.3, 0.6) and g.variation.ball_track_memory == Range(1.0, 4.0)
    var = g.to_dict()["variation"]
    assert var["ball_track_fraction"] == [0.3, 0.6] and var["ball_track_memory"] == [1.0, 4.0]
    d["variation"]["ball_track_fraction"] = 0.5
    assert grid_from_dict(d).fingerprint() != g.fingerprint()
    plan = make_plan(g)
    cfgs = [sample_config(g, plan.conditions, i)[0] for i in range(plan.n_samples)]
    assert all(0.3 <= c.ball_track_fraction <= 0.6 and 1 <= c.ball_track_memory <= 4 for c in cfgs)
    assert len({c.ball_track_fraction for c in cfgs}) == len(cfgs)
    # Without the keys: every contact, and the earlier random stream (same draws as before the option existed).
    plain = grid_from_dict(copy.deepcopy(BASE))
    c0 = sample_config(plain, make_plan(plain).conditions, 0)[0]
    assert c0.ball_track_fraction == 1.0 and plain.to_dict()["variation"]["ball_track_fraction"] is None


def test_structural_noise_option_resolves_and_reaches_the_samples():
    from acbb_sim.dataset.plan import make_plan
    from acbb_sim.dataset.sampling import sample_config
    from acbb_sim.dataset.simulate import SimulationConfig

    d = copy.deepcopy(BASE)
    d["noise"] = {"rms_m_s2": [0.5, 2.0], "structural": [0.2, 0.9]}
    g = grid_from_dict(d)
    assert g.noise.structural == Range(0.2, 0.9) and g.to_dict()["noise"]["structural"] == [0.2, 0.9]
    plan = make_plan(g)
    cfgs = [sample_config(g, plan.conditions, i)[0] for i in range(plan.n_samples)]
    assert all(0.2 <= c.noise_structural <= 0.9 for c in cfgs)
    assert len({c.noise_structural for c in cfgs}) == len(cfgs)
    # Without the key: no structural share, the earlier random stream and the earlier fingerprint's fields.
    d["noise"] = {"rms_m_s2": [0.5, 2.0]}
    plain = grid_from_dict(d)
    assert "structural" not in plain.to_dict()["noise"] and plain.fingerprint() != g.fingerprint()
    c_plain = [sample_config(plain, plan.conditions, i)[0] for i in range(plan.n_samples)]
    assert all(c.noise_structural == 0.0 for c in c_plain)
    assert [c.noise_rms_m_s2 for c in c_plain] == [c.noise_rms_m_s2 for c in cfgs]
    with pytest.raises(ValueError, match=r"noise_structural: must be a share"):
        SimulationConfig(bearing=g.bearing, speed_rpm=1797, radial_load_n=300, axial_load_n=0,
                         noise_structural=1.2)


def test_tone_options_resolve_and_reach_the_samples():
    from acbb_sim.dataset.plan import make_plan
    from acbb_sim.dataset.sampling import sample_config
    from acbb_sim.dataset.simulate import SimulationConfig

    d = copy.deepcopy(BASE)
    d["samples_per_condition"] = 10
    d["noise"] = {"rms_m_s2": 1.0}
    d["interference"] = {"tone_count": [1, 3], "tone_hz": [10, 500], "tone_am": [0.05, 0.2]}
    g = grid_from_dict(d)
    assert g.interference.tone_count == (1, 3) and g.to_dict()["interference"]["tone_hz"] == [10.0, 500.0]
    plan = make_plan(g)
    cfgs = [sample_config(g, plan.conditions, i)[0] for i in range(plan.n_samples)]
    assert all(1 <= len(c.tones) <= 3 for c in cfgs) and {len(c.tones) for c in cfgs} == {1, 2, 3}
    assert all(10 <= f <= 500 and 0.05 <= a <= 0.2 for c in cfgs for f, a in c.tones)
    # Without the keys: no tones, the earlier stream and fingerprint fields.
    d.pop("interference")
    plain = grid_from_dict(d)
    assert "tone_count" not in plain.to_dict()["interference"]
    assert all(sample_config(plain, plan.conditions, i)[0].tones == () for i in range(plan.n_samples))
    assert [sample_config(plain, plan.conditions, i)[0].noise_rms_m_s2 for i in range(4)] == \
        [c.noise_rms_m_s2 for c in cfgs[:4]]
    # depths summing past 1 are a floor amplitude |1 + sum| (simulate._tone_modulation); a negative depth or a tone
    # at or past Nyquist is an error
    deep = SimulationConfig(bearing=g.bearing, speed_rpm=1797, radial_load_n=300, axial_load_n=0, fs_hz=12000,
                            tones=((100.0, 0.6), (200.0, 0.6)))
    assert deep.tones == ((100.0, 0.6), (200.0, 0.6))
    for bad in (((100.0, -0.1),), ((6000.0, 0.1),)):
        with pytest.raises(ValueError, match=r"tones: need frequencies in \(0, fs_hz / 2\) and depths >= 0"):
            SimulationConfig(bearing=g.bearing, speed_rpm=1797, radial_load_n=300, axial_load_n=0, fs_hz=12000,
                             tones=bad)
    with pytest.raises(ValueError, match=r"tones: must be \(frequency_hz, depth\) pairs"):
        SimulationConfig(bearing=g.bearing, speed_rpm=1797, radial_load_n=300, axial_load_n=0, tones=(5.0,))


def test_line_harmonics_become_tones_at_multiples_of_the_mains():
    from acbb_sim.dataset.plan import make_plan
    from acbb_sim.dataset.sampling import sample_config

    d = copy.deepcopy(BASE)
    d["noise"] = {"rms_m_s2": 1.0}
    d["interference"] = {"line_hz": 50, "line_harmonics": [1, 3, 6], "line_harmonic_am": [0.05, 0.15]}
    g = grid_from_dict(d)
    assert g.interference.line_harmonics == (1, 3, 6)
    assert g.to_dict()["interference"]["line_harmonics"] == [1, 3, 6]
    plan = make_plan(g)
    for i in range(plan.n_samples):
        tones = sample_config(g, plan.conditions, i)[0].tones
        assert [f for f, _ in tones] == [50.0, 150.0, 300.0] and all(0.05 <= a <= 0.15 for _, a in tones)


# --- the realism profile -------------------------------------------------------------------------------------------

def _profiled(fs_hz, speeds, **sections):
    d = copy.deepcopy(BASE)
    d["realism"] = "standard"
    d["signal"]["fs_hz"] = fs_hz
    d["grid"]["speed_rpm"] = speeds
    d.update(sections)
    return grid_from_dict(d)


def test_realism_profile_follows_the_machine():
    cwru = _profiled(12000, [1730, 1797])
    rig = _profiled(51200, [600, 1200])
    # transfer-path modes at the same fractions of fs: 1.5-5.5 kHz at 12 kHz, 6.4-23.4 kHz at 51.2 kHz
    assert (cwru.transfer_path.frequency_hz.low, cwru.transfer_path.frequency_hz.high) == pytest.approx((1500, 5496))
    assert rig.transfer_path.frequency_hz.low == pytest.approx(0.125 * 51200)
    assert rig.transfer_path.frequency_hz.high == pytest.approx(0.458 * 51200)
    assert cwru.transfer_path.enabled and rig.transfer_path.enabled
    # speed jitter: half the widest gap between grid speeds, within 0.45-10 % of the slowest; the floor relative to
    # the reference fault, not in m/s^2
    assert cwru.variation.speed_jitter_rpm == pytest.approx(33.5)  # 67 rpm apart
    assert rig.variation.speed_jitter_rpm == pytest.approx(60.0)  # 600 rpm apart: capped at 10 % of 600
    assert _profiled(12000, [1730, 1747, 1764]).variation.speed_jitter_rpm == pytest.approx(8.5)
    assert _profiled(12000, [1797]).variation.speed_jitter_rpm == pytest.approx(0.0045 * 1797)  # a lone speed
    assert _profiled(51200, [600, 700, 800]).variation.speed_jitter_rpm == pytest.approx(50.0)
    assert _profiled(12000, [1730, 1731]).variation.speed_jitter_rpm == pytest.approx(0.0045 * 1730)  # the floor
    assert rig.noise.rms_m_s2 is None and rig.noise.floor_rel == Range(0.006, 0.25)
    assert rig.interference.shaft_power == Range(0.5, 8.0) and rig.variation.ball_track_fraction == Range(0.2, 1.0)
    assert rig.training == {"envelope_band": [0.15, 0.45]}
    assert rig.to_dict()["realism"] == "standard"
    plain = copy.deepcopy(BASE)
    assert grid_from_dict(plain).to_dict().get("realism") is None  # grids without it keep their fingerprint


def test_realism_profile_keys_are_overridden_one_by_one():
    g = _profiled(12000, [1797], transfer_path={"n_modes": [2, 2]}, noise={"rms_m_s2": [1.0, 2.0]},
                  interference={"line_hz": 50}, training={"window_revolutions": 8})
    assert g.transfer_path.n_modes == (2, 2)
    assert g.transfer_path.frequency_hz == Range(1500.0, 0.458 * 12000)  # the profile's, kept
    assert g.noise.rms_m_s2 == Range(1.0, 2.0) and g.noise.floor_rel is None  # an absolute floor replaces it
    assert g.noise.snr_db == Range(0.0, 20.0)
    assert g.interference.line_hz == 50.0 and g.interference.line_am == Range(0.0, 0.6)
    assert g.training == {"envelope_band": [0.15, 0.45], "window_revolutions": 8}
    none = copy.deepcopy(BASE)
    none["realism"] = "none"
    assert not grid_from_dict(none).transfer_path.enabled


def test_template_grid_for_a_new_machine_validates():
    g = load_grid(DATASETS / "my_machine.yaml")
    assert g.realism == "standard" and g.signal.fs_hz == 51200 and min(g.grid.speed_rpm) == 600
    assert g.transfer_path.frequency_hz.low == pytest.approx(0.125 * 51200) and g.interference.line_hz == 50
    assert g.variation.speed_jitter_rpm == pytest.approx(50.0)  # half its 100 rpm steps: no speed left unseen


def test_mfpt_grid_states_the_machine():
    g = load_grid(DATASETS / "mfpt.yaml")
    assert g.bearing.n_balls == 8 and g.signal.fs_hz == 48828 and g.grid.speed_rpm == (1500,)
    assert g.realism == "standard" and g.transfer_path.frequency_hz.high == pytest.approx(0.458 * 48828)


def test_floor_rel_follows_the_reference_fault_and_shaft_harmonics_follow_the_speed():
    from acbb_sim.dataset.plan import make_plan
    from acbb_sim.dataset.sampling import reference_level_m_s2, sample_config

    d = copy.deepcopy(BASE)
    d["grid"]["speed_rpm"] = [600, 1797]
    d["grid"]["fault"] = ["outer_race"]
    d["noise"] = {"floor_rel": 0.1}
    d["transfer_path"] = {"enabled": True, "frequency_hz": [1500, 5500]}
    d["interference"] = {"shaft_harmonics": [1, 3], "shaft_harmonic_am": 0.05}
    g = grid_from_dict(d)
    plan = make_plan(g)
    levels = []
    for c in plan.conditions:
        cfg, _ = sample_config(g, plan.conditions, c.condition_id * g.samples_per_condition)
        ref = reference_level_m_s2(g, c.speed_rpm, c.radial_load_n, c.axial_load_n)
        assert cfg.noise_rms_m_s2 == pytest.approx(0.1 * ref)
        assert [f for f, _ in cfg.tones] == pytest.approx([cfg.speed_rpm / 60, 3 * cfg.speed_rpm / 60])
        assert [a for _, a in cfg.tones] == [0.05, 0.05]
        levels.append(ref)
    assert abs(levels[1] / levels[0] - 1) > 0.05  # the level is the condition's own, not a constant


def test_floor_reference_sample_scales_the_floor_by_the_samples_own_defect():
    """noise.floor_reference: sample: a fault sample's floor is floor_rel x the reference fault at its own defect
    length, a healthy sample's that at the grid's geometric mean, as under the default (grid), which stays out of
    the resolved grid so that grids without the key keep their fingerprint."""
    from acbb_sim.dataset.plan import make_plan
    from acbb_sim.dataset.sampling import reference_level_m_s2, sample_config

    d = copy.deepcopy(BASE)
    d["grid"]["defect_length_mm"] = [0.178, 0.533]
    d["noise"] = {"floor_rel": 0.1}
    g_grid = grid_from_dict(d)
    d["noise"]["floor_reference"] = "sample"
    g = grid_from_dict(d)
    assert "floor_reference" not in g_grid.to_dict()["noise"] and g.to_dict()["noise"]["floor_reference"] == "sample"
    assert g.fingerprint() != g_grid.fingerprint()
    plan = make_plan(g)
    mean = reference_level_m_s2(g, 1797.0, 300.0, 0.0)
    seen = set()
    for c in plan.conditions:
        cfg, _ = sample_config(g, plan.conditions, c.condition_id * g.samples_per_condition)
        cfg_grid, _ = sample_config(g_grid, make_plan(g_grid).conditions, c.condition_id * g.samples_per_condition)
        own = mean if c.fault == "healthy" else reference_level_m_s2(g, 1797.0, 300.0, 0.0, c.defect_length_mm)
        assert cfg.noise_rms_m_s2 == pytest.approx(0.1 * own)
        assert cfg_grid.noise_rms_m_s2 == pytest.approx(0.1 * reference_level_m_s2(g_grid, 1797.0, 300.0, 0.0))
        seen.add((c.fault, c.defect_length_mm))
    assert {f for f, _ in seen} == {"healthy", "outer_race"} and len(seen) == 3
    small, large = (reference_level_m_s2(g, 1797.0, 300.0, 0.0, L) for L in (0.178, 0.533))
    assert small < mean < large  # the rigid-ball cap: a longer pit is louder, so the two choices differ
    with pytest.raises(ValueError, match="floor_reference"):
        grid_from_dict(copy.deepcopy(d) | {"noise": {"floor_rel": 0.1, "floor_reference": "own"}})
    with pytest.raises(ValueError, match="noise.floor_reference: sample .* needs noise.floor_rel or a background"):
        grid_from_dict(copy.deepcopy(d) | {"noise": {"rms_m_s2": 0.1, "floor_reference": "sample"}})


def test_floor_lines_on_a_fault_line_are_left_out():
    """interference.clear_orders: the mains AM (2x, 4x line_hz) and any floor tone within that many shaft orders of
    1-3 x BPFO / BPFI / 2xBSF is dropped from the sample (after its draws); lines clear of them are kept."""
    from acbb_sim.dataset.plan import make_plan
    from acbb_sim.dataset.sampling import fault_line_orders, sample_config

    d = copy.deepcopy(BASE)
    d["grid"]["fault"] = ["healthy"]
    d["noise"] = {"rms_m_s2": 1.0}
    bpfi_hz = float(fault_line_orders(grid_from_dict(d).bearing, 1797)[1]) * 1797 / 60  # 1 x BPFI [Hz]
    # mains at half the BPFI: its 2x AM line and its 2nd harmonic tone sit on BPFI; its 3rd harmonic (8.1 orders)
    # is 0.95 orders from 2 x BPFO and clear of every line; two random tones besides
    d["interference"] = {"line_hz": bpfi_hz / 2, "line_am": [0.3, 0.3], "tone_count": [2, 2], "tone_am": [0.1, 0.1],
                         "tone_hz": [5, 600], "line_harmonics": [2, 3], "line_harmonic_am": [0.1, 0.1]}
    kept = grid_from_dict(d)
    d["interference"]["clear_orders"] = 0.25
    cleared = grid_from_dict(d)
    plan = make_plan(kept)
    a, _ = sample_config(kept, plan.conditions, 0)
    b, _ = sample_config(cleared, plan.conditions, 0)
    assert a.line_am == 0.3 and b.line_am == 0.0
    lines = fault_line_orders(kept.bearing, a.speed_rpm)
    far = [t for t in a.tones if np.min(np.abs(t[0] / (a.speed_rpm / 60) - lines)) >= 0.25]
    assert b.tones == tuple(far)  # the same draws; only the tones on a fault line are gone
    assert (bpfi_hz, 0.1) in a.tones and (bpfi_hz, 0.1) not in b.tones and (1.5 * bpfi_hz, 0.1) in b.tones
    assert a.noise_rms_m_s2 == b.noise_rms_m_s2 and a.seed == b.seed
    d["interference"]["line_hz"] = 60.0  # 2x = 4.01 orders at 1797 rpm: 0.43 from BPFO, 0.70 from 2xBSF
    c, _ = sample_config(grid_from_dict(d), plan.conditions, 0)
    assert c.line_am == 0.3


def test_standard_profile_keeps_the_mains_off_the_mfpt_inner_race_line():
    """At 1500 rpm the MFPT bearing's BPFI (4.76 orders, 119 Hz) sits on 2 x 60 Hz: the profile leaves the mains
    AM out of every sample there and keeps it on the CWRU machine, whose fault lines are clear of 120 / 240 Hz."""
    from acbb_sim.dataset.plan import make_plan
    from acbb_sim.dataset.sampling import sample_config

    for name, on in (("mfpt.yaml", False), ("cwru.yaml", True)):
        g = load_grid(DATASETS / name)
        assert g.interference.clear_orders == 0.25
        plan = make_plan(g)
        n = len(plan.conditions) * g.samples_per_condition
        depths = [sample_config(g, plan.conditions, i)[0].line_am for i in range(0, n, n // 40)]
        assert all(x > 0 for x in depths) if on else all(x == 0 for x in depths)


def test_every_shipped_grid_says_what_it_is_in_its_own_words():
    """``acbb grids`` lists each grid's ``description``: every shipped grid has one, and no two are alike."""
    texts = {p.stem: (yaml.safe_load(p.read_text()) or {}).get("description") for p in DATASETS.glob("*.yaml")}
    assert all(isinstance(t, str) and len(t) > 40 for t in texts.values()), \
        [k for k, t in texts.items() if not isinstance(t, str) or len(t) <= 40]
    assert len(set(texts.values())) == len(texts)


def test_a_yaml_alias_bomb_is_refused_before_it_expands(tmp_path):
    levels = ["a0: &a0 [1, 1, 1, 1, 1, 1, 1, 1, 1]"]
    levels += [f"a{i}: &a{i} [{', '.join([f'*a{i - 1}'] * 9)}]" for i in range(1, 9)]  # 9^9 values when walked
    path = tmp_path / "bomb.yaml"
    path.write_text("\n".join(levels) + "\n")
    with pytest.raises(GridError, match=r"bomb.yaml: more than 16 YAML aliases"):
        load_grid(path)
    few = tmp_path / "few.yaml"  # a handful of aliases is a grid like any other (here: an invalid one)
    few.write_text("x: &x 1\ny: *x\n")
    with pytest.raises(GridError) as e:
        load_grid(few)
    assert "aliases" not in str(e.value)


# --- implausible noise and defect sizes: refused or warned before anything is simulated -----------------------------

GRID = CHEAP_GRID  # refused or failed runs, and bad values (tests/conftest.py)


def test_implausible_noise_and_defects(tmp_path, capsys):
    grid = tmp_path / "g.yaml"
    grid.write_text(json.dumps(dict(GRID, noise={"snr_db": -200})))
    assert main(["generate", "--grid", str(grid), "--out", str(tmp_path / "ds"), "--dry-run"]) == 2
    one_error_line(capsys, "noise.snr_db: must be >= -40, got -200")
    small = tmp_path / "g.json"
    small.write_text(json.dumps(dict(GRID, grid=dict(GRID["grid"], defect_length_mm=[1e-9]))))
    assert main(["generate", "--grid", str(small), "--out", str(tmp_path / "ds"), "--dry-run"]) == 0
    warnings = [ln for ln in capsys.readouterr().err.splitlines() if "defect_length_mm" in ln]
    assert warnings == ["acbb: warning: grid.defect_length_mm: 1e-09 mm (a fault) is below 1 um: the signal is the "
                        "healthy bearing's, and its rows carry a fault label on a healthy signal"]
    assert main(["simulate", "--preset", "skf6205", "--speed-rpm", "1797", "--radial-load-n", "300",
                 "--axial-load-n", "0", "--fault", "outer_race", "--defect-length-mm", "0.0005", "--duration-s", "0.01",
                 "--fs-hz", "12000", "--out", str(tmp_path / "one.parquet")]) == 0
    assert "0.0005 mm (outer race) is below 1 um" in capsys.readouterr().err


def test_a_grid_may_give_the_floor_a_comb_whose_depths_sum_past_1():
    # the floor's amplitude is |1 + sum| (simulate._tone_modulation): no bound on the depths' sum
    d = copy.deepcopy(CHEAP_GRID)
    d.setdefault("noise", {})["rms_m_s2"] = 1.0
    d["interference"] = {"shaft_harmonics": list(range(1, 17)), "shaft_harmonic_am": [0, 0.1]}
    g = grid_from_dict(d)
    assert len(g.interference.shaft_harmonics) * g.interference.shaft_harmonic_am.high == pytest.approx(1.6)


def test_a_missing_bearing_file_names_where_it_was_looked_for(tmp_path):
    d = copy.deepcopy(CHEAP_GRID)
    d["bearing"] = "real/nope.yaml"  # a path relative to the grid file, as the shipped MFPT grid's
    (tmp_path / "g.yaml").write_text(yaml.safe_dump(d))
    with pytest.raises(GridError, match=r"bearing: bearing file not found: real/nope.yaml \(looked for beside the "
                                        r"grid file, in .*, and in the working folder\)") as e:
        load_grid(tmp_path / "g.yaml")
    assert str(tmp_path.resolve()) in str(e.value)
