"""The README is a user document that fits on a few screens, and every relative link in it and in ``docs/*.md``
leads to a file of the repository (links to web pages and to the reference material in ``../shared`` are not
checked)."""

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
PAGES = [README, *sorted((ROOT / "docs").glob("*.md"))]
MAX_README_LINES = 320

# [text](target) and ![alt](target), the target up to the first blank or ")"; an optional "title" after it
_LINK = re.compile(r"!?\[(?:[^\[\]]|\[[^\[\]]*\])*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
_FENCE = re.compile(r"^ {0,3}(```|~~~)")


def _prose(text: str, spans: str = "``") -> str:
    """``text`` without fenced code blocks, indented code blocks and inline code spans (each replaced by ``spans``,
    or kept without its backticks for ``spans=None``), where a bracket is code."""
    out, fenced, prev_blank = [], False, True
    for line in text.splitlines():
        if _FENCE.match(line):
            fenced = not fenced
            out.append("")
            continue
        if fenced or (prev_blank and line.startswith("    ")):
            out.append("")  # code; an indented block stays code until the next blank line
            prev_blank = prev_blank and line.startswith("    ")
            continue
        prev_blank = not line.strip()
        out.append(re.sub(r"`([^`]*)`", (lambda m: m.group(1)) if spans is None else spans, line))
    return "\n".join(out)


def anchors(path: Path) -> set[str]:
    """The anchors GitHub gives the headings of a Markdown page: lower case, punctuation dropped, blanks as hyphens,
    a repeated heading numbered."""
    seen: dict[str, int] = {}
    out = set()
    for line in _prose(path.read_text(), spans=None).splitlines():
        m = re.match(r"^ {0,3}#{1,6}\s+(.*?)\s*#*\s*$", line)
        if m is None:
            continue
        heading = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", m.group(1))  # a link in a heading: its text
        slug = re.sub(r"[^\w\- ]", "", heading.lower()).replace(" ", "-")
        n = seen.get(slug, 0)
        seen[slug] = n + 1
        out.add(slug if n == 0 else f"{slug}-{n}")
    return out


def links(path: Path) -> list[str]:
    return _LINK.findall(_prose(path.read_text()))


def _checked(target: str) -> bool:
    return not (re.match(r"^[a-zA-Z][a-zA-Z0-9+.-]*:", target) or target.startswith("//"))  # http(s), mailto, ...


def test_the_link_pattern():
    text = ("See [a](docs/a.md), ![fig](figures/x.png \"t\"), [b](<docs/b.md>), [web](https://x.org/a), "
            "[here](#top), `[code](not/a/link.md)`.\n\n```\n[fenced](nope.md)\n```\n\n    [indented](nope.md)\n")
    assert _LINK.findall(_prose(text)) == ["docs/a.md", "figures/x.png", "docs/b.md", "https://x.org/a", "#top"]
    assert [t for t in _LINK.findall(_prose(text)) if _checked(t)] == ["docs/a.md", "figures/x.png", "docs/b.md",
                                                                       "#top"]


def test_the_anchors(tmp_path):
    page = tmp_path / "p.md"
    page.write_text("# The page\n\n## `acbb benchmark`, `acbb sim2real`\n\n## Speed: 2x (fast)\n\n## Speed: 2x (fast)\n"
                    "\n```\n# not a heading\n```\n")
    assert anchors(page) == {"the-page", "acbb-benchmark-acbb-sim2real", "speed-2x-fast", "speed-2x-fast-1"}


def test_readme_is_short():
    n = len(README.read_text().splitlines())
    assert n <= MAX_README_LINES, (f"README.md has {n} lines (at most {MAX_README_LINES}): move reference material "
                                   "to docs/ and link it")


def test_readme_links_the_reference_pages():
    readme = set(links(README))
    for page in ("docs/cli.md", "docs/grid.md", "docs/rows.md", "docs/physics.md", "docs/hybrid.md",
                 "docs/experiments.md", "docs/real-data.md"):
        assert any(t.split("#")[0] == page for t in readme), f"README.md does not link {page}"


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.relative_to(ROOT).as_posix())
def test_relative_links_resolve(page):
    """Every relative link names a file that exists, and a link to a heading of a Markdown page names one it has."""
    broken = []
    for target in links(page):
        if not _checked(target):
            continue
        where, _, anchor = target.partition("#")
        resolved = (page.parent / where).resolve() if where else page
        if not resolved.is_relative_to(ROOT):
            if resolved.is_relative_to((ROOT.parent / "shared").resolve()):  # it may be a link
                continue  # the read-only reference material beside the repository
            broken.append(f"{target} (outside the repository)")
            continue
        if not resolved.exists():
            broken.append(target)
        elif anchor and resolved.suffix == ".md" and anchor not in anchors(resolved):
            broken.append(f"{target} (no such heading)")
    assert not broken, f"{page.relative_to(ROOT)}: links to missing files: {broken}"


