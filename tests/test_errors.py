"""Every command fails cleanly (one line ``acbb: error: ...``, exit 2, nothing half-written), warns on doubtful
input, and never replaces work it was not asked to. One test per root cause, then a table of bad
inputs that must never end in a traceback."""

import json
import os

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
import torch

from acbb_sim.cli.acbb import main
from acbb_sim.dataset import generate as gen
from acbb_sim.dataset.checks import static_load_rating_n
from acbb_sim.dataset.grid import grid_from_dict

SIM = ["simulate", "--preset", "qin2020", "--speed-rpm", "10000", "--radial-load-n", "500", "--axial-load-n", "500",
       "--fault", "healthy", "--duration-s", "0.005", "--fs-hz", "51200"]

GRID = {  # 4 conditions x 1 sample of 0.01 s of the CWRU bearing: cheap
    "schema_version": 1, "dataset_id": "err", "seed": 1, "bearing": "skf6205", "model": "high_speed",
    "signal": {"fs_hz": 12000, "duration_s": 0.01},
    "grid": {"speed_rpm": [1797], "radial_load_n": [300], "axial_load_n": [0],
             "fault": ["healthy", "outer_race", "inner_race", "ball"], "defect_length_mm": [0.178]},
    "samples_per_condition": 1, "splits": {"fractions": {"train": 0.5, "validation": 0.25, "test": 0.25}},
}


def one_error_line(capsys, match: str | None = None) -> str:
    err = capsys.readouterr().err
    lines = [ln for ln in err.strip().splitlines() if not ln.startswith(("acbb: warning:", "acbb: note:"))]
    assert len(lines) == 1 and lines[0].startswith("acbb: error:"), err
    assert "Traceback" not in err
    if match is not None:
        assert match in lines[0], lines[0]
    return lines[0]


# --- root cause 1: OS errors on output paths ------------------------------------------------------------------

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


# --- root cause 2: the quasi-static solver -----------------------------------------------------------------------

