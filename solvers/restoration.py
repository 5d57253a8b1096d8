"""Feasibility restoration: minimise the l1 violation alone, where the SQP's convexification runs out while infeasible.

min ‖ce(z)‖₁ + ‖max(ci(z), 0)‖₁  s.t. bounds, by SQP steps on that problem alone: each the elastic
QP with no objective and unit slack weights, its quadratic term the Hessian of the constraints
weighted by the last such QP's multipliers (|ŷ| ≤ 1), convexified by the smallest shift δ ≥ ζ,
where ζ is adapted as a trust region by the ratio of actual to predicted decrease.  Where the step
meets the linearised constraints, it is replaced by the least-norm step onto them, solved to full
accuracy (Newton's on the constraints near feasibility).  The merit weight ν and the
convexification δ of the SQP (both large where its steps stall far from feasibility) play no part.
It ends "feasible" (violation ≤ the SQP's feasibility tolerance: the SQP restarts from there),
"infeasible" (the linearised constraints admit no step that reduces the violation by over 1e-4
of it: a stationary point of the violation, the first-order certificate, as the SQP's own), or
"stalled".
"""
from __future__ import annotations

import numpy as np

ZETA_FIRST, ZETA_MIN, ZETA_MAX = 1e-2, 1e-8, 1e8
MAX_ITERATIONS = 100
STATIONARY = 1e-4                 # predicted decrease of the violation, relative, below which none is left
WEIGHT = 1e6                      # multipliers ×WEIGHT: the Lagrangian's Hessian / WEIGHT is the constraints' alone


def recover(sqp, st):
    """The restoration from the SQP's state st: "infeasible" where it ends at a stationary point of the
    violation; from a feasible point it ends at, the SQP starts afresh (ν, δ and the working set
    forgotten); at most the option max_restorations a solve."""
    st["restorations"] = st.get("restorations", 0) + 1
    if st["restorations"] > sqp.o["max_restorations"]:
        st["status"], st["reason"] = "failed", "the merit steps stalled again after every restoration"
        return
    outcome = restore(sqp, st)
    sqp._evaluate(st)                        # with the multipliers zeroed
    if outcome == "infeasible":
        st["status"] = "infeasible"
    elif outcome == "stalled":
        st["status"], st["reason"] = "failed", "the feasibility restoration stalled"
    else:
        st.update(nu=1.0, stall=0, working=None, polished=False, qp_x=None, qp_y=None)
        sqp.convex.reset()


def restore(sqp, st) -> str:
    """Run the restoration from st["z"] (st["d"] its derivatives); st moves to its last accepted point
    (multipliers zeroed, iterations counted in st["it"]).  Returns "feasible", "infeasible" or "stalled"."""
    n, me, mi, nb = sqp.sizes
    zeta, d, h = ZETA_FIRST, st["d"], np.zeros_like(st["d"]["h"])     # h: the constraints' Hessian
    st["le"], st["li"], st["lb"] = np.zeros(me), np.zeros(mi), np.zeros(nb)
    sqp.convex.reset()
    rejected = False                  # the last step was: the next one is the elastic QP's (ζ bounds it)
    for _ in range(MAX_ITERATIONS):
        z = st["z"]
        if sqp.violation(d["ce"], d["ci"], z) <= sqp.o["feasibility_tol"]:
            return "feasible"
        c1 = sqp.l1(d["ce"], d["ci"])
        l, u = sqp.linearised(d, z)
        p_data = sqp._convex_hessian(h, floor=zeta)   # the smallest δ ≥ ζ on the SQP's ladder
        step = _step(sqp, d, p_data, l, u, plain=not rejected)
        if step is None:
            return "stalled"
        dz, y = step
        lin = sqp._linear_part(d, dz)
        predicted = c1 - sqp.l1(d["ce"] + lin[:me], d["ci"] + lin[me:])
        if predicted <= STATIONARY * c1:
            if sqp._violation_stationary(st):
                return "infeasible"
            zeta = max(ZETA_MIN, zeta / 100.0)       # the step was held back by ζ, not by the constraints
            continue
        trial = np.clip(z + dz, sqp.lo, sqp.hi)
        _, ce, ci = sqp.nlp.values_np(trial, sqp.params)
        actual = c1 - sqp.l1(ce, ci) if np.all(np.isfinite(ce)) and np.all(np.isfinite(ci)) else -np.inf
        if sqp.o["verbose"]:
            print(f"   restoration viol={sqp.violation(d['ce'], d['ci'], z):.2e} l1={c1:.3e} zeta={zeta:.1e} "
                  f"predicted={predicted:.2e} actual={actual:.2e}")
        rejected = actual < 0.1 * predicted
        if rejected:
            zeta = max(zeta, 1e-4) * 4.0
            if zeta > ZETA_MAX:
                return "stalled"
            continue
        d_new = sqp._derivatives(trial, WEIGHT * y[:me], WEIGHT * y[me:me + mi])
        if d_new is None:
            zeta, rejected = max(zeta, 1e-4) * 4.0, True
            continue
        st["z"], d, h = trial, d_new, d_new["h"] / WEIGHT
        st["d"] = {**d_new, "h": None}
        st["it"] += 1
        if actual < 0.01 * c1 and sqp._violation_stationary(st):
            return "infeasible"                      # slow progress: a stationary point may be near
        if actual >= 0.75 * predicted:
            zeta = max(ZETA_MIN, zeta / 4.0)
    return "stalled"


def _step(sqp, d, p_data, l, u, plain=True):
    """(step, multipliers of the constraint rows): the elastic QP's; where its step meets the
    linearised constraints (half the violation or more), or where it finds no decrease (which the
    ADMM's accuracy may hide near feasibility), the least-norm step onto them instead where they
    admit one, solved accurately and then exactly on its active set (plain=False: the elastic step
    alone, after a rejected step, which ζ bounds and the least-norm step does not); None where none solves."""
    n, me, _, nb = sqp.sizes
    g = np.zeros(n)
    sol = sqp.elastic.solve(p_data, {**d, "g": g}, l, u, 1.0)
    if sol.status not in ("solved", "inaccurate"):
        return None
    lin = sqp._linear_part(d, sol.x)
    left, c1 = sqp.l1(d["ce"] + lin[:me], d["ci"] + lin[me:]), sqp.l1(d["ce"], d["ci"])
    if not plain or STATIONARY * c1 < c1 - left < 0.5 * c1:
        return sol.x, sol.y
    a_data = np.concatenate([d["je"], d["ji"], np.ones(nb)])
    plain = sqp.qp.solve(g, l, u, p_data, a_data, x0=sol.x, y0=sol.y, accurate=True)
    if plain.status not in ("solved", "inaccurate"):     # they admit none: the elastic step
        return sol.x, sol.y
    exact = sqp.polish(p_data, g, a_data, l, u, sqp.polish.guess(a_data, l, u, plain.x, plain.y), shift=0.0)
    return (plain.x, plain.y) if exact is None else (exact[0], exact[1])
