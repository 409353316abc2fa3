"""Soak test of interrupted dataset generation, run by hand: nothing lost, nothing silently wrong.

    python scripts/soak.py [--runs 20] [--train-runs 6] [--sim2real-runs 4] [--seed 0]
                           [--samples-per-condition 2] [--n-jobs 2] [--out DIR] [--keep]

1. Generates a tiny grid (2 speeds x 4 classes of the CWRU bearing, 0.1 s at 12 kHz, one sample per shard) once
   without interruption, with ``generate-dataset`` in a subprocess: the reference.
2. ``--runs`` times, starts ``generate-dataset`` on a second folder and stops it at a random moment with SIGKILL,
   SIGTERM or SIGINT (Ctrl-C), chosen at random; each run resumes what the one before left. A quarter of the moments
   fall in the start-up (imports, lock, the check of the shards already there: uniform up to when the reference run
   wrote its first shard); the others while shards are written: once the run has described the folder as running
   (its start-up done) and written 0, 1 or 2 shards of its own, a random fraction of the reference's time per shard
   later (so that the moments follow the run, whatever the machine's load). A dataset that a run completed is
   compared with the reference (byte for byte) and removed, so that every run has shards left to write.
   The signals and moments come from ``--seed``.
3. One more run finishes the dataset. It must be byte-identical to the reference: every file, the shards, the
   ``dataset_info.json`` with its shard checksums and the ``README.md`` card.
4. ``acbb train`` (one epoch, small windows, no baseline) must run on it: the reference run.
5. ``--train-runs`` times, starts the same ``acbb train`` into a second run folder and stops it at a random moment of
   the reference run's time (or of the shortest run so far that ended before its signal) with SIGINT (Ctrl-C),
   SIGTERM or SIGKILL, chosen at random. After SIGINT or SIGTERM the
   run must exit 130 or 143 and leave no folder (it created it); after SIGKILL whatever is left must be either
   nothing of the run's results or a complete ``model.pt`` (written by rename), never a truncated one. Then the
   rerun a user would type (``--overwrite`` only where a SIGKILL left results) must give the reference run's
   metrics, figure for figure, and its weights, bit for bit.
6. ``--sim2real-runs`` times, starts ``acbb sim2real`` (the tiny grid, that training, benchmarked on a manifest of
   four noise recordings) into one folder and stops it at a random moment of an uninterrupted run's time with
   SIGINT, SIGTERM or SIGKILL (exit 130 / 143 after the first two); a run that ends before its signal must hold the
   uninterrupted run's results, and is removed so that the next run starts afresh. The plain rerun must then give
   the uninterrupted run's dataset byte for byte, its run's metrics and weights, and its report's figures.

Prints each interruption (signal, seconds after the start, exit status, shards on disk, the folder's state) and the
verdict; the exit status is 0 only if the dataset is identical and the training ran. A run that ended before its
signal came is reported as such (the later runs of a complete dataset only check it). The folders are removed at the
end unless ``--keep`` (or something failed: then they are kept and named).
"""

from __future__ import annotations

import argparse
import json
import os
import random
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

GRID = """\
schema_version: 1
dataset_id: soak
seed: 3
bearing: skf6205
model: original
signal: {{fs_hz: 12000, duration_s: 0.1}}
grid: {{speed_rpm: [1730, 1797], radial_load_n: [300], axial_load_n: [0],
        fault: [healthy, outer_race, inner_race, ball], defect_length_mm: [0.356]}}
samples_per_condition: {spc}
shard_size: 1
noise: {{snr_db: 10, rms_m_s2: 1.0}}
splits: {{fractions: {{train: 0.34, validation: 0.33, test: 0.33}}}}
"""
"""The tiny grid (``tests/test_workflow.py``'s, one sample per shard so that a run has many moments to stop at)."""

TRAIN_SETS = {"representation": "envelope_order", "window_length": 512, "train_hop": 256, "epochs": 1,
              "batch_size": 16, "threads": 1, "baseline": "false", "window_revolutions": "null",
              "envelope_whiten": "none"}
