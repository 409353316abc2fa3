"""Throughput of the dataset generator: samples per hour for a grid at --n-jobs 1 and 2 (same run), the scaling
from one to two jobs, and the peak memory of the parent and of each worker.

    python scripts/bench_generate.py [--grid datasets/quick.yaml] [--runs 1:auto 2:auto 2:loky]
        [--against OTHER.yaml] [--samples-per-condition K]

``--against-commit REV`` runs the same configurations with the code of git revision REV (checked out into a temporary
worktree) in the same run and prints the speed-up of this tree over it (e.g. ``--grid datasets/cwru.yaml
--samples-per-condition 2 --runs 2:auto --against-commit HEAD~1``; ``--rounds R`` runs the two revisions R times
in turn, the fastest of each kept, so that a machine whose speed drifts during the run moves both alike, and says
whether the two wrote the same bytes). ``--against`` runs the same configurations on a
second grid in the same run and prints its time over the first's
(e.g. a hybrid grid against its synthetic-only original: ``--grid datasets/cwru.yaml --against
datasets/cwru_hybrid.yaml --samples-per-condition 3 --runs 2:auto``). ``--samples-per-condition`` runs smaller
copies of the grids (written to a temporary folder, their relative paths made absolute). A hybrid grid's background
manifest reads its recordings under the real-data root: ``ACBB_REAL_DATA`` where set, else the repository's
``../shared/realdata``, passed to every run.

Each run is N:BACKEND (``acbb generate --n-jobs N --backend BACKEND``); the default backend ``auto`` means threads
for these job counts, so the default runs are the default command at 1 and 2 jobs, then loky processes at 2 jobs
for comparison. Scaling is relative to the first run. A configuration given twice (``--runs 2:auto 2:auto``) runs
twice, each into a fresh folder, and keeps its faster run.

Each configuration runs `acbb generate` in a fresh subprocess (cold caches, as a user would see it) into a
temporary folder; memory is the peak resident set size of the process tree sampled every 0.1 s with psutil
(without psutil: the parent's peak from getrusage, no per-worker figure). The datasets of all runs must be
byte-identical; the script says whether they are.

Last, a probe of the machine: the compiled integration of 48 of the grid's samples, alone (no Python, the GIL
released), on one thread and split over two. Its scaling is the ceiling for the generator's (on the 2-core
development machine: 1.5x to 1.96x from one run to the next; a pure arithmetic loop, 1.9x).
"""

from __future__ import annotations

import argparse
import hashlib
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _yardstick import machine_speed_s  # scripts/ is on sys.path when a script is run

ROOT = Path(__file__).resolve().parents[1]
REAL_DIR = ROOT.parent / "shared" / "realdata"  # the development checkout's real-data root


def _digest(folder: Path) -> str:
    h = hashlib.sha256()
    for p in sorted(folder.rglob("*")):
        if p.is_file():
            h.update(str(p.relative_to(folder)).encode())
            h.update(p.read_bytes())
    return h.hexdigest()


def _real_dir() -> str | None:
    """The real-data root of the runs: ``ACBB_REAL_DATA`` where set, else the development checkout's
    ``../shared/realdata`` where it exists (``docs/real-data.md``)."""
    return os.environ.get("ACBB_REAL_DATA") or (str(REAL_DIR) if REAL_DIR.is_dir() else None)


def _env(code: Path) -> dict:
    """The environment of a run of the code in ``code`` (its package first on the path, the real-data root set)."""
    root = _real_dir()
    return {**os.environ, "PYTHONPATH": str(code), **({"ACBB_REAL_DATA": root} if root else {})}


