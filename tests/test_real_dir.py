"""Where a manifest's recordings are: the real-data root (``--real-dir`` / ``ACBB_REAL_DATA``, ``# root: data``)
or the manifest's own folder (the default), and the errors naming what is missing (docs/real-data.md)."""

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml

from acbb_sim.cli.acbb import main
from acbb_sim.dataset.grid import grid_from_dict, load_grid
from acbb_sim.dataset.recordings import RealDataError, load_manifest, parse_real_spec, read_manifest
from acbb_sim.dataset.validate import GridError

REPO = Path(__file__).resolve().parents[1]
HEADER = "path,label,fs_hz,speed_rpm,bearing,signal_key,defect_size_mm,start_s,end_s\n"
ROOT_LINE = "# root: data\n"


def _signal(path: Path, seed: int, seconds=3.0, fs=48000.0) -> np.ndarray:
    """A 'healthy machine' at 1796 rpm: noise plus shaft lines, written as ``path`` (.npy)."""
    t = np.arange(int(seconds * fs)) / fs
    x = np.random.default_rng(seed).normal(0.0, 0.05, t.size) + 0.2 * np.sin(2 * np.pi * 1796 / 60 * t)
    path.parent.mkdir(parents=True, exist_ok=True)
    np.save(path, x)
    return x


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


# ------------------------------------------------------------------------------------------------------------
# Resolution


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


def test_the_shipped_manifests_hold_no_machine_path():
    # every shipped manifest reads its recordings under the real-data root: no absolute path, no way out of it
    manifests = sorted((REPO / "datasets" / "real").glob("*.csv"))
    assert len(manifests) >= 11
    for m in manifests:
        mf = read_manifest(m)
        assert mf.root == "data", m.name
        for row in mf.rows:
            p = Path(row["path"])
            assert not p.is_absolute() and ".." not in p.parts and "shared" not in p.parts, (m.name, row["path"])
            assert p.parts[0] in ("cwru", "mfpt", "hitsm_mfs"), (m.name, row["path"])


# ------------------------------------------------------------------------------------------------------------
# Grids: the background manifest under the root, --real-dir on the commands, acbb grids --copy


def _grid() -> dict:
    """A tiny hybrid grid at 12 kHz (2 speeds x healthy + outer race x 2 samples of 0.2 s) on ``real/bg.csv``."""
    return {"schema_version": 1, "dataset_id": "tiny-hybrid", "seed": 11, "bearing": "skf6205", "model": "original",
            "signal": {"fs_hz": 12000.0, "duration_s": 0.2, "channels": ["accel_y_m_s2"]},
            "grid": {"speed_rpm": [1730, 1797], "radial_load_n": [300], "axial_load_n": [0],
                     "fault": ["healthy", "outer_race"], "defect_length_mm": [0.356]},
            "samples_per_condition": 2, "shard_size": 4, "background": {"manifest": "real/bg.csv"},
            "splits": {"fractions": {"train": 0.5, "test": 0.5}}}


@pytest.fixture()
def shipped(tmp_path, monkeypatch):
    """A stand-in for the shipped datasets/ folder: the hybrid grid ``hy`` on a root-relative manifest naming a
    bearing YAML beside it, and ``hy_local`` on a manifest relative to itself; and a real-data root."""
    import acbb_sim.dataset.shipped

    data = tmp_path / "shipped"
    (data / "real").mkdir(parents=True)
    (data / "quick.yaml").write_text("{}\n")
    shutil.copyfile(REPO / "datasets" / "real" / "skf6205_cwru.yaml", data / "real" / "b.yaml")
    (data / "hy.yaml").write_text("# a hybrid grid\n" + yaml.safe_dump(_grid(), sort_keys=False))
    (data / "real" / "bg.csv").write_text("# shipped background\n" + ROOT_LINE + HEADER
                                          + "machine/bg.npy,healthy,48000,1796,b.yaml,,,0,1.5\n")
    _signal(data / "real" / "local.npy", seed=4)
    (data / "hy_local.yaml").write_text(yaml.safe_dump(_grid() | {"background": {"manifest": "real/local.csv"}}))
    (data / "real" / "local.csv").write_text(HEADER + "local.npy,healthy,48000,1796,b.yaml,,,0,1.5\n")
    root = tmp_path / "data_root"
    _signal(root / "machine" / "bg.npy", seed=5)
    monkeypatch.setattr(acbb_sim.dataset.shipped, "datasets_dir", lambda: data)
    monkeypatch.delenv("ACBB_REAL_DATA", raising=False)
    return {"data": data, "root": root}


