"""``acbb_sim.dataset.recordings``: the real-data loaders and manifests (the shipped manifests against the
recordings, the manifest format's errors), and where a manifest's recordings are: the real-data root
(``--real-dir`` / ``ACBB_REAL_DATA``, ``# root: data``) or the manifest's own folder, with errors naming what is
missing (docs/real-data.md)."""

import csv
import re
from pathlib import Path

import numpy as np
import pytest
from conftest import HEADER, REALDATA, ROOT_LINE, _grid, _signal

from acbb_sim.cli.acbb import main
from acbb_sim.dataset.grid import grid_from_dict
from acbb_sim.dataset.recordings import (
    CWRU12K_LABEL_INCONSISTENT,
    CWRU48K_LABEL_INCONSISTENT,
    G,
    RealDataError,
    load_cwru,
    load_manifest,
    parse_real_spec,
    read_manifest,
)
from acbb_sim.dataset.validate import GridError
from acbb_sim.physics.bearing import load_bearing

CWRU = REALDATA / "cwru"
needs_cwru = pytest.mark.skipif(not CWRU.is_dir(), reason=f"real CWRU data not found at {CWRU}")

# The committed manifests: their recordings are relative to the real-data root (`# root: data`), which the conftest
# sets for the session (ACBB_REAL_DATA = REALDATA), so their skip conditions look under REALDATA too.
REPO = Path(__file__).resolve().parents[1]
REAL_SETS = REPO / "datasets" / "real"
CWRU48_MANIFEST = REAL_SETS / "cwru48k_manifest.csv"
CWRU48_BEARING = REAL_SETS / "skf6205_cwru.yaml"
CWRU48 = REALDATA / "cwru" / "48k_DE"
needs_cwru48 = pytest.mark.skipif(
    not CWRU48.is_dir(), reason=f"real CWRU 48 kHz data not found at {CWRU48} (used by {CWRU48_MANIFEST.name})")
CWRU12_DE_MANIFEST = REAL_SETS / "cwru12k_de_manifest.csv"
CWRU12_FE_MANIFEST = REAL_SETS / "cwru12k_fe_manifest.csv"
CWRU12 = REALDATA / "cwru" / "12k_DE"
needs_cwru12 = pytest.mark.skipif(
    not CWRU12.is_dir(), reason=f"real CWRU 12 kHz data not found at {CWRU12} (used by {CWRU12_DE_MANIFEST.name})")
MFPT_MANIFEST = REAL_SETS / "mfpt_manifest.csv"
MFPT = REALDATA / "mfpt"
needs_mfpt = pytest.mark.skipif(
    not MFPT.is_dir(), reason=f"real MFPT data not found at {MFPT} (used by {MFPT_MANIFEST.name})")
# shared/realdata/README.md, scoring rule: OR014@6 (files 197-200) and B021 (files 222-225) contradict their label.
CWRU12_INCONSISTENT = {f"12k_Drive_End_OR014@6_{hp}_{197 + hp}" for hp in range(4)} | {
    f"12k_Drive_End_B021_{hp}_{222 + hp}" for hp in range(4)}
CWRU48_INCONSISTENT = {"48k_Drive_End_B021_0_226", "48k_Drive_End_OR014@6_0_201", "48k_Drive_End_IR014_0_174"}
HITSM_MANIFEST = REAL_SETS / "hitsm_mfs_manifest.csv"
HITSM = REALDATA / "hitsm_mfs"
needs_hitsm = pytest.mark.skipif(
    not HITSM.is_dir(), reason=f"real HIT-SM MFS data not found at {HITSM} (used by {HITSM_MANIFEST.name})")


