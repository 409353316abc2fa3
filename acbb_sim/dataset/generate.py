"""Dataset generation: grid -> plan of samples -> parallel simulation -> Parquet shards.

One sample is followed from the grid to a row like this (each stage in its module):

1. :func:`~acbb_sim.dataset.plan.make_plan` expands the grid (:class:`acbb_sim.dataset.grid.GridConfig`) into
   conditions — one per point of the cartesian product, healthy not multiplied by the defect lengths — numbered in
   grid order (``condition_id``), assigns every condition group to one split, and numbers the samples
   ``sample_id = condition_id * samples_per_condition + k``. Each split's samples, in id order, are cut into
   shards of balanced size. Nothing here depends on ``n_jobs`` or the backend.
2. :func:`~acbb_sim.dataset.sampling.sample_config` turns one ``sample_id`` into its
   :class:`~acbb_sim.dataset.simulate.SimulationConfig`. The sample's simulator seed is
   ``SeedSequence(seed, spawn_key=(sample_id,)).generate_state(1, uint64)[0] >> 1`` (63 bits, so it fits Parquet
   int64 and ``acbb simulate --seed``); each of its randomised options (speed jitter, defect angle, SNR, floor,
   modulation, tones, slip, transfer path, ...) draws from its own stream
   ``SeedSequence(seed, spawn_key=(sample_id, 0, k))``, ``k`` the option's fixed key in
   :data:`acbb_sim.dataset.options.OPTIONS`, so adding an option never changes another's draws.
3. Workers (joblib: threads or loky processes locally, or a Dask cluster) simulate chunks of a shard, one thread each;
   the parent assembles each shard in sample order and writes it atomically (temporary name, fsync,
   rename; :mod:`acbb_sim.dataset.shards`). A rerun skips the shards already on disk, so an interrupted run resumes to
   the same bytes.
4. ``OUT/dataset_info.json`` (resolved grid, version, schema, counts, completion state, failed samples, shard
   checksums) and ``OUT/README.md`` (a Hugging Face dataset card) describe the folder (:mod:`acbb_sim.dataset.card`; its
   layout and state on disk: :mod:`acbb_sim.dataset.folder`). The resolved grid is a grid file itself
   (``generate-dataset --grid OUT/dataset_info.json`` rebuilds the folder).
5. A row holds every value of its simulation, so :func:`~acbb_sim.dataset.rebuild.rebuild_row`
   (``acbb simulate --from-row``) simulates one stored row again from its columns
   (:func:`~acbb_sim.dataset.rebuild.config_from_row`) and the grid's bearing (and background), bit for bit.

Checksums: ``dataset_info.json`` lists every finished shard under ``shard_checksums`` (file name -> ``{"sha256",
"bytes"}``: the SHA-256 of the file and its size, taken from the temporary file before it is renamed into place; the
shard's bytes are what they were without it). A rerun (resume) checks every shard on disk against it, in one
streaming pass, and writes again a shard that differs (damaged after it was written) as it does one that is truncated
or not a shard of the grid; a shard with no record (a folder written before the checksums, or a run killed between a
shard and the next rewrite of ``dataset_info.json``) is taken as it is and recorded. The trainer
(``training.data.scan_split``) checks the shards against the list before it reads them; a folder with no list is
read as before.

Splits: the conditions are grouped by ``splits.group_by``; groups are stratified by fault class (when the
fault is part of the grouping), shuffled with ``SeedSequence(seed)`` and allotted to splits by largest
remainder, giving every split at least one group of every class where there are enough groups. So no
condition (group) is in two splits.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np

from .card import _write_description
from .checks import check_output_folder, folder_lock, held_lock, sha256_file, warn
from .folder import DATA_DIR, INFO_FILE, SHARD_NAME, TEMPORARY_NAME, DatasetFolderError, _clear, _folder_state
from .grid import GridConfig
from .plan import Plan, Shard, make_plan
from .sampling import sample_config
from .shards import _read_summary, _write_shard
from .simulate import FAULTS, SimulationConfig, simulate_batch

__all__ = [
    "DiskSpaceError",
    "generate",
    "dry_run",
    "estimate",
]

CHUNK_SAMPLES = 8  # samples per worker task: small enough for a smooth progress bar, big enough to be cheap
INFO_EVERY_S = 2.0  # rewrite dataset_info.json at most this often while running
MAX_FAILED_SHARE = 0.1
"""A run in which more than this share of the planned samples failed is marked ``state: failed`` (not
``complete``) and ends in an error (exit status 2): such a dataset is missing whole regions of its grid."""


class GenerationFailedError(ValueError):
    """More than ``MAX_FAILED_SHARE`` of the samples failed; the folder's state is ``failed``."""


