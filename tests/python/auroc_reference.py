"""scikit-learn's roc_auc_score and roc_curve of a CSV's score and label columns, as JSON:
the reference `taxel auroc` is compared with."""
import json
import sys

import numpy as np
from sklearn.metrics import roc_auc_score, roc_curve

path, score, label = sys.argv[1:4]
data = np.genfromtxt(path, delimiter=",", names=True, dtype=None, encoding="utf-8")
y, s = data[label].astype(int), data[score].astype(float)
fpr, tpr, thresholds = roc_curve(y, s)
print(json.dumps({
    "auroc": float(roc_auc_score(y, s)),
    "fpr": fpr.tolist(),
    "tpr": tpr.tolist(),
    # The first threshold is +inf, which JSON cannot hold.
    "thresholds": [None if np.isinf(t) else float(t) for t in thresholds],
}))
