"""Plan `halt_offcentre` (or another planar-yaw rigid task) and replay it in MJX (or the C engine).

    PYTHONPATH=. python scripts/replay_offcentre.py [SCENARIO] [--engine mjx|c] [--out docs/offcentre]

Writes replay.png (plan against replay: forward and sideways velocity, spin, tip–object gap)
and summary.json (final state of both, whether contact was kept: the gap ≤ 1 mm at every step
from 20 ms after the planned first contact to 20 ms before the plan's end; and when the
replay touched).
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import jax
import matplotlib
import numpy as np

jax.config.update("jax_enable_x64", True)
matplotlib.use("Agg")
import matplotlib.pyplot as plt

from jaxto.planning.planner import Planner
from jaxto.studies.scenes import rigid_replay

KEPT = 1e-3          # m: the largest tip–object gap that counts as contact


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario", nargs="?", default="halt_offcentre")
    ap.add_argument("--engine", choices=("mjx", "c"), default="mjx")
    ap.add_argument("--out", default="docs/offcentre")
    a = ap.parse_args(argv)
    planner, params = Planner.from_scenario(a.scenario)
    plan = planner.solve(params)
    if plan.status != "converged":
        raise SystemExit(f"the plan did not converge ({plan.status})")
    sc, (q, qd, gap) = rigid_replay(plan, params, a.engine)
    t = np.arange(1, len(gap) + 1) * sc.timestep
    t_contact = plan.time[np.argmax(np.any(plan.traj["f"] != 0, axis=1)) - 1]
    window = (t > t_contact + 0.02) & (t <= plan.time[-1] - 0.02)
    touching = t[gap <= KEPT]
    tr = plan.traj
    end = np.searchsorted(t, plan.time[-1])
    summary = {"engine": a.engine, "plan_status": plan.status, "objective": plan.objective,
               "planned_final": {"velocity": tr["yd"][-1, :2].tolist(), "spin": float(tr["om"][-1, -1]),
                                 "yaw": float(tr["th"][-1, -1])},
               "replayed_final": {"velocity": qd[end, :2].tolist(), "spin": float(qd[end, 2]), "yaw": float(q[end, 2])},
               "max_gap_in_contact": float(np.max(gap[window])), "contact_kept": bool(np.all(gap[window] <= KEPT)),
               "planned_contact": [float(t_contact), float(plan.time[-1])],
               "replayed_contact": [float(touching.min()), float(touching.max())] if len(touching) else None}
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "summary.json").write_text(json.dumps(summary, indent=1))
    fig, ax = plt.subplots(4, 1, figsize=(6, 8), sharex=True)
    rows = ((tr["yd"][:, 1], qd[:, 1], "forward ẏ (m/s)"), (tr["yd"][:, 0], qd[:, 0], "sideways ẋ (m/s)"),
            (tr["om"][:, -1], qd[:, 2], "spin ω (rad/s)"))
    for axis, (p, r, label) in zip(ax, rows):
        axis.plot(plan.time, p, "o", ms=3, label="plan (knots)")
        axis.plot(t, r, label=f"replay ({a.engine})")
        axis.set_ylabel(label)
    ax[0].legend()
    ax[3].plot(t, 1e3 * gap)
    ax[3].axhline(1e3 * KEPT, ls=":", c="k")
    ax[3].set_ylabel("tip–object gap (mm, ≤ 50)")
    ax[3].set_xlabel("time (s)")
    fig.suptitle(f"{a.scenario}: box hit 1 cm off-centre, planned and replayed")
    fig.tight_layout()
    fig.savefig(out / "replay.png", dpi=110)
    print(json.dumps(summary))


if __name__ == "__main__":
    main()
