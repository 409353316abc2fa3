"""Real measured recordings: CWRU ``.mat`` files and a generic CSV manifest, read into ``Recording`` objects.

Pure recording I/O (file formats, manifest parsing, units), below both its users: the hybrid datasets' measured
backgrounds (``acbb_sim.dataset.background``, ``acbb_sim.dataset.grid``) and the benchmark on real data
(``training.benchmark``; its windowing and the envelope baseline are ``training.windows`` and
``training.baseline``). Real data scored by the benchmark is a *test set only*: nothing read here is used for
training, model selection or early stopping.

CWRU Bearing Data Center files (Case Western Reserve University), renamed
``<fs>_Drive_End_<fault><size>[@pos]_<load hp>_<file number>.mat``; the drive-end signal is the variable
``X<NNN>_DE_time`` [g], found by its suffix (one file stores ``X173_*`` under number 174), the measured shaft speed
``X<NNN>RPM`` [rev/min]. The healthy file ``normal/normal_0_97.mat`` is sampled at 48 kHz.

Manifest: a CSV with columns ``path`` (the signal file: see *Where the files are* below), ``label`` (healthy /
outer_race / inner_race / ball), ``fs_hz``, ``speed_rpm``, ``bearing`` (preset name or bearing YAML path, relative
to the CSV), optional
``signal_key`` (variable in a ``.mat``, dotted for structs, e.g. ``bearing.gs``; the column index for ``.csv``),
optional ``defect_size_mm``, optional ``label_consistent`` (``true``/``false``, empty = true: whether the
recording's own spectrum agrees with its label; the benchmark also scores the consistent ones on their own) and
optional ``start_s`` / ``end_s`` (the part of the file to use [s], empty = from the start / to the end: one healthy
file can be split in time, one part as a hybrid dataset's background, the rest scored).
Signal files: ``.mat``, ``.npy``, ``.csv`` (one column, or the ``signal_key`` column).

Where the files are (``docs/real-data.md``): lines starting with ``#`` before the header are comments, and one of
them may be the directive ``# root: data`` or ``# root: manifest`` (the default, also without the line).

- ``root: manifest``: a relative ``path`` is relative to the CSV's own folder (a user's manifest beside its
  recordings, e.g. the ``my_machine`` template's).
- ``root: data``: a relative ``path`` is relative to the *real-data root*, the folder the user names with
  ``--real-dir DIR`` (``real_dir=``) or, without it, the environment variable ``ACBB_REAL_DATA`` (the flag wins):
  ``cwru/12k_DE/12k_Drive_End_IR007_0_105.mat``. The shipped manifests (``datasets/real``) are of this kind, so
  they read the same recordings from a source checkout and from an installed wheel. Without a root such a manifest
  is refused, naming itself, ``--real-dir`` / ``ACBB_REAL_DATA`` and the first file it needs.
- An absolute ``path`` is itself under either rule; a ``bearing`` YAML is always relative to the CSV (bearing files
  ship beside the manifests, recordings do not).

Every recording's ``meta`` holds ``sha256`` (of its file) and ``start_s`` / ``end_s`` (its range in the file's
time): what ``acbb benchmark`` compares with a model's background recordings.
"""

from __future__ import annotations

import csv
import functools
import hashlib
import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from acbb_sim.physics.bearing import Bearing, load_bearing
from acbb_sim.physics.kinematics import kinematic_frequencies
from acbb_sim.physics.sensor import resample

from .simulate import FAULTS

__all__ = [
    "Recording",
    "RealDataError",
    "G",
    "LABELS",
    "CWRU12K_LABEL_INCONSISTENT",
    "CWRU48K_LABEL_INCONSISTENT",
    "load_cwru",
    "load_manifest",
    "read_manifest",
    "ManifestFile",
    "REAL_DATA_ENV",
    "real_data_root",
    "parse_real_spec",
    "read_signal",
    "file_sha256",
]

G = 9.80665  # standard gravity [m/s^2]; CWRU signals are in g
LABELS = FAULTS  # the one label vocabulary (acbb_sim.dataset.simulate.FAULTS): healthy, outer_race, inner_race, ball
_CWRU_FAULT = {"IR": "inner_race", "OR": "outer_race", "B": "ball"}
_CWRU_NAME = re.compile(
    r"^(?P<fs>\d+)k_Drive_End_(?P<fault>IR|OR|B)(?P<size>\d{3})(@(?P<pos>\d+))?_(?P<hp>\d)_(?P<num>\d+)$")