def _lay_on_background(row: dict, mix_spec: dict) -> None:
    """Replace the row's channel by the simulated signal laid on its background segment (in place)."""
    from .background import mix, segment

    if row.get("status") != "ok":
        return
    m = mix_spec
    seg = segment(m["recording"], m["draw"], m["n_samples"], m["fs_hz"]) * m["units_scale"]
    x = np.asarray(row[m["channel"]], dtype=np.float64)
    row[m["channel"]] = mix(x, seg, m["draw"].floor_rel, m["reference_rms"], m["add_simulated"]).astype(np.float32)


def _failed_row(cfg: SimulationConfig, status: str) -> dict:
    return {"fault": cfg.fault, "seed": cfg.seed, "status": status[:300]}


def _simulate_chunk(shard_pos: int, chunk_pos: int, configs: list, labels: list) -> tuple[int, int, list[dict]]:
    """Worker task: simulate a chunk in the calling thread (the workers are the parallelism; the compiled
    integration releases the GIL, so thread workers run in parallel too); an exception fails only its own sample."""
    try:
        rows = simulate_batch(configs, parallel=False)
    except Exception:  # find the culprit; the others still count
        rows = []
        for cfg in configs:
            try:
                rows.append(simulate_batch([cfg], parallel=False)[0])
            except Exception as exc:
                rows.append(_failed_row(cfg, f"exception: {type(exc).__name__}: {exc}"))
    for k, (row, lab) in enumerate(zip(rows, labels, strict=True)):
        lab = dict(lab)
        mix_spec = lab.pop("_mix", None)
        if mix_spec is not None:
            try:
                _lay_on_background(row, mix_spec)
            except Exception as exc:  # a failed background fails its own sample only
                rows[k] = row = _failed_row(configs[k], f"exception: background: {type(exc).__name__}: {exc}")
        row.update(lab)
    return shard_pos, chunk_pos, rows


# ----------------------------------------------------------------------------------------------
# Estimates


def estimate(plan: Plan, n_jobs: int) -> dict:
    """Rough CPU and wall time [s] and disk size [bytes] of a plan on ``n_jobs`` workers.

    Time per sample: 5 ms + 2.2 us per recorded step (``k fs_hz duration_s`` of them, defect windows included on
    average) + 0.2 ms per shaft revolution, plus 0.15 s per distinct (speed, loads) for the quasi-static force
    table (per worker process with loky; once with threads); fitted on one core of a quiet 2-core machine at
    1.8-30 krpm (qin2020, skf6205). Disk: 4 bytes per signal value (noisy float32 barely compresses) + 400 bytes of
    labels per row.
    """
    grid = plan.grid
    spc = grid.samples_per_condition
    dur = grid.signal.duration_s
    steps = grid.signal.internal_rate_hz * dur
    cpu = sum(spc * (0.005 + 2.2e-6 * steps + 2e-4 * c.speed_rpm / 60.0 * dur) for c in plan.conditions)
    if grid.variation.speed_jitter_rpm > 0:
        tables = plan.n_samples  # every sample has its own speed
    else:
        per_op = Counter((c.speed_rpm, c.radial_load_n, c.axial_load_n) for c in plan.conditions)
        workers = n_jobs if resolve_backend("auto", n_jobs) == "loky" else 1
        tables = sum(min(workers, max(1, math.ceil(n * spc / CHUNK_SAMPLES))) for n in per_op.values())
    cpu += 0.15 * tables
    nbytes = plan.n_samples * (4 * grid.signal.n_samples * len(grid.signal.channels) + 400)
    return {"cpu_s": cpu, "wall_s": cpu / max(1, n_jobs) + 2.0, "disk_bytes": nbytes}


