"""A sequential quadratic programming method on a ScaledNLP, with OSQP subproblems.

Each iteration: sparse derivatives from JAX; P = exact Lagrangian Hessian + δI (inertia
control); a QP for the step; an l1-merit backtracking line search with a second-order
correction against the Maratos effect and a watchdog against creeping steps
(solvers.line_search); multipliers from the polished QP.  When the QP is
infeasible the step comes from the elastic QP (slacks penalised by the merit weight ν); a
point where the elastic steps no longer reduce the violation, whatever ν, and where the
linearised constraints offer no step that would, is reported "infeasible"; once the steps are
exact again at a nearly feasible point, ν returns to ten times what the multipliers need.  Where no shift δ
convexifies the QP while the point is infeasible, or where no step decreases the merit for
stall_iterations iterations at an infeasible point, a feasibility restoration (solvers.restoration)
minimises the violation alone: "infeasible" at its stationary point, else the SQP restarts from
the feasible point it reaches.  A trial point where the functions or their derivatives are not finite is
rejected like one that does not decrease the merit (shorter steps); no NaN leaves the solver.
Optional row labels (options["row_labels"]: {"eq", "ineq", "bounds"} → a name per row) let
a non-converged result name the constraint group it could not satisfy (solvers.diagnosis).  The object follows
the init/step/terminate pattern; state is a dict.
"""
from __future__ import annotations

import numpy as np

from solvers import line_search
from solvers.active_set import ActiveSetPolish
from solvers.convexify import DELTA_MAX, DELTA_MIN, Ladder
from solvers.elastic import ElasticQP
from solvers.qp_osqp import OSQPBackend, QPSolution
from solvers.restoration import recover

DEFAULTS = dict(max_iterations=200, feasibility_tol=1e-8, stationarity_tol=1e-6,
                complementarity_tol=1e-6, armijo=1e-4, max_backtracks=12, nu_max=1e8, nu_reset_viol=1e-6,
                stall_iterations=6, max_restorations=3, qp_eps=1e-3, qp_polish=False, verbose=False, damped_retry=True, convex_retry=True,
                watchdog=True, row_labels=None)


