"""The SQP's globalisation: an l1-merit backtracking line search with a second-order correction, and its watchdog.

The line search accepts the first step fraction t ∈ {1, ½, ¼, …} whose merit f + ν‖c‖₁ meets
Armijo's condition, after trying the second-order correction at t = 1 (the step re-solved for
the constraints' curvature, against the Maratos effect; repeated for what each correction leaves,
as IPOPT's, up to SOC_ROUNDS times).

The watchdog (Chamberlain's nonmonotone rule, Nocedal & Wright §15.6) stops the merit from
creeping: where an exact step is cut below SHORT, the full step is taken instead, and up to WATCH
more full steps after it, each from where the last one led.  As soon as a point meets Armijo's
condition against the merit at the saved point (at its ν), the new path is kept; otherwise the
SQP returns to the saved point and takes the cut step it had found there.  Along a curved valley
of the feasible set (a force limit active along a contact stage whose timing must move: light
objects, f_d near M a_max), the exact steps' linearisation is good for the step's direction but
not its length, and the l1 merit cut every step to 1/128 for hundreds of iterations; the full
steps return to the valley within a step or two.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

SHORT = 1.0 / 16          # an exact step cut below this fraction starts the watchdog
WATCH = 3                 # full steps after the first before the watchdog gives up
SOC_ROUNDS = 4            # second-order corrections of one step at most


class Search(NamedTuple):
    """A line search's outcome, and what the watchdog takes from it."""
    found: tuple | None   # (z, t[, derivatives]): the accepted point; None where no t decreases the merit
    full: tuple           # (z, 1.0, the derivatives there with the QP's multipliers, or None): the full step
    phi0: float           # the merit at the start, at the search's ν
    dphi: float           # its predicted change along the whole step


def search(sqp, st, d, sol, l, u, a_data, elastic) -> Search:
    """The accepted point (z, step fraction t) by l1-merit backtracking with a second-order correction
    (the full step's derivatives, with the QP's multipliers, as a third item where t = 1)."""
    me, mi = sqp.sizes[1], sqp.sizes[2]
    z, dz, y = st["z"], sol.x, sol.y
    c1 = sqp.l1(d["ce"], d["ci"])
    gd = float(d["g"] @ dz)
    ymax = np.max(np.abs(y[: me + mi]), initial=0.0)
    need = 1.5 * ymax + 1e-3
    if not elastic and st["viol"] <= sqp.o["nu_reset_viol"] and st["nu"] > 1e3 * need:
        # the elastic phase is over and the point nearly feasible: a weight grown there for the
        # violation (up to ν_max) would now cut every step to the merit's curvature of ν·|c|
        # (halting steps of 1e-3); back to ten times what the multipliers need
        st["nu"] = 10.0 * need
    nu = max(st["nu"], need)
    st["nu"] = nu = min(sqp.o["nu_max"], nu)
    phi0 = float(d["f"]) + nu * c1
    dphi = gd - nu * c1
    if elastic:
        dphi = min(dphi, 0.0)
    trial = np.clip(z + dz, sqp.lo, sqp.hi)
    # the full step's derivatives (with the QP's multipliers): the next iterate's, if it is accepted
    known = sqp._derivatives(trial, y[:me], np.maximum(y[me:me + mi], 0.0))
    if known is None:
        phi_t, ce_t, ci_t = np.inf, None, None
    else:
        ce_t, ci_t = known["ce"], known["ci"]
        phi_t = float(known["f"]) + nu * sqp.l1(ce_t, ci_t)
    full = (trial, 1.0, known)
    if np.isfinite(phi_t) and (phi_t <= phi0 + sqp.o["armijo"] * dphi or abs(dphi) <= 1e-14 * (1 + abs(phi0))):
        return Search(full, full, phi0, dphi)
    if known is None:
        phi_t, ce_t, ci_t = sqp._merit(trial, nu)     # a derivative, not a value, may be what is not finite
    if not elastic:
        soc = _second_order(sqp, st, d, sol, l, u, a_data, ce_t, ci_t, phi0, dphi)
        if soc is not None:
            return Search((soc, 1.0), full, phi0, dphi)
    t = 1.0
    for _ in range(sqp.o["max_backtracks"]):
        t *= 0.5
        cut = np.clip(z + t * dz, sqp.lo, sqp.hi)
        if sqp._merit(cut, nu)[0] <= phi0 + sqp.o["armijo"] * t * dphi:
            return Search((cut, t), full, phi0, dphi)
    return Search(None, full, phi0, dphi)


def _second_order(sqp, st, d, sol, l, u, a_data, ce_t, ci_t, phi0, dphi):
    """Correct the step for the curvature of the constraints (up to SOC_ROUNDS corrections, each for
    what the last one left, while they reduce the violation by a tenth or more); None if that fails."""
    n, me, mi, nb = sqp.sizes
    x, before = sol.x, np.inf
    for _ in range(SOC_ROUNDS):
        lin = sqp._linear_part(d, x)
        shift = np.concatenate([ce_t - d["ce"] - lin[:me], ci_t - d["ci"] - lin[me:me + mi], np.zeros(nb)])
        if st.get("working") is not None:
            # on the step's own working set only: one that needs other rows rarely gave an accepted
            # correction (envelope: 2 of 45), at 2 ms a try on the friction planner's first plans
            soc = sqp.polish(d["h"], d["g"], a_data, l - shift, u - shift, st["working"], max_rounds=1)
            x = None if soc is None else soc[0]
        else:
            soc = sqp.qp.solve(d["g"], l - shift, u - shift, x0=sol.x, y0=sol.y, accurate=True)
            x = soc.x if soc.status in ("solved", "inaccurate") else None
        if x is None:
            return None
        trial = np.clip(st["z"] + x, sqp.lo, sqp.hi)
        phi, ce_t, ci_t = sqp._merit(trial, st["nu"])
        if phi <= phi0 + sqp.o["armijo"] * dphi:
            return trial
        c1 = sqp.l1(ce_t, ci_t)
        if not np.isfinite(c1) or c1 > 0.9 * before:
            return None
        before = c1
    return None


class Watchdog:
    """The watchdog's state across the SQP's iterations: the saved point (a shallow copy of the SQP's
    state, whose arrays the SQP replaces rather than changes), its merit and the cut step found there."""

    def __init__(self):
        self.saved = None

    def reset(self):
        self.saved = None

    @property
    def active(self):
        return self.saved is not None

    def start(self, st, search: Search, sol):
        """Save the point, its merit and its cut step (search.found, of the QP solution sol); returns the
        full step to take instead."""
        self.saved = dict(state=dict(st), nu=st["nu"], phi0=search.phi0, dphi=search.dphi, left=WATCH,
                          found=search.found, sol=sol)
        return search.full

    def check(self, sqp, st):
        """At a point the watchdog's full steps led to: "kept" (Armijo's condition against the saved
        merit holds: the watchdog ends), "go on" (another full step) or "back" (none left)."""
        w = self.saved
        phi = float(st["d"]["f"]) + w["nu"] * sqp.l1(st["d"]["ce"], st["d"]["ci"])
        if np.isfinite(phi) and phi <= w["phi0"] + sqp.o["armijo"] * w["dphi"]:
            self.saved = None
            return "kept"
        w["left"] -= 1
        return "go on" if w["left"] >= 0 else "back"

    def back(self, st):
        """Return st to the saved point (the iteration count goes on); (found, sol): its cut step."""
        w, self.saved = self.saved, None
        it = st["it"]
        st.clear()
        st.update(w["state"])
        st["it"] = it
        return w["found"], w["sol"]