class DiskSpaceError(ValueError):
    """The dataset would not fit on the disk it is written to."""


def disk_space_error(plan: Plan, out: Path, n_jobs: int, overwrite: bool = False) -> str | None:
    """Why the rest of ``plan`` would not fit in ``out``'s file system (None: it fits): the estimate of ``estimate``
    less the shards already in ``out`` (a resumed run; none with ``overwrite``), against the free space with a 2 %
    margin."""
    import shutil

    from .checks import _existing_ancestor

    total = estimate(plan, n_jobs)["disk_bytes"]
    done = 0
    data = out / DATA_DIR
    if data.is_dir() and not overwrite:
        done = sum(f.stat().st_size for f in data.glob("*.parquet"))
    need = max(0.0, total - done)
    try:
        free = shutil.disk_usage(_existing_ancestor(out)).free
    except OSError:
        return None
    if need > 0.98 * free:
        return (f"--out: the dataset needs about {_fmt_bytes(need)} more, {_fmt_bytes(free)} are free on the disk "
                f"of {out}: free space, or generate fewer or shorter samples")
    return None


def _fmt_bytes(n: float) -> str:
    for unit in ("B", "kB", "MB", "GB", "TB"):
        if n < 1000 or unit == "TB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1000.0
    return f"{n:.1f} TB"


def _fmt_time(s: float) -> str:
    if s < 90:
        return f"{s:.0f} s"
    if s < 5400:
        return f"{s / 60:.1f} min"
    return f"{s / 3600:.1f} h"