@needs_cwru
def test_cwru_loader():
    recs = load_cwru(CWRU)
    labels = [r.label for r in recs]
    # realdata/README.md: 36 files at 12 kHz (IR, B, OR@6 x 3 sizes x 4 loads) + the healthy file.
    assert len(recs) == 37
    assert labels.count("healthy") == 1 and labels.count("outer_race") == 12
    healthy = next(r for r in recs if r.label == "healthy")
    assert healthy.fs_hz == 12000.0 and healthy.meta["resampled_from_hz"] == 48000.0
    assert len(healthy.signal) == pytest.approx(243938 / 4, abs=2)
    r = next(r for r in recs if r.name == "12k_Drive_End_IR007_0_105")
    assert r.speed_rpm == 1797.0 and r.defect_size_mm == pytest.approx(0.1778)
    assert 0.01 * G < np.std(r.signal) < 100 * G  # m/s^2, from g


@needs_cwru
def test_cwru_quirk_file_key():
    # realdata/README.md: 48k_Drive_End_IR014_0_174.mat stores X173_* and holds 63 788 samples.
    recs = load_cwru(CWRU, subsets=("48k_DE",), fs_hz=None)
    r = next(r for r in recs if r.name == "48k_Drive_End_IR014_0_174")
    assert r.meta["variable"] == "X173_DE_time" and len(r.signal) == 63788
    assert not any(r.meta["position"] in ("3", "12") for r in recs)


@needs_cwru
def test_cwru_loader_flags_the_label_inconsistent_files():
    recs = load_cwru(CWRU)
    assert {r.name for r in recs if not r.meta["label_consistent"]} == CWRU12_INCONSISTENT
    assert sum(r.meta["label_consistent"] for r in recs) == 29
    assert CWRU12K_LABEL_INCONSISTENT == {197, 198, 199, 200, 222, 223, 224, 225}
    # the 48 kHz set has its own subset: B021 and OR014@6 (the same bearings) and IR014 (no inner-race line)
    recs48 = load_cwru(CWRU, subsets=("48k_DE",), fs_hz=None, exclude_positions=())
    assert {r.name for r in recs48 if not r.meta["label_consistent"]} == CWRU48_INCONSISTENT
    assert CWRU48K_LABEL_INCONSISTENT == {174, 201, 226} and sum(r.meta["label_consistent"] for r in recs48) == 10


@needs_cwru48
def test_cwru48k_manifest_loads_every_recording():
    recs = load_manifest(CWRU48_MANIFEST)
    # realdata/README.md: 13 files at 48 kHz, 0 hp (IR, B, OR@6 x 3 sizes, OR@3 and OR@12 x 2 sizes) + healthy.
    assert len(recs) == 14
    by_name = {r.name: r for r in recs}
    labels = [r.label for r in recs]
    assert (labels.count("healthy"), labels.count("inner_race"), labels.count("ball"),
            labels.count("outer_race")) == (1, 3, 3, 7)
    bearing = load_bearing(CWRU48_BEARING)
    sizes = {"007": 0.178, "014": 0.356, "021": 0.533}  # 0.007 / 0.014 / 0.021 in
    for r in recs:
        assert r.fs_hz == 48000.0 and 1790 <= r.speed_rpm <= 1800  # 0 hp, about 1797 rpm
        assert r.bearing == bearing
        assert r.signal.ndim == 1 and len(r.signal) > 60000 and np.all(np.isfinite(r.signal))
        if r.label == "healthy":
            assert r.defect_size_mm is None
        else:
            assert r.defect_size_mm == sizes[re.match(r"48k_Drive_End_(IR|OR|B)(\d{3})", r.name)[2]], r.name
    assert by_name["normal_0_97"].label == "healthy" and len(by_name["normal_0_97"].signal) == 243938
    assert len(by_name["48k_Drive_End_IR014_0_174"].signal) == 63788  # the X173_* quirk file
    # The CSV agrees with the files: same samples (in g here, m/s^2 from load_cwru) and the measured X<NNN>RPM.
    cwru = {r.name: r for r in load_cwru(CWRU48.parent, subsets=("48k_DE", "normal"), fs_hz=None,
                                         exclude_positions=())}
    assert set(cwru) == set(by_name)
    assert {r.name for r in recs if not r.meta["label_consistent"]} == CWRU48_INCONSISTENT
    for name, r in by_name.items():
        assert r.label == cwru[name].label and r.speed_rpm == cwru[name].speed_rpm, name
        assert r.meta["label_consistent"] == cwru[name].meta["label_consistent"], name
        np.testing.assert_array_equal(r.signal * G, cwru[name].signal)


