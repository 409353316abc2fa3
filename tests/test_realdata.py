import os
import re
from pathlib import Path

import numpy as np
import pytest

from acbb_sim.bearing import get_preset, load_bearing
from acbb_sim.kinematics import kinematic_frequencies
from acbb_sim.realdata import (
    G,
    RealDataError,
    cut_windows,
    envelope_diagnosis,
    load_cwru,
    load_manifest,
    parse_real_spec,
)

REALDATA = Path(os.environ.get("ACBB_REALDATA", Path(__file__).resolve().parents[2] / "shared" / "realdata"))
CWRU = REALDATA / "cwru"
needs_cwru = pytest.mark.skipif(not CWRU.is_dir(), reason=f"real CWRU data not found at {CWRU}")

# The committed 48 kHz CWRU manifest: its paths are relative to the CSV and point at ../shared/realdata beside the
# repository (not at ACBB_REALDATA), so its skip condition is resolved the same way, from this file, not the cwd.
REPO = Path(__file__).resolve().parents[1]
REAL_SETS = REPO / "datasets" / "real"
CWRU48_MANIFEST = REAL_SETS / "cwru48k_manifest.csv"
CWRU48_BEARING = REAL_SETS / "skf6205_cwru.yaml"
CWRU48 = REPO.parent / "shared" / "realdata" / "cwru" / "48k_DE"
needs_cwru48 = pytest.mark.skipif(
    not CWRU48.is_dir(), reason=f"real CWRU 48 kHz data not found at {CWRU48} (used by {CWRU48_MANIFEST.name})")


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
def test_envelope_baseline_finds_clear_faults():
    # Smith & Randall (MSSP 2015): inner-race and most outer-race files show their fault line clearly.
    recs = {r.name: r for r in load_cwru(CWRU)}
    for name, label in (("12k_Drive_End_IR007_0_105", "inner_race"), ("12k_Drive_End_OR021@6_1_235", "outer_race")):
        r = recs[name]
        calls = [envelope_diagnosis(w, r.fs_hz, r.frequencies_hz)[0] for w in cut_windows(r.signal, 2048)]
        assert np.mean([c == label for c in calls]) > 0.9


def test_cwru_bearing_yaml_kinematic_ratios():
    # CWRU bearing page, quoted in shared/realdata/README.md: multiples of shaft speed for the SKF 6205-2RS JEM.
    b = load_bearing(CWRU48_BEARING)
    f = {k: v / 30.0 for k, v in kinematic_frequencies(b, 1800.0).items()}  # 1800 rpm = 30 Hz shaft
    assert f["bpfo"] == pytest.approx(3.5848, rel=1e-4)
    assert f["bpfi"] == pytest.approx(5.4152, rel=1e-4)
    assert f["ftf"] == pytest.approx(0.39828, rel=2e-4)  # 0.39831 from z, D, dm as printed
    assert f["two_bsf"] == pytest.approx(4.7135, rel=1e-4)  # the page's "BSF" is 2 x BSF
    # The fields CWRU does not publish come from the skf6205 preset.
    p = get_preset("skf6205")
    assert b.name == "skf6205_cwru" and (b.n_balls, b.contact_angle) == (p.n_balls, p.contact_angle)
    for key in ("ball_diameter", "pitch_diameter", "inner_groove_radius", "outer_groove_radius", "radial_clearance",
                "ring_mass", "damping"):
        assert getattr(b, key) == pytest.approx(getattr(p, key), rel=1e-12), key
    assert (b.ball_material, b.race_material) == (p.ball_material, p.race_material)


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
    for name, r in by_name.items():
        assert r.label == cwru[name].label and r.speed_rpm == cwru[name].speed_rpm, name
        np.testing.assert_array_equal(r.signal * G, cwru[name].signal)


@needs_cwru48
def test_envelope_baseline_inner_race_48k():
    # Smith & Randall (MSSP 2015): IR007 shows its BPFI line clearly. 8192 samples at 48 kHz = 170 ms, the same
    # duration as the 2048-sample windows of the 12 kHz test above.
    r = next(r for r in load_manifest(CWRU48_MANIFEST) if r.name == "48k_Drive_End_IR007_0_109")
    calls = [envelope_diagnosis(w, r.fs_hz, r.frequencies_hz)[0] for w in cut_windows(r.signal, 8192)]
    assert len(calls) == 29
    assert np.mean([c == "inner_race" for c in calls]) > 0.9


def test_envelope_baseline_synthetic():
    fs, f0 = 12000.0, 107.0
    t = np.arange(8192) / fs
    rng = np.random.default_rng(0)
    x = rng.normal(size=t.size)
    for t0 in np.arange(0, t[-1], 1 / f0):
        m = t >= t0
        x[m] += 8 * np.exp(-(t[m] - t0) * 800) * np.sin(2 * np.pi * 3000 * (t[m] - t0))
    freqs = {"shaft": 30.0, "bpfo": f0, "bpfi": 162.0, "bsf": 70.7}
    assert envelope_diagnosis(x, fs, freqs)[0] == "outer_race"
    assert envelope_diagnosis(rng.normal(size=t.size), fs, freqs)[0] == "healthy"


def test_cut_windows():
    w = cut_windows(np.arange(10.0), 4)
    assert w.shape == (2, 4) and w[1, 0] == 4
    assert cut_windows(np.arange(3.0), 4).shape == (0, 4)


def _write_manifest(tmp_path, rows, header="path,label,fs_hz,speed_rpm,bearing"):
    p = tmp_path / "m.csv"
    p.write_text(header + "\n" + "\n".join(rows) + "\n")
    return p


def test_manifest_npy_csv(tmp_path):
    np.save(tmp_path / "a.npy", np.sin(np.arange(4096) * 0.1))
    np.savetxt(tmp_path / "b.csv", np.c_[np.zeros(100), np.ones(100)], delimiter=",")
    m = _write_manifest(tmp_path, ["a.npy,outer_race,12000,1797,skf6205,,0.18", "b.csv,healthy,12000,1797,skf6205,1,"],
                        header="path,label,fs_hz,speed_rpm,bearing,signal_key,defect_size_mm")
    recs = load_manifest(m)
    assert [r.label for r in recs] == ["outer_race", "healthy"]
    assert recs[0].defect_size_mm == pytest.approx(0.18)
    assert np.all(recs[1].signal == 1)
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
])
def test_manifest_errors(tmp_path, rows, header, match):
    np.save(tmp_path / "a.npy", np.zeros(100))
    m = _write_manifest(tmp_path, rows, header or "path,label,fs_hz,speed_rpm,bearing")
    with pytest.raises(RealDataError, match=match):
        load_manifest(m)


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
    np.save(tmp_path / "sig.npy", np.zeros(100))
    m = _write_manifest(sets, ["../../sig.npy,healthy,48000,1796,b.yaml", "../../sig.npy,healthy,48000,1796,"
                               "../../bearings/other.yaml"])
    monkeypatch.chdir(tmp_path / "bearings")
    a, b = load_manifest(Path("..") / m.relative_to(tmp_path))  # a relative CSV path, cwd elsewhere
    assert (a.bearing.name, a.bearing.n_balls) == ("skf6205_cwru", 9)
    assert (b.bearing.name, b.bearing.n_balls) == ("other", 8)


def test_bad_spec():
    with pytest.raises(RealDataError, match="cwru:DIR or manifest"):
        parse_real_spec("s3://bucket")
