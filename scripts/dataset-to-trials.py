#!/usr/bin/env python3
"""Writes an exploration dataset (for example `taxel affordance synth`'s) as a lab keeps its
explorations on disk: one folder per trial with image.png and a record (record.json, or
record.csv for every third trial), and the episode's ground-truth masks in its first trial.
`taxel affordance import` reads this layout back; examples/explorations/ was made with it:

    taxel affordance synth --out /tmp/s --objects 2 --explorations 4 --seed 3
    scripts/dataset-to-trials.py /tmp/s examples/explorations
"""
import csv
import glob
import json
import os
import sys

import pyarrow.parquet as pq

source, out = sys.argv[1:3]
table = pq.read_table(sorted(glob.glob(os.path.join(source, "data", "**", "*.parquet"), recursive=True)))
masks = [c for c in table.column_names if c.startswith("region.")]
for row in table.to_pylist():
    trial = os.path.join(out, f"object{row['object_id']}-config{row['config']}-{row['frame_index']:02d}")
    os.makedirs(trial, exist_ok=True)
    with open(os.path.join(trial, "image.png"), "wb") as f:
        f.write(row["observation.image"]["bytes"])
    if row["frame_index"] == 0:
        for column in masks:
            with open(os.path.join(trial, column.replace(".", "_") + ".png"), "wb") as f:
                f.write(row[column]["bytes"])
    record = {
        "object_id": row["object_id"], "shape": row["shape"], "config": row["config"], "order": row["frame_index"],
        "point": row["action"], "action": row["action_type"], "success": row["success"],
        "tactile": [round(v, 6) for v in row["observation.tactile"]], "ft": [round(v, 6) for v in row["observation.ft"]],
        "why": row["why"],
    }
    if row["frame_index"] % 3 == 2:
        # CSV: lists as numbers separated by spaces, booleans as true/false.
        cell = lambda v: " ".join(str(x) for x in v) if isinstance(v, list) else str(v).lower() if isinstance(v, bool) else str(v)
        with open(os.path.join(trial, "record.csv"), "w", newline="") as f:
            w = csv.writer(f)
            w.writerow([k for k in record if k != "why"])
            w.writerow([cell(v) for k, v in record.items() if k != "why"])
    else:
        with open(os.path.join(trial, "record.json"), "w") as f:
            json.dump(record, f, indent=1)
