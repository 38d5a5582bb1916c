#!/usr/bin/env python3
"""A vision-only reference for an exploration dataset with object masks (for example
`taxel affordance synth`'s): how well success can be predicted from the object's shape, its
extent and the point's offset from the object's centroid alone, by the success rate of the
training explorations of the same shape and extent within 4 px of the same offset. It shows
how much of a test bed the image explains before touch is used, beside `taxel affordance cv`.

    .venv/bin/python scripts/affordance-knn-baseline.py DATASET [--folds 5]

Folds hold out episodes (the "seen" protocol: e % folds == fold); AUROC by scikit-learn.
"""
import argparse
import glob
import io
import os

import numpy as np
import pyarrow.parquet as pq
from PIL import Image
from sklearn.metrics import roc_auc_score

ap = argparse.ArgumentParser()
ap.add_argument("dataset")
ap.add_argument("--folds", type=int, default=5)
args = ap.parse_args()
rows = pq.read_table(sorted(glob.glob(os.path.join(args.dataset, "data", "**", "*.parquet"), recursive=True))).to_pylist()
episodes = {}
for r in rows:
    episodes.setdefault(r["episode_index"], []).append(r)
key, centre = {}, {}
for e, rs in episodes.items():
    mask = np.array(Image.open(io.BytesIO(rs[0]["region.object"]["bytes"]))) > 127
    ys, xs = np.nonzero(mask)
    key[e] = (rs[0]["shape"], int(xs.max() - xs.min()), int(ys.max() - ys.min()))
    centre[e] = np.array([xs.mean(), ys.mean()])
for action in ["grasp", "push_translate", "push_cw", "push_ccw"]:
    per_fold = []
    for fold in range(args.folds):
        train = [(e, r) for e in episodes if e % args.folds != fold for r in episodes[e] if r["action_type"] == action]
        test = [(e, r) for e in episodes if e % args.folds == fold for r in episodes[e] if r["action_type"] == action]
        base = np.mean([r["success"] for _, r in train]) if train else 0.0
        # The training explorations' offsets and outcomes, grouped by object key, computed once.
        groups = {}
        for e, r in train:
            groups.setdefault(key[e], []).append((np.array(r["action"]) - centre[e], r["success"]))
        groups = {k: (np.array([o for o, _ in v]), np.array([s for _, s in v], dtype=float)) for k, v in groups.items()}
        scores, labels = [], []
        for e, r in test:
            offsets, successes = groups.get(key[e], (np.zeros((0, 2)), np.zeros(0)))
            near = np.abs(offsets - (np.array(r["action"]) - centre[e])).max(axis=1) <= 4 if len(offsets) else np.zeros(0, bool)
            scores.append(successes[near].mean() if near.any() else base)
            labels.append(r["success"])
        if 0 < sum(labels) < len(labels):
            per_fold.append(roc_auc_score(labels, scores))
    if per_fold:
        print(f"{action:15s} AUROC {np.mean(per_fold):.3f} ± {np.std(per_fold, ddof=1) if len(per_fold) > 1 else 0:.3f} over {len(per_fold)} folds")