class SQP:
    def __init__(self, nlp, lower, upper, params, options=None, reuse=None):
        """reuse: an earlier SQP on the same nlp whose QP solvers and factorisation patterns this one
        takes over (set up once per structure); its run's state does not carry over."""
        self.o = {**DEFAULTS, **(options or {})}
        self.nlp, self.params = nlp, params
        self._s = s = nlp.s_np
        self.lo, self.hi = np.asarray(lower) / s, np.asarray(upper) / s
        self.bounded = np.flatnonzero(np.isfinite(self.lo) | np.isfinite(self.hi))
        n, me, mi, nb = nlp.n, nlp.m_eq, nlp.m_in, len(self.bounded)
        self.sizes = (n, me, mi, nb)
        eps = self.o["qp_eps"]
        if (reuse is not None and reuse.nlp is nlp and reuse.o["qp_eps"] == eps
                and reuse.o["qp_polish"] == self.o["qp_polish"] and np.array_equal(reuse.bounded, self.bounded)):
            self.qp, self.elastic, self.polish = reuse.qp, reuse.elastic, reuse.polish
            self.convex = reuse.convex
            for part in (self.qp, self.elastic, self.polish, self.convex):
                part.reset()
        else:
            a_rows = np.concatenate([nlp.je.rows, me + nlp.ji.rows, me + mi + np.arange(nb)])
            a_cols = np.concatenate([nlp.je.cols, nlp.ji.cols, self.bounded])
            self.qp = OSQPBackend(nlp.h.rows, nlp.h.cols, a_rows, a_cols, n, me + mi + nb, eps_abs=eps, eps_rel=eps,
                                  polishing=self.o["qp_polish"])
            self.elastic = ElasticQP(nlp.h.rows, nlp.h.cols, nlp.je, nlp.ji, self.bounded, n)
            self.convex = Ladder()
            self.polish = ActiveSetPolish(nlp.h.rows, nlp.h.cols, self.qp.A, n, me + mi + nb, me)
        self._diag = np.flatnonzero(nlp.h.rows == nlp.h.cols)
        self.watch = line_search.Watchdog()
        self._unscale = (nlp.eq_scale_np, nlp.in_scale_np)

    # --- measures -------------------------------------------------------------------------
    def violation(self, ce, ci, z=None):
        """Max violation of the constraints in the problem's own units (bounds included)."""
        es, is_ = self._unscale
        v = max(np.max(np.abs(ce) / es, initial=0.0), np.max(np.maximum(ci, 0) / is_, initial=0.0))
        if z is not None:
            s = self._s
            v = max(v, np.max(np.maximum(self.lo - z, 0) * s, initial=0.0),
                    np.max(np.maximum(z - self.hi, 0) * s, initial=0.0))
        return float(v)

    @staticmethod
    def l1(ce, ci):
        return float(np.sum(np.abs(ce)) + np.sum(np.maximum(ci, 0)))

    def kkt(self, z, d, le, li, lb):
        """Scaled stationarity and complementarity at z with multipliers (le, li, lb)."""
        n, me, mi, nb = self.sizes
        r = d["g"].copy()
        r += np.bincount(self.nlp.je.cols, d["je"] * le[self.nlp.je.rows], minlength=n)
        r += np.bincount(self.nlp.ji.cols, d["ji"] * li[self.nlp.ji.rows], minlength=n)
        r[self.bounded] += lb
        s_d = max(100.0, (np.sum(np.abs(le)) + np.sum(np.abs(li)) + np.sum(np.abs(lb)))
                  / max(1, me + mi + nb)) / 100.0
        stat = float(np.max(np.abs(r), initial=0.0) / s_d)
        zb = z[self.bounded]
        gap = np.where(lb > 0, self.hi[self.bounded] - zb, zb - self.lo[self.bounded])
        comp = max(np.max(np.abs(li * d["ci"]), initial=0.0),
                   np.max(np.abs(lb) * np.minimum(np.abs(gap), 1e20), initial=0.0),
                   np.max(-li, initial=0.0))
        return stat, float(comp / s_d)

    # --- the method ------------------------------------------------------------------------
    def init(self, x0, hot_start=None):
        """The state at x0.  hot_start: a neighbouring solve's Result.hot_start, {"exact": the working set
        its first exact-Hessian step settled on, or None; "convex": the active set of its first
        convexified QP}, each an (upper, lower) pair of row masks.  This solve's first QP is solved on
        the exact set first, then its convexified QP from the convex set, before OSQP is asked for a
        guess; a set that does not settle here is dropped, and where the neighbour's first exact step did
        not settle, the first step is the convexified one.  The first QP is nonconvex, so the path may
        differ from OSQP's (the caller may solve again without: jaxto's Planner does when it fails).
        This solve's own sets are kept as st["first_working"]."""
        n, me, mi, nb = self.sizes
        self.watch.reset()
        z = np.clip(np.asarray(x0, float) / self._s, self.lo, self.hi)
        st = dict(z=z, le=np.zeros(me), li=np.zeros(mi), lb=np.zeros(nb), nu=1.0, it=0,
                  status=None, stall=0, stuck=0, polished=False, best=np.inf, d=None, qp_y=None, qp_x=None,
                  working=None, first_working={"exact": None, "convex": None})

        def rows(pair):
            ok = pair is not None and all(np.shape(w) == (me + mi + nb,) for w in pair)
            return tuple(np.array(w, bool) for w in pair) if ok else None

        if hot_start is not None:
            st["working"], st["hot_start"] = rows(hot_start.get("exact")), rows(hot_start.get("convex"))
            st["first_working"]["convex"] = st["hot_start"]
            st["convex_first"] = hot_start.get("exact") is None    # the neighbour's first exact step did not settle
        return st

    def _derivatives(self, z, le, li):
        """The derivatives at z with multipliers (le, li) as NumPy arrays; None where any is not finite."""
        return self.nlp.derivatives_np(z, le, li, self.params)

    def _evaluate(self, st, d=None):
        """Derivatives (d, when they are known already) and measures at st["z"]; False (st untouched)
        where any value is not finite."""
        d = self._derivatives(st["z"], st["le"], st["li"]) if d is None else d
        if d is None:
            return False
        st["d"] = d
        st["viol"] = self.violation(d["ce"], d["ci"], st["z"])
        st["stat"], st["comp"] = self.kkt(st["z"], d, st["le"], st["li"], st["lb"])
        return True

    def terminate(self, st):
        o = self.o
        if st["status"] is not None:
            return True
        if st["d"] is None and not self._evaluate(st):
            st["status"], st["reason"] = "failed", "non-finite values at the initial point"
            return True
        if (st["viol"] <= o["feasibility_tol"] and st["stat"] <= o["stationarity_tol"]
                and st["comp"] <= o["complementarity_tol"]):
            st["status"] = "converged"
        elif st["it"] >= o["max_iterations"]:
            st["status"] = "max_iterations"
        return st["status"] is not None

    def _subproblem(self, st, d, a_data, l, u, convex=False):
        """(step, elastic?): the exact-Hessian QP on the last working set if it still holds; else
        the convexified QP solved exactly on its active set (found from the hot start, or from a
        coarse OSQP solve), then the exact-Hessian QP on that active set if it settles there, else
        the convexified step (convex=True: the convexified step); the accurate OSQP solve where
        the active-set solve does not settle; the elastic QP where the QP is infeasible."""
        if st.get("working") is not None and not convex:
            exact = self.polish(d["h"], d["g"], a_data, l, u, st["working"])
            if exact is not None:
                return self._exact(st, exact), False
        p_data = self._convex_hessian(d["h"], st["nu"])
        st["polished"], st["working"] = False, None

        def settled(step):
            st["qp_x"], st["qp_y"] = step[0], step[1]           # OSQP's next warm start, hot start or not
            if st["it"] == 0:
                st["first_working"]["convex"] = step[2]
            if not convex and not (st["it"] == 0 and st.get("convex_first")):
                # from the active set of the (unique) solution itself, not of the route to it, which
                # may differ in degenerate rows: the exact step is then the same, hot start or not
                exact = self.polish(d["h"], d["g"], a_data, l, u, self.polish.guess(a_data, l, u, step[0], step[1]))
                if exact is not None:
                    return self._exact(st, exact), False
            return QPSolution(step[0], step[1], "solved", True, 0), False

        hot = st.pop("hot_start", None)
        step = None if hot is None else self.polish(p_data, d["g"], a_data, l, u, hot, shift=DELTA_MIN)
        if step is not None:      # the convexified QP is strictly convex: the same solution as from OSQP's guess
            return settled(step)
        sol = self.qp.solve(d["g"], l, u, p_data, a_data, st["qp_x"], st["qp_y"])
        for accurate in (False, True):
            if sol.status in ("infeasible", "failed"):
                sol = self.elastic.solve(p_data, d, l, u, st["nu"])
                return (None if sol.status == "failed" else sol), True
            st["qp_x"], st["qp_y"] = sol.x, sol.y
            working = self.polish.guess(a_data, l, u, sol.x, sol.y)
            step = self.polish(p_data, d["g"], a_data, l, u, working, shift=DELTA_MIN)
            if step is not None:
                return settled(step)
            if accurate:
                if not convex:
                    exact = self.polish(d["h"], d["g"], a_data, l, u, working)
                    if exact is not None:
                        return self._exact(st, exact), False
                return sol, False
            sol = self.qp.solve(d["g"], l, u, x0=sol.x, y0=sol.y, accurate=True)

    @staticmethod
    def _exact(st, exact):
        st["polished"], st["working"] = True, exact[2]
        if st["it"] == 0:
            st["first_working"]["exact"] = exact[2]
        return QPSolution(exact[0], exact[1], "solved", True, 0)

    def _convex_hessian(self, h, nu=1.0, floor=0.0):
        """h + δI positive definite, δ ≥ floor; δ up to DELTA_MAX × max(1, ν / 1e4): the Hessian's multipliers,
        and with them the shift it needs, grow with the merit weight ν of the elastic steps."""
        h = np.array(h, dtype=float)

        def build(delta):
            p = h.copy()
            p[self._diag] += delta
            return self.qp.P.view(p)

        delta, _, _ = self.convex.search(build, self.sizes[0], floor=floor, cap=DELTA_MAX * max(1.0, nu / 1e4))
        h[self._diag] += delta
        return h

    def _merit(self, z, nu):
        """(l1 merit, ce, ci) at z; the merit is +inf where a value is not finite."""
        f, ce, ci = self.nlp.values_np(z, self.params)
        phi = float(f) + nu * self.l1(ce, ci)
        return (phi if np.isfinite(phi) else np.inf), ce, ci

    def step(self, st):
        n, me, mi, nb = self.sizes
        if self.watch.active and self.watch.check(self, st) == "back":
            return self._take(st, *self.watch.back(st), False)       # the cut step from the saved point
        d, z = st["d"], st["z"]
        a_data = np.concatenate([d["je"], d["ji"], np.ones(nb)])
        l, u = self.linearised(d, z)
        sol, elastic = self._subproblem(st, d, a_data, l, u)
        if sol is None:
            st["status"], st["reason"] = "failed", "the elastic QP failed"
            return st
        searched = self._line_search(st, d, sol, l, u, a_data, elastic)
        found = searched.found
        if self.o["watchdog"] and st["polished"] and not elastic and (found is None or found[1] < 1.0):
            if self.watch.active:                # the watchdog's full steps
                found = searched.full
            elif found is not None and found[1] < line_search.SHORT:
                found = self.watch.start(st, searched, sol)
        floor = 1e-2
        while self.o["damped_retry"] and found is None and st["polished"] and st["working"] is not None and floor <= 1e2:
            # damp the exact step (Levenberg-Marquardt on the working set) before giving it up
            exact = self.polish(d["h"], d["g"], a_data, l, u, st["working"], floor=floor)
            if exact is None:
                break
            sol = QPSolution(exact[0], exact[1], "solved", True, 0)
            found = self._line_search(st, d, sol, l, u, a_data, elastic).found
            floor *= 10.0
        if self.o["convex_retry"] and found is None and st["polished"]:
            # the exact-Hessian step is no descent direction here: take the convexified QP's step
            sol, elastic = self._subproblem(st, d, a_data, l, u, convex=True)
            if sol is None:
                st["status"], st["reason"] = "failed", "the elastic QP failed"
                return st
            found = self._line_search(st, d, sol, l, u, a_data, elastic).found
        st["stuck"] = st["stuck"] + 1 if found is None else 0
        if found is None:                        # no decrease: take the shortest step tried
            t = 0.5 ** self.o["max_backtracks"]
            found = (np.clip(z + t * sol.x, self.lo, self.hi), t)
        st = self._take(st, found, sol, elastic)
        if st["stuck"] >= self.o["stall_iterations"] and st["status"] is None and st["viol"] > self.o["feasibility_tol"]:
            # no step decreases the merit at an infeasible point: the restoration minimises the violation alone
            st["stuck"] = 0
            self.watch.reset()
            recover(self, st)
        return st

    def _take(self, st, found, sol, elastic):
        """Move to the step's accepted point found ((z, t[, derivatives])) and watch for infeasibility."""
        viol_before = st["viol"]
        if not self._accept(st, found, sol):
            st["status"], st["reason"] = "failed", "no finite point along the step"
            return st
        t = st["t"]
        self._watch_infeasibility(st, elastic, viol_before)
        if self.o["verbose"]:
            print(f"{st['it']:4d} f={float(st['d']['f']):+.10e} viol={st['viol']:.2e} stat={st['stat']:.2e} "
                  f"comp={st['comp']:.2e} t={t:.3g} nu={st['nu']:.2g} delta={self.convex.last:.1e} "
                  f"exact={st['polished']}{' elastic' if elastic else ''}")
        return st

    def _accept(self, st, found, sol):
        """Move to the accepted point, shortening the step while the derivatives there are not finite.
        found: (z, t) or, for the full step, (z, 1, the derivatives there with the QP's multipliers)."""
        me, mi = self.sizes[1], self.sizes[2]
        z0, old = st["z"], {k: st[k] for k in ("z", "le", "li", "lb")}
        z, t, known = (*found, None)[:3]
        for _ in range(self.o["max_backtracks"] + 1):
            y = sol.y
            st["z"] = z
            if t == 1.0:
                st["le"], st["li"], st["lb"] = y[:me], np.maximum(y[me:me + mi], 0.0), y[me + mi:]
            else:
                st["le"] = old["le"] + t * (y[:me] - old["le"])
                st["li"] = np.maximum(old["li"] + t * (y[me:me + mi] - old["li"]), 0.0)
                st["lb"] = old["lb"] + t * (y[me + mi:] - old["lb"])
            if self._evaluate(st, known):          # every value and derivative at z finite
                st["it"] += 1
                st["t"] = t
                return True
            known, t = None, t * 0.5
            z = np.clip(z0 + t * sol.x, self.lo, self.hi)
        st.update(old)
        return False

    def _line_search(self, st, d, sol, l, u, a_data, elastic) -> line_search.Search:
        """The merit line search along the QP's step sol (its .found: the accepted point, or None)."""
        return line_search.search(self, st, d, sol, l, u, a_data, elastic)

    def _linear_part(self, d, dz):
        me, mi = self.sizes[1], self.sizes[2]
        return np.concatenate([np.bincount(self.nlp.je.rows, d["je"] * dz[self.nlp.je.cols], minlength=me),
                               np.bincount(self.nlp.ji.rows, d["ji"] * dz[self.nlp.ji.cols], minlength=mi)])

    def _watch_infeasibility(self, st, elastic, viol_before):
        """Elastic steps that stop reducing the violation at the largest ν mean an infeasible problem
        where the violation is stationary there."""
        if not elastic or st["viol"] <= self.o["feasibility_tol"]:
            st["stall"] = 0
            return
        if st["viol"] > (1 - 1e-3) * viol_before:
            st["stall"] += 1
            st["nu"] = min(self.o["nu_max"], st["nu"] * 10)
        else:
            st["stall"] = 0
        if (st["stall"] >= self.o["stall_iterations"] and st["nu"] >= self.o["nu_max"]
                and self._violation_stationary(st)):
            st["status"] = "infeasible"

    def linearised(self, d, z):
        """(l, u): the bounds l ≤ [J_eq; J_in; I_bounded] dz ≤ u of the linearised constraints at z (derivatives d)."""
        mi = self.sizes[2]
        return (np.concatenate([-d["ce"], np.full(mi, -np.inf), self.lo[self.bounded] - z[self.bounded]]),
                np.concatenate([-d["ce"], -d["ci"], self.hi[self.bounded] - z[self.bounded]]))

    def _violation_stationary(self, st):
        """Whether the linearised constraints admit no step (within the bounds) that reduces their
        l1 violation by over 1e-4 of it: a stationary point of the violation, the first-order
        certificate of infeasibility (the elastic QP with no objective; True if it fails to solve)."""
        n, me, mi, nb = self.sizes
        d, z = st["d"], st["z"]
        p_data = np.where(self.nlp.h.rows == self.nlp.h.cols, 1e-6, 0.0)
        sol = self.elastic.solve(p_data, {**d, "g": np.zeros(n)}, *self.linearised(d, z), 1.0)
        if sol.status not in ("solved", "inaccurate"):
            return True
        lin = self._linear_part(d, sol.x)
        before = self.l1(d["ce"], d["ci"])
        return before - self.l1(d["ce"] + lin[:me], d["ci"] + lin[me:]) <= 1e-4 * before

    def run(self, x0, hot_start=None):
        st = self.init(x0, hot_start)
        while not self.terminate(st):
            try:
                st = self.step(st)
            except FloatingPointError as e:     # no shift gives the QP the wanted inertia
                self.watch.reset()
                if st["viol"] > self.o["feasibility_tol"]:
                    recover(self, st)
                else:
                    st["status"], st["reason"] = "failed", str(e)
        if self.watch.active and st["status"] == "max_iterations":
            # out of iterations along the watchdog's full steps: report the saved point, the lower merit
            self.watch.back(st)
            st["status"] = "max_iterations"
        return st