@needs_cwru12
def test_cwru12k_de_manifest_matches_the_cwru_loader():
    recs = load_manifest(CWRU12_DE_MANIFEST)
    # realdata/README.md: 36 files at 12 kHz (IR, B, OR@6 x 3 sizes x 4 loads) + the 48 kHz healthy file.
    assert len(recs) == 37
    labels = [r.label for r in recs]
    assert (labels.count("healthy"), labels.count("inner_race"), labels.count("ball"),
            labels.count("outer_race")) == (1, 12, 12, 12)
    assert {r.name for r in recs if not r.meta["label_consistent"]} == CWRU12_INCONSISTENT
    sizes = {"007": 0.178, "014": 0.356, "021": 0.533}  # 0.007 / 0.014 / 0.021 in
    cwru = {r.name: r for r in load_cwru(CWRU12.parent, fs_hz=None)}
    assert set(cwru) == {r.name for r in recs}
    for r in recs:
        c = cwru[r.name]
        assert (r.label, r.fs_hz, r.speed_rpm, r.meta["label_consistent"]) == (
            c.label, c.fs_hz, c.speed_rpm, c.meta["label_consistent"]), r.name
        assert r.bearing == load_bearing(CWRU48_BEARING)
        np.testing.assert_array_equal(r.signal * G, c.signal)
        if r.label != "healthy":
            assert r.defect_size_mm == sizes[re.match(r"12k_Drive_End_(IR|OR|B)(\d{3})", r.name)[2]], r.name
    assert next(r for r in recs if r.label == "healthy").fs_hz == 48000.0


@needs_cwru12
def test_cwru12k_fe_manifest_is_the_de_manifest_on_the_fan_end_channel():
    import scipy.io

    de, fe = read_manifest(CWRU12_DE_MANIFEST).rows, read_manifest(CWRU12_FE_MANIFEST).rows
    assert len(fe) == 37
    for a, b in zip(de, fe, strict=True):  # same rows, same flags; only the channel differs
        assert {k: v for k, v in a.items() if k != "signal_key"} == {k: v for k, v in b.items() if k != "signal_key"}
        assert b["signal_key"] == a["signal_key"].replace("_DE_time", "_FE_time") != a["signal_key"]
    recs = {r.name: r for r in load_manifest(CWRU12_FE_MANIFEST)}
    assert {n for n, r in recs.items() if not r.meta["label_consistent"]} == CWRU12_INCONSISTENT
    m = scipy.io.loadmat(CWRU12 / "12k_Drive_End_IR007_0_105.mat")
    np.testing.assert_array_equal(recs["12k_Drive_End_IR007_0_105"].signal, m["X105_FE_time"].ravel())
    assert not np.allclose(m["X105_FE_time"], m["X105_DE_time"])


@needs_mfpt
def test_mfpt_manifest_loads_every_recording():
    import scipy.io

    recs = load_manifest(MFPT_MANIFEST)
    # realdata/README.md: 7 inner-race and 7 outer-race files, 146 484 samples at 48 828 Hz, 25 Hz shaft rate.
    assert len(recs) == 14
    assert [r.label for r in recs].count("inner_race") == 7 and [r.label for r in recs].count("outer_race") == 7
    for r in recs:
        assert (r.fs_hz, r.speed_rpm, r.defect_size_mm, r.meta["label_consistent"]) == (48828.0, 1500.0, None, True)
        assert r.signal.shape == (146484,) and np.all(np.isfinite(r.signal))
        assert r.label == ("inner_race" if r.name.startswith("InnerRace") else "outer_race")
    # the files' own BPFO / BPFI / BSF match the bearing YAML (their FTF, 14.84 Hz, is wrong: README)
    m = scipy.io.loadmat(MFPT / "OuterRaceFault_vload_3.mat")
    f = recs[0].frequencies_hz
    for key in ("bpfo", "bpfi", "bsf"):
        assert f[key] == pytest.approx(float(m[key.upper()].ravel()[0]), rel=1e-3), key


