"""The description of a dataset folder: ``dataset_info.json`` and the Hugging Face dataset card ``README.md``.

``dataset_info.json`` holds the resolved grid (a grid file itself), the version, schema, counts, completion state,
failed samples and shard checksums; the card says the same for a reader, with the columns and a loader example.
"""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path
from string import Template

from acbb_sim import __version__

from .folder import CARD_FILE, DATA_DIR, FORMAT, FORMAT_VERSION, INFO_FILE
from .grid import GridConfig
from .plan import Plan
from .shards import CITATION, COLUMN_DOCS, HOMEPAGE, LICENSE, _atomic_write_text, shard_schema, stored_schema
from .simulate import FAULTS

TASK_CATEGORIES = ("tabular-classification", "tabular-regression")
"""Hugging Face task categories: the fault class from a row, and the defect size (``defect_length_mm``). The Hub's
list has no time-series classification category; the card's tags say ``time-series-classification``."""


# ----------------------------------------------------------------------------------------------
# Folder description


def _info(plan: Plan, summaries: dict[str, dict], state: str) -> dict:
    grid = plan.grid
    spc = grid.samples_per_condition
    splits = {}
    for name in plan.split_names():
        shards = [s for s in plan.shards if s.split == name]
        if not shards:
            continue
        done = [summaries[s.name] for s in shards if s.name in summaries]
        counts = Counter()
        for d in done:
            counts.update(d["counts_by_fault"])
        conds = [c for c in plan.conditions if c.split == name]
        splits[name] = {
            "conditions": len(conds),
            "samples_planned": len(conds) * spc,
            "samples_planned_by_fault": dict(sorted(Counter(c.fault for c in conds for _ in range(spc)).items())),
            "samples_written": sum(d["n_rows"] for d in done),
            "counts_by_fault": dict(sorted(counts.items())),
            "shards": [s.name for s in shards],
        }
    failed = sorted((f for d in summaries.values() for f in d["failed_samples"]), key=lambda f: f["sample_id"])
    total = Counter()
    for s in splits.values():
        total.update(s["counts_by_fault"])
    return {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "dataset_id": grid.dataset_id,
        "description": grid.description,
        "acbb_sim_version": __version__,
        "grid_sha256": grid.fingerprint(),
        "state": state,
        "progress": {"shards_total": len(plan.shards), "shards_done": len(summaries),
                     "samples_planned": plan.n_samples,
                     "samples_written": sum(d["n_rows"] for d in summaries.values()),
                     "samples_failed": len(failed)},
        "counts_by_fault": dict(sorted(total.items())),
        "splits": splits,
        # SHA-256 and size of each finished shard: checked by a rerun and by the trainer before they read it
        "shard_checksums": {s.name: summaries[s.name]["checksum"] for s in plan.shards
                            if "checksum" in summaries.get(s.name, {})},
        "failed_samples": failed,
        "schema": [{"name": f.name, "type": str(f.type), "description": COLUMN_DOCS.get(f.name, "")}
                   for f in stored_schema(grid)],
        "seeding": "sample i: simulator seed = SeedSequence(seed, spawn_key=(i,)).generate_state(1, uint64)[0] >> 1; "
                   "each randomised option from SeedSequence(seed, spawn_key=(i, 0, k)), k its stream in "
                   "acbb_sim.options.OPTIONS; a background segment "  # its old path, kept: dataset_info.json unchanged
                   "(hybrid grids) from SeedSequence(seed, spawn_key=(i, 1)); split shuffle from SeedSequence(seed)",
        "notes": list(plan.notes),
        "conditions": [c.as_dict() for c in plan.conditions],
        "grid": grid.to_dict(),
        # the training keys the grid recommends (its realism profile's and its own `training:`), which
        # `acbb train` applies under --config and --set
        "training": dict(grid.training),
    }


def _size_category(n: int) -> str:
    for limit, label in ((1_000, "n<1K"), (10_000, "1K<n<10K"), (100_000, "10K<n<100K"),
                         (1_000_000, "100K<n<1M"), (10_000_000, "1M<n<10M")):
        if n < limit:
            return label
    return "10M<n<100M"


