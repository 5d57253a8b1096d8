"""Warm latency of the experiment's estimate + plan on this machine (target ≤ 20 ms; the paper: < 150 ms for the plan).

    python scripts/bench_latency.py [SCENARIO] [--repeat N] [--qp osqp|jax] [--json]

Times, after compilation, (a) the fit of a 0.2 s window of 100 Hz positions (sims.estimation),
(b) the first plan from the default guess (the pipeline's planner call, jaxto.studies.pipeline.Planning:
the osqp Planner by default; --qp jax: the jitted JitPlanner; the task as the pipeline builds it),
(c) a re-plan 50 ms later from a moving end-effector, warm-started from the previous plan's x, and
(d) the same re-plan from the default guess (hot-started: what the re-planning pipeline runs,
jaxto.studies.pipeline).  Medians over N noisy windows; "estimate + re-plan" is (a) + (d).
"""
from __future__ import annotations

import argparse
import json
import time

import jax
import numpy as np

jax.config.update("jax_enable_x64", True)

from jaxto.problem import scenario
from jaxto.studies.pipeline import BUDGET, WINDOW, Planning, task
from sims import estimation


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("scenario", nargs="?", default="halt")
    ap.add_argument("--repeat", type=int, default=10)
    ap.add_argument("--qp", choices=("osqp", "jax"), default="osqp")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    structure, params = scenario.load(a.scenario)
    t0 = time.perf_counter()
    planning = Planning(structure, params, a.qp)
    v = np.asarray(params["initial"]["velocity"])
    u = v / np.linalg.norm(v)
    speed, mu = float(np.linalg.norm(v)), 0.005
    t = np.arange(1, 21) * 0.01                      # the window; the plan starts at t_plan (the pipeline's)
    t_plan = WINDOW + BUDGET
    s = lambda tt: speed * tt - 0.5 * mu * 9.81 * tt**2  # noqa: E731
    clean = np.asarray(params["initial"]["position"]) + np.outer(s(t) - s(t_plan), u)   # at the scenario's start then
    estimation.fit(t, clean)
    planning.solve([params], [None], [True])
    compile_s = time.perf_counter() - t0
    rng = np.random.default_rng(0)
    rows = {k: [] for k in ("fit", "plan_guess", "replan_warm", "replan_guess")}
    status = {k: [] for k in ("plan_guess", "replan_warm", "replan_guess")}
    c0 = np.asarray(params["initial"]["ee_position"])
    for _ in range(a.repeat):
        s = time.perf_counter()
        est = estimation.fit(t, clean + 1e-3 * rng.standard_normal(clean.shape))
        rows["fit"].append(time.perf_counter() - s)
        y, yd = (x[0] for x in estimation.predict(est, t_plan))
        p0 = task(params, y, yd, c0, np.zeros_like(c0), est.friction)
        (plan,), sec = planning.solve([p0], [None], [True])
        rows["plan_guess"].append(sec)
        status["plan_guess"].append(plan.status)
        tk = 0.05                                   # the next tick: the end-effector is moving
        c = np.array([np.interp(tk, plan.time, plan.traj["c"][:, j]) for j in range(len(c0))])
        cd = np.array([np.interp(tk, plan.time, plan.traj["cd"][:, j]) for j in range(len(c0))])
        y1, yd1 = (x[0] for x in estimation.predict(est, t_plan + tk))
        p1 = task(params, y1, yd1, c, cd, est.friction)
        for key, x0, fresh in (("replan_warm", plan.x, False), ("replan_guess", None, True)):
            (q,), sec = planning.solve([p1], [x0], [fresh])
            rows[key].append(sec)
            status[key].append(q.status)
    ms = {k: 1e3 * float(np.median(v)) for k, v in rows.items()}
    out = {"scenario": a.scenario, "qp": a.qp, "repeat": a.repeat, "compile_seconds": compile_s, "median_ms": ms,
           "estimate_plus_plan_ms": ms["fit"] + ms["plan_guess"], "estimate_plus_replan_ms": ms["fit"] + ms["replan_guess"],
           "converged": {k: float(np.mean([s == "converged" for s in v])) for k, v in status.items()},
           "device": str(jax.devices()[0])}
    if a.json:
        print(json.dumps(out))
        return
    print(f"{a.scenario} ({a.qp}): compiled in {compile_s:.1f} s on {out['device']}; medians over {a.repeat}:")
    for k, v in ms.items():
        conv = f" (converged {out['converged'][k]:.0%})" if k in out["converged"] else ""
        print(f"  {k:14s} {v:8.1f} ms{conv}")
    print(f"  estimate + plan   {out['estimate_plus_plan_ms']:8.1f} ms   (target ≤ 20 ms)")
    print(f"  estimate + re-plan {out['estimate_plus_replan_ms']:7.1f} ms")


if __name__ == "__main__":
    main()
