"""``acbb_sim.dataset.checks``: the checks before and around a run. Output paths, memory, run folders never
replaced unasked, JSON without NaN, the folder locks (one writer, no writer under a reader, as ``sim2real`` holds
them) and removing only what a run wrote."""

import json
import os
import shutil
from pathlib import Path

import numpy as np
import pytest
from conftest import GRID, grid, one_error_line

from acbb_sim.cli.acbb import main
from acbb_sim.dataset.checks import FolderBusyError, folder_lock, remove_new_folder

SIM = ["simulate", "--preset", "qin2020", "--speed-rpm", "10000", "--radial-load-n", "500", "--axial-load-n", "500",
       "--fault", "healthy", "--duration-s", "0.005", "--fs-hz", "51200"]


# ----------------------------------------------------------------------------------------------
# Output paths and memory: refused in one line, nothing half-written


def test_output_path_errors_are_one_line_and_leave_nothing(tmp_path, capsys):
    (tmp_path / "afile").write_text("")
    (tmp_path / "adir.parquet").mkdir()
    for extra, match in (([ "--out", str(tmp_path / "adir.parquet")], "is a folder"),
                         (["--out", str(tmp_path / "afile" / "x.parquet")], "is a file"),
                         (["--out", str(tmp_path / "ok.parquet"), "--plot", str(tmp_path / "afile" / "x.png")],
                          "--plot")):
        assert main(SIM + extra) == 2
        one_error_line(capsys, match)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["adir.parquet", "afile"]  # no Parquet, no *.tmp-PID
    # a failure while writing (here: the figure) leaves neither output nor a temporary file
    import acbb_sim.cli.plotting as plotting

    def broken(row, path, **kw):
        raise PermissionError(13, "Permission denied", str(path))

    mp = pytest.MonkeyPatch()
    mp.setattr(plotting, "plot_signal", broken)
    try:
        assert main(SIM + ["--out", str(tmp_path / "s.parquet"), "--plot", str(tmp_path / "s.png")]) == 2
    finally:
        mp.undo()
    one_error_line(capsys, "Permission denied")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["adir.parquet", "afile"]


def test_work_that_cannot_fit_in_memory_is_refused_before_it_starts(tmp_path, capsys):
    assert main(SIM + ["--duration-s", "1e5", "--out", str(tmp_path / "s.parquet")]) == 2
    one_error_line(capsys, "--duration-s")
    assert not any(tmp_path.iterdir())


# ----------------------------------------------------------------------------------------------
# Run folders, JSON files, and what a run removes


def test_run_folder_is_not_replaced_without_overwrite(tmp_path, capsys):
    from acbb_sim.dataset.checks import OutputPathError, open_run_folder

    run = tmp_path / "run"
    run.mkdir()
    (run / "model.pt").write_text("old")
    (run / "notes.txt").write_text("mine")
    with pytest.raises(OutputPathError, match="already holds results"):
        open_run_folder(run)
    assert main(["train", "--data", str(tmp_path), "--out", str(run)]) == 2  # (the data check comes first)
    capsys.readouterr()
    assert open_run_folder(run, overwrite=True) is False
    assert sorted(p.name for p in run.iterdir()) == ["notes.txt"]  # results gone, other files kept
    with pytest.raises(OutputPathError, match="holds the input"):
        open_run_folder(tmp_path, overwrite=True, inputs=[run / "model.pt"])


def test_json_output_never_holds_nan(tmp_path):
    import math

    from acbb_sim.dataset.checks import finite_json, json_text, write_json

    obj = {"a": float("nan"), "b": [1.0, float("inf"), (np.float64("-inf"), np.float32(2.5))], "c": "NaN",
           "d": {"e": np.int64(3), "f": None, "g": True}}
    assert finite_json(obj) == {"a": None, "b": [1.0, None, [None, 2.5]], "c": "NaN", "d": {"e": 3, "f": None,
                                                                                          "g": True}}

    def strict(text):  # a reader that knows only RFC 8259 JSON
        return json.loads(text, parse_constant=lambda c: (_ for _ in ()).throw(ValueError(c)))

    assert strict(json_text(obj))["b"][1] is None
    write_json(tmp_path / "m.json", {"x": math.nan}, indent=2)
    assert strict((tmp_path / "m.json").read_text()) == {"x": None}
    assert [p.name for p in tmp_path.iterdir()] == ["m.json"]  # no temporary file left
    with pytest.raises(TypeError):
        write_json(tmp_path / "bad.json", {"x": object()})
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.json"]  # a failed write leaves nothing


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


# ----------------------------------------------------------------------------------------------
# Folder locks: one writer, no writer under a reader; sim2real holds the dataset's lock from generation to the end


def test_a_folder_has_one_writer_and_no_writer_while_it_is_read(tmp_path):
    from acbb_sim.dataset.checks import FolderBusyError, folder_lock

    out = tmp_path / "run"
    with folder_lock(out):
        lock = tmp_path / ".run.acbb-lock"
        assert lock.is_file() and str(os.getpid()) in lock.read_text()
        with pytest.raises(FolderBusyError, match=rf"--out: .*run is being used by another acbb process \(pid "
                                                  rf"{os.getpid()}"):
            with folder_lock(out):
                pass
        with pytest.raises(FolderBusyError, match="is being written by another acbb process"):
            with folder_lock(out, "--data", shared=True):
                pass
    assert not lock.exists()  # the last holder removes the file
    with folder_lock(out, shared=True), folder_lock(out, shared=True):  # readers share
        with pytest.raises(FolderBusyError, match="is being used"):
            with folder_lock(out):
                pass
    assert not lock.exists() and not out.exists()  # a lock creates no folder of its own


def _copy(src: Path, dst: Path) -> Path:
    shutil.copytree(src, dst)
    return dst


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