@needs_hitsm
def test_hitsm_manifest_matches_the_shared_one():
    recs = load_manifest(HITSM_MANIFEST)
    # realdata/README.md: healthy / IR / OR at 600, 900, 1200 rpm, arcs of 2 / 5 / 8 degrees; 262 144 samples each
    assert len(recs) == 21
    assert [r.label for r in recs].count("healthy") == 3
    with open(HITSM / "manifest.csv", newline="") as f:
        shared = {Path(row["path"]).stem: row for row in csv.DictReader(f)}
    assert set(shared) == {r.name for r in recs}
    # 1 degree of arc of the raceway circle [mm]: pi x the raceway diameter (31.10 / 46.98 mm) / 360
    arc_mm = {"inner_race": 31.10 * np.pi / 360, "outer_race": 46.98 * np.pi / 360}
    for r in recs:
        row = shared[r.name]
        assert (r.label, r.fs_hz, r.speed_rpm, r.meta["variable"] if "variable" in r.meta else row["signal_key"]) \
            == (row["label"], float(row["fs_hz"]), float(row["speed_rpm"]), row["signal_key"]), r.name
        assert r.signal.shape == (262144,) and np.all(np.isfinite(r.signal)) and r.meta["label_consistent"]
        assert r.bearing == load_bearing("skf6205")
        if r.label == "healthy":
            assert r.defect_size_mm is None
        else:  # the arc's length on its raceway: circumference / 360 x the arc in the file name
            arc = int(re.match(r"(IR|OR)(\d)_", r.name)[2])
            assert r.defect_size_mm == pytest.approx(arc_mm[r.label] * arc, abs=5e-4), r.name


# ------------------------------------------------------------------------------------------------------------
# The manifest format and its errors


def _write_manifest(tmp_path, rows, header="path,label,fs_hz,speed_rpm,bearing"):
    p = tmp_path / "m.csv"
    p.write_text(header + "\n" + "\n".join(rows) + "\n")
    return p


def test_manifest_npy_csv(tmp_path):
    np.save(tmp_path / "a.npy", np.sin(np.arange(4096) * 0.1))
    np.savetxt(tmp_path / "b.csv", np.c_[np.zeros(100), 1 + np.arange(100) % 2], delimiter=",")
    m = _write_manifest(tmp_path, ["a.npy,outer_race,12000,1797,skf6205,,0.18", "b.csv,healthy,12000,1797,skf6205,1,"],
                        header="path,label,fs_hz,speed_rpm,bearing,signal_key,defect_size_mm")
    recs = load_manifest(m)
    assert [r.label for r in recs] == ["outer_race", "healthy"]
    assert recs[0].defect_size_mm == pytest.approx(0.18)
    assert np.array_equal(recs[1].signal, 1 + np.arange(100) % 2)  # column 1
    assert parse_real_spec(f"manifest:{m}")[0].name == "a"


