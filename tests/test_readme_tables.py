"""``scripts/readme_tables.py``: the documentation's generated tables and training/configs/default.yaml are
what the script writes."""

from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_docs_generated_tables_are_up_to_date(load_script):
    # the row schema, the grid keys and the acbb train keys are documented in docs/rows.md, docs/grid.md and
    # docs/cli.md (linked from the README); training/configs/default.yaml is written whole
    mod = load_script("readme_tables")
    assert set(mod.DOCS) == {ROOT / "docs" / "rows.md", ROOT / "docs" / "grid.md", ROOT / "docs" / "cli.md"}
    assert sorted(n for names in mod.DOCS.values() for n in names) == sorted(mod.BLOCKS)
    for path, names in mod.DOCS.items():
        text = path.read_text()
        assert mod.render(text, names, path.name) == text, (
            f"{path.name} is out of date: run python scripts/readme_tables.py")
    assert "| `accel_y_m_s2` |" in (ROOT / "docs" / "rows.md").read_text()
    grid = (ROOT / "docs" / "grid.md").read_text()
    assert "| `transfer_path` |" in grid and "| `noise.floor_rel` |" in grid
    cli = (ROOT / "docs" / "cli.md").read_text()
    assert "| `envelope_band` | [float, float] or str or null | `[0.15, 0.45]` |" in cli
    assert set(mod.FILES) == {ROOT / "training" / "configs" / "default.yaml"}
    for path in mod.FILES:
        assert mod.generated(path, path.read_text()) == path.read_text(), (
            f"{path.name} is out of date: run python scripts/readme_tables.py")
    readme = (ROOT / "README.md").read_text()
    assert "(docs/rows.md)" in readme and "(docs/grid.md)" in readme
