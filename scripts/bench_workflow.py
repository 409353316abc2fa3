"""Wall time and peak memory of each stage a user waits for, for this tree and (``--against REV``) another
revision, side by side in one run on one machine, stage by stage in turn (the other revision's cold quick run, this
tree's, the other's warm run, ...), so that a machine whose speed drifts during the run moves both alike.

    python scripts/bench_workflow.py [--against HEAD~1] [--stages quick,train_quick,sim2real_cwru,cli]
        [--cwru-samples K] [--work DIR]

Stages, each a fresh ``python -m acbb_sim.cli ...`` process of the revision's code (its package first on
``PYTHONPATH``), run as the README gives them:

- ``quick``: ``generate-dataset --grid datasets/quick.yaml`` twice, first with an empty numba cache (``cold``:
  the integrator compiles), then with the cache the first run left (``warm``);
- ``train_quick``: ``acbb train --data <quick dataset>`` with the trainer's defaults (the default pair);
- ``sim2real_cwru``: ``acbb sim2real --grid datasets/cwru.yaml --real cwru:<real-data root>/cwru`` from an empty
  folder (generation, the default pair, the benchmark), with the time of each of its stages read from its
  ``acbb: ==`` lines, and each network's ``seconds_by_stage`` from its ``metrics.json`` where the revision
  writes one. ``--cwru-samples K`` runs a copy of the grid with K samples per condition (a shorter check; the
  target is for the full grid).
- ``cli``: the commands that simulate nothing, ``acbb --help``, ``acbb grids`` and ``acbb bearing`` (one operating
  point's quasi-static solution), the median of three runs each: what a user waits for before any work starts.

Memory is the peak resident set size of the stage's process tree, sampled every 0.2 s with psutil. Each
revision's stages share one numba cache folder of their own, so only its ``quick cold`` run compiles. A machine
yardstick (``_yardstick.machine_speed_s``, ~1.9 s when the machine is quiet) is printed before and after: two runs
compare only where it agrees. The real-data root is ``ACBB_REAL_DATA`` where set, else the development checkout's
``../shared/realdata``; ``sim2real_cwru`` is left out with a note without it.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
REAL_DIR = ROOT.parent / "shared" / "realdata"
STAGES = ("quick", "train_quick", "sim2real_cwru", "cli")
LIGHT_COMMANDS = (["--help"], ["grids"], ["bearing", "--preset", "skf6205", "--speed-rpm", "1797"])
sys.path.insert(0, str(Path(__file__).resolve().parent))

from _yardstick import machine_speed_s  # noqa: E402
from bench_generate import _resized  # noqa: E402


def _real_dir() -> str | None:
    """The real-data root as an absolute path (each stage runs in its own code folder, so a relative one would not
    resolve there)."""
    given = os.environ.get("ACBB_REAL_DATA")
    return str(Path(given).resolve()) if given else (str(REAL_DIR) if REAL_DIR.is_dir() else None)


def run_stage(args: list[str], code: Path, numba_cache: Path, stdout: bool = False) -> dict:
    """Run ``python -m acbb_sim.cli ARGS`` with the code in ``code``: wall time [s], peak RSS of the process tree
    [bytes], and the seconds each of its ``acbb: ==`` stages took (from the time each such stderr line appeared to
    the next one, or to the end)."""
    import psutil

    env = {**os.environ, "PYTHONPATH": str(code), "NUMBA_CACHE_DIR": str(numba_cache)}
    if _real_dir():
        env["ACBB_REAL_DATA"] = _real_dir()
    t0 = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-m", "acbb_sim.cli", *args], cwd=code, env=env,
                            stdout=subprocess.PIPE if stdout else subprocess.DEVNULL, stderr=subprocess.PIPE,
                            text=True, errors="replace")
    marks, tail = [], []

    def read():  # stage lines with the time they appeared; the last lines for an error message
        for line in proc.stderr:
            if line.startswith("acbb: == "):
                marks.append((time.perf_counter() - t0, line[9:].strip()))
            tail.append(line)
            del tail[:-40]

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    peak, root = 0, psutil.Process(proc.pid)
    while proc.poll() is None:
        try:
            peak = max(peak, sum(p.memory_info().rss for p in [root, *root.children(recursive=True)]))
        except psutil.Error:
            pass
        # every 20 ms for the first 2 s (a short command's peak and its end), then every 0.2 s
        time.sleep(0.02 if time.perf_counter() - t0 < 2.0 else 0.2)
    out = proc.stdout.read() if stdout else ""
    reader.join()
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(args)} failed ({proc.returncode}) with the code of {code}:\n{''.join(tail)}")
    ends = [t for t, _ in marks[1:]] + [wall] * bool(marks)
    stages = {" ".join(re.sub(r"^sim2real \d/\d: ", "", name).split()[:2]).rstrip(":"): end - t
              for (t, name), end in zip(marks, ends, strict=True)}
    return {"wall_s": wall, "peak_bytes": peak, "stages": stages, "stdout": out}


def stage_steps(code: Path, work: Path, stages: list[str], cwru_samples: int | None) -> list:
    """Every asked stage with the code in ``code``, in ``work`` (emptied first), as ``(name, run)`` steps in order:
    ``run()`` times the step and returns its result. A step may need the ones before it of the same revision (the
    quick dataset, the numba cache), so one revision's steps run in this order; ``main`` runs two revisions' steps
    in turn."""
    shutil.rmtree(work, ignore_errors=True)
    work.mkdir(parents=True)
    cache = work / "numba-cold"
    steps = []
    if "quick" in stages or "train_quick" in stages:
        steps.append(("generate quick, cold", lambda: run_stage(
            ["generate", "--grid", "datasets/quick.yaml", "--out", str(work / "quick"), "--no-progress"], code,
            cache)))
    if "quick" in stages:
        def warm():
            dry = run_stage(["generate", "--grid", "datasets/quick.yaml", "--out", str(work / "quick-warm"),
                             "--dry-run"], code, cache, stdout=True)
            r = run_stage(["generate", "--grid", "datasets/quick.yaml", "--out", str(work / "quick-warm"),
                           "--no-progress"], code, cache)
            said = re.search(r"estimated time: ([^,(]+)", dry["stdout"])
            return r | {"estimate": said.group(1).strip() if said else None}
        steps.append(("generate quick, warm", warm))
    if "train_quick" in stages:
        def train():
            r = run_stage(["train", "--data", str(work / "quick"), "--out", str(work / "quick-run")], code, cache)
            return r | {"members": _members(work / "quick-run")}
        steps.append(("train quick (default pair)", train))
    if "sim2real_cwru" in stages:
        if not _real_dir() or not (Path(_real_dir()) / "cwru").is_dir():
            print("note: sim2real_cwru left out: no CWRU recordings under the real-data root (ACBB_REAL_DATA)")
        else:
            def sim2real():
                grid = _resized(str(code / "datasets" / "cwru.yaml"), cwru_samples, work)
                # the cache of the quick runs: the integrator is compiled already, as on a user's second command
                r = run_stage(["sim2real", "--grid", grid, "--real", f"cwru:{_real_dir()}/cwru", "--out",
                               str(work / "cwru")], code, cache)
                return r | {"members": _members(work / "cwru" / "run")}
            steps.append(("sim2real cwru", sim2real))
    if "cli" in stages:
        for argv in LIGHT_COMMANDS:
            def light(argv=argv):
                runs = [run_stage(argv, code, cache) for _ in range(3)]
                return sorted(runs, key=lambda r: r["wall_s"])[1]  # the median of three
            steps.append((f"acbb {' '.join(argv)}", light))
    return steps


def _members(run: Path) -> dict:
    """Each trained network's ``seconds_by_stage`` (where the revision writes it), summed over the members."""
    total: dict = {}
    for m in sorted(run.glob("**/metrics.json")):
        d = json.loads(m.read_text()).get("seconds_by_stage") or {}
        for k, v in d.items():
            total[k] = total.get(k, 0.0) + v
    return total