@pytest.mark.parametrize(("rows", "header", "match"), [
    (["a.npy,cage,12000,1797,skf6205"], None, r"m.csv line 2: label must be one of .*got 'cage'"),
    (["a.npy,healthy,-1,1797,skf6205"], None, r"line 2: fs_hz: must be > 0, got '-1'"),
    (["a.npy,healthy,0,1797,skf6205"], None, r"line 2: fs_hz: must be > 0, got '0'"),
    (["a.npy,healthy,12000,0,skf6205"], None, r"line 2: speed_rpm: must be > 0, got '0'"),
    (["a.npy,healthy,12000,-1797,skf6205"], None, r"line 2: speed_rpm: must be > 0, got '-1797'"),
    (["a.npy,healthy,12000,fast,skf6205"], None, r"line 2: speed_rpm: must be a number, got 'fast'"),
    (["a.npy,healthy,12000,1797,nope"], None, r"line 2: bearing: unknown bearing preset 'nope'; valid presets"),
    (["a.npy,healthy,12000,1797,nope.yaml"], None, r"line 2: bearing: bearing file not found: .*nope.yaml"),
    (["missing.npy,healthy,12000,1797,skf6205"], None, r"line 2: signal file not found: .*missing.npy"),
    (["a.txt,healthy,12000,1797,skf6205"], None, "not found|unsupported"),
    (["a.npy,healthy,12000,1797"], "path,label,fs_hz,speed_rpm", r"missing column\(s\) \['bearing'\]"),
    ([], None, "no recordings"),
    (["a.npy,healthy,12000,1797,skf6205,1"], "path,label,fs_hz,speed_rpm,bearing,colour",
     r"unknown column\(s\) \['colour'\]"),
    (["a.npy,healthy,12000,1797,skf6205,true", "a.npy,healthy,12000,1797,skf6205,maybe"],
     "path,label,fs_hz,speed_rpm,bearing,label_consistent", r"m.csv line 3: label_consistent: must be true or false, "
     r"got 'maybe'"),
    (["a.npy,healthy,12000,1797,skf6205,0"], "path,label,fs_hz,speed_rpm,bearing,label_consistent",
     r"line 2: label_consistent: must be true or false, got '0'"),
])
def test_manifest_errors(tmp_path, rows, header, match):
    np.save(tmp_path / "a.npy", np.sin(np.arange(100.0)))
    m = _write_manifest(tmp_path, rows, header or "path,label,fs_hz,speed_rpm,bearing")
    with pytest.raises(RealDataError, match=match):
        load_manifest(m)


def test_manifest_label_consistent_column(tmp_path):
    for k in range(4):
        np.save(tmp_path / f"a{k}.npy", np.sin(np.arange(100.0) + k))
    np.save(tmp_path / "a.npy", np.sin(np.arange(100.0)))
    rows = ["a0.npy,healthy,12000,1797,skf6205,true", "a1.npy,healthy,12000,1797,skf6205,false",
            "a2.npy,healthy,12000,1797,skf6205,", "a3.npy,healthy,12000,1797,skf6205, FALSE "]
    recs = load_manifest(_write_manifest(tmp_path, rows, header="path,label,fs_hz,speed_rpm,bearing,label_consistent"))
    assert [r.meta["label_consistent"] for r in recs] == [True, False, True, False]  # empty: the default, true
    # without the column every recording is consistent, and resampling keeps the flag
    (r,) = load_manifest(_write_manifest(tmp_path, ["a.npy,healthy,48000,1797,skf6205"]))
    assert r.meta["label_consistent"] is True and r.resampled(12000.0).meta["label_consistent"] is True


@pytest.fixture
def signal_files(tmp_path):
    """A CWRU-like .mat (two (n, 1) signals, a scalar RPM, a struct), a two-column .csv and a corrupt .mat."""
    import scipy.io

    x = np.sin(np.arange(256) * 0.1)[:, None]  # (n, 1) like the CWRU files
    scipy.io.savemat(tmp_path / "s.mat", {"X001_DE_time": x, "X001_FE_time": 2 * x, "X001RPM": np.array([[1797]]),
                                          "rec": {"gs": x}})
    np.savetxt(tmp_path / "s.csv", np.c_[x, 3 * x], delimiter=",")
    (tmp_path / "bad.mat").write_bytes(b"not a MATLAB file")
    return tmp_path, x.ravel()


@pytest.mark.parametrize(("signal", "rows", "match"), [
    (np.zeros(100), ["a.npy,healthy,12000,1797,skf6205,,"], r"line 2: the signal is constant \(0 throughout\)"),
    (np.exp(1j * np.arange(100.0)), ["a.npy,healthy,12000,1797,skf6205,,"], r"line 2: the signal is complex"),
    (1e200 * np.sin(np.arange(100.0)), ["a.npy,healthy,12000,1797,skf6205,,"],
     r"line 2: the signal reaches 1e\+200 m/s\^2, beyond any accelerometer's range"),
    (np.sin(np.arange(100.0)), ["a.npy,healthy,12000,1797,skf6205,,0.3"],
     r"line 2: defect_size_mm '0.3' on a healthy recording"),
    (np.sin(np.arange(100.0)), ["a.npy,outer_race,12000,1797,skf6205,,0.3", "a.npy,outer_race,12000,1797,skf6205,,0.3"],
     r"line 3: the same recording as line 2"),
])
def test_manifest_refuses_what_cannot_be_a_recording(tmp_path, signal, rows, match):
    np.save(tmp_path / "a.npy", signal)
    m = _write_manifest(tmp_path, rows, header="path,label,fs_hz,speed_rpm,bearing,signal_key,defect_size_mm")
    with pytest.raises(RealDataError, match=match):
        load_manifest(m)


