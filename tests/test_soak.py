"""``scripts/soak.py``: a smoke run of the soak test of interrupted generation and training."""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_soak_script_smoke(tmp_path):
    proc = subprocess.run([sys.executable, str(ROOT / "scripts" / "soak.py"), "--runs", "2", "--train-runs", "2",
                           "--sim2real-runs", "1", "--seed", "1", "--samples-per-condition", "1",
                           "--out", str(tmp_path / "soak")],
                          cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    lines = proc.stdout.splitlines()
    assert len([ln for ln in lines if ln.startswith("run ")]) == 2
    assert len([ln for ln in lines if ln.startswith("train ")]) == 2
    assert any(ln.startswith("soak: identical: after 2 runs") and "acbb train ran on it" in ln for ln in lines)
    assert any(ln.startswith("soak: train: after 2 runs") and "the uninterrupted run's metrics" in ln for ln in lines)
    assert len([ln for ln in lines if ln.startswith("sim2real ")]) == 1
    assert lines[-1].startswith("soak: sim2real: after 1 runs") and "byte for byte" in lines[-1]
    assert not (tmp_path / "soak").exists()