def _fmt(r: dict | None) -> str:
    if r is None:
        return "—"
    return f"{r['wall_s']:7.1f} s {r['peak_bytes'] / 2**30:5.2f} GiB"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--against", metavar="REV", help="also run the code of this git revision (e.g. HEAD~1)")
    ap.add_argument("--stages", default=",".join(STAGES), help=f"comma-separated, of {', '.join(STAGES)}")
    ap.add_argument("--cwru-samples", type=int, default=None, metavar="K",
                    help="sim2real on a copy of the CWRU grid with K samples per condition [the full grid]")
    ap.add_argument("--work", default=None, help="work folder [a temporary one, removed after]")
    a = ap.parse_args(argv)
    stages = [s.strip() for s in a.stages.split(",") if s.strip()]
    bad = sorted(set(stages) - set(STAGES))
    if bad:
        ap.error(f"--stages: unknown {', '.join(bad)} (known: {', '.join(STAGES)})")
    work = Path(a.work).resolve() if a.work else Path(tempfile.mkdtemp(prefix="acbb-bench-workflow-"))
    print(f"machine yardstick before: {machine_speed_s():.2f} s (about 1.9 s quiet)")
    head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True,
                          text=True).stdout.strip()
    dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=ROOT, capture_output=True,
                           text=True).stdout.strip()
    runs, plans, old = {}, {}, None
    try:
        if a.against:
            sha = subprocess.run(["git", "rev-parse", "--short", a.against], cwd=ROOT, check=True,
                                 capture_output=True, text=True).stdout.strip()
            old = work / f"code-{sha}"
            subprocess.run(["git", "worktree", "add", "--detach", str(old), sha], cwd=ROOT, check=True,
                           capture_output=True)
            plans[f"{a.against} ({sha})"] = stage_steps(old, work / "old", stages, a.cwru_samples)
        plans[f"this tree ({head}{' + uncommitted changes' if dirty else ''})"] = stage_steps(
            ROOT, work / "new", stages, a.cwru_samples)
        # stage by stage, the revisions in turn: a machine whose speed drifts during the run moves both alike
        for i in range(max(len(p) for p in plans.values())):
            for name, plan in plans.items():
                if i < len(plan):
                    step, run = plan[i]
                    print(f"== {step}: {name} ==", flush=True)
                    runs.setdefault(name, {})[step] = run()
    finally:
        if old is not None:
            subprocess.run(["git", "worktree", "remove", "--force", str(old)], cwd=ROOT, capture_output=True)
        if not a.work:
            shutil.rmtree(work, ignore_errors=True)
    print(f"machine yardstick after: {machine_speed_s():.2f} s")
    names = list(runs)
    keys = list(dict.fromkeys(k for r in runs.values() for k in r))
    print()
    print("| stage | " + " | ".join(f"{n}: wall, peak RSS" for n in names)
          + (" | speed-up |" if len(names) > 1 else " |"))
    print("|---" * (len(names) + 1 + (len(names) > 1)) + "|")
    for k in keys:
        cells = [_fmt(runs[n].get(k)) for n in names]
        up = ""
        if len(names) > 1 and all(k in runs[n] for n in names):
            up = f" | {runs[names[0]][k]['wall_s'] / runs[names[-1]][k]['wall_s']:.2f}x"
        print(f"| {k} | " + " | ".join(cells) + up + " |")
    for k in keys:
        for n in names:
            got = runs[n].get(k) or {}
            if len(got.get("stages") or {}) > 1:
                print(f"  {k}, {n}: stages " + ", ".join(f"{s} {v:.0f} s" for s, v in got["stages"].items()))
            if got.get("estimate"):
                print(f"  {k}, {n}: the dry run's estimate beforehand: {got['estimate']}")
            members = got.get("members")
            if members:
                print(f"  {k}, {n}: networks' seconds by stage (summed): "
                      + ", ".join(f"{s} {v:.0f}" for s, v in members.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
