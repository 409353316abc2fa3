"""``scripts/bench_generate.py``: its flags, the grid copies it times, and one tiny timed run end to end (a grid of
four 0.01 s samples, one configuration)."""

import re
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(autouse=True)
def _scripts_on_the_path(monkeypatch):
    """The script imports ``_yardstick`` from its own folder, first on ``sys.path`` when it is run."""
    monkeypatch.syspath_prepend(str(ROOT / "scripts"))
TINY = {"schema_version": 1, "dataset_id": "bench-tiny", "seed": 1, "bearing": "skf6205", "model": "original",
        "signal": {"fs_hz": 12000, "duration_s": 0.01},
        "grid": {"speed_rpm": [1797], "radial_load_n": [300], "axial_load_n": [0],
                 "fault": ["healthy", "outer_race", "inner_race", "ball"], "defect_length_mm": [0.178]},
        "samples_per_condition": 1, "splits": {"fractions": {"train": 0.5, "test": 0.5}}}


def test_help_names_the_runs_and_the_comparisons():
    r = subprocess.run([sys.executable, str(ROOT / "scripts" / "bench_generate.py"), "--help"], capture_output=True,
                       text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    for flag in ("--grid", "--runs", "--against", "--samples-per-condition", "--against-commit"):
        assert flag in r.stdout


def test_a_resized_grid_keeps_its_bearing_file_and_loads(load_script, tmp_path):
    from acbb_sim.dataset.grid import load_grid
    from acbb_sim.dataset.plan import make_plan

    bench = load_script("bench_generate")
    mfpt = str(ROOT / "datasets" / "mfpt.yaml")
    assert bench._resized(mfpt, None, tmp_path) == mfpt  # no --samples-per-condition: the grid itself
    copy = bench._resized(mfpt, 2, tmp_path)
    d = yaml.safe_load(Path(copy).read_text())
    assert d["samples_per_condition"] == 2 and Path(d["bearing"]).is_absolute() and Path(d["bearing"]).is_file()
    plan = make_plan(load_grid(copy))
    assert plan.n_samples == 2 * len(plan.conditions)
    (tmp_path / "a").mkdir()
    (tmp_path / "a" / "f").write_bytes(b"x")
    before = bench._digest(tmp_path / "a")
    (tmp_path / "a" / "f").write_bytes(b"y")
    assert bench._digest(tmp_path / "a") != before


def test_a_tiny_grid_timed_once(load_script, tmp_path, capsys, monkeypatch):
    bench = load_script("bench_generate")
    monkeypatch.setattr(bench, "machine_speed_s", lambda: 1.9)  # the yardstick has its own test
    grid = tmp_path / "tiny.yaml"
    grid.write_text(yaml.safe_dump(TINY))
    assert bench.main(["--grid", str(grid), "--runs", "1:auto"]) == 0
    out = capsys.readouterr().out
    assert "grid bench-tiny: 4 conditions, 4 samples of 0.01 s at 12000 Hz" in out
    assert "n_jobs 1 backend auto (threads): " in out  # auto is threads at one job
    row = re.search(r"^\s+1\s+threads\s+([\d.]+)\s+(\d+)\s+1\.00x\s+[\d.]+\s+\d+\s+1\.00x\s+\d+\s+\d+$", out, re.M)
    assert row and float(row.group(1)) > 0 and int(row.group(2)) > 0, out
    assert re.search(r"integration alone \(GIL released\), 4 of the grid's samples: 1 thread [\d.]+ s", out)
    assert "datasets byte-identical across runs: yes" in out


def test_against_a_commit_runs_the_revisions_in_turn_and_compares_their_bytes(load_script, tmp_path, capsys,
                                                                                monkeypatch):
    """``--against-commit REV --rounds 2``: REV's code and this tree's run in turn (REV, tree, REV, tree), each
    keeps its fastest run, and the revisions' datasets are compared. The runs are stand-ins (a real one is timed
    in test_a_tiny_grid_timed_once); the worktree of REV is real."""
    bench = load_script("bench_generate")
    monkeypatch.setattr(bench, "machine_speed_s", lambda: 1.9)
    monkeypatch.setattr(bench, "_warm", lambda grid, code: 0.0)
    monkeypatch.setattr(bench, "_kernel_scaling", lambda grid, code: "integration alone: stand-in")
    order, walls = [], iter([4.0, 2.0, 3.0, 2.5])
    digests = {"first": "aaaa", "second": "bbbb"}

    def run(grid, out, n_jobs, backend, code):
        order.append("tree" if code == bench.ROOT else "rev")
        return {"wall_s": next(walls), "cpu_s": 1.0, "parent_rss": 1e8, "worker_rss": 0, "n_workers": 0,
                "digest": digests["first" if order[-1] == "rev" or len(order) < 4 else "second"], "stdout": "ok"}

    monkeypatch.setattr(bench, "_run", run)
    grid = tmp_path / "tiny.yaml"
    grid.write_text(yaml.safe_dump(TINY))
    assert bench.main(["--grid", str(grid), "--runs", "1:auto", "--against-commit", "HEAD", "--rounds", "2"]) == 1
    out = capsys.readouterr().out
    assert order == ["rev", "tree", "rev", "tree"]
    assert "round 2 of 2" in out
    # the fastest of each: REV 3.0 s (of 4.0, 3.0), the tree 2.0 s (of 2.0, 2.5)
    assert "n_jobs 1 threads: 3.0 s -> 2.0 s = 1.50x faster" in out
    # the tree's second run wrote other bytes: not identical across its runs, nor between the revisions
    assert "datasets byte-identical across runs: NO" in out
    assert "datasets byte-identical between the two revisions: no" in out
