"""``acbb_sim.dataset.card``: a generated dataset's card (its README.md): the front matter, the tables, the
column types and the split sizes."""

import re

import pyarrow.parquet as pq
import pytest
import yaml
from conftest import SMALL

from acbb_sim.dataset.generate import FAULTS
from acbb_sim.dataset.grid import grid_from_dict


def _front_matter(card: str) -> dict:
    assert card.startswith("---\n")
    return yaml.safe_load(card.split("---\n")[1])


def _cells(line: str) -> int:
    """Cells of a Markdown table row: the ``|`` that are not escaped, minus one."""
    return len(re.findall(r"(?<!\\)\|", line)) - 1


def _tables(text: str) -> list[list[str]]:
    tables, cur = [], []
    for line in text.splitlines():
        if line.startswith("|"):
            cur.append(line)
        elif cur:
            tables.append(cur)
            cur = []
    return tables + ([cur] if cur else [])


def test_card_front_matter_and_tables_parse(small):
    out, info = small
    card = (out / "README.md").read_text()
    front = _front_matter(card)
    assert front["license"] == "mit"
    assert front["task_categories"] and all(isinstance(t, str) for t in front["task_categories"])
    names = [f["name"] for f in front["dataset_info"]["features"]]
    assert names == pq.read_schema(next((out / "data").glob("*.parquet"))).names  # every column, in order
    tables = _tables(card)
    assert len(tables) >= 2
    for table in tables:  # a stray "|" (the transfer_path row did) breaks a row out of its table
        assert len({_cells(line) for line in table}) == 1, table
    assert "## Uses and limitations" in card and "## License" in card
    assert "Mechanism and Machine Theory" in card and "103627" in card and "@software{acbb_sim" in card


def test_card_types_are_those_of_the_parquet_files(small):
    out, info = small
    schema = pq.read_schema(next((out / "data").glob("*.parquet")))
    rows = {}
    for line in (out / "README.md").read_text().splitlines():
        m = re.match(r"^\| `(\w+)` \| (.*?) \| ", line)
        if m:
            rows[m.group(1)] = m.group(2)
    assert rows == {f.name: str(f.type) for f in schema}
    assert rows["accel_y_m_s2"] == "list<element: float>"
    assert {c["name"]: c["type"] for c in info["schema"]} == rows


def test_card_features_declare_fault_a_class_label(small):
    datasets = pytest.importorskip("datasets")
    out, _ = small
    front = _front_matter((out / "README.md").read_text())
    features = datasets.Features._from_yaml_list(front["dataset_info"]["features"])
    assert isinstance(features["fault"], datasets.ClassLabel)
    assert features["fault"].names == list(FAULTS) == ["healthy", "outer_race", "inner_race", "ball"]
    ds = datasets.load_dataset(str(out))  # the folder as a dataset: the card's features are applied
    assert ds["train"].features["fault"].names == list(FAULTS)
    stored = pq.read_table(out / "data", columns=["sample_id", "fault"]).to_pylist()
    by_id = {r["sample_id"]: FAULTS.index(r["fault"]) for r in stored}
    for split in ds.values():
        for r in split.select_columns(["sample_id", "fault"]):
            assert r["fault"] == by_id[r["sample_id"]]


def test_card_metadata_gives_the_split_sizes_datasets_measures(small, tmp_path):
    """A complete dataset's card lists each split's rows and bytes (``dataset_info.splits``): the rows the shards
    hold, and the bytes Hugging Face ``datasets`` records when it loads them (with its split checks on). A dataset
    still being written gives no sizes."""
    datasets = pytest.importorskip("datasets")
    out, info = small
    splits = _front_matter((out / "README.md").read_text())["dataset_info"]["splits"]
    assert [s["name"] for s in splits] == list(info["splits"])
    rows = {s: pq.read_table(sorted((out / "data").glob(f"{s}-*.parquet"))).num_rows for s in info["splits"]}
    assert {s["name"]: s["num_examples"] for s in splits} == rows
    ds = datasets.load_dataset(str(out), verification_mode="all_checks", cache_dir=str(tmp_path / "hf"))
    for s in splits:  # the loaded info holds what datasets measured, whatever the card said
        assert ds[s["name"]].info.splits[s["name"]].num_bytes == s["num_bytes"] > 0
        assert ds[s["name"]].num_rows == s["num_examples"]
    from acbb_sim.dataset.card import _card
    from acbb_sim.dataset.plan import make_plan

    running = _front_matter(_card(make_plan(grid_from_dict(SMALL)), dict(info, state="running")))
    assert "splits" not in running["dataset_info"] and "features" in running["dataset_info"]