def test_generate_reads_a_background_manifest_under_real_dir(shipped, tmp_path, capsys, monkeypatch):
    grid = shipped["data"] / "hy.yaml"
    assert main(["generate", "--grid", str(grid), "--out", str(tmp_path / "ds"), "--dry-run"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "background.manifest:" in err and "--real-dir DIR or set ACBB_REAL_DATA" in err
    assert "the first file it needs is machine/bg.npy" in err
    assert main(["generate", "--grid", str(grid), "--out", str(tmp_path / "ds"), "--dry-run",
                 "--real-dir", str(shipped["root"])]) == 0
    monkeypatch.setenv("ACBB_REAL_DATA", str(shipped["root"]))
    g = load_grid(grid)
    assert g.background.recordings[0].path == str((shipped["root"] / "machine" / "bg.npy").resolve())
    # the fingerprint does not depend on where the recordings lie
    other = tmp_path / "elsewhere"
    shutil.copytree(shipped["root"], other)
    assert load_grid(grid, real_dir=other).fingerprint() == g.fingerprint()


def test_grids_copy_of_a_hybrid_grid_copies_its_manifest_and_the_copy_loads(shipped, tmp_path, capsys):
    dest = tmp_path / "mine"
    assert main(["grids", "--copy", "hy", f"{dest}/"]) == 0
    out = capsys.readouterr().out
    for f in ("hy.yaml", "real/bg.csv", "real/b.yaml"):
        assert (dest / f).is_file() and str(dest / f) in out, f
    assert (dest / "hy.yaml").read_text() == (shipped["data"] / "hy.yaml").read_text()
    copied = read_manifest(dest / "real" / "bg.csv")
    assert copied.root == "data" and copied.rows[0]["path"] == "machine/bg.npy"  # still under the root
    assert copied.comments == ["# shipped background", "# root: data"]
    g = load_grid(dest / "hy.yaml", real_dir=shipped["root"])
    assert g.background.manifest == str((dest / "real" / "bg.csv").resolve())
    assert g.fingerprint() == load_grid(shipped["data"] / "hy.yaml", real_dir=shipped["root"]).fingerprint()
    assert main(["generate", "--grid", str(dest / "hy.yaml"), "--out", str(tmp_path / "ds"), "--dry-run",
                 "--real-dir", str(shipped["root"])]) == 0
    # a manifest relative to itself: its rows become absolute paths of the same files, its bearing file is copied
    mine = tmp_path / "other"
    assert main(["grids", "--copy", "hy_local", f"{mine}/"]) == 0
    local = read_manifest(mine / "real" / "local.csv")
    assert local.rows[0]["path"] == str((shipped["data"] / "real" / "local.npy").resolve())
    assert local.rows[0]["bearing"] == "b.yaml" and (mine / "real" / "b.yaml").is_file()
    assert load_grid(mine / "hy_local.yaml").background.recordings[0].sha256 == \
        load_grid(shipped["data"] / "hy_local.yaml").background.recordings[0].sha256
    assert main(["grids", "--copy", "hy", str(dest)]) == 2  # never replaces a file
    assert "exists" in capsys.readouterr().err


def test_benchmark_refuses_the_background_by_checksum_whatever_the_root(shipped, tmp_path):
    # the background read under one root, the scored manifest under another copy of the same file: one recording
    from training.benchmark import BackgroundOverlapError, check_disjoint

    g = load_grid(shipped["data"] / "hy.yaml", real_dir=shipped["root"])
    background = [r.to_dict() for r in g.background.recordings]
    other = tmp_path / "copy_of_root"
    shutil.copytree(shipped["root"], other)
    held = tmp_path / "held.csv"
    held.write_text(ROOT_LINE + HEADER + "machine/bg.npy,healthy,48000,1796,skf6205,,,1.0,\n")
    with pytest.raises(BackgroundOverlapError, match=r"overlaps the measured background bg \(0-1.5 s\)"):
        check_disjoint(parse_real_spec(f"manifest:{held}", fs_hz=None, real_dir=other), background)
    held.write_text(ROOT_LINE + HEADER + "machine/bg.npy,healthy,48000,1796,skf6205,,,1.5,\n")
    check_disjoint(parse_real_spec(f"manifest:{held}", fs_hz=None, real_dir=other), background)  # the rest: fine


def test_simulate_from_row_of_a_hybrid_dataset_takes_real_dir(shipped, tmp_path, capsys):
    from acbb_sim.dataset.generate import generate

    generate(load_grid(shipped["data"] / "hy.yaml", real_dir=shipped["root"]), tmp_path / "ds", n_jobs=1,
             progress=False)
    sample = json.loads((tmp_path / "ds" / "dataset_info.json").read_text())["progress"]["samples_written"] - 1
    spec = f"{tmp_path / 'ds'}:{sample}"
    assert main(["simulate", "--from-row", spec, "--out", str(tmp_path / "one.parquet")]) == 2
    assert "--real-dir" in capsys.readouterr().err
    assert main(["simulate", "--from-row", spec, "--out", str(tmp_path / "one.parquet"),
                 "--real-dir", str(shipped["root"])]) == 0
    assert "identical to the stored row" in capsys.readouterr().out