# A figure or table made from generated data carries a stamp naming the data it was made from:
#   <!-- from-data: grid=datasets/a.yaml[,datasets/b.yaml] fingerprint=HEX12[,HEX12] [train=HEX12] -->
# fingerprint: each grid's ``GridConfig.fingerprint()`` (grid, package and data-format version: equal fingerprints
# give identical data); train: ``train_defaults_stamp()``, the trainer's default config. A change to a grid, to the
# data format or to the training defaults fails this test until the figure is made again (its command stands beside
# it) and the stamp updated.
STAMP = re.compile(r"<!-- from-data: (?P<body>[^>]*?) -->")


def train_defaults_stamp() -> str:
    """The first 12 hex digits of the SHA-256 of the trainer's default config (without data and out) and the
    benchmark's default healthy prior: what a results table trained and scored with the defaults depends on."""
    import dataclasses
    import hashlib
    import json

    from training.evaluate import HEALTHY_PRIOR
    from training.train import load_config

    cfg = {k: v for k, v in dataclasses.asdict(load_config(None)).items() if k not in ("data", "out")}
    text = json.dumps({"train": cfg, "healthy_prior": HEALTHY_PRIOR}, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:12]


def _stamps():
    for path in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]:
        for m in STAMP.finditer(path.read_text()):
            fields = dict(part.split("=", 1) for part in m.group("body").split())
            yield path.name, fields


def test_figures_made_from_data_name_the_data_they_were_made_from():
    from acbb_sim.dataset.grid import load_grid

    stamps = list(_stamps())
    named = {f["grid"] for _, f in stamps}
    assert "datasets/quick.yaml" in named  # the quick figure and the quick RMS table
    assert any("datasets/hitsm_mfs.yaml" in g for g in named)  # the results table
    for where, f in stamps:
        grids, prints = f["grid"].split(","), f["fingerprint"].split(",")
        assert len(grids) == len(prints), (where, f)
        for grid, fp in zip(grids, prints, strict=True):
            now = load_grid(ROOT / grid).fingerprint()[:12]
            assert now == fp, (f"{where}: made from {grid} with fingerprint {fp}, which is {now} now: make the "
                               f"figure again with the command beside it and update its stamp")
        if "train" in f:
            assert f["train"] == train_defaults_stamp(), (
                f"{where}: made with other training defaults (stamp {f['train']}, now {train_defaults_stamp()}): "
                f"measure it again with today's defaults and update its stamp")


def test_readme_keeps_the_ci_test_command():
    first = (ROOT / "README.md").read_text().split("---")[0]
    assert 'pip install torch==2.13.0 && pip install -e ".[dev]" && python -m pytest -q' in first
    ci = (ROOT / ".ci" / "run").read_text()
    assert 'pip install torch==2.13.0 && pip install -e ".[dev]" && python -m pytest -q' in ci