def default_n_jobs() -> int:
    """The number of cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def dry_run(grid: GridConfig, out: str | Path, n_jobs: int | None = None, overwrite: bool = False,
            timer=None) -> str:
    """What :func:`generate` would do, as text; reads ``out`` but writes nothing. The same errors and warnings as
    a real run (``check_plan``) come first. ``timer``: a function ``(plan, n_jobs) -> dict`` that estimates the
    time from a few of the plan's own samples simulated here (``acbb_sim.dataset.timing.timed_estimate``, which
    ``generate-dataset --dry-run`` passes: two per class, a few seconds); None: the rough formula of ``estimate``
    alone, nothing simulated."""
    plan = make_plan(grid)
    n_jobs = n_jobs or default_n_jobs()
    check_plan(plan, n_jobs)
    est = estimate(plan, n_jobs)
    out = Path(out)
    lines = [f"dataset {grid.dataset_id}: {len(plan.conditions)} conditions x {grid.samples_per_condition} "
             f"samples = {plan.n_samples} samples, {len(plan.shards)} shards (at most {grid.shard_size} samples)"]
    by_fault = Counter(c.fault for c in plan.conditions)
    lines.append("conditions by class: " + ", ".join(f"{f} {by_fault[f]}" for f in FAULTS if by_fault[f]))
    for name in grid.splits.names:
        conds = [c for c in plan.conditions if c.split == name]
        n_sh = sum(1 for s in plan.shards if s.split == name)
        lines.append(f"  {name}: {len(conds)} conditions, {len(conds) * grid.samples_per_condition} samples, "
                     f"{n_sh} shards")
    lines.extend(f"note: {n}" for n in plan.notes)
    lines.append(f"estimated disk size: {_fmt_bytes(est['disk_bytes'])}")
    disk = disk_space_error(plan, out, n_jobs, overwrite)
    if disk:
        lines.append(f"would refuse: {disk.removeprefix('--out: ')}")
    if timer is not None:
        t = timer(plan, n_jobs)
        each = ", ".join(f"{f} {v:.2g} s" for f, v in t["per_sample_s"].items())
        lines.append(f"estimated time: {_fmt_time(t['wall_s'])} on {n_jobs} worker(s), from {t['probes']} of its "
                     f"samples simulated here ({each} each"
                     + (f"; the integrator's compile {t['compile_s']:.0f} s included" if t["compile_s"] else "")
                     + f"; the rough formula: {_fmt_time(est['wall_s'])})")
    else:
        lines.append(f"estimated time: {_fmt_time(est['wall_s'])} on {n_jobs} worker(s) (rough)")
    state, why = _folder_state(out, grid)
    if state == "new":
        lines.append(f"{out}: new dataset folder")
    elif state == "same" and not overwrite:
        data = out / DATA_DIR
        done = sum(1 for s in plan.shards if _read_summary(data / s.name, grid.fingerprint(), s) is not None)
        lines.append(f"{out}: same grid, {done} of {len(plan.shards)} shards done; a run resumes")
    elif overwrite:
        lines.append(f"{out}: would be replaced (--overwrite)")
    else:
        lines.append(f"{out}: would refuse: {why}; use --overwrite")
    lines.append("dry run: nothing written")
    return "\n".join(lines)


# ----------------------------------------------------------------------------------------------
# Running


BACKENDS = ("auto", "threads", "loky", "dask")
DASK_WORKER_WAIT_S = 5.0  # how long a scheduler without workers is given to get one
AUTO_THREADS_MAX = 4
"""``auto`` uses threads up to this many jobs and loky processes above. Per sample, about 15 % of the work (setup,
sensor path, resampling) holds the GIL; the integration does not. Threads skip the worker start-up (imports, numba
cache, force tables per process), which dominates small grids, but the GIL share caps them at a few cores."""


def resolve_backend(backend: str, n_jobs: int) -> str:
    """The backend ``generate`` runs: ``auto`` becomes ``threads`` or ``loky`` by ``n_jobs``."""
    if backend not in BACKENDS:
        raise ValueError(f"--backend: must be one of {', '.join(BACKENDS)}, got {backend!r}")
    if backend == "auto":
        return "threads" if n_jobs <= AUTO_THREADS_MAX else "loky"
    return backend


@contextlib.contextmanager
def _backend(backend: str, scheduler: str | None):
    """joblib settings for the run; with Dask, connect first so that a bad address writes nothing."""
    if backend in ("threads", "loky"):
        if scheduler is not None:
            raise ValueError("--scheduler: only used with --backend dask")
        yield {"backend": "threading" if backend == "threads" else "loky"}
    elif backend == "dask":
        if not scheduler:
            raise ValueError("--scheduler: required with --backend dask (e.g. tcp://127.0.0.1:8786)")
        import joblib
        from distributed import Client

        try:
            client = Client(scheduler, timeout="10s")
        except (OSError, TimeoutError, ValueError) as exc:
            raise ValueError(f"--scheduler: cannot connect to the Dask scheduler at {scheduler!r}: {exc}") from None
        if not client.scheduler_info().get("workers"):  # else joblib waits 10 s and fails with a raw TimeoutError
            try:
                client.wait_for_workers(1, timeout=DASK_WORKER_WAIT_S)
            except Exception:
                client.close()
                raise ValueError(f"--scheduler: the Dask scheduler at {scheduler!r} has no workers (waited "
                                 f"{DASK_WORKER_WAIT_S:g} s); start some (dask worker {scheduler}) and rerun; nothing "
                                 f"was written") from None
        with client, joblib.parallel_config(backend="dask"):
            yield {}
    else:
        raise ValueError(f"--backend: must be one of {', '.join(BACKENDS)}, got {backend!r}")


def generate(grid: GridConfig, out: str | Path, *, n_jobs: int | None = None, backend: str = "auto",
             scheduler: str | None = None, overwrite: bool = False, progress: bool = True, lock: bool = True) -> dict:
    """Simulate a grid into a dataset folder, resuming whatever is already there.

    Parameters
    ----------
    grid : GridConfig
        The validated grid (apply ``--shard-size`` with ``grid.with_shard_size`` first).
    out : str or Path
        Dataset folder: ``data/{split}-{index:05d}-of-{count:05d}.parquet``, ``dataset_info.json``, ``README.md``.
    n_jobs : int, optional
        Local workers, threads or processes (default: all usable cores). Results do not depend on it.
    backend : {"auto", "threads", "loky", "dask"}
        ``"threads"``: worker threads in this process (the integration runs without the GIL); ``"loky"``: worker
        processes; ``"auto"`` (default): threads up to ``AUTO_THREADS_MAX`` jobs, loky above. ``"dask"`` runs the
        tasks on the cluster at ``scheduler``; the parent process writes the files. Results do not depend on it.
    scheduler : str, optional
        Dask scheduler address (``tcp://host:port``).
    overwrite : bool
        Replace a dataset folder made from another grid (or this one) instead of refusing / resuming.
    progress : bool
        Show a tqdm progress bar (samples, rate, ETA) on stderr.
    lock : bool
        Take the folder's writer lock (``checks.folder_lock``) for the run. False only where the caller holds it
        exclusively already (``acbb sim2real``, which hands it on to its training: ``FolderLock.share``).

    Returns
    -------
    dict
        The final ``dataset_info.json`` content.

    Raises
    ------
    DatasetFolderError
        If ``out`` holds another grid's dataset (without ``overwrite``) or foreign files.
    """
    if n_jobs is not None and (isinstance(n_jobs, bool) or not isinstance(n_jobs, int) or n_jobs < 1):
        raise ValueError(f"--n-jobs: must be an integer >= 1, got {n_jobs!r}")
    out = Path(out)
    plan = make_plan(grid)
    jobs = n_jobs or default_n_jobs()
    backend = resolve_backend(backend, jobs)
    check_plan(plan, jobs if backend != "dask" else None)
    check_output_folder(out, "--out")
    if not lock:
        held = held_lock(out)
        if held is None or held.shared:
            raise ValueError(f"generate(lock=False): the caller must hold folder_lock({str(out)!r}) exclusively")
    with folder_lock(out, "--out") if lock else contextlib.nullcontext(), _backend(backend, scheduler) as parallel_kw:
        msg = disk_space_error(plan, out, jobs, overwrite)  # (one writer per dataset folder: the lock above)
        if msg:
            raise DiskSpaceError(msg)
        summaries = _open_folder(out, plan, overwrite)
        for note in plan.notes:
            print(f"acbb: note: {note}", file=sys.stderr)
        todo = [s for s in plan.shards if s.name not in summaries]
        if todo:
            jobs = jobs if backend != "dask" else -1  # dask: every worker of the cluster
            try:
                _run_shards(out, plan, todo, summaries, joblib_kw={"n_jobs": jobs, **parallel_kw}, progress=progress)
            except BaseException:  # interrupted or failed: record the shards finished so far, checksums included
                with contextlib.suppress(Exception):
                    _write_description(out, plan, summaries, "running")
                raise
        n_failed = sum(len(d["failed_samples"]) for d in summaries.values())
        if n_failed > MAX_FAILED_SHARE * plan.n_samples:
            _write_description(out, plan, summaries, "failed")
            first = min((f for d in summaries.values() for f in d["failed_samples"]), key=lambda f: f["sample_id"])
            raise GenerationFailedError(
                f"{n_failed} of {plan.n_samples} samples failed (more than {MAX_FAILED_SHARE:.0%}); {out} is marked "
                f"'failed' (see failed_samples in {INFO_FILE}; sample {first['sample_id']}: {first['status']})")
        return _write_description(out, plan, summaries, "complete")


def check_plan(plan: Plan, n_jobs: int | None) -> None:
    """Before any simulation: errors for impossible conditions (a defect longer than its part, a speed beyond the
    solver), warnings for doubtful ones (loads beyond the static load rating, fs below ``FS_MARGIN`` x 3 x BPFI),
    and a memory estimate for ``n_jobs`` local workers (None: remote workers, not checked)."""
    from acbb_sim.physics.quasi_static import speed_limit_error

    from .checks import (
        check_memory,
        defect_size_error,
        defect_size_warning,
        load_warning,
        sample_rate_warning,
        simulation_bytes,
        warn,
    )

    grid = plan.grid
    bearing = grid.bearing
    top_speed = max(c.speed_rpm for c in plan.conditions) + grid.variation.speed_jitter_rpm
    msg = speed_limit_error(bearing, top_speed)
    if msg:
        raise ValueError(f"grid.{msg}")
    for fault, length in sorted({(c.fault, c.defect_length_mm) for c in plan.conditions}):
        msg = defect_size_error(bearing, fault, length)
        if msg:
            raise ValueError(f"grid.{msg} ({fault})")

    for length in sorted({c.defect_length_mm for c in plan.conditions if c.fault != "healthy"}):
        msg = defect_size_warning("a fault", length)  # once per length, for every fault class alike
        if msg:
            warn(f"grid.{msg}")
    for fr, fa in sorted({(c.radial_load_n, c.axial_load_n) for c in plan.conditions}):
        msg = load_warning(bearing, fr, fa)
        if msg:
            warn(msg)
    msg = sample_rate_warning(bearing, top_speed, grid.signal.fs_hz)
    if msg:
        warn(f"signal.{msg}")
    if grid.noise.floor_rel is not None or (grid.background is not None):  # the per-condition reference fault
        slowest = min(c.speed_rpm for c in plan.conditions)
        ref_s = max(0.05, 8 * 60.0 / slowest)  # reference_level_m_s2: 8 revolutions
        check_memory(simulation_bytes(ref_s, grid.signal.fs_hz), f"the reference-level simulation of the floor "
                     f"({ref_s:.3g} s: 8 revolutions at {slowest:g} rpm, at fs_hz {grid.signal.fs_hz:g})",
                     "raise the lowest speed, or give the floor absolutely (noise.rms_m_s2)")
    if n_jobs is not None:
        check_memory(n_jobs * CHUNK_SAMPLES * simulation_bytes(grid.signal.duration_s, grid.signal.fs_hz),
                     f"{n_jobs} worker(s) x {CHUNK_SAMPLES} samples of signal.duration_s {grid.signal.duration_s:g} "
                     f"at fs_hz {grid.signal.fs_hz:g}", "use fewer --n-jobs or a shorter signal.duration_s")


def _open_folder(out: Path, plan: Plan, overwrite: bool) -> dict[str, dict]:
    """Check, clear or resume the folder; return the summaries of the shards already complete."""
    grid = plan.grid
    state, why = _folder_state(out, grid)
    if state == "different" and not overwrite:
        raise DatasetFolderError(f"--out: {why}; use --overwrite to replace it or choose another folder")
    if overwrite and state != "new":
        _clear(out)
    recorded = _recorded_checksums(out) if state == "same" and not overwrite else {}
    data = out / DATA_DIR
    data.mkdir(parents=True, exist_ok=True)
    for stale in data.iterdir():  # left by an interrupted run
        if TEMPORARY_NAME.match(stale.name) and stale.is_file():
            stale.unlink()
    planned = {shard.name for shard in plan.shards}
    for stray in sorted(data.glob("*.parquet")):
        if stray.name in planned:
            continue
        if SHARD_NAME.match(stray.name):  # a shard of another shard count: a Hugging Face loader would read it
            stray.unlink()
        else:
            warn(f"--out: {stray} is not a shard of this dataset; left in place (a Parquet reader of {data} "
                 f"reads it too)")
    summaries = {}
    for shard in plan.shards:
        path = data / shard.name
        if path.exists():
            summary = _read_summary(path, grid.fingerprint(), shard)
            if summary is not None:
                digest, size = sha256_file(path)
                want = recorded.get(shard.name)
                if isinstance(want, dict) and (want.get("sha256"), want.get("bytes")) != (digest, size):
                    print(f"acbb: note: {path} differs from the checksum recorded when it was written ({size} "
                          f"bytes, SHA-256 {digest[:12]}...; recorded {want.get('bytes')} bytes, "
                          f"{str(want.get('sha256'))[:12]}...): damaged; writing it again", file=sys.stderr)
                    summary = None
                else:
                    summary["checksum"] = {"sha256": digest, "bytes": size}
            if summary is None:
                path.unlink()  # not a complete, intact shard of this grid: redo it
            else:
                summaries[shard.name] = summary
    _write_description(out, plan, summaries, "running")
    return summaries


def _recorded_checksums(out: Path) -> dict:
    """The ``shard_checksums`` of the folder's ``dataset_info.json`` ({} where it records none)."""
    try:
        sums = json.loads((out / INFO_FILE).read_text()).get("shard_checksums")
    except (OSError, ValueError, AttributeError):
        return {}
    return sums if isinstance(sums, dict) else {}


def _integrator_cached() -> bool:
    """Whether the compiled integrator is loaded in this process or in numba's on-disk cache (else the first
    simulation compiles it: about half a minute on two quiet cores)."""
    from acbb_sim.physics.dynamics import _integrate_serial

    if _integrate_serial.signatures:
        return True
    try:  # numba's cache index of the function; a private attribute, so any surprise means "not known to be cached"
        return Path(_integrate_serial._cache._cache_file._index_path).is_file()
    except AttributeError:
        return False


def _warm_up(plan: Plan, sample_id: int) -> None:
    """Compile the integrator (or load it from numba's cache) in this process before the progress bar's clock
    starts: one short simulation of a sample of the plan, thrown away. Says so on stderr when it compiles."""
    import dataclasses

    cold = not _integrator_cached()
    if cold:
        print("acbb: compiling the integrator (first run only, about half a minute on two cores)...", file=sys.stderr,
              flush=True)
    t0 = time.monotonic()
    cfg, _ = sample_config(plan.grid, plan.conditions, sample_id)
    try:
        simulate_batch([dataclasses.replace(cfg, duration_s=min(cfg.duration_s, 0.01))], parallel=False)
    except Exception:  # the run itself records this sample's failure, as for any other
        pass
    if cold:
        print(f"acbb: compiled in {time.monotonic() - t0:.3g} s; later runs load it from the cache",
              file=sys.stderr, flush=True)


def _run_shards(out: Path, plan: Plan, todo: list[Shard], summaries: dict, *, joblib_kw: dict,
                progress: bool) -> None:
    """Simulate the shards in ``todo`` chunk by chunk in parallel; write each shard as soon as it is whole."""
    import joblib
    from tqdm import tqdm

    grid = plan.grid
    chunks = [[shard.sample_ids[i:i + CHUNK_SAMPLES] for i in range(0, len(shard.sample_ids), CHUNK_SAMPLES)]
              for shard in todo]

    def tasks():  # lazily: the parent holds only the configurations being dispatched
        for pos, shard_chunks in enumerate(chunks):
            for ci, ids in enumerate(shard_chunks):
                specs = [sample_config(grid, plan.conditions, i) for i in ids]
                yield joblib.delayed(_simulate_chunk)(pos, ci, [s[0] for s in specs], [s[1] for s in specs])

    parts: dict[int, dict[int, list]] = {}  # shard position -> chunk position -> rows
    last_info = time.monotonic()
    n_done = sum(len(s.sample_ids) for s in plan.shards if s.name in summaries)
    runner = joblib.Parallel(return_as="generator_unordered", batch_size=1, pre_dispatch="2*n_jobs", **joblib_kw)
    if joblib_kw.get("backend") in ("threading", "loky"):  # local workers: compile here, out of the bar's ETA
        _warm_up(plan, todo[0].sample_ids[0])
    with tqdm(total=plan.n_samples, initial=n_done, unit="sample", desc=grid.dataset_id, disable=not progress,
              file=sys.stderr, dynamic_ncols=True, smoothing=0.05) as bar:
        for pos, ci, rows in runner(tasks()):
            bar.update(len(rows))
            got = parts.setdefault(pos, {})
            got[ci] = rows
            if len(got) < len(chunks[pos]):
                continue
            shard = todo[pos]
            done = parts.pop(pos)
            shard_rows = [r for c in range(len(chunks[pos])) for r in done[c]]
            summaries[shard.name] = _write_shard(out / DATA_DIR / shard.name, plan, shard, shard_rows)
            if time.monotonic() - last_info > INFO_EVERY_S:
                _write_description(out, plan, summaries, "running")
                last_info = time.monotonic()
