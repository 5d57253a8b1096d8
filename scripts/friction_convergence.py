"""Does the osqp Planner converge on `halt` with rolling friction? Converged counts over μ_r × speed.

    python scripts/friction_convergence.py [--iterations N] [--model smooth|fixed] [--continuation]
                                           [--planner osqp|jit] [--ipopt]

By the osqp Planner or (--planner jit) the jitted JitPlanner (times: warm, after a first compiling
call); --ipopt adds CasADi + IPOPT (scripts/casadi_peer.py) on each task and the relative difference
of the objectives, "rel", where both converged.  From the default guess (or, --continuation, warm-started from the frictionless plan: the pipeline's
jaxto.studies.pipeline.Planning), over μ_r ∈ {0, .005, .01, .015, .02} and speeds {0.5, .6, .7, .8} m/s.
--model fixed replaces the planner's smoothed law −μ_r g ẏ/sqrt(|ẏ|² + ε²) by kinetic friction of
constant direction, −μ_r g m̂ with m̂ the initial motion direction (exact for a halt, which slows
monotonically along m̂; no switch at ẏ → 0): the test of whether the ε-transition stalls the SQP.
Each converged plan is checked against two invariants: the impulse of contact force + friction over
the plan (trapezoid on the knots) equals M Δẏ, and an independent fine integration (RK4, 1 ms, with the
simulation's friction sims.friction) of the object under the planned force (linear between knots) ends at the planned final velocity.
Also checks that the simulation's friction (sims.friction) is the planner's law.
"""
from __future__ import annotations

import argparse
import copy
import sys
import time
from pathlib import Path

import jax
import numpy as np

jax.config.update("jax_enable_x64", True)

from jaxto.planning.jit_planner import JitPlanner
from jaxto.planning.planner import Planner
from jaxto.problem import physics, scenario
from sims import friction

MUS, SPEEDS = (0.0, 0.005, 0.01, 0.015, 0.02), (0.5, 0.6, 0.7, 0.8)


def fixed_direction(yd, f, in_contact, params):
    """Kinetic friction along the initial motion direction m̂ = −n (the halt's exact law)."""
    m = -physics.contact_normal(params)
    return in_contact[..., None] * f / params["object"]["mass"] - params["object"]["rolling_friction"] * physics.GRAVITY * m + 0 * yd


def invariants(plan, p, in_contact):
    """(|impulse − M Δẏ| in N s, |ẏ_N(RK4) − ẏ_N(plan)| in m/s)."""
    M = float(p["object"]["mass"])
    t, yd, f = plan.time, plan.traj["yd"], plan.traj["f"]
    acc = lambda v, ff, k: np.asarray(physics.object_acceleration(v, ff, np.asarray(k), p))  # noqa: E731
    a = acc(yd, f, in_contact)
    impulse = np.sum(np.diff(t)[:, None] / 2 * M * (a[:-1] + a[1:]), axis=0)
    err_momentum = float(np.max(np.abs(impulse - M * (yd[-1] - yd[0]))))
    mu = float(p["object"]["rolling_friction"])
    acc_sim = lambda v, ff, k: k * ff / M + friction.force(np, v, mu, M) / M  # noqa: E731
    v = yd[0].copy()
    for i in range(len(t) - 1):                      # RK4 of v' = a(v, f(t)) with f linear on the segment
        n = max(1, int(np.ceil((t[i + 1] - t[i]) / 1e-3)))
        h = (t[i + 1] - t[i]) / n
        fi = lambda s: f[i] + (f[i + 1] - f[i]) * s  # noqa: E731
        k = float(in_contact[i + 1])                 # the segment's mode: contact iff its end is
        for j in range(n):
            s0, s1 = j / n, (j + 1) / n
            k1 = acc_sim(v, fi(s0), k)
            k2 = acc_sim(v + h / 2 * k1, fi((s0 + s1) / 2), k)
            k3 = acc_sim(v + h / 2 * k2, fi((s0 + s1) / 2), k)
            k4 = acc_sim(v + h * k3, fi(s1), k)
            v = v + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return err_momentum, float(np.max(np.abs(v - yd[-1])))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--iterations", type=int, default=30)
    ap.add_argument("--model", choices=("smooth", "fixed"), default="smooth")
    ap.add_argument("--continuation", action="store_true")
    ap.add_argument("--planner", choices=("osqp", "jit"), default="osqp")
    ap.add_argument("--ipopt", action="store_true")
    a = ap.parse_args()
    if a.model == "fixed":
        physics.object_acceleration = fixed_direction
    structure, params = scenario.load("halt")
    structure = scenario.with_friction(structure)
    planner = (JitPlanner if a.planner == "jit" else Planner)(structure, params, {"max_iterations": a.iterations})
    solve = planner.plan if a.planner == "jit" else planner.solve
    if a.planner == "jit":
        solve(params)                                                # compile once: the times below are warm
    in_contact = planner.tr._in_contact
    if a.ipopt:
        sys.path.insert(0, str(Path(__file__).parent))
        import casadi_peer
    worst, ipopt_ok = 0.0, 0
    u = np.asarray(params["initial"]["velocity"]) / np.linalg.norm(params["initial"]["velocity"])
    rng = np.random.default_rng(0)
    vs = rng.normal(size=(100, 3)) * rng.choice([1e-3, 1e-2, 1], size=(100, 1))
    p1 = scenario.set_path(params, "object.rolling_friction", 0.01)
    law = max(float(np.max(np.abs(friction.force(np, v, 0.01, 20.0) / 20.0
                                  - np.asarray(physics.object_acceleration(v, 0 * v, np.zeros(()), p1))))) for v in vs)
    print(f"sims.friction vs planner law, max |Δa| over 100 velocities: {law:.1e} m/s²")
    ok = 0
    for mu in MUS:
        row = []
        for sp in SPEEDS:
            p = scenario.set_path(scenario.set_path(params, "initial.velocity", sp * u), "object.rolling_friction", mu)
            t0 = time.perf_counter()
            x0 = solve(scenario.set_path(p, "object.rolling_friction", 0.0)).x if a.continuation and mu > 0 else None
            plan = solve(p, x0)
            cell = f"{plan.status[:4]} {plan.iterations:2d} it {time.perf_counter() - t0:5.2f}s"
            if plan.status == "converged":
                ok += 1
                cell += " inv %.0e/%.0e" % invariants(plan, p, in_contact)
            if a.ipopt:
                raw = copy.deepcopy(scenario.read("halt"))
                raw["object"]["rolling_friction"], raw["initial"]["velocity"] = mu, list(sp * u)
                ref = casadi_peer.build(raw, expand=True).solve()
                solved = ref["status"] in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
                rel = abs(plan.objective - ref["objective"]) / max(1.0, abs(ref["objective"]))
                ipopt_ok += solved
                if solved and plan.status == "converged":
                    worst = max(worst, rel)
                cell += (f" J={plan.objective:.6f} ipopt {ref['objective']:.6f}"
                         f"{'' if solved else ' (' + ref['status'] + ')'} rel {rel:.0e}")
            row.append(cell)
        print(f"μ_r={mu:<5}: " + " | ".join(row), flush=True)
    print(f"converged {ok}/{len(MUS) * len(SPEEDS)} ({a.planner} planner, model {a.model},"
          f" {'continuation' if a.continuation else 'default guess'}, {a.iterations} iterations)")
    if a.ipopt:
        print(f"IPOPT converged {ipopt_ok}/{len(MUS) * len(SPEEDS)};"
              f" largest relative objective difference where both did: {worst:.1e}")


if __name__ == "__main__":
    main()
