"""Checks before the work starts: output paths, memory, physical plausibility.

Every command that writes checks its outputs first (``check_output_file``, ``check_output_folder``), so that a bad
path fails in a second with one clear line instead of after the simulation or the training. A run folder
(``acbb train``, ``evaluate``, ``benchmark``) that already holds results is only replaced with ``--overwrite``
(``open_run_folder``), like a dataset folder. A simulation that cannot fit in memory is refused before it starts
(``check_memory``). Impossible input is an error (``defect_size_error``); legal but doubtful input is a warning
on stderr, ``acbb: warning: ...`` (``load_warning``, ``sample_rate_warning``).

Runs that overlap, stop or meet damaged files: one writer per folder and no writer under a reader (``folder_lock``,
whose handle can hand a writer's lock on to the reading stages that follow, ``share``); a failed or interrupted run
removes what it wrote and nothing else (``remove_new_folder``: its results by name, its temporary files, and the
folder only where it made it and nothing else is left in it); files are checked against a SHA-256 read in one
streaming pass (``sha256_file``); and an error of a library (pyarrow, torch) about a file it read or wrote becomes
one line naming the file (``reading`` at the places that read, ``library_error`` for the command line's last resort).
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import os
import re
import shutil
import sys
import time
from pathlib import Path

__all__ = ["OutputPathError", "FolderBusyError", "FolderLock", "folder_lock", "held_lock", "RUN_ARTEFACTS",
           "FS_MARGIN", "check_output_file", "check_output_folder", "open_run_folder", "remove_new_folder",
           "remove_run_files", "sha256_file", "FileReadError", "reading", "library_error", "warn", "os_error_message",
           "available_memory_bytes", "simulation_bytes", "check_memory", "static_load_rating_n",
           "equivalent_static_load_n", "load_warning", "sample_rate_warning", "defect_size_error",
           "defect_size_warning", "MIN_DEFECT_MM"]

RUN_ARTEFACTS = ("model.pt", "metrics.json", "config.yaml", "confusion_matrix.png", "summary.md", "ensemble.json",
                 "windows.csv", "evaluate", "reliability.png", "diagnosis.json")
"""What a run, report or diagnosis folder holds (plus ``seed-*/`` members, ``envelope_*.png`` and
``diagnosis_*.png``); ``--overwrite`` removes these and nothing else, and so does the clean-up of a failed run
(``remove_new_folder``)."""

_TEMPORARY = re.compile(r"^\..+\.tmp(-\d+)?$")
"""The temporary names the writers use beside their file (``.NAME.tmp-PID``, ``.model.pt.tmp``)."""


class OutputPathError(ValueError):
    """An output path that cannot be written, or that holds work that would be replaced."""


def warn(message: str) -> None:
    """One line ``acbb: warning: ...`` on stderr: legal but doubtful input."""
    print(f"acbb: warning: {message}", file=sys.stderr, flush=True)


def _existing_ancestor(path: Path) -> Path:
    p = path
    while not p.exists() and p != p.parent:
        p = p.parent
    return p


def _check_parent(path: Path, flag: str) -> None:
    anc = _existing_ancestor(path.parent if path.parent != Path("") else Path("."))
    if not anc.is_dir():
        raise OutputPathError(f"{flag}: {anc} is a file, so {path} cannot be created under it; choose another path")
    if not os.access(anc, os.W_OK | os.X_OK):
        raise OutputPathError(f"{flag}: cannot write in {anc} (permission denied); choose a writable folder")


def check_output_file(path, flag: str) -> Path:
    """Fail early unless ``path`` can be created or replaced as a file: not a folder, not under a file, writable."""
    path = Path(path)
    if path.is_dir():
        raise OutputPathError(f"{flag}: {path} is a folder; give a file name")
    _check_parent(path, flag)
    if path.exists() and not os.access(path, os.W_OK):
        raise OutputPathError(f"{flag}: {path} is read-only; choose another file")
    return path


def check_output_folder(path, flag: str) -> Path:
    """Fail early unless ``path`` is a writable folder or can be created as one."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise OutputPathError(f"{flag}: {path} exists and is not a folder; choose a folder")
    if path.is_dir():
        if not os.access(path, os.W_OK | os.X_OK):
            raise OutputPathError(f"{flag}: cannot write in {path} (permission denied); choose a writable folder")
    else:
        _check_parent(path, flag)
    return path