_CARD = Template("""\
---
$front_matter---

# $dataset_id

Synthetic vibration of a ball bearing ($bearing, model `$model`) simulated with
acbb-sim $version, the physics-based fault model of Qin, Li, Cao & Chen,
*A fault dynamic model of high-speed angular contact ball bearings*, Mechanism and Machine Theory 143 (2020)
103627, with the paper's errors corrected.

$description

State: **$state** ($shards_done of $shards_total shards, $written of $planned samples written, $failed failed).

## Contents

One row per sample: the signals $channels at $fs_hz Hz for $duration_s s, the class label `fault`
(healthy, outer_race, inner_race, ball), the defect and the operating condition, and the characteristic
frequencies. Splits are assigned by condition (grouped by $group_by), so no condition appears in two splits.

| split | conditions | $fault_header |
|---|---|$fault_rule
$count_rows

$notes
## Loading

```python
import datasets
ds = datasets.load_dataset("path/to/this/folder")  # the card's features: `fault` a ClassLabel (0-3, named)
raw = datasets.load_dataset("parquet", data_dir="path/to/this/folder")  # the shards alone: `fault` as text

import pandas as pd
train = pd.read_parquet("path/to/this/folder/data", filters=[("split", "==", "train")])
```

## Columns

| column | type | meaning |
|---|---|---|
$column_rows

`fault` is stored as text; the front matter above declares it a `ClassLabel` ($class_names, in this order), so
`datasets.load_dataset("path/to/this/folder")` (the first form above) gives it as integers 0-3 with those names.

## Uses and limitations

Intended uses: training and testing fault classifiers (`fault`) and defect-size regressors (`defect_length_mm`)
before, or beside, measured data; studying what a model learns from physics that is known exactly (every row's
parameters are in its columns); teaching and benchmarking signal-processing methods (envelope analysis) against
ground truth.

Limitations: the signals are simulated, not measured. The model is a rigid inner ring on quasi-static balls with a
geometric defect drop; it has no housing or shaft dynamics beyond the random damped modes of the transfer path, no
lubricant film, no wear or spall growth, no thermal effects, and one defect per bearing. Noise, modulation and
transfer path are statistical stand-ins chosen by the grid, not a model of any particular machine, so absolute
levels and the accuracy a model reaches here say little about real recordings: score a model on measured data
(`acbb benchmark`) before trusting it. A dataset made without a noise floor (`noise.rms_m_s2` / `floor_rel` or
`realism: standard`) has healthy rows of near-zero level, separable by level alone. Not intended for safety-critical
decisions about a real machine.

## License

The data is released under the MIT license, the license of acbb-sim ($homepage).

## Citation

The physics is that of Qin, Li, Cao & Chen (2020), corrected; please cite the paper and acbb-sim:

```bibtex
$citation
```

## Reproducing

Every row holds every value that was drawn or set for it (its simulator `seed`, speed, defect angle, noise,
modulation, transfer path, solver settings), so

```bash
acbb simulate --from-row path/to/this/folder:SAMPLE_ID --out row.parquet
```

rebuilds any row bit for bit from its columns and the bearing's definition in `dataset_info.json` (a hybrid row
also reads its background recording, at the path listed there). The whole dataset is rebuilt bit for bit by
`generate-dataset --grid path/to/this/folder/dataset_info.json --out OUT` (the `grid` it holds is a grid file, of
grid SHA-256 `$grid_sha256`) with acbb-sim $version, whatever `--n-jobs` or backend.
""")


