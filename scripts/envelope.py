"""Reliability across the user envelope (docs/known-issues.md): jaxto's planner against CasADi + IPOPT on seeded random tasks.

    python scripts/envelope.py [--scenario halt halt_push] [-n 30] [--seed 0] [--json FILE]

Each task draws mass 5–30 kg, speed 0.3–0.9 m/s (along +y), a workspace 0.5–1.0 m long along
the motion (its low end 0.15–0.35 m, the end-effector starting 20–80 % of the way along it),
desired force 15–40 N and acceleration limit 5–15 m/s²; `halt_push` also a goal y* whose
contact point lies 0.05–0.15 m past the workspace's low end (reachable by pushing back).
Both solvers start from their default initial guess.  Prints one row per task and a summary:
converged, agreeing with IPOPT's objective to 1e-6 relative, failures by status, and the
tasks IPOPT also finds infeasible.
"""
from __future__ import annotations

import argparse
import copy
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))

from jaxto.planning.planner import Planner
from jaxto.problem import scenario

IPOPT_SOLVED = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
IPOPT_INFEASIBLE = ("Infeasible_Problem_Detected", "Restoration_Failed")


def sample(name: str, rng) -> tuple[dict, dict]:
    """(raw scenario dict, the drawn figures) of one random task of the envelope."""
    raw = copy.deepcopy(scenario.read(name))
    lo = rng.uniform(0.15, 0.35)
    length = rng.uniform(0.5, 1.0)
    task = dict(mass=rng.uniform(5, 30), speed=rng.uniform(0.3, 0.9), lo=lo, hi=lo + length,
                c0=lo + rng.uniform(0.2, 0.8) * length, f_d=rng.uniform(15, 40), a_max=rng.uniform(5, 15))
    raw["object"]["mass"] = task["mass"]
    raw["initial"]["velocity"] = [0.0, task["speed"], 0.0]
    raw["initial"]["ee_position"] = [0.0, task["c0"], 0.0]
    raw["robot"]["workspace_lo"][1], raw["robot"]["workspace_hi"][1] = lo, lo + length
    raw["robot"]["max_acceleration"] = task["a_max"]
    raw["force"]["desired"] = ({"-1": task["f_d"], "1": task["f_d"]} if isinstance(raw["force"]["desired"], dict)
                               else task["f_d"])
    if "position" in raw.get("goal", {}):
        b = raw["object"].get("half_size", 0.1)
        task["y_goal"] = lo + rng.uniform(0.05, 0.15) - b
        raw["goal"]["position"] = [0.0, task["y_goal"], 0.0]
    return raw, task


def run_scenario(name: str, n: int, seed: int, options=None) -> list[dict]:
    import casadi_peer  # the peer only here: `sample` serves machines without CasADi

    rng = np.random.default_rng(seed)
    planner = None
    rows = []
    for k in range(n):
        raw, task = sample(name, rng)
        structure, params = scenario.parse(raw)
        if planner is None:
            planner = Planner(structure, params, options)
        plan = planner.solve(params)
        ref = casadi_peer.build(raw, expand=True).solve()
        rel = abs(plan.objective - ref["objective"]) / max(1.0, abs(ref["objective"]))
        rows.append(dict(scenario=name, task=k, **{key: round(v, 4) for key, v in task.items()},
                         status=plan.status, iterations=plan.iterations, objective=plan.objective,
                         seconds=plan.solve_seconds, violation=plan.constraint_violation,
                         blocking=plan.info.get("blocking"),
                         ipopt_status=ref["status"], ipopt_objective=ref["objective"], rel_diff=rel))
        r = rows[-1]
        print(f"{name:9s} {k:3d} M={task['mass']:5.1f} v={task['speed']:.2f} ws=[{task['lo']:.2f},{task['hi']:.2f}] "
              f"c0={task['c0']:.2f} fd={task['f_d']:4.1f} a={task['a_max']:4.1f} "
              f"{'y*=%.2f ' % task['y_goal'] if 'y_goal' in task else ''}| {r['status']:14s} it={r['iterations']:3d} "
              f"J={r['objective']:.8g} t={r['seconds']:.2f}s | ipopt {r['ipopt_status'][:22]:22s} "
              f"J={r['ipopt_objective']:.8g} rel={rel:.1e}{' blocking=' + str(r['blocking']) if r['blocking'] else ''}",
              flush=True)
    return rows


def summary(rows: list[dict]) -> dict:
    ipopt_ok = [r for r in rows if r["ipopt_status"] in IPOPT_SOLVED]
    ipopt_inf = [r for r in rows if r["ipopt_status"] in IPOPT_INFEASIBLE]
    fails = {}
    for r in rows:
        if r["status"] != "converged":
            fails.setdefault(r["status"], []).append(r["task"])
    return dict(tasks=len(rows), converged=sum(r["status"] == "converged" for r in rows),
                ipopt_solved=len(ipopt_ok),
                agree=sum(r["status"] == "converged" and r["rel_diff"] <= 1e-6 for r in ipopt_ok),
                ipopt_infeasible=[r["task"] for r in ipopt_inf],
                ours_on_ipopt_infeasible={r["task"]: r["status"] for r in ipopt_inf},
                not_converged=fails,
                disagree=[r["task"] for r in ipopt_ok if r["status"] == "converged" and r["rel_diff"] > 1e-6],
                median_seconds=float(np.median([r["seconds"] for r in rows])),
                median_iterations=float(np.median([r["iterations"] for r in rows])))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", nargs="+", default=["halt", "halt_push"])
    ap.add_argument("-n", type=int, default=30, help="tasks per scenario")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", help="write every row and the summaries to this file")
    ap.add_argument("--qp-eps", type=float, default=None, help="OSQP's tolerances in the SQP (default: the SQP's)")
    a = ap.parse_args(argv)
    options = None if a.qp_eps is None else {"qp_eps": a.qp_eps}
    t0 = time.perf_counter()
    out = {}
    for name in a.scenario:
        rows = run_scenario(name, a.n, a.seed, options)
        out[name] = dict(rows=rows, summary=summary(rows))
    for name in a.scenario:
        print(name, json.dumps(out[name]["summary"]))
    print(f"total {time.perf_counter() - t0:.0f} s")
    if a.json:
        Path(a.json).write_text(json.dumps(out, indent=1, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main())