def _artefacts(folder: Path) -> list[Path]:
    found = [folder / name for name in RUN_ARTEFACTS if (folder / name).exists()]
    found += sorted(p for p in folder.glob("seed-*") if p.is_dir())
    found += sorted(folder.glob("envelope_*.png")) + sorted(folder.glob("diagnosis_*.png"))
    return found


def open_run_folder(path, flag: str = "--out", overwrite: bool = False, check_only: bool = False,
                    inputs=()) -> bool:
    """Check (and, unless ``check_only``, create) a run or report folder; return whether it was absent.

    A folder that already holds results (``RUN_ARTEFACTS``) is refused unless ``overwrite``; with it those results
    are removed (other files are left alone) so that nothing of the old run stays beside the new one. A folder that
    holds one of ``inputs`` (the checkpoint being evaluated) is always refused.
    """
    path = check_output_folder(path, flag)
    for p in inputs:
        if Path(p).resolve().is_relative_to(path.resolve()):
            raise OutputPathError(f"{flag}: {path} holds the input {p}; write the results to another folder")
    existed = path.exists()
    old = _artefacts(path) if existed else []
    if old and not overwrite:
        names = ", ".join(p.name for p in old[:4]) + (", ..." if len(old) > 4 else "")
        raise OutputPathError(f"{flag}: {path} already holds results ({names}); use --overwrite to replace them "
                              f"or choose another folder")
    if check_only:
        return not existed
    for p in old:
        if p.is_dir():
            shutil.rmtree(p)
        else:
            p.unlink()
    path.mkdir(parents=True, exist_ok=True)
    return not existed


class FolderBusyError(ValueError):
    """Another process is writing the folder (or reading the dataset this one would replace)."""


LOCK_SUFFIX = ".acbb-lock"


def _lock_path(folder: Path) -> Path:
    return folder.parent / f".{folder.name}{LOCK_SUFFIX}"


def _holder(lock: Path) -> str:
    with contextlib.suppress(OSError):
        text = lock.read_text().strip()
        if text:
            return f" (pid {text})"
    return ""


