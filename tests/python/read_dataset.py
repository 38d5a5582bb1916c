"""Reads a taxel dataset with pyarrow, pandas, polars, DuckDB and Hugging Face `datasets` (the
loader LeRobot builds its hf_dataset with), as they are, and prints what each saw as JSON, for
tests/cli_datasets.rs to compare with the fixture's truth."""
import glob
import json
import os
import sys
import tempfile

os.environ.setdefault("HF_HUB_OFFLINE", "1")
os.environ.setdefault("HF_DATASETS_CACHE", tempfile.mkdtemp(prefix="taxel-hf-"))
import datasets  # noqa: E402
import numpy as np  # noqa: E402

import duckdb
import pandas as pd
import polars as pl
import pyarrow.parquet as pq

root = sys.argv[1]
data = f"{root}/data/*/*.parquet"

table = pq.read_table(f"{root}/data/chunk-000/file-000.parquet")
state = table.column("observation.state").combine_chunks()
tasks = pd.read_parquet(f"{root}/meta/tasks.parquet")
episodes = pl.read_parquet(f"{root}/meta/episodes/chunk-000/file-000.parquet")
frames = pl.read_parquet(data)
con = duckdb.connect()
duck = con.sql(f"SELECT COUNT(*), SUM(\"next.reward\"), COUNT(DISTINCT episode_index) FROM read_parquet('{data}')").fetchall()[0]

hf = datasets.load_dataset("parquet", data_files=sorted(glob.glob(data)), split="train")
first_image = hf[0]["observation.images.wrist"]
hf_np = hf.with_format("numpy")

print(json.dumps({
    "hf_datasets": {
        "rows": hf.num_rows,
        "image_feature": type(hf.features["observation.images.wrist"]).__name__,
        "state_feature": str(hf.features["observation.state"]),
        "first_image": [first_image.size[0], first_image.size[1], first_image.mode],
        "state_sum": float(np.asarray(hf_np["observation.state"], dtype=np.float64).sum()),
        "done_sum": int(np.asarray(hf_np["next.done"]).sum()),
    },
    "pyarrow": {
        "rows": table.num_rows,
        "state_type": str(table.schema.field("observation.state").type),
        "state_sum": float(sum(sum(r) for r in state.to_pylist())),
        "image_fields": [f.name for f in table.schema.field("observation.images.wrist").type],
    },
    "pandas_tasks": {"index_name": tasks.index.name, "tasks": list(tasks.index), "task_index": tasks["task_index"].tolist()},
    "polars": {"frames": frames.height, "episodes": episodes.height, "sources": episodes["source"].to_list() if "source" in episodes.columns else None,
                "reward_sum": float(frames["next.reward"].sum())},
    "duckdb": {"frames": duck[0], "reward_sum": float(duck[1]), "episodes": duck[2]},
}))