_CWRU_RPM_BY_HP = {0: 1797.0, 1: 1772.0, 2: 1750.0, 3: 1730.0}  # realdata/README.md
# The 12 kHz drive-end files whose own spectra contradict their label (shared realdata/README.md, scoring rule):
# OR014@6 (files 197-200, no BPFO fundamental above the floor) and B021 (222-225, the inner-race comb). Fixed once
# from the spectra, never from what a model gets right; the label-consistent subset is the other 29 recordings.
CWRU12K_LABEL_INCONSISTENT = frozenset((197, 198, 199, 200, 222, 223, 224, 225))
# The same for the 48 kHz drive-end files: B021 (226) and OR014@6 (201), the same bearings as the 12 kHz
# exclusions, and IR014 (174), whose envelope shows no inner-race line but 2 x BSF 14.2 dB over the floor
# (``scripts/experiments/record_fault_lines.py manifest:datasets/real/cwru48k_manifest.csv``). The other 11 recordings.
CWRU48K_LABEL_INCONSISTENT = frozenset((174, 201, 226))


class RealDataError(ValueError):
    """A real-data file or manifest is unusable; the message names the file, row and field."""


@dataclass
class Recording:
    """One measured signal.

    Attributes
    ----------
    name : str;  label : one of LABELS;  fs_hz : float [Hz];  speed_rpm : float [rev/min]
    bearing : Bearing;  signal : (n,) float64 acceleration [m/s^2]
    defect_size_mm : float or None;  meta : dict (load hp, position, source path, label_consistent ...)
    """

    name: str
    label: str
    fs_hz: float
    speed_rpm: float
    bearing: Bearing
    signal: np.ndarray
    defect_size_mm: float | None = None
    meta: dict = field(default_factory=dict)

    def resampled(self, fs_hz: float) -> Recording:
        """The same recording at another rate (anti-aliased; e.g. the 48 kHz healthy CWRU file to 12 kHz)."""
        if fs_hz == self.fs_hz:
            return self
        return Recording(self.name, self.label, fs_hz, self.speed_rpm, self.bearing,
                         resample(self.signal, self.fs_hz, fs_hz), self.defect_size_mm,
                         dict(self.meta, resampled_from_hz=self.fs_hz))

    @property
    def frequencies_hz(self) -> dict:
        """Kinematic characteristic frequencies at the recording's speed."""
        return kinematic_frequencies(self.bearing, self.speed_rpm)


@functools.lru_cache(maxsize=256)
def _sha256(path: str, mtime_ns: int, size: int) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def file_sha256(path) -> str:
    """SHA-256 of a file (hex); cached per process while the file's size and mtime stay the same."""
    st = Path(path).stat()
    return _sha256(str(Path(path).resolve()), st.st_mtime_ns, st.st_size)


def _load_mat(path: Path):
    import scipy.io

    try:
        return scipy.io.loadmat(path, squeeze_me=False, struct_as_record=False)
    except Exception as exc:  # scipy raises several types for corrupt files
        raise RealDataError(f"{path}: cannot read as a MATLAB file ({exc})") from None


def _mat_key(m: dict, key: str, path: Path):
    obj = m
    for i, part in enumerate(key.split(".")):
        if isinstance(obj, dict):
            if part not in obj:
                have = sorted(k for k in obj if not k.startswith("__"))
                raise RealDataError(f"{path}: no variable {'.'.join(key.split('.')[:i + 1])!r}; has {have}")
            obj = obj[part]
        else:
            arr = np.asarray(obj)
            if arr.dtype == object and arr.size == 1:
                obj = arr.item()
            if not hasattr(obj, part):
                raise RealDataError(f"{path}: struct has no field {part!r} (in signal_key {key!r})")
            obj = getattr(obj, part)
    arr = np.asarray(obj)
    if arr.dtype == object and arr.size == 1:
        arr = np.asarray(arr.item())
    return arr


