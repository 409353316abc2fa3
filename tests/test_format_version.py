"""The data format version guards the data: a fixed seed's rows may change only together with
``acbb_sim.DATA_FORMAT_VERSION``.

The reference figures in ``tests/data/format_reference.json`` are recorded per format version. When simulator output
changes on purpose, bump ``DATA_FORMAT_VERSION`` and record the new version's figures:

    python tests/test_format_version.py --record

(the recorder refuses to overwrite a version already recorded). The cases cover the four classes at the CWRU rate
with the standard realism profile (noise floor, modulation, transfer path, jitter, ball-track wander: every random
stream of a sample) and the high-speed model at 10 000 rpm.
"""

import json
import sys
from pathlib import Path

import numpy as np
import pytest

REFERENCE = Path(__file__).parent / "data" / "format_reference.json"
RTOL = 1e-5  # float32 rows: far above rounding, far below any change of the physics or of a random stream

GRIDS = {
    "cwru_standard": {
        "schema_version": 1, "dataset_id": "format-guard", "seed": 2026, "bearing": "skf6205", "model": "high_speed",
        "realism": "standard", "signal": {"fs_hz": 12000, "duration_s": 0.05},
        "grid": {"speed_rpm": [1750], "radial_load_n": [400], "axial_load_n": [0],
                 "fault": ["healthy", "outer_race", "inner_race", "ball"], "defect_length_mm": [0.356]},
        "samples_per_condition": 1, "defect": {"excitation": "rectangular", "width_mm": 0.178, "depth_mm": 0.279}},
    "qin_high_speed": {
        "schema_version": 1, "dataset_id": "format-guard-qin", "seed": 7, "bearing": "qin2020", "model": "high_speed",
        "signal": {"fs_hz": 51200, "duration_s": 0.02},
        "grid": {"speed_rpm": [10000], "radial_load_n": [500], "axial_load_n": [500], "fault": ["outer_race"],
                 "defect_length_mm": [0.3]},
        "samples_per_condition": 1, "noise": {"snr_db": 20}},
}


def figures() -> dict:
    """Per case and sample: a few figures of every signal column and the drawn parameters."""
    from acbb_sim.dataset.grid import grid_from_dict
    from acbb_sim.dataset.plan import make_plan
    from acbb_sim.dataset.sampling import sample_config
    from acbb_sim.dataset.simulate import simulate_batch

    out = {}
    for name, d in GRIDS.items():
        grid = grid_from_dict(d)
        plan = make_plan(grid)
        for i in range(plan.n_samples):
            cfg, _ = sample_config(grid, plan.conditions, i)
            row = simulate_batch([cfg], parallel=False)[0]
            fig = {"speed_rpm": row["speed_rpm"], "seed": row["seed"]}
            for ch in ("accel_y_m_s2", "accel_x_m_s2"):
                x = np.asarray(row[ch], dtype=np.float64)
                fig[ch] = [float(x.std()), float(np.abs(x).max()), float(x[len(x) // 3]), float(x[-1])]
            out[f"{name}/{i}/{row['fault']}"] = fig
    return out


def _close(a, b) -> bool:
    if isinstance(a, dict):
        return sorted(a) == sorted(b) and all(_close(a[k], b[k]) for k in a)
    if isinstance(a, list):
        return len(a) == len(b) and all(_close(x, y) for x, y in zip(a, b, strict=True))
    return bool(np.isclose(a, b, rtol=RTOL, atol=0.0))


def test_a_fixed_seeds_output_changes_only_with_the_format_version():
    from acbb_sim import DATA_FORMAT_VERSION

    recorded = json.loads(REFERENCE.read_text())
    assert str(DATA_FORMAT_VERSION) in recorded, (
        f"DATA_FORMAT_VERSION {DATA_FORMAT_VERSION} has no recorded reference: run "
        f"`python tests/test_format_version.py --record` and commit {REFERENCE.name}")
    want = recorded[str(DATA_FORMAT_VERSION)]
    got = figures()
    assert sorted(got) == sorted(want)
    changed = [k for k in want if not _close(got[k], want[k])]
    assert not changed, (f"the output of a fixed seed changed for {changed} while DATA_FORMAT_VERSION stayed "
                         f"{DATA_FORMAT_VERSION}: bump it (acbb_sim/__init__.py) and record the new figures")


def test_resume_refuses_a_folder_of_another_format_version(tmp_path):
    from acbb_sim import DATA_FORMAT_VERSION as v
    from acbb_sim.dataset.folder import DatasetFolderError
    from acbb_sim.dataset.generate import generate
    from acbb_sim.dataset.grid import grid_from_dict

    grid = grid_from_dict(GRIDS["qin_high_speed"] | {"signal": {"fs_hz": 51200, "duration_s": 0.005}})
    generate(grid, tmp_path / "ds", n_jobs=1, progress=False)
    info_path = tmp_path / "ds" / "dataset_info.json"
    info = json.loads(info_path.read_text())
    info["format_version"] -= 1  # a folder written by the previous format (its fingerprint differed too)
    info["grid_sha256"] = "0" * 64
    info_path.write_text(json.dumps(info))
    with pytest.raises(DatasetFolderError, match=rf"another data format version \({v - 1}; this acbb-sim writes {v}\)"):
        generate(grid, tmp_path / "ds", n_jobs=1, progress=False)


def _record() -> None:
    from acbb_sim import DATA_FORMAT_VERSION

    recorded = json.loads(REFERENCE.read_text()) if REFERENCE.is_file() else {}
    if str(DATA_FORMAT_VERSION) in recorded:
        raise SystemExit(f"version {DATA_FORMAT_VERSION} is already recorded in {REFERENCE}: output that changes "
                         f"needs a new DATA_FORMAT_VERSION")
    recorded[str(DATA_FORMAT_VERSION)] = figures()
    REFERENCE.parent.mkdir(exist_ok=True)
    REFERENCE.write_text(json.dumps(recorded, indent=1) + "\n")
    print(f"recorded version {DATA_FORMAT_VERSION} in {REFERENCE}")


if __name__ == "__main__" and "--record" in sys.argv:
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    _record()
