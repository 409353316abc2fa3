"""Concurrent, interrupted and damaged runs: nothing lost, nothing silently wrong.

Shard checksums (recorded by the generator, checked by a resume and by the trainer), the dataset's identity across
a training run's split scans and passes, clean-up that removes only a run's own files, library errors as one line
naming the file, ``acbb sim2real``'s dataset lock, and a smoke run of ``scripts/soak.py``."""

import copy
import hashlib
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from acbb_sim.cli.acbb import main
from acbb_sim.dataset import generate as gen
from acbb_sim.dataset.checks import FolderBusyError, folder_lock, held_lock, remove_new_folder
from acbb_sim.dataset.grid import grid_from_dict

ROOT = Path(__file__).resolve().parents[1]

# 2 speeds x 4 classes x 1 sample of 0.05 s at 12 kHz (600 samples), one sample per shard: a few seconds
GRID = {
    "schema_version": 1, "dataset_id": "damaged", "seed": 5, "bearing": "skf6205", "model": "original",
    "signal": {"fs_hz": 12000, "duration_s": 0.05},
    "grid": {"speed_rpm": [1730, 1797], "radial_load_n": [300], "axial_load_n": [0],
             "fault": ["healthy", "outer_race", "inner_race", "ball"], "defect_length_mm": [0.356]},
    "samples_per_condition": 1, "shard_size": 1, "noise": {"snr_db": 10, "rms_m_s2": 1.0},
    "splits": {"fractions": {"train": 0.34, "validation": 0.33, "test": 0.33}},
}
TRAIN = {"representation": "raw", "window_length": 256, "train_hop": 128, "epochs": 1, "batch_size": 8,
         "threads": 1, "baseline": False, "window_revolutions": None, "envelope_log": False, "envelope_band": None}
SETS = [f"--set={k}={'null' if v is None else str(v).lower() if isinstance(v, bool) else v}" for k, v in TRAIN.items()]


def grid(**changes):
    d = copy.deepcopy(GRID)
    d.update(changes)
    return grid_from_dict(d)


def snapshot(folder: Path) -> dict:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def one_error_line(capsys, *parts: str) -> str:
    err = capsys.readouterr().err
    lines = [ln for ln in err.strip().splitlines() if not ln.startswith(("acbb: warning:", "acbb: note:"))]
    assert len(lines) == 1 and lines[0].startswith("acbb: error:"), err
    assert "Traceback" not in err
    for part in parts:
        assert part in lines[0], lines[0]
    return lines[0]


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    out = tmp_path_factory.mktemp("damaged") / "ds"
    gen.generate(grid(), out, n_jobs=1, progress=False)
    return out


def _copy(src: Path, dst: Path) -> Path:
    shutil.copytree(src, dst)
    return dst


def _train_shard(folder: Path) -> Path:
    return sorted((folder / "data").glob("train-*.parquet"))[0]


def _flip_a_byte(path: Path) -> None:
    data = bytearray(path.read_bytes())
    data[64] ^= 0xFF  # in the first data page: the footer, and so the schema and the shard's summary, still read
    path.write_bytes(bytes(data))
    assert json.loads(pq.read_schema(path).metadata[b"acbb_shard"])["file"] == path.name


def _spec():
    from training.data import WindowSpec

    return WindowSpec(window_length=256, hop=128)


def _train_cfg(data: Path, out: Path, **changes):
    from training.train import load_config

    return load_config(None, {**TRAIN, "data": str(data), "out": str(out), **changes})


# --- 1. per-shard checksums ---------------------------------------------------------------------------------------

