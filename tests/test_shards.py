"""``acbb_sim.dataset.shards``: what the metadata of every shard says."""

import json

import pyarrow.parquet as pq


def test_shard_metadata_describes_the_dataset_not_the_shard(small):
    out, info = small
    metas = [pq.read_schema(p).metadata for p in sorted((out / "data").glob("*.parquet"))]
    assert len(metas) >= 2
    dataset = [json.loads(m[b"acbb_dataset"]) for m in metas]
    assert all(d == dataset[0] for d in dataset)  # the same in every shard
    d = dataset[0]
    assert d["dataset_id"] == "newcomer" and d["grid_sha256"] == info["grid_sha256"] and d["license"] == "mit"
    assert d["samples_planned"] == info["progress"]["samples_planned"] and "sample_ids" not in d
    shards = [json.loads(m[b"acbb_shard"]) for m in metas]
    assert sorted(s["file"] for s in shards) == sorted(p.name for p in (out / "data").glob("*.parquet"))
