"""Rewrite the documentation's generated tables and files from the code, so they cannot drift from it.

    python scripts/readme_tables.py           # rewrite docs/rows.md, docs/grid.md, docs/cli.md and
                                              # training/configs/default.yaml in place
    python scripts/readme_tables.py --check   # exit 1 (and say which) if a file differs from what the code gives

Three marked blocks, each in the page that documents it (``DOCS``):

- ``<!-- columns:start -->`` ... ``<!-- columns:end -->`` in ``docs/rows.md``: the row schema of a dataset, one line
  per column of the shards (``acbb_sim.dataset.shards.stored_schema`` of the quick grid: its types as a Parquet reader
  sees them) with its line of ``acbb_sim.dataset.shards.COLUMN_DOCS``;
- ``<!-- grid-keys:start -->`` ... ``<!-- grid-keys:end -->`` in ``docs/grid.md``: every grid key, parsed from the
  schema block of the ``acbb_sim.dataset.grid`` module docstring (key, its comment, the default in brackets at the
  comment's
  end), with the keys of the option sections from their table, ``acbb_sim.dataset.options.OPTIONS`` (default, draw and
  stream, meaning, bounds, row column and ``acbb simulate`` flag);
- ``<!-- train-keys:start -->`` ... ``<!-- train-keys:end -->`` in ``docs/cli.md``: every ``acbb train`` key with its
  type, default, allowed values and meaning, from the key table ``training.keys.TRAIN_KEYS``.

And one whole file (``FILES``): ``training/configs/default.yaml``, every ``acbb train`` key with its default
(``training.keys.default_yaml``).

``tests/test_readme_tables.py`` fails when a block or default.yaml differs from what this script writes,
``tests/test_keys.py`` when default.yaml differs from the key table's defaults. (The tables were in the README until
the README became a user document; the script keeps its name.)
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

_LINE = re.compile(r"^(?P<indent> *)(?P<key>[a-z_][a-z0-9_]*):(?P<value>[^#]*?)\s*(?:#\s?(?P<comment>.*))?$")
_CONT = re.compile(r"^ +#\s*(?P<comment>.*)$")


def _cell(text: str) -> str:
    return " ".join(str(text).split()).replace("|", "\\|")


def columns_table() -> str:
    """The row schema: column, type as stored, meaning."""
    from acbb_sim.dataset.grid import load_grid
    from acbb_sim.dataset.shards import COLUMN_DOCS, stored_schema

    grid = load_grid(ROOT / "datasets" / "quick.yaml")
    lines = ["| column | type | meaning |", "|---|---|---|"]
    for f in stored_schema(grid):
        lines.append(f"| `{f.name}` | {_cell(f.type)} | {_cell(COLUMN_DOCS.get(f.name, ''))} |")
    return "\n".join(lines)


def grid_keys() -> list[tuple[str, str, str]]:
    """``(dotted key, example, default, meaning)`` for every key of the grid schema in
    ``acbb_sim.dataset.grid.__doc__``; for
    a per-sample option (``acbb_sim.dataset.options.OPTIONS``) the example column says how it is drawn."""
    import acbb_sim.dataset.grid

    doc = acbb_sim.dataset.grid.__doc__
    block = doc.split("defaults in brackets::", 1)[1].split("\n\n", 2)[1]
    rows: list[list[str]] = []
    stack: list[tuple[int, str]] = []
    for line in block.splitlines():
        m = _LINE.match(line)
        if m is None:
            c = _CONT.match(line)
            if c is None or not rows:
                raise ValueError(f"acbb_sim.dataset.grid docstring: cannot read the schema line {line!r}")
            rows[-1][1] += " " + c["comment"].strip()
            continue
        indent = len(m["indent"])
        while stack and stack[-1][0] >= indent:
            stack.pop()
        key = ".".join([k for _, k in stack] + [m["key"]])
        stack.append((indent, m["key"]))
        rows.append([key, (m["comment"] or "").strip(), m["value"].strip()])
    from acbb_sim.dataset.grid import OPTION_SECTIONS
    from acbb_sim.dataset.options import SECTIONS, keys_table

    out = []
    options = keys_table()
    mixed = set(SECTIONS) - set(OPTION_SECTIONS)  # sections with keys of their own too (background: its manifest)
    for key, comment, example in rows:
        if key in OPTION_SECTIONS:  # its keys: the table's
            out.append((key, "", "", comment))
            out.extend((name, draw, default, what) for name, default, draw, what in options
                       if name.startswith(f"{key}."))
            continue
        section = key.split(".")[0]
        if section in mixed and "." in key:  # the table's keys of the section follow its first own key
            mixed.discard(section)
            out.append(_row(key, comment, example))
            out.extend((name, draw, default, what) for name, default, draw, what in options
                       if name.startswith(f"{section}."))
            continue
        out.append(_row(key, comment, example))
    return out


def _row(key: str, comment: str, example: str) -> tuple[str, str, str, str]:
    """A docstring row of the grid schema: the default is the bracketed clause that ends its comment."""
    default = "required" if comment.startswith("required") else ""
    # the default: the last "[...]" that ends the comment or a clause of it ("... [0]; with ...")
    for m in reversed(list(re.finditer(r"\[([^\[\]]*)\]", comment))):
        rest = comment[m.end():].strip()
        if not rest or rest.startswith(";"):
            default, comment = m.group(1), comment[: m.start()].rstrip() + rest
            break
    return key, example, default, comment.rstrip(" ;,")


def grid_keys_table() -> str:
    lines = ["| key | example or draw | default | meaning |", "|---|---|---|---|"]
    for key, example, default, comment in grid_keys():
        ex = f"`{example}`" if example else ""
        lines.append(f"| `{key}` | {_cell(ex)} | {_cell(default)} | {_cell(comment)} |")
    return "\n".join(lines)


def train_keys_table() -> str:
    from training.keys import keys_table

    return keys_table()


def default_config() -> str:
    from training.keys import default_yaml

    return default_yaml()


BLOCKS = {"columns": columns_table, "grid-keys": grid_keys_table, "train-keys": train_keys_table}
DOCS = {ROOT / "docs" / "rows.md": ("columns",), ROOT / "docs" / "grid.md": ("grid-keys",),
        ROOT / "docs" / "cli.md": ("train-keys",)}
"""The page that holds each block."""
FILES = {ROOT / "training" / "configs" / "default.yaml": default_config}
"""The files written whole, each by its function."""


def render(text: str, names=tuple(BLOCKS), where: str = "the text") -> str:
    """``text`` with every marked block of ``names`` replaced by what the code gives now."""
    for name in names:
        make = BLOCKS[name]
        start, end = f"<!-- {name}:start -->", f"<!-- {name}:end -->"
        if text.count(start) != 1 or text.count(end) != 1:
            raise ValueError(f"{where}: expected one {start} and one {end}")
        head, rest = text.split(start)
        _, tail = rest.split(end)
        text = f"{head}{start}\n{make()}\n{end}{tail}"
    return text


def generated(path: Path, text: str) -> str:
    """What the code gives for ``path`` (a page of ``DOCS`` whose text is ``text`` now, or a file of ``FILES``)."""
    if path in FILES:
        return FILES[path]()
    return render(text, DOCS[path], path.relative_to(ROOT).as_posix())


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--check", action="store_true", help="only compare; exit 1 when a page is out of date")
    args = ap.parse_args(argv)
    stale = []
    for path in [*DOCS, *FILES]:
        where = path.relative_to(ROOT).as_posix()
        text = path.read_text()
        new = generated(path, text)
        if new == text:
            continue
        stale.append(where)
        if not args.check:
            path.write_text(new)
            print(f"wrote {where}")
    if args.check:
        if stale:
            print(f"{', '.join(stale)}: the generated tables are out of date; run python scripts/readme_tables.py",
                  file=sys.stderr)
            return 1
        print("generated tables up to date")
        return 0
    if not stale:
        print("generated tables up to date")
    return 0


if __name__ == "__main__":
    sys.exit(main())