"""A small, fast training: 512-sample windows of the 1200-sample rows, one epoch, no classical baseline."""

SIGNALS = (signal.SIGKILL, signal.SIGTERM, signal.SIGINT)
TRAIN_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGKILL)
EXIT_STATUS = {signal.SIGINT: 130, signal.SIGTERM: 143, signal.SIGKILL: -signal.SIGKILL}
"""What ``acbb`` exits with after each signal (128 + the signal; a SIGKILL is not handled: -9 from Popen)."""
RESULTS = ("model.pt", "metrics.json", "config.yaml", "confusion_matrix.png")
"""A single run's results (``acbb_sim.dataset.checks.RUN_ARTEFACTS``)."""
COMPARED = ("test_accuracy", "test_macro_f1", "confusion_matrix", "test_size_mae_mm", "best_epoch", "temperature")
"""The metrics an interrupted-then-rerun training must reproduce exactly."""


def _generate_cmd(grid: Path, out: Path, n_jobs: int) -> list[str]:
    return [sys.executable, "-m", "acbb_sim.cli", "generate", "--grid", str(grid), "--out", str(out),
            "--n-jobs", str(n_jobs), "--no-progress"]


def snapshot(folder: Path) -> dict[str, bytes]:
    """Every file of a folder, by relative path -> bytes."""
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def _state(folder: Path) -> str:
    try:
        return json.loads((folder / "dataset_info.json").read_text())["state"]
    except (OSError, ValueError, KeyError):
        return "none"


def _shards(folder: Path) -> int:
    return len(list(folder.glob("data/*.parquet")))


def _shard_files(folder: Path) -> set[tuple[str, int]]:
    """The shards on disk as (name, inode): a shard written again is a new one."""
    out = set()
    for p in folder.glob("data/*.parquet"):
        try:
            out.add((p.name, p.stat().st_ino))
        except FileNotFoundError:
            pass
    return out


def _info_identity(folder: Path) -> tuple | None:
    try:
        st = (folder / "dataset_info.json").stat()
    except FileNotFoundError:
        return None
    return st.st_ino, st.st_mtime_ns


def _stderr_path(folder: Path) -> Path:
    return folder.parent / f"{folder.name}.stderr.txt"


def _stderr(folder: Path) -> str:
    """What the last interrupted run into ``folder`` wrote on stderr."""
    p = _stderr_path(folder)
    return p.read_text(errors="replace") if p.is_file() else ""


def interrupted_run(cmd: list[str], sig: signal.Signals, folder: Path, delay_s: float,
                    after_shards: int | None = None) -> tuple[int | None, float | None]:
    """Start ``cmd`` (a run into ``folder``) and send it ``sig`` ``delay_s`` seconds after it starts, or, with
    ``after_shards``, ``delay_s`` seconds after it has rewritten ``dataset_info.json`` (the start-up done: the shards
    on disk checked, the folder described as running) and written that many shards; returns (exit status, seconds
    from the start to the signal; None: the run ended before it)."""
    before, info = _shard_files(folder), _info_identity(folder)
    t0 = time.perf_counter()
    with open(_stderr_path(folder), "w") as err:  # for what ended the run (read by _stderr)
        proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=err, start_new_session=True)
    if after_shards is not None:
        while _info_identity(folder) in (None, info) or len(_shard_files(folder) - before) < after_shards:
            if proc.poll() is not None:
                return proc.returncode, None
            time.sleep(0.002)
    try:
        proc.wait(timeout=delay_s)
        return proc.returncode, None  # it ended before the signal
    except subprocess.TimeoutExpired:
        pass
    at = time.perf_counter() - t0
    if sig == signal.SIGKILL:
        os.killpg(proc.pid, signal.SIGKILL)  # the process group: worker processes too, as a kill -9 of a job would
    else:
        proc.send_signal(sig)
    try:
        proc.wait(timeout=120)
    except subprocess.TimeoutExpired:  # never expected: SIGTERM takes Ctrl-C's clean-up path
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    return proc.returncode, at