def _cwru_file(path: Path, bearing: Bearing) -> Recording:
    m = _load_mat(path)
    de = [k for k in m if k.endswith("_DE_time")]
    if len(de) != 1:
        raise RealDataError(f"{path}: expected one *_DE_time variable, found {de}")
    x = checked_signal(m[de[0]], str(path)) * G
    check_level(x, str(path))
    rpm_keys = [k for k in m if k.endswith("RPM")]
    stem = path.stem
    if stem.startswith("normal"):
        label, size, pos, fs = "healthy", None, None, 48000.0
        hp = int(stem.split("_")[1])
        consistent = True
    else:
        mm = _CWRU_NAME.match(stem)
        if not mm:
            raise RealDataError(f"{path}: file name does not follow <fs>k_Drive_End_<fault><size>[@pos]_<hp>_<n>")
        label = _CWRU_FAULT[mm["fault"]]
        size = int(mm["size"]) * 0.0254  # thousandths of an inch -> mm
        pos = mm["pos"]
        fs = float(mm["fs"]) * 1000.0
        hp = int(mm["hp"])
        consistent = not ((fs == 12000.0 and int(mm["num"]) in CWRU12K_LABEL_INCONSISTENT)
                          or (fs == 48000.0 and int(mm["num"]) in CWRU48K_LABEL_INCONSISTENT))
    rpm = float(np.asarray(m[rpm_keys[0]]).ravel()[0]) if rpm_keys else _CWRU_RPM_BY_HP[hp]
    return Recording(stem, label, fs, rpm, bearing, x, size,
                     {"load_hp": hp, "position": pos, "path": str(path), "variable": de[0],
                      "label_consistent": consistent, "sha256": file_sha256(path), "start_s": 0.0,
                      "end_s": len(x) / fs})


def load_cwru(folder, subsets=("12k_DE", "normal"), fs_hz: float | None = 12000.0,
              exclude_positions=("3", "12")) -> list[Recording]:
    """Load CWRU drive-end recordings from ``folder`` (e.g. ``DATA/cwru``, docs/real-data.md).

    Parameters
    ----------
    folder : path with the subfolders ``12k_DE``, ``48k_DE``, ``normal``
    subsets : which subfolders to read
    fs_hz : resample every recording to this rate (the 48 kHz healthy file to 12 kHz by default); None keeps rates
    exclude_positions : outer-race positions to leave out (the benchmark's four classes use OR @6 only)

    ``meta["label_consistent"]`` is False for the eight 12 kHz files of ``CWRU12K_LABEL_INCONSISTENT``, True for
    every other recording.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise RealDataError(f"CWRU folder not found: {folder}")
    bearing = load_bearing("skf6205")
    recs = []
    for sub in subsets:
        d = folder / sub
        if not d.is_dir():
            raise RealDataError(f"CWRU folder {folder} has no subfolder {sub!r}")
        for path in sorted(d.glob("*.mat")):
            r = _cwru_file(path, bearing)
            if r.meta.get("position") in exclude_positions:
                continue
            recs.append(r.resampled(fs_hz) if fs_hz else r)
    if not recs:
        raise RealDataError(f"no .mat recordings under {folder} ({', '.join(subsets)})")
    return recs


REAL_DATA_ENV = "ACBB_REAL_DATA"
"""The environment variable naming the real-data root when no ``--real-dir`` is given."""
MANIFEST_ROOTS = ("manifest", "data")  # what a relative `path` is relative to: the CSV's folder, the real-data root
_ROOT_LINE = re.compile(r"^#\s*root\s*:\s*(?P<value>.*?)\s*$", re.IGNORECASE)


def real_data_root(real_dir=None) -> tuple[Path | None, str]:
    """The real-data root and what named it: ``real_dir`` (``--real-dir``) when given, else the environment variable
    ``ACBB_REAL_DATA``, else ``(None, "")``."""
    if real_dir is not None and str(real_dir).strip():
        return Path(real_dir).expanduser(), "--real-dir"
    env = os.environ.get(REAL_DATA_ENV, "").strip()
    if env:
        return Path(env).expanduser(), REAL_DATA_ENV
    return None, ""


@dataclass
class ManifestFile:
    """A manifest CSV as written: its leading comment lines, the ``root`` they declare, the columns and the rows.

    ``first_line`` is the file's line number of the first row (after the comments and the header)."""

    path: Path
    root: str
    comments: list[str]
    columns: list[str]
    rows: list[dict]
    first_line: int

    def text(self, rows: list[dict] | None = None) -> str:
        """The manifest's text again (the comments, the header and ``rows``, default its own)."""
        import io

        out = io.StringIO()
        out.writelines(line + "\n" for line in self.comments)
        writer = csv.DictWriter(out, self.columns, lineterminator="\n")
        writer.writeheader()
        writer.writerows(self.rows if rows is None else rows)
        return out.getvalue()