def test_every_finished_shard_has_its_sha256_and_size_in_dataset_info(dataset):
    info = json.loads((dataset / "dataset_info.json").read_text())
    files = sorted((dataset / "data").glob("*.parquet"))
    assert sorted(info["shard_checksums"]) == [f.name for f in files] and len(files) == 8
    for f in files:
        assert info["shard_checksums"][f.name] == {"sha256": hashlib.sha256(f.read_bytes()).hexdigest(),
                                                   "bytes": f.stat().st_size}
    # the shard holds no checksum of its own: its metadata is what it was
    meta = pq.read_schema(files[0]).metadata
    assert set(meta) == {b"acbb_dataset", b"acbb_shard", b"acbb_grid", b"acbb_sim_version"}
    assert "checksum" not in json.loads(meta[b"acbb_shard"])


def test_a_flipped_byte_is_named_by_the_trainer_and_written_again_by_a_rerun(dataset, tmp_path, capsys, monkeypatch):
    from training.data import DatasetError, scan_split

    d = _copy(dataset, tmp_path / "ds")
    shard = _train_shard(d)
    _flip_a_byte(shard)
    with pytest.raises(DatasetError, match=rf"{shard}: damaged: its SHA-256 .* rerun generate-dataset"):
        scan_split(d, "train", _spec())
    assert main(["train", "--data", str(d), "--out", str(tmp_path / "run"), *SETS]) == 2
    one_error_line(capsys, str(shard), "damaged", "rerun generate-dataset")
    assert not (tmp_path / "run").exists()
    # the rerun finds it, says so, and simulates that shard alone again: the folder is the intact one again
    written = []
    real = gen._write_shard
    monkeypatch.setattr(gen, "_write_shard", lambda *a: written.append(a[2].name) or real(*a))
    gen.generate(grid(), d, n_jobs=1, progress=False)
    assert written == [shard.name]
    assert f"{shard} differs from the checksum recorded" in capsys.readouterr().err
    assert snapshot(d) == snapshot(dataset)


