"""Why a solve did not converge, by the constraint groups named in options["row_labels"]."""
from __future__ import annotations

import numpy as np


def diagnose(sqp, st):
    """Where the SQP's point st fails: the largest violation per labelled constraint group, the worst
    group ("blocking"), and the groups of active inequalities and bounds by multiplier size."""
    labels = sqp.o["row_labels"]
    if not labels or st["d"] is None:
        return {}
    es, is_ = sqp._unscale
    d = st["d"]
    worst, active = {}, {}

    def add(table, names, values):
        for name, v in zip(np.asarray(names, dtype=object), values):
            if name is not None and v > table.get(name, 0.0):
                table[name] = float(v)

    add(worst, labels.get("eq", ()), np.abs(d["ce"]) / es)
    add(worst, labels.get("ineq", ()), np.maximum(d["ci"], 0) / is_)
    add(active, labels.get("ineq", ()), st["li"])
    if "bounds" in labels:
        add(active, np.asarray(labels["bounds"], dtype=object)[sqp.bounded], np.abs(st["lb"]))
    out = {"violation_by_group": worst,
           "active_groups": sorted((k for k, v in active.items() if v > 1e-9), key=lambda k: -active[k])}
    if worst and max(worst.values()) > sqp.o["feasibility_tol"]:
        out["blocking"] = max(worst, key=worst.get)
    return out