def soak(runs: int, seed: int, folder: Path, samples_per_condition: int = 2, n_jobs: int = 2,
         train_runs: int = 6, sim2real_runs: int = 4) -> bool:
    """The soak test in ``folder``; returns whether it passed (and prints as it goes)."""
    rng = random.Random(seed)
    grid = folder / "grid.yaml"
    grid.write_text(GRID.format(spc=samples_per_condition))
    reference, part = folder / "reference", folder / "interrupted"
    t0 = time.perf_counter()
    proc = subprocess.Popen(_generate_cmd(grid, reference, n_jobs), cwd=ROOT, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True)
    first_s = None
    while proc.poll() is None:  # when the first shard appears: the start-up ends
        if first_s is None and _shards(reference):
            first_s = time.perf_counter() - t0
        time.sleep(0.005)
    ref_s = time.perf_counter() - t0
    if proc.returncode != 0:
        print(f"soak: FAILED: the reference run exited {proc.returncode}:\n{proc.stderr.read()}", flush=True)
        return False
    first_s = ref_s if first_s is None else first_s
    total = _shards(reference)
    print(f"soak: reference: {total} shards in {ref_s:.2f} s (the first after {first_s:.2f} s); {runs} interrupted "
          f"runs, seed {seed}", flush=True)
    counts = {s.name: 0 for s in SIGNALS}
    per_shard_s = (ref_s - first_s) / max(total, 1)
    for i in range(1, runs + 1):
        sig = rng.choice(SIGNALS)
        if _state(part) == "complete":  # checked now and removed: the next runs have shards to write again
            if snapshot(part) != snapshot(reference):
                print(f"soak: FAILED: the dataset completed by run {i - 1} differs from the uninterrupted one",
                      flush=True)
                return False
            print(f"           complete and byte-identical to the uninterrupted run; removed, run {i} starts afresh",
                  flush=True)
            shutil.rmtree(part)
        left = total - _shards(part)
        if rng.random() < 0.25:
            when, delay, after = "in the start-up", rng.uniform(0.0, first_s), None
        else:
            after = rng.randrange(min(left, 3))
            delay = rng.uniform(0.0, per_shard_s)
            when = f"{after} shard(s) into the run"
        rc, at = interrupted_run(_generate_cmd(grid, part, n_jobs), sig, part, delay, after)
        on_disk = f"{_shards(part)}/{total} shards on disk, state {_state(part)}"
        if at is not None:
            counts[sig.name] += 1
            print(f"run {i:3d}/{runs}: {sig.name} after {at:5.2f} s ({when}) -> exit {rc} ({on_disk})", flush=True)
        else:
            print(f"run {i:3d}/{runs}: ended before the {sig.name} ({when}), exit {rc} ({on_disk})", flush=True)
        if at is None and rc != 0:
            print(f"soak: FAILED: run {i} exited {rc} without a signal", flush=True)
            return False
    done = subprocess.run(_generate_cmd(grid, part, n_jobs), cwd=ROOT, capture_output=True, text=True)
    if done.returncode != 0:
        print(f"soak: FAILED: the last (resuming) run exited {done.returncode}:\n{done.stderr}", flush=True)
        return False
    want, got = snapshot(reference), snapshot(part)
    if want != got:
        differ = sorted(k for k in want.keys() | got.keys() if want.get(k) != got.get(k))
        print(f"soak: FAILED: the resumed dataset differs from the uninterrupted one in {len(differ)} file(s): "
              f"{', '.join(differ[:8])}{', ...' if len(differ) > 8 else ''}", flush=True)
        return False
    t_train = time.perf_counter()
    done = subprocess.run(_train_cmd(part, folder / "run"), cwd=ROOT, capture_output=True, text=True)
    train_s = time.perf_counter() - t_train
    if done.returncode != 0 or not (folder / "run" / "model.pt").is_file():
        print(f"soak: FAILED: acbb train on the resumed dataset exited {done.returncode}:\n{done.stderr[-2000:]}",
              flush=True)
        return False
    first = runs - sum(counts.values())
    print(f"soak: identical: after {runs} runs ({counts['SIGKILL']} killed by SIGKILL, {counts['SIGTERM']} by "
          f"SIGTERM, {counts['SIGINT']} by SIGINT{f', {first} ended first' if first else ''}) the resumed dataset "
          f"equals the uninterrupted one byte for byte ({len(got)} files); acbb train ran on it ({train_s:.1f} s)",
          flush=True)
    if not soak_train(train_runs, rng, part, folder / "run", folder / "run-interrupted", train_s):
        return False
    return soak_sim2real(sim2real_runs, rng, grid, folder, n_jobs)