def test_manifest_lists_a_file_twice_only_for_two_time_ranges(tmp_path):
    np.save(tmp_path / "a.npy", np.sin(np.arange(1000.0)))
    rows = ["a.npy,healthy,1000,1797,skf6205,0,0.5", "a.npy,healthy,1000,1797,skf6205,0.5,"]
    first, second = load_manifest(_write_manifest(tmp_path, rows, header="path,label,fs_hz,speed_rpm,bearing,"
                                                                          "start_s,end_s"))
    assert len(first.signal) == len(second.signal) == 500


def test_manifest_signal_keys(signal_files):
    d, x = signal_files
    rows = ["s.mat,healthy,12000,1797,skf6205,X001_FE_time", "s.mat,healthy,12000,1797,skf6205,rec.gs",
            "s.csv,healthy,12000,1797,skf6205,1"]
    m = _write_manifest(d, rows, header="path,label,fs_hz,speed_rpm,bearing,signal_key")
    fe, struct, col = load_manifest(m)
    np.testing.assert_allclose(fe.signal, 2 * x)
    np.testing.assert_allclose(struct.signal, x)
    np.testing.assert_allclose(col.signal, 3 * x)


@pytest.mark.parametrize(("file", "key", "match"), [
    ("s.mat", "X002_DE_time", r"line 2: signal_key: .*s.mat: no variable 'X002_DE_time'; has \['X001RPM', 'X001_DE"),
    ("s.mat", "", r"line 2: signal_key is required for s.mat \(variables: \['X001_DE_time', 'X001_FE_time'\]"),
    ("s.mat", "rec.acc", r"line 2: signal_key: .*s.mat: struct has no field 'acc' \(in signal_key 'rec.acc'\)"),
    ("s.mat", "X001RPM", r"line 2: signal must be one-dimensional with >= 16 samples, got shape \(\)"),
    ("s.csv", "2", r"line 2: s.csv has 2 columns, signal_key asks for 2"),
    ("s.csv", "-1", r"line 2: signal_key of a .csv is a column number >= 0, got -1"),
    ("s.csv", "first", r"line 2: signal_key of a .csv is a column number \(0, 1, ...\), got 'first'"),
    ("bad.mat", "X001_DE_time", r"line 2: .*bad.mat: cannot read as a MATLAB file"),
])
def test_manifest_signal_key_errors(signal_files, file, key, match):
    d, _ = signal_files
    m = _write_manifest(d, [f"{file},healthy,12000,1797,skf6205,{key}"],
                        header="path,label,fs_hz,speed_rpm,bearing,signal_key")
    with pytest.raises(RealDataError, match=match):
        load_manifest(m)


def test_manifest_bearing_yaml_relative_to_csv(tmp_path, monkeypatch):
    # A bearing YAML in the manifest is found next to the CSV (or relative to it), whatever the working directory.
    sets = tmp_path / "sets" / "real"
    (tmp_path / "bearings").mkdir()
    sets.mkdir(parents=True)
    (sets / "b.yaml").write_text(CWRU48_BEARING.read_text())
    (tmp_path / "bearings" / "other.yaml").write_text(CWRU48_BEARING.read_text().replace(
        "n_balls: 9", "n_balls: 8").replace("name: skf6205_cwru", "name: other"))
    np.save(tmp_path / "sig.npy", np.sin(np.arange(100.0)))
    np.save(tmp_path / "sig2.npy", np.cos(np.arange(100.0)))
    m = _write_manifest(sets, ["../../sig.npy,healthy,48000,1796,b.yaml", "../../sig2.npy,healthy,48000,1796,"
                               "../../bearings/other.yaml"])
    monkeypatch.chdir(tmp_path / "bearings")
    a, b = load_manifest(Path("..") / m.relative_to(tmp_path))  # a relative CSV path, cwd elsewhere
    assert (a.bearing.name, a.bearing.n_balls) == ("skf6205_cwru", 9)
    assert (b.bearing.name, b.bearing.n_balls) == ("other", 8)


