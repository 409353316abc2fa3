"""The product speaks of the product: code, tests, grids and docs name a result by its date, data-format version or
commit, never by the round of work or the numbered request that produced it. The record of experiments is
``docs/experiments.md``, organised by question."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SCANNED_DIRS = ("acbb_sim", "training", "scripts", "tests", "datasets", "docs")
SCANNED_FILES = ("README.md",)
SKIPPED_DIRS = {"__pycache__", ".pytest_cache"}

# The two words are assembled from pieces so that this file's own source never matches the pattern.
_WORDS = ("ses" + "sion", "iss" + "ue")
PATTERN = re.compile(r"\b(?:" + "|".join(_WORDS) + r")s?[\s_-]*#?\d", re.IGNORECASE)

# Temporary allow-list: files that still carry such names and are being rewritten by work in progress elsewhere.
# Remove each entry once its file is clean.
ALLOWED = {
}


def _text_files():
    for name in SCANNED_FILES:
        path = ROOT / name
        if path.is_file():
            yield path
    for folder in SCANNED_DIRS:
        for path in sorted((ROOT / folder).rglob("*")):
            if path.is_file() and not SKIPPED_DIRS.intersection(path.relative_to(ROOT).parts):
                yield path


def _read_text(path):
    data = path.read_bytes()
    if b"\0" in data:  # binary: figures, arrays, recordings
        return None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        return None


def test_the_pattern_finds_every_spelling_and_nothing_else():
    s, i = _WORDS
    for hit in (f"{s} 8", f"{s.title()} 12 (2026-12-17)", f"{s}s 1-7", f"{s}s 11, 13", f"{s}-10 profile",
                f"{i} 16", f"{i.upper()} 17's targets", f"{i} #18", f"{i}s 19 and 20"):
        assert PATTERN.search(hit), hit
    for miss in (f'@pytest.fixture(scope="{s}")', f"the {i}'s rig", f"start_new_{s}=True", f"t{i} 3",
                 f"({i}: trainer)", f"this {s}, 2026-12-22"):
        assert not PATTERN.search(miss), miss


def test_no_round_of_work_or_request_number_is_named():
    found = []
    for path in _text_files():
        where = path.relative_to(ROOT).as_posix()
        if where in ALLOWED:
            continue
        text = _read_text(path)
        if text is None:
            continue
        for match in PATTERN.finditer(text):
            line = text.count("\n", 0, match.start()) + 1
            found.append(f"{where}:{line}: {match.group(0)!r}")
    assert not found, ("name the result by its date, data-format version or commit instead (the record belongs in "
                       "docs/experiments.md):\n" + "\n".join(found))


# What a user of the package does not have: the development checkout's shared folder and its documents.
OUTSIDE = re.compile(r"shared physics|physics reference|REFERENCE\.md|PERFORMANCE\.md|CONVENTIONS\.md|/work/|"
                     r"shared/realdata|shared/paper", re.IGNORECASE)
PACKAGE_DIRS = ("acbb_sim", "training")


def test_the_package_and_its_grids_cite_nothing_outside_the_project():
    """Docstrings and comments of the installed packages, and the shipped grids, cite the paper, textbooks or the
    project's own docs (docs/physics.md), never a file of the development checkout's shared folder."""
    paths = [p for d in PACKAGE_DIRS for p in sorted((ROOT / d).rglob("*.py"))]
    paths += sorted((ROOT / "datasets").glob("*.yaml"))
    found = []
    for path in paths:
        text = _read_text(path)
        for match in OUTSIDE.finditer(text or ""):
            line = text.count("\n", 0, match.start()) + 1
            found.append(f"{path.relative_to(ROOT).as_posix()}:{line}: {match.group(0)!r}")
    assert not found, "cite docs/physics.md, the paper or a textbook instead:\n" + "\n".join(found)
    assert OUTSIDE.search("the shared physics reference §2") and OUTSIDE.search("../shared/realdata/cwru")
