"""Compare the robust options of `jaxto robustness` from the summaries its `--out` folders hold.

    python scripts/robust_options.py docs/robustness/{progress,time}_{select,upper,formulation} \
        --out docs/robustness/options.png

Each folder is one run (one --playback, one --robust) over the same spreads; the nominal plan is
the run's `nominal_aware`, the baselines its `agnostic` and `compliance`. Prints two Markdown tables,
success rate · peak force p50/p95/max [N], and per plan objective · contact duration [s] · the
largest |c̈| of the plan time-scaled to the fastest speed of the spread over a_max (what the
progress playback asks of the robot), and draws success and p95 peak force against the spread.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt

A_MAX = 10.0          # halt's robot.max_acceleration


def load(folder):
    """(playback, option name, summaries); a run with --robust none is named by its folder (P_NAME)."""
    runs = json.loads((Path(folder) / "summary.json").read_text())
    name = runs[0]["robust"] if runs[0]["robust"] != "none" else Path(folder).name.split("_", 1)[-1]
    return runs[0]["playback"], name, runs


def cell(m):
    f = m["peak_force"]
    return f"{m['success_rate']:.2f} · {f['p50']:.0f}/{f['p95']:.0f}/{f['max']:.0f}"


def cost(m, spread, planned_for):
    """J · contact [s] · the largest |c̈| of the plan time-scaled to the fastest speed, over a_max
    (progress playback: rate s = (1 + spread) / (1 + the speed factor it was planned for))."""
    out = f"{m['objective']:.3f} · {m['contact_duration']:.2f}"
    if planned_for and "alpha" in m:
        out += f" (at the estimate {at_estimate(m, planned_for):.3f})"
    if "max_acceleration" in m:
        out += f" · {m['max_acceleration'] * ((1 + spread) / (1 + planned_for)) ** 2 / A_MAX:.2f}"
    return out


def at_estimate(m, planned_for):
    """The objective of a plan for the speed factor 1 + planned_for when progress playback meets an
    object at the estimate: the plan slowed by s = 1 / (1 + planned_for), so α × s, accelerations and
    forces × s², durations / s, J(s) = Σ (−l) α_l s + s³ (J − Σ (−l) α_l) (halt's weights: w_α = 1, w_T = 0)."""
    s = 1.0 / (1.0 + planned_for)
    stiff = sum(-int(st) * a for st, a in m["alpha"].items())
    return stiff * s + s**3 * (m["objective"] - stiff)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folders", nargs="+")
    ap.add_argument("--out", help="PNG of success and p95 peak force against the spread")
    args = ap.parse_args(argv)
    runs = [load(f) for f in args.folders]
    spreads = [s["spread"] for s in runs[0][2]]
    table = {(pb, r): {s["spread"]: {"nominal_aware": s["aware"], **s} for s in data} for pb, r, data in runs}
    cols = []
    for playback in dict.fromkeys(pb for pb, _, _ in runs):
        mine = [r for pb, r, _ in runs if pb == playback]
        part = ([(f"nominal, {playback}", playback, mine[0], "nominal_aware")]
                + [(f"{r}, {playback}", playback, r, "aware") for r in mine]
                + [(f"agnostic, {playback}", playback, mine[0], "agnostic")]
                + ([("compliance-only", playback, mine[0], "compliance")] if not cols else []))
        cols += part
        print("| spread | " + " | ".join(c[0] for c in part) + " |")
        print("|---" * (len(part) + 1) + "|")
        for s in spreads:
            print(f"| ±{s:.0%} | " + " | ".join(cell(table[(pb, r)][s][m]) for _, pb, r, m in part) + " |")
        print()
    plans = [c for c in cols if c[3] in ("aware", "nominal_aware") and c[1] == cols[0][1]]
    print("| spread | " + " | ".join(c[0].split(",")[0] for c in plans) + " |")
    print("|---" * (len(plans) + 1) + "|")
    for s in spreads:
        row = [table[(pb, r)][s] for _, pb, r, _ in plans]
        print(f"| ±{s:.0%} | " + " | ".join(
            cost(d[m], s, d["selection"]["planned_for"] if m == "aware" and "selection" in d else 0.0)
            for d, (_, _, _, m) in zip(row, plans)) + " |")
    if args.out:
        plot(args.out, cols, table, spreads)


def plot(out, cols, table, spreads):
    """Success against the spread for each playback, and p95 peak force (one colour per option)."""
    playbacks = list(dict.fromkeys(c[1] for c in cols))
    names = list(dict.fromkeys(c[0].split(",")[0] for c in cols))
    fig, ax = plt.subplots(1, len(playbacks) + 1, figsize=(5 * (len(playbacks) + 1), 3.8))
    x = np.multiply(spreads, 100)
    for name, pb, r, m in cols:
        k = names.index(name.split(",")[0])
        rate = [table[(pb, r)][s][m]["success_rate"] for s in spreads]
        p95 = [table[(pb, r)][s][m]["peak_force"]["p95"] for s in spreads]
        style = dict(color=f"C{k}", ls="-" if pb == playbacks[0] else "--", marker="o", ms=3)
        ax[playbacks.index(pb)].plot(x, np.add(rate, 0.006 * k), label=name.split(",")[0], **style)
        ax[-1].semilogy(x, p95, label=name, **style)
    for a, pb in zip(ax, playbacks):
        a.set(xlabel="spread ±S [%]", ylabel="success rate (options offset by 0.006)", ylim=(-0.03, 1.08), title=f"success, {pb} playback")
        a.legend(fontsize=7)
    ax[-1].set(xlabel="spread ±S [%]", ylabel="p95 peak force [N]",
               title=f"peak force (solid: {playbacks[0]}, dashed: {', '.join(playbacks[1:])})")
    for a in ax:
        a.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