def _train_cmd(data: Path, out: Path, overwrite: bool = False) -> list[str]:
    return [sys.executable, "-m", "acbb_sim.cli", "train", "--data", str(data), "--out", str(out),
            *[f"--set={k}={v}" for k, v in TRAIN_SETS.items()], *(["--overwrite"] if overwrite else [])]


def _metrics(run: Path) -> dict:
    """The compared metrics of a run, and the SHA-256 of its weights as its checkpoint records them."""
    import torch

    m = json.loads((run / "metrics.json").read_text())
    ckpt = torch.load(run / "model.pt", map_location="cpu", weights_only=True)
    return {k: m.get(k) for k in COMPARED} | {"weights_sha256": ckpt["weights_sha256"]}


def soak_train(runs: int, rng: random.Random, data: Path, reference: Path, folder: Path, train_s: float) -> bool:
    """``runs`` interrupted ``acbb train`` runs into ``folder`` on the complete dataset ``data``, then the rerun;
    its metrics must equal those of the uninterrupted run ``reference`` (``train_s`` seconds). Prints as it goes."""
    want = _metrics(reference)
    counts = {s.name: 0 for s in TRAIN_SIGNALS} | {"start-up": 0, "lost": 0}
    for i in range(1, runs + 1):
        sig = rng.choice(TRAIN_SIGNALS)
        delay = rng.uniform(0.0, train_s)
        leftover = [n for n in RESULTS if (folder / n).exists()]
        existed = folder.exists()
        before = set(os.listdir(folder)) if existed else set()
        t0 = time.perf_counter()
        rc, at = interrupted_run(_train_cmd(data, folder, overwrite=bool(leftover)), sig, folder, delay)
        files = sorted(p.name for p in folder.iterdir()) if folder.is_dir() else []
        if at is None:  # it finished first: a complete run, which the next runs replace
            train_s = min(train_s, time.perf_counter() - t0)  # later moments fall inside a run as long as this one
            print(f"train {i:3d}/{runs}: ended before the {sig.name}, exit {rc} ({len(files)} files)", flush=True)
            if rc != 0 or _metrics(folder) != want:
                print(f"soak: FAILED: train run {i} exited {rc} or its metrics differ from the reference's",
                      flush=True)
                return False
            continue
        counts[sig.name] += 1
        print(f"train {i:3d}/{runs}: {sig.name} after {at:5.2f} s -> exit {rc} (left: {', '.join(files) or 'nothing'})",
              flush=True)
        if rc == -sig and sig != signal.SIGKILL and "metrics.json" in files and _metrics(folder) == want:
            # Ctrl-C or SIGTERM after the command's work was done (at the interpreter's exit, once acbb's handlers
            # are gone): the default exit by the signal, the results complete
            print(f"           the {sig.name} came after the run had written its results (exit by the signal); "
                  f"they are complete and the reference's", flush=True)
            continue
        if rc == 0 and sig == signal.SIGINT and "metrics.json" in files and _metrics(folder) == want:
            # A lost Ctrl-C. The ways known are closed: inside an import (acbb_sim.cli.acbb._Deferred), inside a
            # finaliser (acbb_sim.cli.acbb._swallowed), a soak started with Ctrl-C ignored (main()). Should one be
            # lost still, nothing is lost or wrong (the results are the reference's, the rerun below checks the
            # weights too), but the Ctrl-C was ignored: said and counted
            counts["SIGINT"] -= 1
            counts["lost"] += 1
            print("           LOST: the SIGINT never reached acbb; the run completed, its results complete and the "
                  "reference's", flush=True)
            continue
        if rc in (1, -signal.SIGINT) and sig == signal.SIGINT and not (set(files) - before) \
                and "KeyboardInterrupt" in _stderr(folder):
            # before acbb's entry point ran (the interpreter's start-up, importing the command line itself): Python's
            # own KeyboardInterrupt, before anything was written
            counts["SIGINT"] -= 1
            counts["start-up"] += 1
            print("           the SIGINT came in the interpreter's start-up, before acbb ran: Python's own exit, "
                  "nothing written", flush=True)
            continue
        if rc != EXIT_STATUS[sig]:
            print(f"soak: FAILED: after {sig.name} acbb train exited {rc}, not {EXIT_STATUS[sig]}", flush=True)
            return False
        if sig != signal.SIGKILL and (folder.exists() if not existed else set(files) - before):
            print(f"soak: FAILED: after {sig.name} the run left {', '.join(files) or folder}; a run that fails "
                  f"removes what it wrote (and the folder, if it created it)", flush=True)
            return False
        if sig == signal.SIGKILL and (folder / "model.pt").exists():
            import torch  # a complete checkpoint or none: it loads

            try:
                torch.load(folder / "model.pt", map_location="cpu", weights_only=True)
            except Exception as exc:  # noqa: BLE001 - any failure to load is the finding
                print(f"soak: FAILED: a SIGKILL left a model.pt that does not load: {exc}", flush=True)
                return False
    leftover = [n for n in RESULTS if (folder / n).exists()]
    done = subprocess.run(_train_cmd(data, folder, overwrite=bool(leftover)), cwd=ROOT, capture_output=True,
                          text=True)
    if done.returncode != 0:
        print(f"soak: FAILED: the rerun of acbb train exited {done.returncode}:\n{done.stderr[-2000:]}", flush=True)
        return False
    got = _metrics(folder)
    if got != want:
        differ = [k for k in want if got.get(k) != want.get(k)]
        print(f"soak: FAILED: the rerun's metrics differ from the uninterrupted run's: {', '.join(differ)}",
              flush=True)
        return False
    print(f"soak: train: after {runs} runs ({_tally(runs, counts, 'SIGINT in the start-up')}) the rerun gives the "
          f"uninterrupted run's metrics ({', '.join(COMPARED)}) and weights (SHA-256)", flush=True)
    return True


