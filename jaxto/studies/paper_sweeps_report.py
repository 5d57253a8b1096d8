"""What `jaxto reproduce` writes of the paper's halt-push sweeps: paper_sweeps.png, paper_sweeps.csv and a Markdown table."""
from __future__ import annotations

import os

import numpy as np

from jaxto import figures

SWEEPS = (("workspace", "workspace limit w [m] (y* = 0.8 m)"), ("desired_position", "desired position y* [m] (w = 0.5 m)"))
LABELS = {"canonical": "canonical formulation", "paper": "paper variant"}
CSV_COLUMNS = ("variant", "sweep", "value", "published_alpha_deformation", "alpha_deformation", "alpha_restitution",
               "peak_force", "contact_duration", "status")


def _alpha(table):
    """α_−1 per point, NaN where the solve did not converge."""
    return np.array([a if s == "converged" else np.nan for a, s in zip(table["alpha_deformation"], table["status"])])


def figure(out, summary, curves):
    """paper_sweeps.png (α_−1 over both sweeps, ours against the published values; the paper variant's force
    profiles) and paper_sweeps.csv (one row per variant and point) in the folder `out`.

    summary, curves: `paper_sweeps.sweeps`'s."""
    fig, ax = figures.subplots(2, 2, figsize=(10, 7))
    for col, (key, xlabel) in enumerate(SWEEPS):
        a = ax[0, col]
        for name, style in (("canonical", "s--"), ("paper", "o-")):
            t = summary[name][key]
            a.plot(t[key], _alpha(t), style, label=LABELS[name])
        pub = [(v, p) for v, p in zip(summary["paper"][key][key], summary["paper"][key]["published_alpha_deformation"])
               if p is not None]
        a.plot(*zip(*pub), "kx", ms=10, mew=2, label="the paper")
        a.set(xlabel=xlabel, ylabel="α−1 [1/s]")
        a.grid(alpha=0.3), a.legend(fontsize=8)
        b = ax[1, col]
        for v, p in zip(summary["paper"][key][key], curves["paper"][key]):
            if p.status == "converged":
                b.plot(p.time - p.contact_start, p.normal_force, marker=".", ms=3, label=f"{v:g} m: α−1 = {p.alpha[-1]:.2f}")
        b.set(xlabel="time from first contact [s]", ylabel="planned n·f [N] (paper variant)")
        b.grid(alpha=0.3), b.legend(fontsize=8)
    figures.save(fig, os.path.join(out, "paper_sweeps.png"))
    cols = {k: [] for k in CSV_COLUMNS}
    for name in summary:
        for key, _ in SWEEPS:
            t = summary[name][key]
            for i, v in enumerate(t[key]):
                pub = t["published_alpha_deformation"][i]
                row = {"variant": name, "sweep": key, "value": v, "published_alpha_deformation": "" if pub is None else pub,
                       **{k: round(t[k][i], 4) for k in CSV_COLUMNS[4:-1]}, "status": t["status"][i]}
                for k in CSV_COLUMNS:
                    cols[k].append(row[k])
    figures.write_csv(os.path.join(out, "paper_sweeps.csv"), cols)


def table(summary) -> str:
    """The Markdown table of both sweeps: per point the paper's α_−1 and, per variant, α_−1, α_+1, the
    planned peak force and the contact duration ("infeasible" etc. where a solve did not converge; "not
    planned" where the canonical sweep lacks the variant's point)."""
    head = ("| sweep | the paper α−1 | canonical α−1 / α+1 | canonical peak, contact | "
            "variant α−1 / α+1 | variant peak, contact |\n|---|---|---|---|---|---|\n")
    lines = []
    for key, label in (("workspace", "w = {:g} m"), ("desired_position", "y* = {:g} m")):
        c, p = summary["canonical"][key], summary["paper"][key]
        for i, v in enumerate(p[key]):
            pub = p["published_alpha_deformation"][i]
            cells = [label.format(v), "—" if pub is None else f"{pub:.2f}"]
            for t in (c, p):
                j = t[key].index(v) if v in t[key] else None
                if j is None:
                    cells += ["not planned", "—"]
                elif t["status"][j] != "converged":
                    cells += [t["status"][j], "—"]
                else:
                    cells += [f"{t['alpha_deformation'][j]:.2f} / {t['alpha_restitution'][j]:.1f}",
                              f"{t['peak_force'][j]:.1f} N, {t['contact_duration'][j]:.2f} s"]
            lines.append("| " + " | ".join(cells) + " |")
    return head + "\n".join(lines) + "\n"
