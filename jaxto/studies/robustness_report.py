"""What `jaxto robustness --out DIR` writes: per-rollout and per-spread CSV, and PNG figures of them."""
from __future__ import annotations

import json
import os

import numpy as np

from jaxto.studies.reproduce_report import DPI, write_csv
from jaxto.studies.robustness import METHODS

COLORS = {"aware": "C0", "agnostic": "C3", "compliance": "C2", "nominal_aware": "C7"}
LABELS = {"aware": "impact-aware", "agnostic": "impact-agnostic", "compliance": "compliance-only",
          "nominal_aware": "impact-aware, nominal plan"}


def write_all(out, summaries, rows):
    """summaries: one JSON-contract dict per spread; rows: the per-rollout outcomes of each spread."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    os.makedirs(out, exist_ok=True)
    names = [m for m in (*METHODS, "nominal_aware") if any(m in s for s in summaries)]
    summaries = [{"nominal_aware": s["aware"], **s} for s in summaries]     # nominal chosen: the same plan
    rows = [{"nominal_aware": r["aware"], **r} for r in rows]
    cols = {k: [] for k in ("spread", "method", "epsilon", "peak_force", "success", "contact_lost", "halted", "diverged")}
    for s, r in zip(summaries, rows):
        for m in names:
            n = len(r["epsilon"])
            cols["spread"] += [s["spread"]] * n
            cols["method"] += [names.index(m)] * n
            cols["epsilon"] += list(r["epsilon"])
            for k in ("peak_force", "success", "contact_lost", "halted", "diverged"):
                cols[k] += list(np.asarray(r[m][k], np.float64))
    write_csv(os.path.join(out, "rollouts.csv"), cols)
    with open(os.path.join(out, "methods.json"), "w") as fh:
        json.dump(dict(enumerate(names)), fh)
    write_csv(os.path.join(out, "spreads.csv"), {"spread": [s["spread"] for s in summaries], **{
        f"{m}_{k}": [s[m][k] if k in s[m] else s[m]["peak_force"][k] for s in summaries]
        for m in names for k in ("success_rate", "contact_lost_rate", "halted_rate", "p50", "p95", "max")}})
    with open(os.path.join(out, "summary.json"), "w") as fh:
        json.dump(summaries, fh, indent=1)

    widest = int(np.argmax([s["spread"] for s in summaries]))
    r = rows[widest]
    fig, ax = plt.subplots(1, 3, figsize=(13, 3.6))
    order = np.argsort(r["epsilon"])
    for m in names:
        e, o = r["epsilon"][order] * 100, r[m]
        ax[0].plot(e, np.asarray(o["success"])[order] + 0.02 * names.index(m), ".-", color=COLORS[m], label=LABELS[m])
        ax[1].semilogy(e, np.asarray(o["peak_force"])[order], ".-", color=COLORS[m], label=LABELS[m])
        ax[2].hist(np.log10(np.maximum(o["peak_force"], 1e-3)), bins=30, alpha=0.5, color=COLORS[m], label=LABELS[m])
    ax[0].set(xlabel="ε [%] (true = estimated speed × (1 + ε))", ylabel="success (0/1)", title="success against ε")
    ax[1].set(xlabel="ε [%]", ylabel="peak contact force [N]", title="peak force against ε")
    ax[2].set(xlabel="log10 peak force [N]", ylabel="rollouts", title=f"peak forces, ±{summaries[widest]['spread']:.0%}")
    for a in ax:
        a.grid(alpha=0.3)
    ax[1].legend(fontsize=7)
    _save(fig, out, "epsilon.png")

    if len(summaries) > 1:
        sp = [s["spread"] * 100 for s in summaries]
        fig, ax = plt.subplots(1, 2, figsize=(10, 3.6))
        for m in names:
            ax[0].plot(sp, [s[m]["success_rate"] for s in summaries], "o-", color=COLORS[m], label=LABELS[m])
            ax[1].semilogy(sp, [s[m]["peak_force"]["p95"] for s in summaries], "o-", color=COLORS[m], label=LABELS[m])
            ax[1].semilogy(sp, [s[m]["peak_force"]["p50"] for s in summaries], ":", color=COLORS[m])
        ax[0].set(xlabel="spread ±S [%]", ylabel="success rate", ylim=(-0.03, 1.03), title="success against spread")
        ax[1].set(xlabel="spread ±S [%]", ylabel="peak force [N] (solid p95, dotted p50)", title="peak force against spread")
        for a in ax:
            a.grid(alpha=0.3)
        ax[0].legend(fontsize=7)
        _save(fig, out, "spread.png")


def _save(fig, out, name):
    import matplotlib.pyplot as plt
    fig.tight_layout()
    fig.savefig(os.path.join(out, name), dpi=DPI)
    plt.close(fig)
