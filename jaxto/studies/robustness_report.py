"""What `jaxto robustness --out DIR` writes: per-rollout and per-spread CSV, and PNG figures of them."""
from __future__ import annotations

import os

import numpy as np

from jaxto import figures
from jaxto.studies.baselines import METHODS

COLORS = {"aware": "C0", "agnostic": "C3", "compliance": "C2", "nominal_aware": "C7"}
LABELS = {"aware": "impact-aware", "agnostic": "impact-agnostic", "compliance": "compliance-only",
          "nominal_aware": "impact-aware, nominal plan"}


def write_all(out, summaries, rows):
    """Create the folder `out` and write rollouts.csv, methods.json, spreads.csv, summary.json,
    epsilon.png (the widest spread) and, with several spreads, spread.png into it.

    summaries: `Study.run`'s summary per spread; rows: its per-rollout outcomes per spread
    ("epsilon" (S,), and per method name → (S,) arrays)."""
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
    figures.write_csv(os.path.join(out, "rollouts.csv"), cols, figures.DECIMALS)
    figures.write_json(os.path.join(out, "methods.json"), dict(enumerate(names)), indent=None)
    figures.write_csv(os.path.join(out, "spreads.csv"), {"spread": [s["spread"] for s in summaries], **{
        f"{m}_{k}": [s[m][k] if k in s[m] else s[m]["peak_force"][k] for s in summaries]
        for m in names for k in ("success_rate", "contact_lost_rate", "halted_rate", "p50", "p95", "max")}},
        figures.DECIMALS)
    figures.write_json(os.path.join(out, "summary.json"), summaries)

    widest = int(np.argmax([s["spread"] for s in summaries]))
    r = rows[widest]
    fig, ax = figures.subplots(1, 3, figsize=(13, 3.6))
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
    figures.save(fig, os.path.join(out, "epsilon.png"))

    if len(summaries) > 1:
        sp = [s["spread"] * 100 for s in summaries]
        fig, ax = figures.subplots(1, 2, figsize=(10, 3.6))
        for m in names:
            ax[0].plot(sp, [s[m]["success_rate"] for s in summaries], "o-", color=COLORS[m], label=LABELS[m])
            ax[1].semilogy(sp, [s[m]["peak_force"]["p95"] for s in summaries], "o-", color=COLORS[m], label=LABELS[m])
            ax[1].semilogy(sp, [s[m]["peak_force"]["p50"] for s in summaries], ":", color=COLORS[m])
        ax[0].set(xlabel="spread ±S [%]", ylabel="success rate", ylim=(-0.03, 1.03), title="success against spread")
        ax[1].set(xlabel="spread ±S [%]", ylabel="peak force [N] (solid p95, dotted p50)", title="peak force against spread")
        for a in ax:
            a.grid(alpha=0.3)
        ax[0].legend(fontsize=7)
        figures.save(fig, os.path.join(out, "spread.png"))