def test_quasi_static_failure_names_the_requested_speed_and_small_loads_solve(capsys):
    assert main(["bearing", "--preset", "skf6205", "--speed-rpm", "30000", "--axial-load-n", "1e6",
                 "--radial-load-n", "0"]) == 2
    line = one_error_line(capsys, "on the way to 30000 rpm")
    assert "Fa = 1e+06 N" in line
    # a small axial load alone, lifted off by F_c at speed, used to end in a singular Jacobian
    assert main(["bearing", "--preset", "skf6205", "--speed-rpm", "30000", "--axial-load-n", "1",
                 "--radial-load-n", "0", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["frequencies_hz"]["bpfo"] > 0
    assert main(["bearing", "--preset", "qin2020", "--speed-rpm", "1e9"]) == 2  # used to never return
    one_error_line(capsys, "beyond the 1e+07")


# --- root cause 3: memory ----------------------------------------------------------------------------------------

def test_work_that_cannot_fit_in_memory_is_refused_before_it_starts(tmp_path, capsys):
    assert main(SIM + ["--duration-s", "1e5", "--out", str(tmp_path / "s.parquet")]) == 2
    one_error_line(capsys, "--duration-s")
    assert not any(tmp_path.iterdir())


# --- root cause 4: a .pt file that is not a checkpoint -----------------------------------------------------------

@pytest.mark.parametrize("content", ["text", "tensor", "dict"])
def test_a_file_that_is_not_a_checkpoint(tmp_path, capsys, content):
    pt = tmp_path / "model.pt"
    if content == "text":
        pt.write_text("not a checkpoint")
    else:
        torch.save(torch.zeros(3) if content == "tensor" else {"model_state": {}}, pt)
    assert main(["evaluate", "--model", str(pt), "--data", str(tmp_path), "--out", str(tmp_path / "ev")]) == 2
    one_error_line(capsys, "not a training checkpoint")
    assert not (tmp_path / "ev").exists()


# --- root cause 5: compare on a Parquet file that is not a simulation --------------------------------------------

def test_compare_on_a_parquet_file_that_is_not_a_simulation(tmp_path, capsys):
    np.save(tmp_path / "real.npy", np.random.default_rng(0).standard_normal(4096))
    pq.write_table(pa.table({"x": [1.0, 2.0]}), tmp_path / "other.parquet")
    assert main(["compare", "--real", str(tmp_path / "real.npy"), "--fs-hz", "12000", "--speed-rpm", "1797",
                 "--sim", str(tmp_path / "other.parquet")]) == 2
    one_error_line(capsys, "not a simulation")


def test_compare_warns_on_another_bearing_and_speed(tmp_path, capsys):
    np.save(tmp_path / "real.npy", np.random.default_rng(0).standard_normal(4096))
    assert main(SIM + ["--out", str(tmp_path / "s.parquet")]) == 0
    capsys.readouterr()
    assert main(["compare", "--real", str(tmp_path / "real.npy"), "--fs-hz", "12000", "--speed-rpm", "1797",
                 "--sim", str(tmp_path / "s.parquet")]) == 0
    err = capsys.readouterr().err
    assert "acbb: warning: --sim row is of bearing 'qin2020'" in err and "10000 rpm" in err


# --- root cause 6: --set with invalid YAML; --device cuda without CUDA -------------------------------------------

def test_invalid_set_yaml_and_absent_cuda(tmp_path, capsys):
    assert main(["train", "--data", str(tmp_path), "--out", str(tmp_path / "run"), "--set", "lr=[1"]) == 2
    one_error_line(capsys, "not valid YAML")
    if torch.cuda.is_available():
        pytest.skip("this machine has CUDA")
    assert main(["train", "--data", str(tmp_path), "--out", str(tmp_path / "run"), "--device", "cuda"]) == 2
    one_error_line(capsys, "no CUDA device")
    assert not (tmp_path / "run").exists()


# --- root cause 7: a Dask scheduler without workers --------------------------------------------------------------

def test_dask_scheduler_without_workers(tmp_path, capsys, monkeypatch):
    distributed = pytest.importorskip("distributed")
    monkeypatch.setattr(gen, "DASK_WORKER_WAIT_S", 0.5)
    grid = tmp_path / "g.yaml"
    grid.write_text(json.dumps(GRID))
    with distributed.LocalCluster(n_workers=0, processes=False, dashboard_address=None) as cluster:
        assert main(["generate", "--grid", str(grid), "--out", str(tmp_path / "ds"), "--backend", "dask",
                     "--scheduler", cluster.scheduler_address, "--no-progress"]) == 2
    one_error_line(capsys, "has no workers")
    assert not (tmp_path / "ds").exists()  # not left in state "running"


# --- exit codes, run folders, plausibility -----------------------------------------------------------------------

def test_a_run_in_which_every_sample_failed_exits_non_zero(tmp_path, capsys, monkeypatch):
    def fail_all(configs, parallel=True):
        raise RuntimeError("boom")

    monkeypatch.setattr(gen, "simulate_batch", fail_all)
    grid = tmp_path / "g.yaml"
    grid.write_text(json.dumps(GRID))
    assert main(["generate", "--grid", str(grid), "--out", str(tmp_path / "ds"), "--no-progress"]) == 2
    one_error_line(capsys, "4 of 4 samples failed")
    assert json.loads((tmp_path / "ds" / "dataset_info.json").read_text())["state"] == "failed"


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


def test_impossible_and_doubtful_physics(tmp_path, capsys, skf):
    out = str(tmp_path / "s.parquet")
    assert main(SIM + ["--fault", "ball", "--defect-length-mm", "40", "--out", out]) == 2
    one_error_line(capsys, "ball's circumference")
    assert main(SIM + ["--fs-hz", "4000", "--out", out]) == 0
    assert "acbb: warning: fs_hz = 4000 Hz is below 2.5 x 3 x BPFI" in capsys.readouterr().err
    assert main(SIM + ["--radial-load-n", "20000", "--out", out]) == 0
    assert "exceed the static load rating of qin2020" in capsys.readouterr().err
    # ISO 76 estimate from the geometry against the SKF catalogue's C0 = 7.8 kN for a 6205
    assert static_load_rating_n(skf)[0] == pytest.approx(7800, rel=0.03)
    with pytest.raises(ValueError, match="defect_length_mm"):
        gen.generate(grid_from_dict(GRID | {"grid": GRID["grid"] | {"defect_length_mm": [200.0]}}), tmp_path / "ds",
                     n_jobs=1, progress=False)
    assert not (tmp_path / "ds").exists()
    # a dry run says the same before anything is simulated
    low_fs = grid_from_dict(GRID | {"signal": {"fs_hz": 1000, "duration_s": 0.05},
                                    "transfer_path": {"frequency_hz": [100, 400]}})
    gen.dry_run(low_fs, tmp_path / "ds")
    assert "acbb: warning: signal.fs_hz = 1000 Hz is below 2.5 x 3 x BPFI" in capsys.readouterr().err
    assert not (tmp_path / "ds").exists()


# --- no traceback, whatever the input ----------------------------------------------------------------------------

BAD = [
    ["simulate", "--preset", "qin2020"],
    SIM + ["--out", "{tmp}"],
    SIM + ["--out", "{tmp}/afile/x.parquet"],
    SIM + ["--out", "{tmp}/x.parquet", "--speed-rpm", "0"],
    SIM + ["--out", "{tmp}/x.parquet", "--radial-load-n", "0", "--axial-load-n", "0"],
    SIM + ["--out", "{tmp}/x.parquet", "--fault", "inner_race", "--defect-length-mm", "500"],
    ["bearing", "--preset", "skf6205", "--speed-rpm", "1e12"],
    ["bearing", "--preset", "skf6205", "--axial-load-n", "1e7", "--radial-load-n", "0"],
    ["compare", "--real", "{tmp}/nope.mat", "--sim", "{tmp}/nope.parquet"],
    ["compare", "--real", "{tmp}/afile", "--fs-hz", "1000", "--speed-rpm", "100", "--sim", "{tmp}/afile"],
    ["evaluate", "--model", "{tmp}/afile", "--data", "{tmp}"],
    ["evaluate", "--model", "{tmp}/nope.pt", "--data", "{tmp}"],
    ["benchmark", "--model", "{tmp}/afile", "--real", "cwru:{tmp}", "--out", "{tmp}/r"],
    ["benchmark", "--model", "{tmp}", "--real", "cwru:{tmp}", "--out", "{tmp}/r"],
    ["train", "--data", "{tmp}", "--out", "{tmp}/afile/run"],
    ["train", "--data", "{tmp}", "--out", "{tmp}/run", "--set", "model=: :"],
    ["train", "--data", "{tmp}", "--out", "{tmp}/run", "--set", "nokey"],
    ["generate", "--grid", "{tmp}/afile", "--out", "{tmp}/ds"],
    ["generate", "--grid", "{tmp}/nope.yaml", "--out", "{tmp}/ds"],
    ["sim2real", "--grid", "{tmp}/nope.yaml", "--real", "cwru:{tmp}", "--out", "{tmp}/w"],
]


@pytest.mark.parametrize("argv", BAD, ids=[" ".join(a[:1] + a[-2:]) for a in BAD])
def test_no_traceback_for_bad_input(tmp_path, capsys, argv):
    (tmp_path / "afile").write_text("x: [")
    assert main([a.replace("{tmp}", str(tmp_path)) for a in argv]) == 2
    one_error_line(capsys)
    assert not list(tmp_path.glob("**/.*tmp*"))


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


def test_two_writers_of_one_dataset_or_run(tmp_path, capsys):
    from acbb_sim.dataset.checks import folder_lock

    grid = tmp_path / "g.yaml"
    grid.write_text(json.dumps(GRID))
    out = tmp_path / "ds"
    with folder_lock(out):  # as another `acbb generate` would hold it
        assert main(["generate", "--grid", str(grid), "--out", str(out), "--no-progress", "--n-jobs", "1"]) == 2
    err = capsys.readouterr().err
    assert "is being used by another acbb process" in err and not out.exists()
    assert not list(tmp_path.glob(".*acbb-lock"))
    assert main(["generate", "--grid", str(grid), "--out", str(out), "--no-progress", "--n-jobs", "1"]) == 0
    before = {p: p.read_bytes() for p in out.rglob("*") if p.is_file()}
    with folder_lock(out, "--data", shared=True):  # a training reading the dataset: no --overwrite under it
        grid.write_text(json.dumps(dict(GRID, seed=GRID["seed"] + 1)))
        assert main(["generate", "--grid", str(grid), "--out", str(out), "--no-progress", "--n-jobs", "1",
                     "--overwrite"]) == 2
    assert "is being used by another acbb process" in capsys.readouterr().err
    assert {p: p.read_bytes() for p in out.rglob("*") if p.is_file()} == before  # nothing lost
    run = tmp_path / "run"
    with folder_lock(run):  # a second `acbb train` into one --out
        assert main(["train", "--data", str(out), "--out", str(run), "--epochs", "1"]) == 2
    assert "--out: " in capsys.readouterr().err and not run.exists()


def test_resources_are_checked_before_any_work(tmp_path, capsys, monkeypatch):
    import shutil
    from collections import namedtuple

    grid = tmp_path / "g.yaml"
    grid.write_text(json.dumps(dict(GRID, samples_per_condition=10**9)))  # 4e9 samples: the plan alone is ~800 GB
    for extra in (["--dry-run"], []):
        assert main(["generate", "--grid", str(grid), "--out", str(tmp_path / "ds"), "--no-progress", *extra]) == 2
        one_error_line(capsys, "the plan of 4,000,000,000 samples")
    assert not (tmp_path / "ds").exists()
    # a floor relative to the reference fault at 0.5 rpm: 8 revolutions are 960 s of signal at 51.2 kHz, simulated
    slow = dict(GRID, signal={"fs_hz": 51200, "duration_s": 0.01},
                grid=dict(GRID["grid"], speed_rpm=[0.5]), noise={"floor_rel": [0.01, 0.1]})
    grid.write_text(json.dumps(slow))
    monkeypatch.setattr("acbb_sim.dataset.checks.available_memory_bytes", lambda: 2e9)
    assert main(["generate", "--grid", str(grid), "--out", str(tmp_path / "ds"), "--no-progress"]) == 2
    one_error_line(capsys, "the reference-level simulation of the floor (960 s: 8 revolutions at 0.5 rpm")
    # a disk with less free space than the dataset needs: refused before the folder is made, --dry-run says so
    grid.write_text(json.dumps(dict(GRID, samples_per_condition=50)))
    usage = namedtuple("usage", "total used free")
    monkeypatch.setattr(shutil, "disk_usage", lambda p: usage(10**9, 10**9 - 1000, 1000))
    assert main(["generate", "--grid", str(grid), "--out", str(tmp_path / "ds"), "--no-progress"]) == 2
    one_error_line(capsys, "more, 1.0 kB are free on the disk of")
    assert not (tmp_path / "ds").exists()
    assert main(["generate", "--grid", str(grid), "--out", str(tmp_path / "ds"), "--dry-run"]) == 0
    assert "would refuse: the dataset needs about" in capsys.readouterr().out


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
