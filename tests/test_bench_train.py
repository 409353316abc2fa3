"""``scripts/bench_train.py``: one epoch on a few synthetic windows in a fresh process, and the line it prints."""

import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_one_epoch_on_a_few_windows():
    r = subprocess.run([sys.executable, str(ROOT / "scripts" / "bench_train.py"), "--windows", "30", "--epochs", "1",
                        "--threads", "1", "--input", "raw"], capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    lines = r.stdout.splitlines()
    assert re.match(r"wrote 30 training windows \(\d+ MiB of Parquet\) in [\d.]+ s", lines[0]), lines
    (line,) = [ln for ln in lines if ln.lstrip().startswith("raw:")]  # after the trainer's own epoch lines
    m = re.fullmatch(r"\s+raw: (\d+) windows, ([\d.]+) s/epoch on 1 threads \((\d+) windows/s\), peak RSS (\d+) MiB",
                     line)
    assert m, lines
    assert int(m.group(1)) > 0 and float(m.group(2)) > 0 and int(m.group(3)) > 0 and int(m.group(4)) > 50