def _tally(runs: int, counts: dict, start_up: str) -> str:
    """How the interrupted runs ended, for the verdict line: by signal, ended first, ``start_up``, lost."""
    first = runs - sum(counts.values())
    return (f"{counts['SIGINT']} stopped by SIGINT, {counts['SIGTERM']} by SIGTERM, {counts['SIGKILL']} killed by "
            f"SIGKILL{f', {first} ended first' if first else ''}"
            f"{f', {n} {start_up}' if (n := counts['start-up']) else ''}"
            f"{f', {n} SIGINT lost' if (n := counts['lost']) else ''}")


REPORT_COMPARED = ("accuracy", "balanced_accuracy", "confusion_matrix", "false_alarm_rate", "size_mae_mm",
                   "per_recording")
"""What an interrupted-then-rerun ``acbb sim2real`` must reproduce in its benchmark report's metrics.json."""


def _noise_manifest(folder: Path) -> Path:
    """Four 0.5 s noise recordings at 12 kHz / 1797 rpm, one per class (the "real" set of the sim2real soak)."""
    import numpy as np

    folder.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(0)
    rows = []
    for i, label in enumerate(["healthy", "outer_race", "inner_race", "ball"]):
        np.save(folder / f"r{i}.npy", rng.normal(size=6000))
        rows.append(f"r{i}.npy,{label},12000,1797,skf6205,,{['', 0.178, 0.356, 0.533][i]}")
    (folder / "m.csv").write_text("path,label,fs_hz,speed_rpm,bearing,signal_key,defect_size_mm\n"
                                  + "\n".join(rows) + "\n")
    return folder / "m.csv"