def _run(grid: Path, out: Path, n_jobs: int, backend: str, code: Path = ROOT) -> dict:
    cmd = [sys.executable, "-m", "acbb_sim.cli", "generate", "--grid", str(grid), "--out", str(out),
           "--n-jobs", str(n_jobs), "--backend", backend, "--no-progress"]
    t0 = time.perf_counter()
    ru0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    proc = subprocess.Popen(cmd, cwd=code, env=_env(code), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    parent_peak, worker_peak, n_workers = 0, 0, 0
    try:
        import psutil

        root = psutil.Process(proc.pid)
        while proc.poll() is None:
            try:
                parent_peak = max(parent_peak, root.memory_info().rss)
                kids = root.children(recursive=True)
                workers = [k for k in kids if "python" in (k.name() or "")]
                n_workers = max(n_workers, len(workers))
                for k in workers:
                    with_rss = k.memory_info().rss
                    worker_peak = max(worker_peak, with_rss)
            except psutil.Error:
                pass
            time.sleep(0.1)
    except ImportError:
        pass
    stdout, stderr = proc.communicate()
    wall = time.perf_counter() - t0
    ru1 = resource.getrusage(resource.RUSAGE_CHILDREN)  # the run and its reaped workers
    cpu = (ru1.ru_utime - ru0.ru_utime) + (ru1.ru_stime - ru0.ru_stime)
    if proc.returncode != 0:
        raise SystemExit(f"generate failed ({proc.returncode}): {stderr.strip()}")
    if parent_peak == 0:  # no psutil: the largest waited-for child, in kB on Linux
        parent_peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss * 1024
    return {"wall_s": wall, "cpu_s": cpu, "parent_rss": parent_peak, "worker_rss": worker_peak, "n_workers": n_workers,
            "digest": _digest(out), "stdout": stdout.strip()}


_WARM = """
import sys
from acbb_sim.dataset.generate import make_plan, sample_config
from acbb_sim.dataset.grid import load_grid
from acbb_sim.dataset.simulate import simulate_batch
grid = load_grid(sys.argv[1])
plan = make_plan(grid)
simulate_batch([sample_config(grid, plan.conditions, 0)[0]], parallel=False)
"""


_PROBE = """
import sys, threading, time
from acbb_sim.physics.dynamics import integrate_batch
from acbb_sim.dataset.generate import make_plan, sample_config
from acbb_sim.dataset.grid import load_grid
from acbb_sim.dataset.simulate import _prepare
grid = load_grid(sys.argv[1])
plan = make_plan(grid)
n = min(plan.n_samples, 48) // 2 * 2
setups = [_prepare(sample_config(grid, plan.conditions, i * plan.n_samples // n)[0])[1] for i in range(n)]
integrate_batch(setups[:1], parallel=False)
def timed(parts):
    threads = [threading.Thread(target=integrate_batch, args=(p,), kwargs={"parallel": False}) for p in parts]
    t0 = time.perf_counter()
    for t in threads: t.start()
    for t in threads: t.join()
    return time.perf_counter() - t0
one = min(timed([setups]) for _ in range(2))
two = min(timed([setups[: n // 2], setups[n // 2:]]) for _ in range(2))
print(f"{n} {one:.3f} {two:.3f}")
"""


def _kernel_scaling(grid: str, code: Path = ROOT) -> str:
    """The integration alone (no Python, no GIL) on 1 and on 2 threads: how far this machine lets the kernel scale."""
    out = subprocess.run([sys.executable, "-c", _PROBE, grid], cwd=code, env=_env(code), check=True,
                         capture_output=True, text=True)
    n, one, two = out.stdout.split()
    return (f"integration alone (GIL released), {n} of the grid's samples: 1 thread {float(one):.2f} s, 2 threads "
            f"{float(two):.2f} s, scaling {float(one) / float(two):.2f}x")


def _resized(grid_path: str, k: int | None, folder: Path) -> str:
    """The grid file, or a copy with ``samples_per_condition: k`` whose relative paths still resolve."""
    if k is None:
        return grid_path
    import yaml

    src = Path(grid_path).resolve()
    d = yaml.safe_load(src.read_text())
    d["samples_per_condition"] = k
    if isinstance(d.get("bearing"), str) and (src.parent / d["bearing"]).is_file():
        d["bearing"] = str(src.parent / d["bearing"])
    if isinstance(d.get("background"), dict) and "manifest" in d["background"]:
        d["background"]["manifest"] = str(src.parent / d["background"]["manifest"])
    out = folder / f"{src.stem}-k{k}.yaml"
    out.write_text(yaml.safe_dump(d, sort_keys=False))
    return str(out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grid", default=str(ROOT / "datasets" / "quick.yaml"))
    ap.add_argument("--runs", nargs="+", default=["1:auto", "2:auto", "2:loky"], help="N:BACKEND per run")
    ap.add_argument("--against", default=None, help="a second grid, timed in the same run (ratio printed)")
    ap.add_argument("--samples-per-condition", type=int, default=None, help="run copies with this many per condition")
    ap.add_argument("--against-commit", default=None, metavar="REV",
                    help="also run the grid with the code of this git revision (speed-up printed)")
    ap.add_argument("--rounds", type=int, default=1,
                    help="with --against-commit: run both revisions this many times in turn, the fastest kept")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        grids = [_resized(g, args.samples_per_condition, Path(tmp)) for g in [args.grid, args.against] if g]
        if args.against_commit:
            return _against_commit(grids[0], args.runs, args.against_commit, Path(tmp), max(1, args.rounds))
        walls, same = [], True
        for g in grids:
            wall, ok = _bench(g, args.runs)
            walls.append(wall)
            same = same and ok
            print()
        if len(walls) == 2:
            print(f"{Path(args.against).name} against {Path(args.grid).name}, same runs, same machine:")
            for key in walls[0]:
                print(f"  n_jobs {key[0]} {key[1]}: {walls[1][key]:.1f} s / {walls[0][key]:.1f} s = "
                      f"{walls[1][key] / walls[0][key]:.2f}x")
    return 0 if same else 1


def _against_commit(grid: str, run_specs: list[str], rev: str, tmp: Path, rounds: int = 1) -> int:
    """The grid with the code of ``rev`` and with this tree in one run, ``rounds`` times in turn (``rev``, this tree,
    ``rev``, ...) so that a machine that speeds up or slows down during the run moves both alike; each keeps its
    fastest run per configuration. Prints both tables, the speed-up, and whether the two revisions wrote the same
    bytes."""
    sha = subprocess.run(["git", "rev-parse", "--short", rev], cwd=ROOT, check=True, capture_output=True,
                         text=True).stdout.strip()
    head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, check=True, capture_output=True,
                          text=True).stdout.strip()
    dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=ROOT, check=True,
                           capture_output=True, text=True).stdout.strip()
    old = tmp / f"code-{sha}"
    names = {"before": f"code of {rev} ({sha})",
             "after": f"this tree ({head}{' + uncommitted changes' if dirty else ''})"}
    subprocess.run(["git", "worktree", "add", "--detach", str(old), sha], cwd=ROOT, check=True, capture_output=True)
    runs = _parse_runs(run_specs)
    results, digests = {"before": {}, "after": {}}, {"before": set(), "after": set()}
    try:
        n = _describe(grid)
        for which, code in (("before", old), ("after", ROOT)):
            print(f"numba cache warm-up, {names[which]} (one sample, own process): {_warm(grid, code):.1f} s")
        with tempfile.TemporaryDirectory() as out:
            for r in range(rounds):
                for which, code in (("before", old), ("after", ROOT)):
                    print(f"round {r + 1} of {rounds}, {names[which]}:")
                    _time_runs(grid, runs, code, Path(out) / f"r{r}-{which}", results[which], digests[which])
        print(f"load average after {os.getloadavg()[0]:.2f}")
        same = True
        for which, code in (("before", old), ("after", ROOT)):
            print()
            print(f"== {names[which]} ==")
            same = _table(grid, n, results[which], digests[which], code) and same
    finally:
        subprocess.run(["git", "worktree", "remove", "--force", str(old)], cwd=ROOT, capture_output=True)
    print()
    print(f"this tree against {rev} ({sha}), same grid, same machine, one run, {rounds} round(s) in turn, the "
          "fastest of each:")
    before, after = results["before"], results["after"]
    for key in after:
        print(f"  n_jobs {key[0]} {key[1]}: {before[key]['wall_s']:.1f} s -> {after[key]['wall_s']:.1f} s = "
              f"{before[key]['wall_s'] / after[key]['wall_s']:.2f}x faster")
    both = digests["before"] | digests["after"]
    print(f"datasets byte-identical between the two revisions: {'yes' if len(both) == 1 else 'no'}")
    return 0 if same else 1