def test_bad_spec():
    with pytest.raises(RealDataError, match="cwru:DIR or manifest"):
        parse_real_spec("s3://bucket")


@pytest.mark.parametrize(("name", "match"), [("t.csv", "t.csv is not a numeric CSV"),
                                             ("t.npy", "t.npy is not a NumPy array file")])
def test_a_signal_file_that_is_not_one_is_named_not_quoted(tmp_path, name, match):
    (tmp_path / name).write_text("root:x:0:0:the-secret-line\n")
    m = _write_manifest(tmp_path, [f"{name},healthy,12000,1797,skf6205"])
    with pytest.raises(RealDataError, match=match) as e:
        load_manifest(m)
    assert "secret" not in str(e.value)


# ------------------------------------------------------------------------------------------------------------
# The real-data root: where a manifest's recordings are (the root, or the manifest's own folder)


@pytest.fixture()
def roots(tmp_path):
    """Two real-data roots holding ``machine/bg.npy`` (different signals), and a root-relative manifest in
    ``sets/`` that lists it."""
    a = _signal(tmp_path / "root_a" / "machine" / "bg.npy", seed=1)
    b = _signal(tmp_path / "root_b" / "machine" / "bg.npy", seed=2)
    (tmp_path / "sets").mkdir()
    m = tmp_path / "sets" / "m.csv"
    m.write_text("# my recordings, kept wherever the machine's data lives\n" + ROOT_LINE + HEADER
                 + "machine/bg.npy,healthy,48000,1796,skf6205,,,0,1.5\n")
    return {"a": (tmp_path / "root_a", a), "b": (tmp_path / "root_b", b), "manifest": m, "tmp": tmp_path}


def test_a_root_manifest_reads_under_the_env_root_and_the_flag_wins(roots, monkeypatch):
    (root_a, a), (root_b, b) = roots["a"], roots["b"]
    monkeypatch.setenv("ACBB_REAL_DATA", str(root_a))
    (rec,) = load_manifest(roots["manifest"])
    np.testing.assert_array_equal(rec.signal, a[:72000])
    assert Path(rec.meta["path"]) == root_a / "machine" / "bg.npy"
    (rec,) = load_manifest(roots["manifest"], real_dir=root_b)  # --real-dir over ACBB_REAL_DATA
    np.testing.assert_array_equal(rec.signal, b[:72000])
    (rec,) = parse_real_spec(f"manifest:{roots['manifest']}", fs_hz=None, real_dir=root_b)
    assert Path(rec.meta["path"]) == root_b / "machine" / "bg.npy"
    monkeypatch.delenv("ACBB_REAL_DATA")
    (rec,) = load_manifest(roots["manifest"], real_dir=str(root_a))  # the flag alone
    np.testing.assert_array_equal(rec.signal, a[:72000])


def test_line_numbers_count_the_comment_lines(roots, monkeypatch):
    monkeypatch.setenv("ACBB_REAL_DATA", str(roots["a"][0]))
    (rec,) = load_manifest(roots["manifest"])
    assert rec.meta["line"] == 4  # two comment lines, the header, the row
    m = roots["manifest"]
    m.write_text(m.read_text() + "machine/bg.npy,faulty,48000,1796,skf6205,,,1.5,\n")
    with pytest.raises(RealDataError, match=r"m.csv line 5: label must be one of"):
        load_manifest(m)