class FolderLock:
    """The handle ``folder_lock`` yields: ``share`` hands a writer's lock on to the readers of what it wrote; ``memo``
    is a dict for what the holders in this process want to keep while the lock is held (the trainer: the identity
    of the dataset it read first, ``training.data.scan_split``)."""

    def __init__(self, folder: Path, fd: int | None, shared: bool):
        self.folder, self._fd, self.shared = folder, fd, shared
        self.memo: dict = {}

    def share(self) -> None:
        """Turn an exclusive lock into a shared one: readers (the training of the dataset just written) may join, a
        writer still may not. ``flock(2)`` converts the lock held; other acbb processes only try a lock, never wait
        for one, so none slips in between."""
        if self._fd is not None and not self.shared:
            import fcntl

            fcntl.flock(self._fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
        self.shared = True


_HELD: dict[str, list[FolderLock]] = {}  # resolved folder -> the locks this process holds on it, outermost first


def _key(folder) -> str:
    return str(Path(folder).resolve())


def held_lock(folder) -> FolderLock | None:
    """The outermost lock this process holds on ``folder`` (``folder_lock``), or None."""
    held = _HELD.get(_key(folder))
    return held[0] if held else None


@contextlib.contextmanager
def _holding(handle: FolderLock):
    key = _key(handle.folder)
    _HELD.setdefault(key, []).append(handle)
    try:
        yield handle
    finally:
        _HELD[key].remove(handle)
        if not _HELD[key]:
            del _HELD[key]


@contextlib.contextmanager
def folder_lock(folder, flag: str = "--out", shared: bool = False):
    """Hold an advisory lock on ``folder`` for the body: one writer at a time, and no writer while readers read.

    A writer (``shared`` False) takes the lock exclusively, a reader (training, of its dataset) shared; a second
    writer, or a writer while a reader reads, gets :class:`FolderBusyError` at once, naming the holder, instead of
    both going on and one silently replacing the other's files. The lock is ``flock(2)`` on a hidden file beside the
    folder (``.NAME.acbb-lock``), so it goes with its process, also when that is killed; the last holder removes the
    file. Where the file system has no locks (some network mounts) the body runs unlocked, with a warning. The body
    gets a :class:`FolderLock` (``share``: from writing to reading without letting a writer in between). The folders
    it makes for the lock file (the parents of a new ``--out``) are removed again on the way out where nothing is left
    in them, so a run that fails, and removes its own folder, leaves no empty folders behind.
    """
    folder = Path(folder)
    lock = _lock_path(folder)
    made = _missing_parents(lock.parent)
    with contextlib.suppress(FileExistsError):
        lock.parent.mkdir(parents=True, exist_ok=True)
    try:
        with _locked(folder, lock, flag, shared) as handle:
            yield handle
    finally:  # the folders made for the lock, where the run left nothing in them (a failed run removed its own)
        for d in made:
            with contextlib.suppress(OSError):
                d.rmdir()


def _missing_parents(path: Path) -> list[Path]:
    """``path`` and its ancestors that do not exist, deepest first."""
    out = []
    while not path.exists() and path.parent != path:
        out.append(path)
        path = path.parent
    return out


@contextlib.contextmanager
def _locked(folder: Path, lock: Path, flag: str, shared: bool):
    """``folder_lock``'s body once the lock file's folder exists."""
    import fcntl

    mode = fcntl.LOCK_SH if shared else fcntl.LOCK_EX
    while True:
        try:
            fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            warn(f"{flag}: cannot lock {folder} ({os_error_message(exc)}); going on without a lock")
            with _holding(FolderLock(folder, None, shared)) as handle:
                yield handle
            return
        try:
            fcntl.flock(fd, mode | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            doing = "written" if shared else "used"
            raise FolderBusyError(f"{flag}: {folder} is being {doing} by another acbb process{_holder(lock)}; wait "
                                  f"for it to finish, or choose another folder") from None
        except OSError as exc:  # ENOLCK: no locks on this file system
            os.close(fd)
            warn(f"{flag}: cannot lock {folder} ({os_error_message(exc)}); going on without a lock")
            with _holding(FolderLock(folder, None, shared)) as handle:
                yield handle
            return
        try:  # the file may have been removed by its last holder between our open and our lock: take the new one
            same = os.stat(lock).st_ino == os.fstat(fd).st_ino
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(fd)
    if not shared:
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}, {' '.join(sys.argv[:3])}".encode())
    try:
        with _holding(FolderLock(folder, fd, shared)) as handle:
            yield handle
    finally:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)  # the last holder: nobody else shares it
            with contextlib.suppress(OSError):
                if os.stat(lock).st_ino == os.fstat(fd).st_ino:
                    lock.unlink()
        except OSError:
            pass
        os.close(fd)


def remove_run_files(path) -> None:
    """Remove the results a run wrote in the run folder ``path`` (``RUN_ARTEFACTS``, ``envelope_*.png``, the members'
    ``seed-*/`` and ``evaluate/`` folders in the same way, and the writers' hidden temporary files); anything else
    (a file or folder a user put there) stays, and so does a member folder that still holds some."""
    path = Path(path)
    if not path.is_dir():
        return
    for p in _artefacts(path) + [p for p in path.iterdir() if _TEMPORARY.match(p.name)]:
        with contextlib.suppress(OSError):
            if p.is_dir() and not p.is_symlink():
                remove_run_files(p)
                p.rmdir()  # only when nothing else is left in it
            else:
                p.unlink()


def remove_new_folder(path, created: bool) -> None:
    """After a failure: remove what this run wrote in its run folder ``path``, and the folder itself where this run
    created it (``created``) and nothing else is left in it.

    ``open_run_folder`` let the run start only in a folder without results (or removed them, ``--overwrite``), so the
    results found now are this run's (``remove_run_files``); a file someone else put in the folder, before or while
    the run ran, stays, and with it the folder. A folder this run did not create is never removed.
    """
    remove_run_files(path)
    if created:
        with contextlib.suppress(OSError):
            Path(path).rmdir()  # fails, and keeps it, where anything else is left in it


