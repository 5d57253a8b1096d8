"""CasADi + IPOPT peer: an independent transcription of the canonical formulation (docs/formulation.md).

Used as the peer in benchmarks and as a check of jaxto's own solver.  The scenario is the
dict parsed from a TOML scenario file (docs/scenarios.md).  The NLP is built once
(`build`); `Peer.solve()` times only the IPOPT call.

Conventions (docs/formulation.md):
  * a phase's ``knots`` entry is its number of segments n_p; knots i = 0..N, N = sum n_p;
    knot i takes the mode (and stage) of segment i, knot N that of segment N-1;
  * friction: the 4-edge pyramid cone{n ± mu t1, n ± mu t2} written in its exact halfspace
    form  ±t1·f ± t2·f <= mu n·f  (4 rows; 2-D: |t·f| <= mu n·f; 1-D: bounds only);
  * "first contact knot": every contact knot whose predecessor is free (or knot 0);
    "hand-over knot": a contact knot of stage +1 whose predecessor is of stage -1;
  * impulse: trapezoidal integral of n·f over every segment touching a contact knot
    (free knots carry f = 0, so this is the integral over the whole horizon);
  * for dimension < 3 with 3-vectors in the file, the axis of largest |ydot0| is kept,
    plus the remaining axes in x, y, z order (2-D of a y-motion: (x, y)).

Variants of the formulation that jaxto does not offer, for scripts/paper_variants.py (keyword arguments
of `build`; none given: the canonical formulation):
  * ``desired=(low, high, weight)``: the desired force of the stages in ``free_stages`` (default both) a
    decision variable within [low, high] N at a cost of weight per N (the others keep the file's);
  * ``goal_stage=-1``: the goal position imposed at the hand-over knot (the end of the halting stage)
    instead of the last knot;
  * ``priced="contact"``: the duration cost (cost.duration) on the contact phases only;
  * ``contact_time=T``: the contact phases' total time fixed at T s;
  * ``horizon=(low, high)``: the whole motion's time Σ n_p ΔT_p within [low, high] s;
  * ``dt_free=(low, high)``: the free phases' ΔT bounds in place of timing.dt;
  * ``push_per_m=k``: the pushing stage's desired force k N/m times the distance from the object's
    position at the hand-over knot to the goal.

CLI:  python scripts/casadi_peer.py SCENARIO.toml [--repeat N] [--no-expand] [--agnostic]
"""
import argparse
import json
import statistics
import sys
import time
import tomllib

import casadi as ca
import numpy as np

MU_C = 0.5      # friction coefficient of the pyramid
EPS_V = 0.01    # rolling-friction smoothing, m/s
GRAV = 9.81
NAMES = ("y", "yd", "c", "cd", "cdd", "f", "fd")


def _axes(scn, nu):
    v0 = np.abs(np.asarray(scn["initial"]["velocity"], float))
    if len(v0) == nu:
        return list(range(nu))
    first = int(np.argmax(v0))
    return sorted([first] + [a for a in range(len(v0)) if a != first][: nu - 1])


def _stage_value(desired, stage):
    """force.desired: a number, or a table by stage ("-1", "1" / "+1" keys)."""
    if isinstance(desired, dict):
        for key in (str(stage), f"{stage:+d}", stage):
            if key in desired:
                return float(desired[key])
        raise KeyError(f"force.desired has no entry for stage {stage}")
    return float(desired)


def _tangents(n):
    """Orthonormal tangent directions of the unit normal n (nu - 1 of them)."""
    nu = len(n)
    if nu == 1:
        return []
    if nu == 2:
        return [np.array([-n[1], n[0]])]
    e = np.eye(3)[int(np.argmin(np.abs(n)))]
    t1 = e - (e @ n) * n
    t1 /= np.linalg.norm(t1)
    return [t1, np.cross(n, t1)]