def test_no_root_is_one_clear_error_naming_the_manifest_the_root_and_the_first_file(roots, monkeypatch, capsys):
    monkeypatch.delenv("ACBB_REAL_DATA", raising=False)
    with pytest.raises(RealDataError) as e:
        load_manifest(roots["manifest"])
    msg = str(e.value)
    assert str(roots["manifest"]) in msg and "--real-dir" in msg and "ACBB_REAL_DATA" in msg
    assert "the first file it needs is machine/bg.npy" in msg
    # the same through the command line, before anything is generated: one line, exit status 2
    out = roots["tmp"] / "s2r"
    assert main(["sim2real", "--grid", "quick", "--real", f"manifest:{roots['manifest']}", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("acbb: error: ") and err.count("\n") == 1 and msg in err and not out.exists()
    # a grid's background manifest: the same message under its key
    grid = _grid() | {"background": {"manifest": "m.csv"}}
    with pytest.raises(GridError, match=r"background.manifest: .*m.csv: its recordings are relative to the "
                                        r"real-data root .* --real-dir DIR or set ACBB_REAL_DATA"):
        grid_from_dict(grid, base_dir=roots["manifest"].parent)


def test_a_missing_file_under_the_root_names_the_root_and_the_file(roots, monkeypatch):
    root_a = roots["a"][0]
    (root_a / "machine" / "bg.npy").unlink()
    monkeypatch.setenv("ACBB_REAL_DATA", str(root_a))
    with pytest.raises(RealDataError) as e:
        load_manifest(roots["manifest"])
    msg = str(e.value)
    assert msg.startswith("m.csv line 4: signal file not found: ") and str(root_a / "machine" / "bg.npy") in msg
    assert f"under the real-data root {root_a}, from ACBB_REAL_DATA" in msg
    with pytest.raises(RealDataError, match=r"real-data root .*nowhere \(from --real-dir\) is not a folder; the "
                                            r"manifest reads machine/bg.npy under it"):
        load_manifest(roots["manifest"], real_dir=roots["tmp"] / "nowhere")


def test_a_root_one_level_too_deep_is_named(roots):
    (roots["tmp"] / "root_a" / "other").mkdir()
    with pytest.raises(RealDataError, match=r"it is under .*root_a: give that folder as the root"):
        load_manifest(roots["manifest"], real_dir=roots["tmp"] / "root_a" / "other")


def test_a_root_value_other_than_data_or_manifest_is_refused(tmp_path):
    (tmp_path / "m.csv").write_text("# root: somewhere\n" + HEADER)
    with pytest.raises(RealDataError, match=r"m.csv line 1: root must be data .* or manifest"):
        load_manifest(tmp_path / "m.csv")


def test_user_manifests_relative_to_their_own_file_still_work(roots, monkeypatch):
    # no directive (today's manifests, the my_machine template's), or `# root: manifest`: relative to the CSV,
    # whatever ACBB_REAL_DATA or --real-dir say; an absolute path needs no root under either rule
    tmp = roots["tmp"]
    x = _signal(tmp / "mine" / "recordings" / "run.npy", seed=3)
    monkeypatch.setenv("ACBB_REAL_DATA", str(roots["a"][0]))
    for head in ("", "# root: manifest\n", "# a comment, no directive\n"):
        (tmp / "mine" / "m.csv").write_text(head + HEADER + "recordings/run.npy,healthy,48000,1796,skf6205,,,,\n")
        monkeypatch.chdir(roots["a"][0])  # the working directory plays no part either
        for real_dir in (None, roots["b"][0]):
            (rec,) = load_manifest(tmp / "mine" / "m.csv", real_dir=real_dir)
            np.testing.assert_array_equal(rec.signal, x)
    monkeypatch.delenv("ACBB_REAL_DATA")
    (tmp / "abs.csv").write_text(ROOT_LINE + HEADER + f"{tmp / 'mine' / 'recordings' / 'run.npy'},healthy,48000,1796,"
                                 f"skf6205,,,,\n")
    (rec,) = load_manifest(tmp / "abs.csv")  # `# root: data`, yet nothing relative: no root needed
    np.testing.assert_array_equal(rec.signal, x)