def read_manifest(csv_path) -> ManifestFile:
    """Read a manifest CSV without loading its recordings: comments, ``# root:`` directive, columns, rows."""
    csv_path = Path(csv_path)
    if not csv_path.is_file():
        raise RealDataError(f"manifest not found: {csv_path}")
    root, comments = "manifest", []
    with open(csv_path, newline="") as fh:
        while True:
            pos = fh.tell()
            line = fh.readline()
            if not line or not (line.lstrip().startswith("#") or not line.strip()):
                fh.seek(pos)
                break
            comments.append(line.rstrip("\r\n"))
            m = _ROOT_LINE.match(line.strip())
            if m:
                value = m["value"].lower()
                if value not in MANIFEST_ROOTS:
                    raise RealDataError(f"{csv_path.name} line {len(comments)}: root must be data (paths relative to "
                                        f"the real-data root, --real-dir / {REAL_DATA_ENV}) or manifest (relative to "
                                        f"this file), got {m['value']!r}")
                root = value
        reader = csv.DictReader(fh)
        cols = list(reader.fieldnames or [])
        rows = list(reader)
    return ManifestFile(csv_path, root, comments, cols, rows, len(comments) + 2)


def _no_root_error(mf: ManifestFile, first: str) -> RealDataError:
    return RealDataError(
        f"{mf.path}: its recordings are relative to the real-data root (# root: data), and no root is given: pass "
        f"--real-dir DIR or set {REAL_DATA_ENV}=DIR (the folder holding cwru/, mfpt/, hitsm_mfs/; see "
        f"docs/real-data.md); the first file it needs is {first}")


def _resolve_path(mf: ManifestFile, text: str, root: Path | None, source: str, where: str) -> Path:
    """The signal file of a manifest row's ``path`` cell ``text`` (the module docstring's rule), checked to exist."""
    given = Path(text)
    if given.is_absolute():
        path = given
    elif mf.root == "manifest":
        path = mf.path.parent / given
    else:
        if root is None:
            raise _no_root_error(mf, text)
        if not root.is_dir():
            raise RealDataError(f"{where}: the real-data root {root} (from {source}) is not a folder; the manifest "
                                f"reads {text} under it")
        path = root / given
    if not path.is_file():
        hint = ""
        if mf.root == "data" and not given.is_absolute():
            hint = f" (path {text} under the real-data root {root}, from {source})"
            if (root.parent / given).is_file():
                hint += f"; it is under {root.parent}: give that folder as the root"
        raise RealDataError(f"{where}: signal file not found: {path}{hint}")
    return path


_MANIFEST_REQUIRED = ("path", "label", "fs_hz", "speed_rpm", "bearing")
_MANIFEST_OPTIONAL = ("signal_key", "defect_size_mm", "label_consistent", "start_s", "end_s")


def _positive(value: str, where: str) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise RealDataError(f"{where}: must be a number, got {value!r}") from None
    if not (math.isfinite(v) and v > 0):
        raise RealDataError(f"{where}: must be > 0, got {value!r}")
    return v


def _flag(value: str | None, where: str) -> bool:
    """``true`` / ``false`` (any case); empty or absent means true."""
    text = (value or "").strip().lower()
    if text in ("", "true"):
        return True
    if text == "false":
        return False
    raise RealDataError(f"{where}: must be true or false, got {value!r}")


def _time_range(row: dict, n: int, fs: float, where: str) -> tuple[int, int]:
    """The manifest row's ``start_s`` / ``end_s`` as sample indices into a file of ``n`` samples at ``fs``."""
    start_text, end_text = (row.get("start_s") or "").strip(), (row.get("end_s") or "").strip()
    start = 0.0
    if start_text:
        try:
            start = float(start_text)
        except ValueError:
            raise RealDataError(f"{where}: start_s: must be a number, got {start_text!r}") from None
        if not (math.isfinite(start) and start >= 0):
            raise RealDataError(f"{where}: start_s: must be >= 0, got {start_text!r}")
    end = _positive(end_text, f"{where}: end_s") if end_text else n / fs
    if end <= start:
        raise RealDataError(f"{where}: end_s ({end:.4g} s) must be > start_s ({start:.4g} s)")
    if end > n / fs * (1 + 1e-9):
        raise RealDataError(f"{where}: end_s ({end:.4g} s) is past the end of the recording ({n / fs:.4g} s)")
    return int(round(start * fs)), min(n, int(round(end * fs)))


