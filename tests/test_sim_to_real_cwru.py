"""``scripts/sim_to_real_cwru.sh``: the ``acbb sim2real`` command it runs (``acbb`` stubbed on the PATH: the workflow
takes minutes) on files that exist, its summary printed, and the error without the recordings."""

import os
import shlex
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "scripts" / "sim_to_real_cwru.sh"


def test_without_the_recordings_it_says_where_it_looked(tmp_path):
    r = subprocess.run(["bash", str(SCRIPT), str(tmp_path / "none"), str(tmp_path / "out")], capture_output=True,
                       text=True, cwd=ROOT)
    assert r.returncode == 2 and f"real CWRU data not found at {tmp_path / 'none'}/cwru" in r.stderr
    assert not (tmp_path / "out").exists()


def test_it_runs_sim2real_on_the_cwru_sets_and_prints_the_summary(tmp_path):
    real, out = tmp_path / "real", tmp_path / "out"
    (real / "cwru").mkdir(parents=True)
    stub = tmp_path / "bin" / "acbb"
    stub.parent.mkdir()
    stub.write_text("#!/usr/bin/env bash\n"
                    f"printf '%s\\n' \"$@\" > {shlex.quote(str(tmp_path / 'args'))}\n"
                    f"mkdir -p {shlex.quote(str(out))}\n"
                    f"echo '| the summary |' > {shlex.quote(str(out / 'summary.md'))}\n")
    stub.chmod(0o755)
    env = {**os.environ, "PATH": f"{stub.parent}{os.pathsep}{os.environ['PATH']}", "SEEDS": "2"}
    r = subprocess.run(["bash", str(SCRIPT), str(real), str(out)], capture_output=True, text=True, cwd=ROOT, env=env)
    assert r.returncode == 0, r.stderr
    assert r.stdout == "| the summary |\n"
    args = (tmp_path / "args").read_text().splitlines()
    assert args == ["sim2real", "--grid", "datasets/cwru.yaml", "--out", str(out), "--seeds", "2", "--real-dir",
                    str(real), "--real", f"cwru:{real}/cwru", "--real", "manifest:datasets/real/cwru48k_manifest.csv",
                    "--real", "manifest:datasets/real/cwru12k_fe_manifest.csv"]
    for spec in (args[2], args[-3].split(":", 1)[1], args[-1].split(":", 1)[1]):
        assert (ROOT / spec).is_file(), spec  # the grid and the manifests it names ship