def finite_json(obj):
    """``obj`` with every non-finite float (NaN, +-inf) as None, recursively through dicts, lists and tuples: JSON
    has no NaN (RFC 8259, Sec. 6), and a reader that is not Python's fails on the ``NaN`` token Python writes."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: finite_json(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [finite_json(v) for v in obj]
    if hasattr(obj, "item") and not isinstance(obj, str | bytes):  # numpy / torch scalars
        return finite_json(obj.item())
    return obj


def json_text(obj, **kwargs) -> str:
    """``json.dumps`` of ``finite_json(obj)`` that refuses what JSON cannot hold (``allow_nan=False``)."""
    return json.dumps(finite_json(obj), allow_nan=False, **kwargs)


def write_json(path, obj, **kwargs) -> None:
    """Write ``json_text(obj)`` atomically: a temporary name beside ``path``, then a rename, so a reader (or a run
    stopped mid-write) never sees half a file; the temporary file is removed on failure."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        tmp.write_text(json_text(obj, **kwargs) + "\n")
        tmp.replace(path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def os_error_message(exc: OSError) -> str:
    """One line for an ``OSError``: the path, what went wrong, what to do."""
    import errno

    name = exc.filename if exc.filename is not None else None
    if name is None:
        return str(exc)
    what = exc.strerror or str(exc)
    hint = {
        errno.EACCES: "choose a writable location", errno.EPERM: "choose a writable location",
        errno.EROFS: "the file system is read-only; choose another location",
        errno.EISDIR: "it is a folder; give a file name", errno.ENOTDIR: "a part of the path is a file, not a folder",
        errno.EEXIST: "it exists and is in the way; choose another path", errno.ENOSPC: "free some disk space",
        errno.ENOENT: "check the path",
    }.get(exc.errno, "check the path")
    return f"{name}: {what}; {hint}"


# ----------------------------------------------------------------------------------------------
# Checksums and the errors of libraries about files

SETTLED_S = 2.0
"""A file's checksum is kept for the process (``sha256_file``) once the file had not changed for this long when it
was read: a file written within the file system's timestamp resolution can change again without its times
changing."""
_DIGESTS: dict[tuple, str] = {}


def sha256_file(path) -> tuple[str, int]:
    """SHA-256 (hex) and size [bytes] of a file, read in one streaming pass.

    Kept per process while the file's identity (device, inode, size, modification and change times) stays the same
    (see ``SETTLED_S``), so that the stages of one process (generate, then train, then the members of an ensemble)
    read each file once."""
    with open(path, "rb") as f:
        st = os.fstat(f.fileno())
        key = (st.st_dev, st.st_ino, st.st_size, st.st_mtime_ns, st.st_ctime_ns)
        if key in _DIGESTS:
            return _DIGESTS[key], st.st_size
        digest = hashlib.file_digest(f, "sha256").hexdigest()
        size = f.tell()
    if size == st.st_size and time.time_ns() - max(st.st_mtime_ns, st.st_ctime_ns) > SETTLED_S * 1e9:
        _DIGESTS[key] = digest
    return digest, size


class FileReadError(ValueError):
    """A library (pyarrow, torch) could not read or write a file: damaged, truncated, or not of its kind."""


LIBRARIES = ("pyarrow", "torch", "pickle", "_pickle", "zipfile")
"""Top-level modules whose errors about a file are reported as one line naming the file (``library_error``)."""
_PATH_ARGUMENTS = ("f", "source", "where", "path", "file", "filename", "name_or_buffer")


def _library_frames(exc: BaseException) -> list:
    """The frames of the library call ``exc`` came out of (outermost first), or [] if it was raised elsewhere."""
    frames, tb = [], exc.__traceback__
    while tb is not None:
        frames.append(tb.tb_frame)
        tb = tb.tb_next

    def in_library(frame) -> bool:
        return str(frame.f_globals.get("__name__", "")).partition(".")[0] in LIBRARIES

    if not frames or not (in_library(frames[-1]) or type(exc).__module__.partition(".")[0] in LIBRARIES):
        return []
    k = len(frames)
    while k > 0 and in_library(frames[k - 1]):
        k -= 1
    return frames[k:]


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip()
    return text.splitlines()[0][:300] if text else type(exc).__name__


@contextlib.contextmanager
def reading(path, hint: str = ""):
    """Turn a library's error raised in the body (pyarrow's ``ArrowInvalid`` on a damaged Parquet file, torch's
    ``RuntimeError`` on a truncated checkpoint, ...) into one :class:`FileReadError` ``PATH: what; hint``. The body's
    other errors pass unchanged."""
    try:
        yield
    except Exception as exc:
        if isinstance(exc, FileReadError) or not _library_frames(exc):
            raise
        raise FileReadError(f"{path}: {_first_line(exc)}" + (f"; {hint}" if hint else "")) from exc


def library_error(exc: BaseException) -> str | None:
    """``FILE: what`` for an error a library raised about a file it was reading or writing (the path the library
    call was given, or the error's own ``filename``), else None: the command line's last resort for the library
    errors no ``reading`` named."""
    frames = _library_frames(exc)
    if not frames:
        return None
    path = getattr(exc, "filename", None) if isinstance(exc, OSError) else None
    for frame in frames:
        if path is not None:
            break
        for name in _PATH_ARGUMENTS:
            value = frame.f_locals.get(name)
            if isinstance(value, str | os.PathLike) and str(value):
                path = os.fspath(value)
                break
    if path is None:
        return None
    return f"{path}: {_first_line(exc)}"


# ----------------------------------------------------------------------------------------------
# Memory

BYTES_PER_INTERNAL_SAMPLE = 200
"""Peak memory of one simulation per sample at the simulator's internal rate ``k fs_hz`` [bytes]: 130 measured
(1 s at 51.2 kHz, qin2020, outer-race fault: the step grid, the recorded ring states, their derivative, the
sensor path and the resampling), with margin for the defect windows' fine steps."""


def available_memory_bytes() -> int | None:
    """Memory available to a new allocation [bytes] (psutil's ``available``, else ``os.sysconf``), or None."""
    try:
        import psutil

        return int(psutil.virtual_memory().available)
    except ImportError:
        pass
    try:
        return int(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):
        return None


def simulation_bytes(duration_s: float, fs_hz: float) -> float:
    """Estimated peak memory of one simulation of ``duration_s`` [s] at ``fs_hz`` [Hz] [bytes]."""
    from .simulate import oversample_factor

    return BYTES_PER_INTERNAL_SAMPLE * duration_s * fs_hz * oversample_factor(fs_hz)


def check_memory(nbytes: float, what: str, fix: str) -> None:
    """Refuse, before it starts, work that needs more memory than is available; warn above half of it."""
    avail = available_memory_bytes()
    if avail is None:
        return
    if nbytes > avail:
        raise MemoryError(f"{what} needs about {nbytes / 1e9:.3g} GB of memory, {avail / 1e9:.3g} GB are "
                          f"available; {fix}")
    if nbytes > 0.5 * avail:
        warn(f"{what} needs about {nbytes / 1e9:.3g} GB of memory, more than half of the {avail / 1e9:.3g} GB "
             f"available")


# ----------------------------------------------------------------------------------------------
# Physical plausibility

CONTACT_STRESS_C0_PA = 4.2e9
"""ISO 76:2006 Sec. 6.1: the static load rating of a ball bearing is the load that gives a calculated contact
stress of 4200 MPa at the centre of the most heavily loaded ball-raceway contact."""

FS_MARGIN = 2.5
"""fs must be at least this many times the highest fault line of interest, 3 x BPFI (the envelope spectrum's third
harmonic of the fastest line): below it the fault's harmonics fold back or vanish (Nyquist 2x plus a margin for
the anti-alias filter's transition band)."""

N_HARMONICS_OF_INTEREST = 3


def static_load_rating_n(bearing) -> tuple[float, float]:
    """Static radial and axial load ratings C0r, C0a [N] estimated from the geometry (ISO 76 basis).

    The heaviest ball load at 4200 MPa on the inner contact (the more conforming, higher-stress one):
    Q* = Q_ref (4200 MPa / p_max(Q_ref))^3, since p_max ~ Q^(1/3) (Hertz). Then C0r = Z Q* cos(alpha) / 5
    (Stribeck's Q_max = 5 F_r / (Z cos alpha), the basis of ISO 76's f0 table) and C0a = Z Q* sin(alpha) (pure
    axial load shared by all balls; 0 for a zero contact angle). For a 6205 this gives C0r = 7.83 kN
    (SKF catalogue: 7.8 kN).
    """
    import math

    from acbb_sim.physics.hertz import bearing_hertz_constants, contact_ellipse

    h = bearing_hertz_constants(bearing)
    q_ref = 1000.0
    p_ref = float(contact_ellipse(q_ref, h.inner, h.e_prime)["p_max"])
    q_star = q_ref * (CONTACT_STRESS_C0_PA / p_ref) ** 3
    a = bearing.contact_angle
    return bearing.n_balls * q_star * math.cos(a) / 5.0, bearing.n_balls * q_star * math.sin(a)


def equivalent_static_load_n(bearing, radial_load_n: float, axial_load_n: float) -> float:
    """ISO 76 equivalent static radial load P0 = max(F_r, X0 F_r + Y0 F_a) [N] of a single-row ball bearing:
    X0 = 0.6, Y0 = 0.5 below 15 deg, X0 = 0.5 and Y0 from 0.46 (15 deg) to 0.26 (40 deg) above (ISO 76 Table 3)."""
    import math

    import numpy as np

    deg = math.degrees(bearing.contact_angle)
    if deg < 15:
        x0, y0 = 0.6, 0.5
    else:
        x0, y0 = 0.5, float(np.interp(deg, [15, 20, 25, 30, 35, 40], [0.46, 0.42, 0.38, 0.33, 0.29, 0.26]))
    return max(radial_load_n, x0 * radial_load_n + y0 * axial_load_n)


def load_warning(bearing, radial_load_n: float, axial_load_n: float) -> str | None:
    """A warning when the loads exceed the static load rating (permanent raceway deformation), else None."""
    c0r, c0a = static_load_rating_n(bearing)
    p0 = equivalent_static_load_n(bearing, radial_load_n, axial_load_n)
    if p0 > c0r or (c0a > 0 and axial_load_n > c0a):
        return (f"Fr = {radial_load_n:g} N, Fa = {axial_load_n:g} N exceed the static load rating of {bearing.name} "
                f"(C0r ~ {c0r / 1e3:.3g} kN estimated from the geometry, ISO 76): the raceways would deform "
                f"permanently; Hertz contact no longer holds")
    return None


def sample_rate_warning(bearing, speed_rpm: float, fs_hz: float) -> str | None:
    """A warning when ``fs_hz`` is below ``FS_MARGIN`` x the highest fault line of interest (3 x BPFI)."""
    from acbb_sim.physics.kinematics import kinematic_frequencies

    top = N_HARMONICS_OF_INTEREST * kinematic_frequencies(bearing, speed_rpm)["bpfi"]
    if fs_hz < FS_MARGIN * top:
        return (f"fs_hz = {fs_hz:g} Hz is below {FS_MARGIN:g} x {N_HARMONICS_OF_INTEREST} x BPFI = "
                f"{FS_MARGIN * top:g} Hz at {speed_rpm:g} rpm: the fault lines and their harmonics fold back or are "
                f"lost; raise fs_hz")
    return None


MIN_DEFECT_MM = 1e-3
"""Below a micrometre a defect's drop (a fraction of its length, and less than the surface roughness of a bearing
raceway, 0.05-0.2 um Ra) leaves the signal the healthy bearing's: its rows would carry a fault label on a healthy
signal."""


def defect_size_warning(fault: str, defect_length_mm: float) -> str | None:
    """A warning when a fault's defect is too small to change the signal (``MIN_DEFECT_MM``), else None."""
    if fault != "healthy" and 0 < defect_length_mm < MIN_DEFECT_MM:
        return (f"defect_length_mm: {defect_length_mm:g} mm ({fault.replace('_', ' ')}) is below "
                f"{MIN_DEFECT_MM * 1e3:g} um: the signal is the healthy bearing's, and its rows carry a fault label "
                f"on a healthy signal")
    return None


def defect_size_error(bearing, fault: str, defect_length_mm: float) -> str | None:
    """An error message when a defect is longer than the part it lies on (ball circumference, raceway), else None."""
    import math

    D, dm, a = bearing.ball_diameter, bearing.pitch_diameter, bearing.contact_angle
    limit = {"ball": math.pi * D, "inner_race": math.pi * (dm - D * math.cos(a)),
             "outer_race": math.pi * (dm + D * math.cos(a))}.get(fault)
    if limit is not None and defect_length_mm * 1e-3 >= limit:
        part = "the ball's circumference" if fault == "ball" else f"the {fault.replace('_', ' ')}way's circumference"
        return (f"defect_length_mm: {defect_length_mm:g} mm is not shorter than {part} ({limit * 1e3:.4g} mm) of "
                f"{bearing.name}")
    return None