def read_signal(path, key: str | None, where: str) -> np.ndarray:
    """One signal of a ``.mat`` / ``.npy`` / ``.csv`` file as stored (its own unit), shape (n,); ``where`` names it
    in errors."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".mat":
        try:
            m = _load_mat(path)
        except RealDataError as exc:
            raise RealDataError(f"{where}: {exc}") from None
        if not key:
            cand = [k for k in m if not k.startswith("__") and np.asarray(m[k]).dtype != object
                    and np.asarray(m[k]).size > 1]
            if len(cand) != 1:
                raise RealDataError(f"{where}: signal_key is required for {path.name} (variables: {sorted(cand)})")
            key = cand[0]
        try:
            x = _mat_key(m, key, path)
        except RealDataError as exc:  # name the manifest row, like every other manifest error
            raise RealDataError(f"{where}: signal_key: {exc}") from None
    elif suffix == ".npy":
        try:
            x = np.load(path, allow_pickle=False)
        except (ValueError, OSError, EOFError):  # never the file's content in the message: it may be anyone's
            raise RealDataError(f"{where}: {path.name} is not a NumPy array file (.npy of numbers)") from None
    elif suffix == ".csv":
        try:
            x = np.loadtxt(path, delimiter=",", ndmin=2)
        except (ValueError, OSError, UnicodeDecodeError):
            raise RealDataError(f"{where}: {path.name} is not a numeric CSV (comma-separated numbers, one column per "
                                f"channel, no header)") from None
        try:
            col = int(key) if key else 0
        except ValueError:
            raise RealDataError(f"{where}: signal_key of a .csv is a column number (0, 1, ...), got {key!r}") from None
        if col < 0:  # -1 would read the last column: never a guess
            raise RealDataError(f"{where}: signal_key of a .csv is a column number >= 0, got {col}")
        if col >= x.shape[1]:
            raise RealDataError(f"{where}: {path.name} has {x.shape[1]} columns, signal_key asks for {col}")
        x = x[:, col]
    else:
        raise RealDataError(f"{where}: unsupported signal file type {suffix!r} (use .mat, .npy or .csv)")
    return checked_signal(x, where)


def checked_signal(x, where: str) -> np.ndarray:
    """A stored signal as a float array, shape (n,), refused where it cannot be a vibration recording: complex,
    not numeric, not one-dimensional or shorter than 16 samples, non-finite, or constant."""
    x = np.asarray(x)
    if np.iscomplexobj(x):  # float() would drop the imaginary part without a word
        raise RealDataError(f"{where}: the signal is complex ({x.dtype}); a vibration recording is real-valued (a "
                            f"spectrum or an analytic signal is not a recording)")
    if x.dtype.kind not in "biuf":
        raise RealDataError(f"{where}: the signal is not numeric ({x.dtype})")
    x = x.astype(float).squeeze()
    if x.ndim != 1 or x.size < 16:
        raise RealDataError(f"{where}: signal must be one-dimensional with >= 16 samples, got shape {x.shape}")
    if not np.all(np.isfinite(x)):
        raise RealDataError(f"{where}: signal has non-finite values")
    if np.ptp(x) == 0:
        raise RealDataError(f"{where}: the signal is constant ({x[0]:g} throughout): a disconnected or saturated "
                            f"channel, not a vibration")
    return x


MAX_ACCEL_M_S2 = 1e6
"""The largest acceleration [m/s^2] a recording may hold, about 100 000 g: beyond the range of any accelerometer
(shock accelerometers reach some 50 000-100 000 g), so a larger value is a wrong unit or a damaged file."""


def check_level(x: np.ndarray, where: str) -> None:
    """Refuse a signal [m/s^2] beyond any accelerometer's range (``MAX_ACCEL_M_S2``), naming the likely cause."""
    peak = float(np.max(np.abs(x)))
    if peak > MAX_ACCEL_M_S2:
        raise RealDataError(f"{where}: the signal reaches {peak:.3g} m/s^2, beyond any accelerometer's range "
                            f"({MAX_ACCEL_M_S2:.0e} m/s^2, about 100 000 g): a wrong unit (--units) or a damaged "
                            f"file")


