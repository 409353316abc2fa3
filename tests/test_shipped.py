"""``acbb_sim.dataset.shipped``: the grids, manifests and training config that ship with the package, by name
and in the wheel."""

import subprocess
import sys
import zipfile
from pathlib import Path

from conftest import REPO

from acbb_sim.cli.acbb import main
from acbb_sim.dataset.recordings import read_manifest

ROOT = Path(__file__).resolve().parents[1]


def test_shipped_grid_by_name(tmp_path, capsys):
    from acbb_sim.dataset.shipped import grid_names, resolve_grid

    assert {"quick", "cwru", "mfpt", "my_machine"} <= set(grid_names())
    assert resolve_grid("quick") == ROOT / "datasets" / "quick.yaml"
    assert main(["generate", "--grid", "quick", "--out", str(tmp_path / "q"), "--dry-run"]) == 0
    assert "1792 samples" in capsys.readouterr().out
    assert main(["generate", "--grid", "nope", "--out", str(tmp_path / "q"), "--dry-run"]) == 2
    assert "shipped: " in capsys.readouterr().err


def test_wheel_ships_grids_manifests_and_training_config(tmp_path):
    # ~10 s on two cores (an isolated build environment from the package index)
    r = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", str(ROOT), "-w", str(tmp_path)],
                       capture_output=True, text=True, cwd=tmp_path)
    assert r.returncode == 0, r.stderr[-2000:]
    (wheel,) = tmp_path.glob("acbb_sim-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    for grid in (ROOT / "datasets").glob("*.yaml"):
        assert f"acbb_sim/_datasets/{grid.name}" in names
    for f in (ROOT / "datasets" / "real").iterdir():
        assert f"acbb_sim/_datasets/real/{f.name}" in names
    assert "training/configs/default.yaml" in names
    assert any(n.endswith(".dist-info/licenses/LICENSE") for n in names)
    meta = zipfile.ZipFile(wheel).read(next(n for n in names if n.endswith(".dist-info/METADATA"))).decode()
    assert "License-Expression: MIT" in meta
    requires = [line for line in meta.splitlines() if line.startswith("Requires-Dist:")]
    core = [line for line in requires if "extra ==" not in line]
    assert not any(k in line for line in core for k in ("torch", "matplotlib", "dask", "pandas", "scikit-learn"))
    assert any("torch" in line and "extra == \"train\"" in line for line in requires)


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