def _parse_runs(run_specs: list[str]) -> list[tuple[int, str]]:
    runs = []
    for text in run_specs:
        j, _, b = text.partition(":")
        runs.append((int(j), b or "auto"))
    return runs


def _describe(grid_path: str) -> int:
    """Print the grid's size and the machine's; the number of samples."""
    sys.path.insert(0, str(ROOT))
    from acbb_sim.dataset.generate import default_n_jobs
    from acbb_sim.dataset.grid import load_grid
    from acbb_sim.dataset.plan import make_plan

    grid = load_grid(grid_path, real_dir=_real_dir())
    plan = make_plan(grid)
    print(f"grid {grid.dataset_id}: {len(plan.conditions)} conditions, {plan.n_samples} samples of "
          f"{grid.signal.duration_s:g} s at {grid.signal.fs_hz:g} Hz, {len(plan.shards)} shards")
    print(f"machine: {default_n_jobs()} usable cores, load average before {os.getloadavg()[0]:.2f}, yardstick "
          f"(30 M-step Python loop) {machine_speed_s():.2f} s")
    return plan.n_samples


def _warm(grid_path: str, code: Path) -> float:
    """Fill numba's on-disk cache of ``code`` (a fresh install or an edited kernel compiles once, 20-50 s): the timed
    runs then see what a user's second and later runs see. Each timed run is still a fresh process. Seconds."""
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", _WARM, grid_path], cwd=code, env=_env(code), check=True)
    return time.perf_counter() - t0