class Peer:
    """The NLP built once for one scenario; `solve()` runs IPOPT from the default guess.

    exact_bounds: IPOPT on the bounds as given (``bound_relax_factor`` 0) instead of its default, which
    relaxes every bound by 1e-8 of its size: at an active bound (α at 20) that buys objective beyond
    the 1e-6 to which the envelope compares optima, and costs IPOPT iterations (halt: 66 against 36)."""

    def __init__(self, scn, expand=True, agnostic=None, desired=None, free_stages=(-1, 1), goal_stage=1,
                 priced="all", contact_time=None, horizon=None, dt_free=None, push_per_m=None, exact_bounds=False):
        self.scn = scn
        method = scn.get("method", "aware")
        self.agnostic = (method == "agnostic") if agnostic is None else bool(agnostic)
        nu = int(scn.get("dimension", 3))
        ax = _axes(scn, nu)
        vec = lambda v: np.asarray(v, float)[ax] if len(v) != nu else np.asarray(v, float)
        obj, ini, rob, frc, cst = (scn[k] for k in ("object", "initial", "robot", "force", "cost"))
        M, b = float(obj["mass"]), float(obj.get("half_size", 0.1))
        mu_r = float(obj.get("rolling_friction", 0.0))
        y0, v0, c0 = vec(ini["position"]), vec(ini["velocity"]), vec(ini["ee_position"])
        n = -v0 / np.linalg.norm(v0)
        clo, chi = vec(rob["workspace_lo"]), vec(rob["workspace_hi"])
        amax, fmax = float(rob["max_acceleration"]), float(rob["max_force"])
        vjump = float(rob.get("velocity_jump", 0.0))
        alo, ahi = map(float, frc.get("alpha", [0.5, 20.0]))
        dtlo, dthi = map(float, scn["timing"]["dt"])
        w_a, w_acc = float(cst.get("alpha", 1.0)), float(cst.get("acceleration", 1e-2))
        w_f = float(cst.get("force", 1e-4))
        if self.agnostic and method != "agnostic":
            w_T = 1.0   # the agnostic variant's default; the file's value is the aware one's
        else:
            w_T = float(cst.get("duration", 1.0 if self.agnostic else 0.0))

        phases = scn["phase"]
        P = len(phases)
        seg_phase, seg_mode, seg_stage = [], [], []
        for p, ph in enumerate(phases):
            k = 1 if ph["mode"] == "contact" else 0
            l = int(ph.get("stage", -1)) if k else 0
            seg_phase += [p] * int(ph["knots"])
            seg_mode += [k] * int(ph["knots"])
            seg_stage += [l] * int(ph["knots"])
        N = len(seg_phase)
        kmode = seg_mode + [seg_mode[-1]]
        kstage = seg_stage + [seg_stage[-1]]
        stages = sorted({l for l in seg_stage if l != 0}) if not self.agnostic else []
        self.N, self.P, self.nu, self.n, self.stages = N, P, nu, n, stages
        self.phase_contact = [ph["mode"] == "contact" for ph in phases]
        self.phase_n = [int(ph["knots"]) for ph in phases]
        fd_l = {l: _stage_value(frc["desired"], l) * n for l in stages}

        # ---- decision variables: 7 knot blocks (N+1, nu), dT (P), alpha (L)
        nk = (N + 1) * nu
        n_fd = len(stages) if desired is not None else 0
        nx = 7 * nk + P + len(stages) + n_fd
        x = ca.MX.sym("x", nx)
        blk = {nm: ca.reshape(x[j * nk:(j + 1) * nk], nu, N + 1) for j, nm in enumerate(NAMES)}
        dT = x[7 * nk:7 * nk + P]
        alpha = {l: x[7 * nk + P + j] for j, l in enumerate(stages)}
        fd_var = {l: x[7 * nk + P + len(stages) + j] for j, l in enumerate(stages) if desired is not None}
        if desired is not None:
            fd_l = {l: (fd_var[l] if l in free_stages else _stage_value(frc["desired"], l)) * n for l in stages}
        h_knot = next((i for i in range(1, N + 1) if kstage[i - 1] == -1 and kstage[i] == 1), None)
        Y, Yd, C, Cd, Cdd, F, Fd = (blk[nm] for nm in NAMES)
        if push_per_m is not None:
            fd_l[1] = push_per_m * ca.dot(ca.DM(n), ca.DM(vec(scn["goal"]["position"])) - Y[:, h_knot]) * n
        lbx, ubx = np.full(nx, -np.inf), np.full(nx, np.inf)

        def idx(nm, i):            # indices of knot i of block nm in x
            j = NAMES.index(nm)
            return slice(j * nk + i * nu, j * nk + (i + 1) * nu)

        def fix(nm, i, val):
            lbx[idx(nm, i)] = val
            ubx[idx(nm, i)] = val

        nT = [ca.DM(n)]
        acc = [kmode[i] * F[:, i] / M
               - (mu_r * GRAV * Yd[:, i] / ca.sqrt(ca.sumsqr(Yd[:, i]) + EPS_V ** 2)
                  if mu_r else 0) for i in range(N + 1)]
        g, lbg, ubg = [], [], []

        def add(expr, lo, hi):
            expr = ca.vec(expr)
            g.append(expr)
            lbg.extend(np.broadcast_to(lo, expr.shape[0]).tolist())
            ubg.extend(np.broadcast_to(hi, expr.shape[0]).tolist())

        J = 0
        for i in range(N):
            h, j = dT[seg_phase[i]], i + 1
            # object dynamics, every segment
            add(Y[:, j] - Y[:, i] - h / 2 * (Yd[:, i] + Yd[:, j]), 0, 0)
            add(Yd[:, j] - Yd[:, i] - h / 2 * (acc[i] + acc[j]), 0, 0)
            if kmode[i] == 0 and kmode[j] == 0:            # free -> free
                add(C[:, j] - C[:, i] - h / 2 * (Cd[:, i] + Cd[:, j]), 0, 0)
                add(Cd[:, j] - Cd[:, i] - h / 2 * (Cdd[:, i] + Cdd[:, j]), 0, 0)
            elif kmode[i] != kmode[j]:                     # mode transition
                add(C[:, j] - C[:, i] - h * Cd[:, i], 0, 0)
                add(Cd[:, j] - Cd[:, i], -vjump, vjump)
            elif not self.agnostic:                        # contact -> contact: cd-DS
                a_l, fdes = alpha[seg_stage[i]], fd_l[seg_stage[i]]
                phi = [a_l ** 2 * (fdes - F[:, q]) - 2 * a_l * Fd[:, q] for q in (i, j)]
                add(F[:, j] - F[:, i] - h / 2 * (Fd[:, i] + Fd[:, j]), 0, 0)
                add(Fd[:, j] - Fd[:, i] - h / 2 * (phi[0] + phi[1]), 0, 0)
            J += w_acc * h / 2 * (ca.sumsqr(Cdd[:, i]) + ca.sumsqr(Cdd[:, j]))
            J += w_f * h / 2 * (ca.sumsqr(F[:, i]) + ca.sumsqr(F[:, j]))
        J += w_a * sum(-l * alpha[l] for l in stages)
        if desired is not None:
            J += desired[2] * sum(fd_var[l] for l in stages if l in free_stages)
        J += w_T * sum(self.phase_n[p] * dT[p] for p in range(P) if priced == "all" or self.phase_contact[p])
        if horizon is not None:
            add(sum(self.phase_n[p] * dT[p] for p in range(P)), *horizon)
        if contact_time is not None:
            add(sum(self.phase_n[p] * dT[p] for p in range(P) if self.phase_contact[p]), contact_time, contact_time)

        tans = _tangents(n)
        for i in range(N + 1):
            lbx[idx("c", i)], ubx[idx("c", i)] = clo, chi          # workspace box
            lbx[idx("cdd", i)], ubx[idx("cdd", i)] = -amax, amax   # acceleration limit
            nf = ca.dot(nT[0], F[:, i])
            if kmode[i] == 0:                                      # free knot
                fix("f", i, 0.0)
                fix("fd", i, 0.0)
                add(-ca.dot(nT[0], C[:, i] - Y[:, i]) - b, 0, np.inf)
                continue
            add(C[:, i] - (Y[:, i] - b * nT[0]), 0, 0)             # contact knot
            add(Cd[:, i] - Yd[:, i], 0, 0)
            add(Cdd[:, i] - acc[i], 0, 0)
            add(nf, 0, fmax)
            if len(tans) == 1:
                add(ca.dot(ca.DM(tans[0]), F[:, i]) - MU_C * nf, -np.inf, 0)
                add(-ca.dot(ca.DM(tans[0]), F[:, i]) - MU_C * nf, -np.inf, 0)
            elif len(tans) == 2:
                t1, t2 = ca.DM(tans[0]), ca.DM(tans[1])
                for s1 in (1, -1):
                    for s2 in (1, -1):
                        add(s1 * ca.dot(t1, F[:, i]) + s2 * ca.dot(t2, F[:, i]) - MU_C * nf,
                            -np.inf, 0)
            if self.agnostic:
                fix("fd", i, 0.0)                                  # no force rate
            elif i == 0 or kmode[i - 1] == 0:                      # first contact knot
                fix("f", i, 0.0)
                fix("fd", i, 0.0)
            if i > 0 and kmode[i - 1] == 1 and kstage[i - 1] == -1 and kstage[i] == 1:
                fix("yd", i, 0.0)                                  # hand-over knot
        fix("y", 0, y0)
        fix("yd", 0, v0)
        fix("c", 0, c0)
        fix("cd", 0, 0.0)
        goal = scn.get("goal", {})
        if "velocity" in goal:
            fix("yd", N, vec(goal["velocity"]))
        if "position" in goal:
            at = N if goal_stage == 1 else next(i for i in range(1, N + 1) if kstage[i - 1] == -1 and kstage[i] == 1)
            fix("y", at, vec(goal["position"]))
        lbx[7 * nk:7 * nk + P], ubx[7 * nk:7 * nk + P] = dtlo, dthi
        if dt_free is not None:
            for p in range(P):
                if not self.phase_contact[p]:
                    lbx[7 * nk + p], ubx[7 * nk + p] = dt_free
        lbx[7 * nk + P:7 * nk + P + len(stages)], ubx[7 * nk + P:7 * nk + P + len(stages)] = alo, ahi
        if desired is not None:
            for j, l in enumerate(stages):                     # a stage not freed keeps the file's
                k = 7 * nk + P + len(stages) + j
                lbx[k], ubx[k] = (desired[0], desired[1]) if l in free_stages else (_stage_value(frc["desired"], l),) * 2

        # ---- default initial guess
        t = 0.05 * np.arange(N + 1)
        guess = {nm: np.zeros((N + 1, nu)) for nm in NAMES}
        guess["y"] = y0 + t[:, None] * v0
        guess["yd"][:] = v0
        guess["c"][:] = c0
        fd0 = [np.clip([_stage_value(frc["desired"], l) for l in stages], desired[0], desired[1])] if n_fd else []
        self.x0 = np.concatenate([guess[nm].ravel() for nm in NAMES]
                                 + [np.full(P, 0.05), np.full(len(stages), 5.0)] + fd0)
        self.lbx, self.ubx, self.lbg, self.ubg = lbx, ubx, np.array(lbg), np.array(ubg)
        self.nk = nk
        opts = {"ipopt.print_level": 0, "print_time": False, "expand": bool(expand),
                "ipopt.sb": "yes", **({"ipopt.bound_relax_factor": 0.0} if exact_bounds else {})}
        self.solver = ca.nlpsol("peer", "ipopt", {"x": x, "f": J, "g": ca.vertcat(*g)}, opts)
        self._fg = ca.Function("fg", [x], [J, ca.vertcat(*g)])

    def evaluate(self, x):
        """(objective, largest violation of the constraints and bounds) of this transcription at x."""
        x = np.asarray(x, float)
        f, g = (np.asarray(v, float).ravel() for v in self._fg(x))
        viol = max(0.0, np.max(self.lbg - g, initial=0.0), np.max(g - self.ubg, initial=0.0),
                   np.max(self.lbx - x, initial=0.0), np.max(x - self.ubx, initial=0.0))
        return float(f[0]), float(viol)

    def solve(self, x0=None):
        """Solve from the default initial guess (or x0); returns the result dict."""
        t0 = time.perf_counter()
        sol = self.solver(x0=self.x0 if x0 is None else x0, lbx=self.lbx, ubx=self.ubx,
                          lbg=self.lbg, ubg=self.ubg)
        wall = time.perf_counter() - t0
        st = self.solver.stats()
        xs = np.asarray(sol["x"]).ravel()
        N, P, nu, nk = self.N, self.P, self.nu, self.nk
        out = {nm: xs[j * nk:(j + 1) * nk].reshape(N + 1, nu) for j, nm in enumerate(NAMES)}
        dT = xs[7 * nk:7 * nk + P]
        seg_h = np.concatenate([np.full(self.phase_n[p], dT[p]) for p in range(P)])
        contact_knot = np.array([self.phase_contact[p] for p in range(P)
                                 for _ in range(self.phase_n[p])] + [self.phase_contact[-1]])
        nf = out["f"] @ self.n
        touch = contact_knot[:-1] | contact_knot[1:]
        res = {
            "objective": float(sol["f"]),
            "alpha": {str(l): float(xs[7 * nk + P + j]) for j, l in enumerate(self.stages)},
            "desired": xs[7 * nk + P + len(self.stages):].tolist(),
            "dt": dT.tolist(),
            "contact_duration": float(sum(self.phase_n[p] * dT[p] for p in range(P)
                                          if self.phase_contact[p])),
            "peak_force": float(nf.max()),
            "impulse": float(np.sum((seg_h / 2 * (nf[:-1] + nf[1:]))[touch])),
            "status": st["return_status"],
            "success": bool(st["success"]),
            "iterations": int(st["iter_count"]),
            "solve_seconds": wall,
        }
        res.update(out)
        return res