def _sim2real_cmd(grid: Path, manifest: Path, out: Path, n_jobs: int) -> list[str]:
    return [sys.executable, "-m", "acbb_sim.cli", "sim2real", "--grid", str(grid), "--real", f"manifest:{manifest}",
            "--out", str(out), "--n-jobs", str(n_jobs), *[f"--set={k}={v}" for k, v in TRAIN_SETS.items()]]


def _sim2real_results(out: Path) -> dict:
    """What must not depend on interruptions: the dataset's files, the run's metrics and weights, the report's."""
    reports = sorted(p for p in out.glob("report-*") if p.is_dir())
    got = {"dataset": snapshot(out / "dataset") if (out / "dataset").is_dir() else None,
           "run": _metrics(out / "run") if (out / "run" / "metrics.json").is_file() else None}
    for r in reports:
        m = json.loads((r / "metrics.json").read_text()) if (r / "metrics.json").is_file() else {}
        got[r.name] = {k: m.get(k) for k in REPORT_COMPARED}
    return got


def soak_sim2real(runs: int, rng: random.Random, grid: Path, folder: Path, n_jobs: int) -> bool:
    """``runs`` interrupted ``acbb sim2real`` runs (generate, train and benchmark the tiny grid on a noise manifest)
    into one folder, at random moments of an uninterrupted run's time with SIGINT, SIGTERM or SIGKILL, then the
    plain rerun: its dataset, run and report must equal the uninterrupted run's (bytes, metrics, weights)."""
    if runs == 0:
        return True
    manifest = _noise_manifest(folder / "real")
    reference, part = folder / "sim2real", folder / "sim2real-interrupted"
    t0 = time.perf_counter()
    done = subprocess.run(_sim2real_cmd(grid, manifest, reference, n_jobs), cwd=ROOT, capture_output=True, text=True)
    ref_s = time.perf_counter() - t0
    if done.returncode != 0:
        print(f"soak: FAILED: the reference acbb sim2real exited {done.returncode}:\n{done.stderr[-2000:]}",
              flush=True)
        return False
    want = _sim2real_results(reference)
    counts = {s.name: 0 for s in TRAIN_SIGNALS} | {"start-up": 0, "lost": 0}
    for i in range(1, runs + 1):
        sig = rng.choice(TRAIN_SIGNALS)
        t0 = time.perf_counter()
        rc, at = interrupted_run(_sim2real_cmd(grid, manifest, part, n_jobs), sig, part, rng.uniform(0.0, ref_s))
        state = ", ".join(sorted(p.name for p in part.iterdir())) if part.is_dir() else "nothing"
        if at is None:
            ref_s = min(ref_s, time.perf_counter() - t0)  # later moments fall inside a run as long as this one
            print(f"sim2real {i:3d}/{runs}: ended before the {sig.name}, exit {rc} (left: {state})", flush=True)
            if rc != 0:
                print(f"soak: FAILED: sim2real run {i} exited {rc} without a signal", flush=True)
                return False
            if _sim2real_results(part) != want:
                print(f"soak: FAILED: sim2real run {i} completed with results that differ from the uninterrupted "
                      f"run's", flush=True)
                return False
            # complete and the reference's: removed, so that the next run has the whole workflow to be stopped in
            # (a complete folder leaves a rerun nothing to do)
            print("           complete and the uninterrupted run's; removed, the next run starts afresh", flush=True)
            shutil.rmtree(part)
            continue
        print(f"sim2real {i:3d}/{runs}: {sig.name} after {at:5.2f} s -> exit {rc} (left: {state})", flush=True)
        if rc == -sig and sig != signal.SIGKILL and _sim2real_results(part) == want:
            # after the workflow had written everything, at the interpreter's exit (acbb's handlers gone): the
            # default exit by the signal, every result complete and the uninterrupted run's (seen 2026-12-24)
            counts["start-up"] += 1
            print(f"           the {sig.name} came after the run had written its results (exit by the signal); "
                  f"complete and the uninterrupted run's", flush=True)
            continue
        if rc in (1, -signal.SIGINT) and sig == signal.SIGINT and "KeyboardInterrupt" in _stderr(part):
            # Python's own KeyboardInterrupt, outside acbb's handler: in the interpreter's start-up, or after the
            # work was done (see soak_train); the rerun below checks that nothing was lost or left wrong
            counts["start-up"] += 1
            continue
        if rc == 0 and sig == signal.SIGINT:  # a lost Ctrl-C (see soak_train): the rerun below checks the results
            counts["lost"] += 1
            print("           LOST: the SIGINT never reached acbb; the run completed", flush=True)
            continue
        if rc != EXIT_STATUS[sig]:
            print(f"soak: FAILED: after {sig.name} acbb sim2real exited {rc}, not {EXIT_STATUS[sig]}", flush=True)
            return False
        counts[sig.name] += 1
    done = subprocess.run(_sim2real_cmd(grid, manifest, part, n_jobs), cwd=ROOT, capture_output=True, text=True)
    if done.returncode != 0:
        print(f"soak: FAILED: the rerun of acbb sim2real exited {done.returncode}:\n{done.stderr[-2000:]}",
              flush=True)
        return False
    got = _sim2real_results(part)
    if got != want:
        differ = [k for k in want.keys() | got.keys() if want.get(k) != got.get(k)]
        print(f"soak: FAILED: the rerun of acbb sim2real differs from the uninterrupted one in: {', '.join(differ)}",
              flush=True)
        return False
    print(f"soak: sim2real: after {runs} runs ({_tally(runs, counts, 'outside acbb (start-up or exit)')}) "
          f"the rerun gives the uninterrupted run's dataset (byte for byte), run (metrics and weights) and report "
          f"({ref_s:.1f} s each)", flush=True)
    return True


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=20, help="interrupted runs [default: 20]")
    ap.add_argument("--train-runs", type=int, default=6,
                    help="interrupted acbb train runs on the finished dataset [default: 6]")
    ap.add_argument("--sim2real-runs", type=int, default=4,
                    help="interrupted acbb sim2real runs of the tiny grid on a noise manifest [default: 4]")
    ap.add_argument("--seed", type=int, default=0, help="seed of the signals and moments [default: 0]")
    ap.add_argument("--samples-per-condition", type=int, default=2,
                    help="samples (and shards) per condition of the tiny grid [default: 2]")
    ap.add_argument("--n-jobs", type=int, default=2, help="generate-dataset --n-jobs [default: 2]")
    ap.add_argument("--out", help="work folder (created; default: a temporary folder)")
    ap.add_argument("--keep", action="store_true", help="keep the work folder")
    args = ap.parse_args(argv)
    if signal.getsignal(signal.SIGINT) == signal.SIG_IGN:
        # started with Ctrl-C ignored (a shell's background job, nohup): the commands would inherit that and, as Python
        # does, keep ignoring it, so every SIGINT of the soak would read as lost; they get Ctrl-C as from a terminal
        signal.signal(signal.SIGINT, signal.default_int_handler)
    if min(args.runs, args.train_runs, args.sim2real_runs) < 0 or args.samples_per_condition < 1 or args.n_jobs < 1:
        ap.error("--runs, --train-runs and --sim2real-runs must be >= 0, --samples-per-condition and --n-jobs >= 1")
    if args.out:
        folder = Path(args.out)
        if folder.exists() and any(folder.iterdir()):
            ap.error(f"--out: {folder} is not empty; give a new or empty folder")
        folder.mkdir(parents=True, exist_ok=True)
    else:
        folder = Path(tempfile.mkdtemp(prefix="acbb-soak-"))
    ok = soak(args.runs, args.seed, folder, args.samples_per_condition, args.n_jobs, args.train_runs,
              args.sim2real_runs)
    if ok and not args.keep:
        shutil.rmtree(folder, ignore_errors=True)
    else:
        print(f"soak: the work folder is {folder}", flush=True)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
