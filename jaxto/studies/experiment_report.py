"""Figures and CSV of `jaxto experiment --out DIR`: the paper's experiment plots, and the open/closed-loop curves."""
from __future__ import annotations

import os

import numpy as np

from jaxto import figures
from jaxto.studies.baselines import COMPLIANCE_STIFFNESS
from jaxto.studies.experiment_study import BOUND


def write_runs(out, runs):
    """Create the folder `out` and write experiment_{speed}.csv per run, summary.json, force.png (every
    speed: the contact force at every physics step, the first touch marked with its force and closing
    speed) and positions.png (the fastest) into it; runs: [(summary, curves)] of `Experiment.run`."""
    os.makedirs(out, exist_ok=True)
    for s, c in runs:
        every = int(round(0.01 / (c["time"][1] - c["time"][0])))       # the force sensor at 100 Hz
        figures.write_csv(os.path.join(out, f"experiment_{s['speed']:.2f}.csv"),
                          {"time": c["time"], "force": c["force"], "baseline_force": c["baseline_force"],
                           "planned_force": c["planned_force"], "object_face": c["object_face"], "ee": c["ee"],
                           "sensor_100hz": np.isin(np.arange(len(c["time"])), np.arange(every - 1, len(c["time"]), every))})
    figures.write_json(os.path.join(out, "summary.json"), [s for s, _ in runs])
    fig, axes = figures.subplots(1, len(runs), figsize=(5.5 * len(runs), 3.6), squeeze=False)
    for ax, (s, c) in zip(axes[0], runs):
        t = c["time"]
        ax.plot(t, c["baseline_force"], color="tab:red", lw=1, label=f"compliance K = {COMPLIANCE_STIFFNESS:g} (peak {s['baseline_peak_force']:.0f} N)")
        ax.plot(t, c["force"], color="tab:blue", lw=1.2, label=f"impact-aware (peak {s['peak_force']:.1f} N)")
        ax.plot(t, c["planned_force"], color="k", ls="--", lw=1, label=f"planned (peak {s['planned_peak_force']:.1f} N)")
        if (touch := s.get("first_touch")) is not None:
            ax.plot([touch["time"]], [touch["force"]], "v", color="tab:blue", ms=7,
                    label=f"first touch: {touch['force']:.1f} N at {1e3 * touch['closing_speed']:.1f} mm/s closing")
        ax.set_yscale("symlog", linthresh=20)
        ax.set_yticks([0, 10, 20, 50, 100, 200, 500, 1000, 2000])
        ax.set_yticklabels(["0", "10", "20", "50", "100", "200", "500", "1000", "2000"])
        ax.set(xlabel="time [s]", ylabel="contact force [N] (every physics step)",
               title=f"{s['speed']:.2f} m/s" + (f", re-planning {s['replan_hz']:g} Hz" if s["replan_hz"] else ", open loop"))
        ax.legend(fontsize=7)
    figures.save(fig, os.path.join(out, "force.png"))
    s, c = max(runs, key=lambda r: r[0]["speed"])
    fig, ax = figures.subplots(figsize=(6, 3.6))
    ax.plot(c["time"], c["object_face"], label="object (face)")
    ax.plot(c["time"], c["ee"], label="end-effector")
    ax.plot(c["sample_time"], c["sample_object"] + (c["object_face"][0] - c["object"][0]), ".", ms=2,
            color="gray", label="tracked (100 Hz, face)")
    ax.set(xlabel="time [s]", ylabel="position along the motion [m]", title=f"positions at {s['speed']:.2f} m/s")
    ax.legend(fontsize=8)
    figures.save(fig, os.path.join(out, "positions.png"))


def write_study(out, summaries, rows):
    """Create the folder `out` and write study.json, study_{spread}.csv per spread and replan.png (peak
    and first-touch force against ε at the last spread with BOUND × the planned peak; halted, contact kept
    and within that bound against ε; the share so against the spread) into it.

    summaries, rows: `experiment_study.compare`'s (summary, rows) per spread."""
    os.makedirs(out, exist_ok=True)
    figures.write_json(os.path.join(out, "study.json"), summaries)
    for s, r in zip(summaries, rows):
        figures.write_csv(os.path.join(out, f"study_{s['spread']:.2f}.csv"),
                          {"epsilon": r["epsilon"], **{f"{m}_{k}": r[m][k] for m in ("open_loop", "replan") for k in r[m]}})
    fig, axes = figures.subplots(1, 3, figsize=(15, 3.6))
    r, s = rows[-1], summaries[-1]
    for m, color in (("open_loop", "tab:red"), ("replan", "tab:blue")):
        axes[0].plot(r["epsilon"], r[m]["peak_force"], "o-", ms=3, color=color, label=f"{m.replace('_', ' ')}: peak")
        axes[0].plot(r["epsilon"], r[m]["first_touch_force"], "v", ms=5, mfc="none", color=color,
                     label=f"{m.replace('_', ' ')}: first touch")
        within = r[m]["halted"] & ~r[m]["contact_lost"] & (r[m]["peak_force"] <= BOUND * r[m]["planned_peak_force"])
        axes[1].plot(r["epsilon"], within.astype(float), "o", ms=4, color=color, label=m.replace("_", " "))
        axes[2].plot([q["spread"] for q in summaries], [q[m]["within_bound_rate"] for q in summaries], "o-", color=color,
                     label=m.replace("_", " "))
    axes[0].plot(r["epsilon"], BOUND * r["replan"]["planned_peak_force"], "k--", lw=1, label=f"{BOUND:g} × planned (re-planning)")
    axes[0].set(xlabel="velocity-estimation error ε", ylabel="force [N]", yscale="log",
                title=f"{s['speed']:.2f} m/s, re-planning {s['replan_hz']:g} Hz")
    axes[1].set(xlabel="velocity-estimation error ε", ylabel=f"halted, peak within {BOUND:g} × planned", ylim=(-0.1, 1.1))
    axes[2].set(xlabel="spread S (ε over ±S)", ylabel=f"share within {BOUND:g} × planned", ylim=(-0.05, 1.05))
    for ax in axes:
        ax.legend(fontsize=8)
    figures.save(fig, os.path.join(out, "replan.png"))