def _split_bytes(out: Path, info: dict) -> dict[str, int]:
    """Per split, the bytes of its rows in memory as Hugging Face ``datasets`` loads them (the card's
    ``dataset_info.splits[].num_bytes``): the Arrow size of each shard's table with ``fault`` as its int64 class id
    (the card's ClassLabel), read one row group at a time."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    sizes = {}
    for name, s in info["splits"].items():
        total = 0
        for shard in s["shards"]:
            f = pq.ParquetFile(out / DATA_DIR / shard)
            for rg in range(f.num_row_groups):
                t = f.read_row_group(rg)
                i = t.schema.get_field_index("fault")
                ids = pa.array([FAULTS.index(v) for v in t.column(i).to_pylist()], pa.int64())
                total += t.set_column(i, "fault", ids).nbytes
        sizes[name] = total
    return sizes


def _card(plan: Plan, info: dict, split_bytes: dict[str, int] | None = None) -> str:
    """The dataset card (README.md); ``split_bytes`` (:func:`_split_bytes`, a complete dataset's) adds the split
    sizes to its metadata."""
    import yaml

    grid = plan.grid
    splits = info["splits"]
    front = {
        "pretty_name": f"acbb-sim {grid.dataset_id}",
        "license": LICENSE,
        "task_categories": list(TASK_CATEGORIES),
        "tags": ["synthetic", "vibration", "bearing", "fault-diagnosis", "time-series", "time-series-classification"],
        "size_categories": [_size_category(plan.n_samples)],
        # the split sizes only once every shard is written: `datasets` checks them against the rows it reads
        "dataset_info": {"features": _card_features(grid),
                         **({"splits": [{"name": name, "num_bytes": split_bytes[name],
                                         "num_examples": splits[name]["samples_written"]} for name in splits]}
                            if split_bytes is not None else {})},
        "configs": [{"config_name": "default",
                     "data_files": [{"split": name, "path": f"{DATA_DIR}/{name}-*"} for name in splits]}],
    }
    faults = [f for f in FAULTS if f in grid.grid.fault]
    rows = []
    for name, s in splits.items():
        cells = " | ".join(str(s["counts_by_fault"].get(f, 0)) for f in faults)
        rows.append(f"| {name} | {s['conditions']} | {cells} |")
    notes = "".join(f"Note: {n}\n\n" for n in plan.notes)
    columns = "\n".join(f"| `{c['name']}` | {_cell(c['type'])} | {_cell(c['description'])} |"
                        for c in info["schema"])
    prog = info["progress"]
    return _CARD.substitute(
        front_matter=yaml.safe_dump(front, sort_keys=False), dataset_id=grid.dataset_id,
        bearing=grid.bearing.name, model=grid.model, version=__version__,
        description=grid.description.strip(), state=info["state"], shards_done=prog["shards_done"],
        shards_total=prog["shards_total"], written=prog["samples_written"], planned=prog["samples_planned"],
        failed=prog["samples_failed"], channels=", ".join(f"`{c}`" for c in grid.signal.channels),
        fs_hz=f"{grid.signal.fs_hz:g}", duration_s=f"{grid.signal.duration_s:g}",
        group_by=", ".join(grid.splits.group_by), fault_header=" | ".join(faults),
        fault_rule="---|" * len(faults), count_rows="\n".join(rows), notes=notes, column_rows=columns,
        class_names=", ".join(f"`{f}`" for f in FAULTS), homepage=HOMEPAGE,
        citation=Template(CITATION).substitute(version=__version__), grid_sha256=grid.fingerprint())


def _cell(text: str) -> str:
    """Text for one Markdown table cell: a ``|`` would end the cell."""
    return str(text).replace("|", "\\|").replace("\n", " ")


def _card_features(grid: GridConfig) -> list[dict]:
    """The card's ``dataset_info.features`` (Hugging Face YAML form), one per shard column: ``fault`` a
    ``ClassLabel`` of ``FAULTS`` in their order, the signals lists of float32, the rest their Arrow type."""
    import pyarrow as pa

    dtype = {pa.string(): "string", pa.int64(): "int64", pa.float64(): "float64", pa.float32(): "float32",
             pa.bool_(): "bool"}
    out = []
    for f in shard_schema(grid):
        if f.name == "fault":
            out.append({"name": f.name, "dtype": {"class_label": {"names": {str(i): n for i, n in enumerate(FAULTS)}}}})
        elif pa.types.is_list(f.type):
            out.append({"name": f.name, "list": dtype[f.type.value_type]})
        else:
            out.append({"name": f.name, "dtype": dtype[f.type]})
    return out


def _background_card(grid: GridConfig) -> str:
    """The card's section on a hybrid dataset's measured background: the protocol and every recording."""
    bg = grid.background
    if bg is None:
        return ""
    rows = "\n".join(f"| `{r.name}` | {r.speed_rpm:g} | {r.fs_hz:g} | {r.start_s:.4g}-{r.end_s:.4g} | `{r.sha256}` |"
                      for r in bg.recordings)
    return f"""
## Measured background (hybrid dataset)

Every sample lies on a segment of a measured healthy recording of manifest `{Path(bg.manifest).name}` (unit
{bg.units}), warped in time to the sample's speed{'' if bg.order_resample else ' (off: segments used as recorded)'},
with the simulated bearing vibration added so that the segment's RMS is {bg.floor_rel.low:g} to {bg.floor_rel.high:g}
times that of the grid's reference fault at the sample's condition. Healthy samples are the
segment alone{' plus the simulated healthy bearing' if bg.healthy_bearing else ''}. The columns `background_*`
say which recording, where, and at what level (`acbb simulate --from-row` rebuilds a whole row while these files are
at the paths listed in `dataset_info.json`). A model trained on this dataset must
not be scored on these time ranges of these files (`acbb benchmark` refuses):

| recording | speed [rpm] | fs [Hz] | time range [s] | SHA-256 of the file |
|---|---|---|---|---|
{rows}
"""


def _write_description(out: Path, plan: Plan, summaries: dict, state: str) -> dict:
    info = _info(plan, summaries, state)
    _atomic_write_text(out / INFO_FILE, json.dumps(info, indent=1) + "\n")
    split_bytes = _split_bytes(out, info) if state == "complete" else None
    _atomic_write_text(out / CARD_FILE, _card(plan, info, split_bytes) + _background_card(plan.grid))
    return info