def _time_runs(grid_path: str, runs: list[tuple[int, str]], code: Path, out: Path, results: dict,
               digests: set) -> None:
    """One fresh ``acbb generate`` per N:BACKEND into folders of its own under ``out`` (a repeated N:BACKEND is a
    fresh run, not a resume); ``results`` keeps the fastest run per configuration, ``digests`` every run's."""
    sys.path.insert(0, str(ROOT))
    from acbb_sim.dataset.generate import resolve_backend

    for i, (j, b) in enumerate(runs):
        key = (j, resolve_backend(b, j))
        r = _run(Path(grid_path), out / f"run{i}-jobs{j}-{b}", j, b, code)
        digests.add(r["digest"])
        if key not in results or r["wall_s"] < results[key]["wall_s"]:
            results[key] = r
        print(f"  n_jobs {j} backend {b} ({key[1]}): {r['wall_s']:.1f} s  ({r['stdout']})", flush=True)


def _table(grid_path: str, n: int, results: dict, digests: set, code: Path) -> bool:
    """The table of the runs in ``results`` and the kernel probe of ``code``; whether every run wrote the same
    bytes (one digest in ``digests``)."""
    # Wall-clock figures are what this machine gave; on a shared machine (load average above the core count)
    # they understate the scaling. The CPU-based figures assume each worker has a core of its own: n_jobs
    # workers finish in cpu_s / n_jobs, which is what an otherwise idle machine with n_jobs cores would show.
    print(f"{'n_jobs':>6} {'backend':>8} {'wall s':>7} {'samples/h':>10} {'scaling':>8} {'CPU s':>7} {'samples/h':>10} "
          f"{'scaling':>8} {'parent MB':>10} {'per worker MB':>14}")
    print(f"{'':>6} {'':>8} {'':>7} {'(wall)':>10} {'(wall)':>8} {'':>7} {'(CPU est)':>10} {'(CPU)':>8}")
    (j0, _), first = next(iter(results.items()))
    for (j, b), r in results.items():
        rate = n / r["wall_s"] * 3600
        est = n / (r["cpu_s"] / j) * 3600
        est_first = n / (first["cpu_s"] / j0) * 3600
        worker = r["worker_rss"] if r["n_workers"] else r["parent_rss"]  # threads and n_jobs 1: the parent
        print(f"{j:>6} {b:>8} {r['wall_s']:>7.1f} {rate:>10.0f} {first['wall_s'] / r['wall_s']:>7.2f}x "
              f"{r['cpu_s']:>7.1f} {est:>10.0f} {est / est_first:>7.2f}x {r['parent_rss'] / 1e6:>10.0f} "
              f"{worker / 1e6:>14.0f}")
    print(_kernel_scaling(grid_path, code))
    same = len(digests) == 1
    print(f"datasets byte-identical across runs: {'yes' if same else 'NO'}")
    return same


def _bench(grid_path: str, run_specs: list[str], code: Path = ROOT) -> tuple[dict, bool]:
    """Time ``acbb generate`` of one grid for each N:BACKEND; print the table; (wall s per run, identical?)."""
    n = _describe(grid_path)
    print(f"numba cache warm-up (one sample, own process): {_warm(grid_path, code):.1f} s")
    results, digests = {}, set()
    with tempfile.TemporaryDirectory() as tmp:
        _time_runs(grid_path, _parse_runs(run_specs), code, Path(tmp), results, digests)
    print(f"load average after {os.getloadavg()[0]:.2f}")
    print()
    same = _table(grid_path, n, results, digests, code)
    return {k: r["wall_s"] for k, r in results.items()}, same


if __name__ == "__main__":
    sys.exit(main())