def test_a_truncated_shard_is_named_and_written_again(dataset, tmp_path, capsys):
    from training.data import DatasetError, scan_split

    d = _copy(dataset, tmp_path / "ds")
    shard = _train_shard(d)
    size = shard.stat().st_size
    with open(shard, "r+b") as f:
        f.truncate(size // 2)
    with pytest.raises(DatasetError, match=rf"{shard}: damaged: {size // 2} bytes, {size} when it was written"):
        scan_split(d, "train", _spec())
    assert main(["generate", "--grid", str(d / "dataset_info.json"), "--out", str(d), "--no-progress",
                 "--n-jobs", "1"]) == 0
    assert snapshot(d) == snapshot(dataset)
    scan_split(d, "train", _spec())


def test_a_dataset_written_before_the_checksums_loads_as_before(dataset, tmp_path, monkeypatch):
    from training.data import ShardWindows, scan_split

    d = _copy(dataset, tmp_path / "ds")
    info = json.loads((d / "dataset_info.json").read_text())
    del info["shard_checksums"]
    (d / "dataset_info.json").write_text(json.dumps(info, indent=1) + "\n")
    old = {s: scan_split(d, s, _spec()) for s in ("train", "validation", "test")}
    new = {s: scan_split(dataset, s, _spec()) for s in ("train", "validation", "test")}
    for s in old:
        assert [f.name for f in old[s].files] == [f.name for f in new[s].files]
        assert (old[s].n_rows, old[s].n_windows, old[s].class_counts) == \
            (new[s].n_rows, new[s].n_windows, new[s].class_counts)
        a = [x for x, *_ in ShardWindows(old[s].files, _spec(), shuffle=True, buffer_size=4, seed=1)]
        b = [x for x, *_ in ShardWindows(new[s].files, _spec(), shuffle=True, buffer_size=4, seed=1)]
        assert len(a) == len(b) and all(bool((x == y).all()) for x, y in zip(a, b, strict=True))
    # a damaged shard of such a folder is not known to be damaged, but pyarrow's error names it, in one line
    # (test_library_errors_name_the_file); a rerun of the generator records the checksums without simulating
    monkeypatch.setattr(gen, "_simulate_chunk", lambda *a: pytest.fail("nothing should be simulated"))
    gen.generate(grid(), d, n_jobs=1, progress=False)
    assert snapshot(d) == snapshot(dataset)


# --- 2. one dataset per training run ------------------------------------------------------------------------------

def test_a_dataset_regenerated_between_the_split_scans_is_an_error(dataset, tmp_path, monkeypatch):
    import training.train
    from training.data import DatasetError, scan_split

    d = _copy(dataset, tmp_path / "ds")
    other = tmp_path / "other"
    gen.generate(grid(seed=6), other, n_jobs=1, progress=False)  # the same layout, another dataset
    with folder_lock(d, "--data", shared=True):  # as acbb train holds it
        scan_split(d, "train", _spec())
        shutil.copytree(other, d, dirs_exist_ok=True)  # regenerated by something that ignores the lock
        with pytest.raises(DatasetError, match="the dataset changed while this run read it .*grid_sha256"):
            scan_split(d, "validation", _spec())
    scan_split(d, "validation", _spec())  # a new run: the dataset it finds

    # through the trainer: regenerated after its first scan, before the next
    d2 = _copy(dataset, tmp_path / "ds2")
    real = training.train.scan_split
    calls = []

    def scan_then_regenerate(*args, **kw):
        out = real(*args, **kw)
        if not calls:
            shutil.copytree(other, d2, dirs_exist_ok=True)
        calls.append(args[1])
        return out

    monkeypatch.setattr(training.train, "scan_split", scan_then_regenerate)
    with pytest.raises(DatasetError, match="changed while this run read it"):
        training.train.train(_train_cfg(d2, tmp_path / "run"))
    assert len(calls) == 1 and not (tmp_path / "run").exists()  # the second scan refused it


def test_a_shard_replaced_while_training_stops_it_before_the_model_is_written(dataset, tmp_path, monkeypatch):
    import training.train
    from training.data import DatasetError

    d = _copy(dataset, tmp_path / "ds")
    shard = _train_shard(d)
    real = training.train.validate

    def replace_then_validate(*args, **kw):  # after the last (only) epoch's training pass: a train shard replaced
        tmp = shard.with_name("copy")
        shutil.copy2(shard, tmp)
        os.replace(tmp, shard)  # the same bytes, another file
        return real(*args, **kw)

    monkeypatch.setattr(training.train, "validate", replace_then_validate)
    with pytest.raises(DatasetError, match=rf"{shard}: replaced or changed while it was being read"):
        training.train.train(_train_cfg(d, tmp_path / "run"))
    assert not (tmp_path / "run").exists()


def test_a_shard_of_another_grid_is_named(dataset, tmp_path):
    from training.data import DatasetError, scan_split

    d = _copy(dataset, tmp_path / "ds")
    other = tmp_path / "other"
    gen.generate(grid(seed=6), other, n_jobs=1, progress=False)
    info = json.loads((d / "dataset_info.json").read_text())
    del info["shard_checksums"]  # (with them, the foreign shard is simply damaged)
    (d / "dataset_info.json").write_text(json.dumps(info))
    shard = _train_shard(d)
    shutil.copy(other / "data" / shard.name, shard)
    with pytest.raises(DatasetError, match=rf"{shard}: a shard of another dataset .*mixes two generations"):
        scan_split(d, "train", _spec())


# --- 3. clean-up removes only the run's own files -----------------------------------------------------------------

def test_a_failed_run_removes_its_files_and_keeps_a_users(dataset, tmp_path, monkeypatch):
    import training.train

    def fail(*args, **kw):  # the last step: model.pt, config.yaml and metrics.json are written by now
        raise OSError(28, "No space left on device", str(tmp_path / "x.png"))

    monkeypatch.setattr(training.train, "plot_confusion", fail)
    # a user's file in the run folder before the run: it stays, the failed run's results go
    run = tmp_path / "run"
    run.mkdir()
    (run / "notes.txt").write_text("mine")
    with pytest.raises(OSError):
        training.train.train(_train_cfg(dataset, run))
    assert sorted(p.name for p in run.iterdir()) == ["notes.txt"]

    # a user's file put in a folder the run created, while it ran: it stays, and the folder with it
    def user_writes_then_fail(*args, **kw):
        (tmp_path / "new" / "mine.txt").write_text("mine")
        fail()

    monkeypatch.setattr(training.train, "plot_confusion", user_writes_then_fail)
    with pytest.raises(OSError):
        training.train.train(_train_cfg(dataset, tmp_path / "new"))
    assert sorted(p.name for p in (tmp_path / "new").iterdir()) == ["mine.txt"]


def test_a_failed_run_leaves_no_empty_folders_it_made(dataset, tmp_path, monkeypatch):
    """The parents a run made for a new ``--out`` go with it when it fails; a folder it did not make stays, and a
    run that succeeds keeps them all."""
    import training.train

    def fail(*args, **kw):
        raise OSError(28, "No space left on device", str(tmp_path / "x.png"))

    monkeypatch.setattr(training.train, "plot_confusion", fail)
    with pytest.raises(OSError):
        training.train.train(_train_cfg(dataset, tmp_path / "a" / "b" / "run"))
    assert not (tmp_path / "a").exists()
    (tmp_path / "keep").mkdir()
    with pytest.raises(OSError):
        training.train.train(_train_cfg(dataset, tmp_path / "keep" / "b" / "run"))
    assert (tmp_path / "keep").is_dir() and not list((tmp_path / "keep").iterdir())
    monkeypatch.undo()
    training.train.train(_train_cfg(dataset, tmp_path / "c" / "d" / "run"))
    assert (tmp_path / "c" / "d" / "run" / "model.pt").is_file()
    assert not list(tmp_path.rglob("*acbb-lock"))


def test_train_reads_the_dataset_description_under_the_dataset_lock(dataset, tmp_path, monkeypatch):
    """The description the run uses is read while it holds the dataset's lock (a first read before it only names a
    bad ``--data`` early): a generation between the two cannot slip in."""
    import training.train

    calls = []
    real = training.train.read_dataset_info

    def spy(data_dir):
        calls.append(held_lock(data_dir) is not None)
        return real(data_dir)

    monkeypatch.setattr(training.train, "read_dataset_info", spy)
    training.train.train(_train_cfg(dataset, tmp_path / "run"))
    assert calls[0] is False and calls[-1] is True


def test_evaluate_holds_the_dataset_and_report_locks(dataset, tmp_path, monkeypatch):
    """``acbb evaluate`` reads the dataset under its shared lock and writes its report folder under an exclusive
    one: a generation of the dataset, or a second evaluate into the same folder, is refused at once."""
    import training.evaluate
    import training.train

    run = tmp_path / "run"
    training.train.train(_train_cfg(dataset, run))
    with folder_lock(dataset, "--out"), pytest.raises(FolderBusyError, match="--data: .* is being written"):
        training.evaluate.evaluate_checkpoint(run, dataset, with_baseline=False)
    with folder_lock(run / "evaluate", "--out"), pytest.raises(FolderBusyError, match="--out: .* is being used"):
        training.evaluate.evaluate_checkpoint(run, dataset, with_baseline=False)
    assert not (run / "evaluate").exists()
    seen = []
    real = training.evaluate._predict_members

    def spy(paths, data_dir, *args, **kw):
        seen.append(held_lock(data_dir) is not None and held_lock(run / "evaluate") is not None)
        return real(paths, data_dir, *args, **kw)

    monkeypatch.setattr(training.evaluate, "_predict_members", spy)
    m = training.evaluate.evaluate_checkpoint(run, dataset, with_baseline=False)
    assert seen == [True] and (run / "evaluate" / "metrics.json").is_file() and m["test_n_windows"] > 0


def test_remove_new_folder_never_removes_what_it_did_not_write(tmp_path):
    run = tmp_path / "run"
    (run / "seed-0").mkdir(parents=True)
    for name in ("model.pt", "metrics.json", "windows.csv", "envelope_ball.png", ".metrics.json.tmp-123",
                 "seed-0/model.pt"):
        (run / name).write_text("x")
    (run / "seed-1").mkdir()
    (run / "seed-1" / "mine.txt").write_text("mine")
    (run / "data").mkdir()
    remove_new_folder(run, created=True)
    assert sorted(str(p.relative_to(run)) for p in run.rglob("*")) == ["data", "seed-1", "seed-1/mine.txt"]
    (run / "seed-1" / "mine.txt").unlink()
    (run / "seed-1").rmdir()
    remove_new_folder(run, created=False)  # not created by the run: kept, even empty
    assert run.is_dir()
    (run / "data").rmdir()
    remove_new_folder(run, created=True)
    assert not run.exists()


def test_generate_overwrite_and_resume_keep_a_users_files(dataset, tmp_path, capsys):
    d = _copy(dataset, tmp_path / "ds")
    (d / "notes.txt").write_text("mine")
    (d / "data" / "mine.parquet").write_bytes(b"mine")
    (d / "data" / "mine").mkdir()
    gen.generate(grid(), d, n_jobs=1, progress=False)  # a resume: a stray shard of another layout would go
    assert f"{d / 'data' / 'mine.parquet'} is not a shard of this dataset; left in place" in capsys.readouterr().err
    gen.generate(grid(seed=6), d, n_jobs=1, progress=False, overwrite=True)
    assert (d / "notes.txt").read_text() == "mine" and (d / "data" / "mine.parquet").read_bytes() == b"mine"
    assert (d / "data" / "mine").is_dir()
    assert json.loads((d / "dataset_info.json").read_text())["grid"]["seed"] == 6


# --- 4. library errors: one line naming the file ------------------------------------------------------------------

def test_library_errors_name_the_file(tmp_path, capsys):
    import argparse

    import torch

    pq.write_table(pa.table({"x": np.arange(1000.0)}), tmp_path / "t.parquet")
    data = (tmp_path / "t.parquet").read_bytes()
    (tmp_path / "bad.parquet").write_bytes(data[: len(data) // 2])
    torch.save({"w": torch.zeros(1000)}, tmp_path / "m.pt")
    data = (tmp_path / "m.pt").read_bytes()
    (tmp_path / "bad.pt").write_bytes(data[: len(data) // 2])

    def parser(func):
        p = argparse.ArgumentParser(prog="acbb")
        p.set_defaults(func=func)
        return p

    # raised by the libraries themselves, no wrapper on the way: the CLI's own error path names the file
    assert main([], parser=parser(lambda a: pq.read_table(str(tmp_path / "bad.parquet")))) == 2  # ArrowInvalid
    one_error_line(capsys, f"acbb: error: {tmp_path / 'bad.parquet'}: ", "Parquet magic bytes not found")
    assert main([], parser=parser(lambda a: torch.load(tmp_path / "bad.pt", weights_only=True))) == 2  # RuntimeError
    one_error_line(capsys, f"acbb: error: {tmp_path / 'bad.pt'}: ", "PytorchStreamReader failed")
    with pytest.raises(ZeroDivisionError):  # an error that is no library's about a file: a bug, not hidden
        main([], parser=parser(lambda a: 1 / 0))

    # the commands: a damaged checkpoint, a damaged shard of a dataset without checksums (train, plot)
    assert main(["evaluate", "--model", str(tmp_path / "bad.pt"), "--data", str(tmp_path),
                 "--out", str(tmp_path / "ev")]) == 2
    one_error_line(capsys, str(tmp_path / "bad.pt"), "PytorchStreamReader failed")


def test_a_damaged_shard_of_an_old_dataset_is_one_line_naming_it(dataset, tmp_path, capsys):
    d = _copy(dataset, tmp_path / "ds")
    info = json.loads((d / "dataset_info.json").read_text())
    del info["shard_checksums"]
    (d / "dataset_info.json").write_text(json.dumps(info))
    shard = _train_shard(d)
    data = shard.read_bytes()
    shard.write_bytes(data[: len(data) // 2])
    assert main(["train", "--data", str(d), "--out", str(tmp_path / "run"), *SETS]) == 2
    one_error_line(capsys, f"acbb: error: {shard}: ", "rerun generate-dataset")
    assert not (tmp_path / "run").exists()
    pytest.importorskip("matplotlib")
    assert main(["plot", "--data", str(d), "--sample-id", "99", "--out", str(tmp_path / "p.png")]) == 2
    one_error_line(capsys, f"acbb: error: {d / 'data'}/", "Parquet")


# --- 5. sim2real: the dataset's lock, exclusive while it generates ------------------------------------------------

def test_sim2real_holds_the_dataset_lock_from_generation_to_the_end(dataset, tmp_path, monkeypatch):
    import acbb_sim.cli.workflow
    import acbb_sim.dataset.generate

    w = tmp_path / "w"
    _copy(dataset, w / "dataset")  # complete already: the generator only checks it
    (tmp_path / "g.yaml").write_text(json.dumps(GRID))
    rec = tmp_path / "rec"
    rec.mkdir()
    rows = []
    for i, label in enumerate(["healthy", "outer_race", "inner_race", "ball"]):
        np.save(rec / f"r{i}.npy", np.random.default_rng(i).normal(size=3000))
        rows.append(f"r{i}.npy,{label},12000,1797,skf6205,,{'' if label == 'healthy' else 0.356}")
    (rec / "m.csv").write_text("path,label,fs_hz,speed_rpm,bearing,signal_key,defect_size_mm\n" + "\n".join(rows))
    real_spec = f"manifest:{rec / 'm.csv'}"
    seen = []
    real_generate = acbb_sim.dataset.generate.generate

    def generate(*args, **kw):
        with pytest.raises(FolderBusyError, match="is being written by another acbb process"):
            with folder_lock(w / "dataset", "--data", shared=True):  # a reader (a training) must wait
                pass
        seen.append("generate")
        return real_generate(*args, **kw)

    class Stop(Exception):
        pass

    def train_run(cfg, *args, **kw):
        with folder_lock(cfg.data, "--data", shared=True):  # the training reads it
            pass
        # a second sim2real, or a generate of the folder, while this one trains: refused at once
        with pytest.raises(FolderBusyError, match="is being used by another acbb process"):
            real_generate(grid(), w / "dataset", n_jobs=1, progress=False)
        with pytest.raises(FolderBusyError, match="is being used by another acbb process"):
            acbb_sim.cli.workflow.sim2real(tmp_path / "g.yaml", [real_spec], w, progress=False)
        seen.append("train")
        raise Stop

    monkeypatch.setattr(acbb_sim.dataset.generate, "generate", generate)
    monkeypatch.setattr(acbb_sim.cli.workflow, "train_run", train_run)
    with pytest.raises(Stop):
        acbb_sim.cli.workflow.sim2real(tmp_path / "g.yaml", [real_spec], w, progress=False)
    assert seen == ["generate", "train"]
    with folder_lock(w / "dataset"):  # released at the end
        pass
    assert not list(w.glob(".*acbb-lock"))


# --- 6. the soak test ---------------------------------------------------------------------------------------------

def test_soak_script_smoke(tmp_path):
    proc = subprocess.run([sys.executable, str(ROOT / "scripts" / "soak.py"), "--runs", "2", "--train-runs", "2",
                           "--seed", "1", "--samples-per-condition", "1", "--out", str(tmp_path / "soak")],
                          cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    lines = proc.stdout.splitlines()
    assert len([ln for ln in lines if ln.startswith("run ")]) == 2
    assert len([ln for ln in lines if ln.startswith("train ")]) == 2
    assert any(ln.startswith("soak: identical: after 2 runs") and "acbb train ran on it" in ln for ln in lines)
    assert lines[-1].startswith("soak: train: after 2 runs") and "the uninterrupted run's metrics" in lines[-1]
    assert not (tmp_path / "soak").exists()