def load_manifest(csv_path, units_scale: float = 1.0, real_dir=None, labelled: bool = True) -> list[Recording]:
    """Load the recordings listed in a manifest CSV (module docstring); every error names row and column.

    ``units_scale`` multiplies every signal (e.g. ``G`` for signals stored in g). ``real_dir`` is the real-data root
    (``--real-dir``) that the rows of a ``# root: data`` manifest are relative to; None: ``ACBB_REAL_DATA``.
    ``labelled`` False (``acbb diagnose``): the ``label`` column may be absent or a cell empty (the recording's
    ``label`` is then None); a label given is checked as ever.
    """
    mf = read_manifest(csv_path)
    csv_path, cols, rows = mf.path, mf.columns, mf.rows
    required = _MANIFEST_REQUIRED if labelled else tuple(c for c in _MANIFEST_REQUIRED if c != "label")
    missing = [c for c in required if c not in cols]
    if missing:
        raise RealDataError(f"{csv_path.name}: missing column(s) {missing}; required {list(required)}")
    unknown = [c for c in cols if c not in _MANIFEST_REQUIRED + _MANIFEST_OPTIONAL]
    if unknown:
        raise RealDataError(f"{csv_path.name}: unknown column(s) {unknown}")
    if not rows:
        raise RealDataError(f"{csv_path.name}: no recordings listed")
    root, source = real_data_root(real_dir) if mf.root == "data" else (None, "")
    if mf.root == "data" and root is None:  # before any row: the one thing to fix is named first
        first = next((t for t in ((r["path"] or "").strip() for r in rows) if t and not Path(t).is_absolute()), None)
        if first is not None:
            raise _no_root_error(mf, first)
    recs, seen = [], {}
    for i, row in enumerate(rows, start=mf.first_line):  # the file's own line numbers (comments, header before)
        where = f"{csv_path.name} line {i}"
        label = (row.get("label") or "").strip()
        if label not in LABELS and (labelled or label):
            raise RealDataError(f"{where}: label must be one of {', '.join(LABELS)}"
                                f"{'' if labelled else ' or empty'}, got {label!r}")
        label = label or None
        fs = _positive(row["fs_hz"], f"{where}: fs_hz")
        rpm = _positive(row["speed_rpm"], f"{where}: speed_rpm")
        bspec = (row["bearing"] or "").strip()
        bpath = csv_path.parent / bspec
        try:
            bearing = load_bearing(bpath if bspec.endswith((".yaml", ".yml")) else bspec)
        except ValueError as exc:
            raise RealDataError(f"{where}: bearing: {exc}") from None
        text = (row["path"] or "").strip()
        if not text:
            raise RealDataError(f"{where}: path is empty")
        path = _resolve_path(mf, text, root, source, where)
        size = (row.get("defect_size_mm") or "").strip()
        if size and label == "healthy":
            raise RealDataError(f"{where}: defect_size_mm {size!r} on a healthy recording: a healthy bearing has no "
                                f"defect; leave the cell empty")
        size = _positive(size, f"{where}: defect_size_mm") if size else None
        consistent = _flag(row.get("label_consistent"), f"{where}: label_consistent")
        key = (row.get("signal_key") or "").strip() or None
        x = read_signal(path, key, where) * units_scale
        check_level(x, where)
        i0, i1 = _time_range(row, len(x), fs, where)
        if i1 - i0 < 16:
            raise RealDataError(f"{where}: start_s..end_s holds {i1 - i0} samples; at least 16 are needed")
        ident = (str(path.resolve()), key, i0, i1)
        if ident in seen:  # the same samples twice would count twice
            raise RealDataError(f"{where}: the same recording as line {seen[ident]} ({path.name}"
                                f"{', ' + key if key else ''}, the same time range); list each recording once")
        seen[ident] = i
        recs.append(Recording(path.stem, label, fs, rpm, bearing, x[i0:i1], size,
                              {"path": str(path), "line": i, "label_consistent": consistent, "signal_key": key,
                               "sha256": file_sha256(path), "start_s": i0 / fs, "end_s": i1 / fs}))
    return recs


def parse_real_spec(spec: str, fs_hz: float | None = 12000.0, real_dir=None) -> list[Recording]:
    """``cwru:DIR`` or ``manifest:FILE.csv`` -> recordings (``real_dir``: the real-data root, ``load_manifest``)."""
    kind, _, target = spec.partition(":")
    if kind == "cwru" and target:
        return load_cwru(target, fs_hz=fs_hz)
    if kind == "manifest" and target:
        recs = load_manifest(target, real_dir=real_dir)
        return [r.resampled(fs_hz) for r in recs] if fs_hz else recs
    raise RealDataError(f"--real: expected cwru:DIR or manifest:FILE.csv, got {spec!r}")