def build(scenario: dict, expand: bool = True, agnostic=None, **variant) -> Peer:
    """Build the NLP once for a parsed scenario; agnostic=None follows scenario['method']; variant: the
    variants of the module's docstring (none given: the canonical formulation)."""
    return Peer(scenario, expand=expand, agnostic=agnostic, **variant)


def main(argv=None):
    """CLI: solve a scenario, print the results and the median of N warm solves as JSON."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario")
    ap.add_argument("--repeat", type=int, default=5, help="timed warm solves (default 5)")
    ap.add_argument("--no-expand", action="store_true", help="keep the MX graph (expand=False)")
    ap.add_argument("--agnostic", action="store_true", help="the impact-agnostic variant")
    ap.add_argument("--trajectories", action="store_true", help="also print knot arrays")
    a = ap.parse_args(argv)
    with open(a.scenario, "rb") as fh:
        scn = tomllib.load(fh)
    t0 = time.perf_counter()
    peer = build(scn, expand=not a.no_expand, agnostic=True if a.agnostic else None)
    t_build = time.perf_counter() - t0
    res = peer.solve()                                   # warm-up (first call)
    times = [peer.solve()["solve_seconds"] for _ in range(max(a.repeat, 1))]
    out = {k: v for k, v in res.items() if k not in NAMES}
    out.update(file=a.scenario, method="agnostic" if peer.agnostic else "aware",
               expand=not a.no_expand, build_seconds=t_build,
               median_solve_seconds=statistics.median(times), repeat=len(times))
    if a.trajectories:
        out.update({nm: res[nm].tolist() for nm in NAMES})
    json.dump(out, sys.stdout, indent=1)
    print()


if __name__ == "__main__":
    main()
