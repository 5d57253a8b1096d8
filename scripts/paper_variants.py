"""The paper's two halt-push sweeps under each candidate formulation, measured against its published α (docs/reproduce.md).

The paper (section "Halt-Push the object with multi-mode TO"): at a desired position of 0.8 m, α_−1
falls from 7.72 to 2.23 as the workspace limit grows from 0.1 to 0.5 m (its figure's points: 0.1,
0.12, 0.2, 0.5 m); at a 0.5 m workspace it falls from 2.23 to 1.75 as the desired position moves
from 0.8 to 0.4 m (points 0.8, 0.6, 0.4 m), with a similar contact duration and a falling peak
force; α_+1 stays at its bound 20 throughout. Each candidate plans both sweeps, every point from
the default first guess, and is scored on those statements:

- frames (where the workspace limit w and the desired position y* are measured), in the canonical
  formulation: "far end" (the workspace reaches w back from its far end y = 1 m, y* from the
  object's start), "box centre" (the box is 0.75 ± w/2 m) and "robot" (y* measured back from
  y = 0.95 m, against the motion, the box [0.2, 0.2 + w] m: `halt_push_paper`'s frame);
- costs, in the far-end frame: a duration cost w_T (the paper: "minimize duration of motion") with
  f_d = 20 N in both stages or a 6 N push (the duration variant: w_T = 1 with the 6 N push), the
  window of w_T around it, and a force cost 100× the default;
- transcriptions in the CasADi peer (scripts/casadi_peer.py, IPOPT): the desired force of each
  stage a decision variable within [1, 200] N at 0.03 per N (also with the object starting at
  0.2 m, so that it reaches the narrowest boxes in time), and the goal imposed at the end of the
  halting stage; the peer also re-solves the duration variant;
- in the peer, on the duration variant: f_d free at 0.1 per N with its duration cost (also with the
  object starting at 0.3 m), the duration cost on the contact phases only, the contact fixed at
  2 s, the free phase's ΔT up to 0.5 s, a push whose f_d grows with its distance; in jaxto, the
  workspace 0.9 ± w m around the end-effector's start;
- a limit on the whole motion's time (2.5 s, the "robot" frame, no duration cost, a 6 N push),
  alone and with the halting stage's f_d (or both stages') free at 0.1 per N, in the peer; the
  latter in jaxto too (`halt_push_paper`: timing.horizon, force.desired_range, cost.desired).

    python scripts/paper_variants.py [--only NAME ...] [--json FILE]

prints one table row per candidate (α_−1 at every point, "inf" where infeasible or not converged,
the relative errors against 7.72, 2.23 and 1.75, and which statements hold).
"""
from __future__ import annotations

import argparse
import copy
import json
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import casadi_peer  # noqa: E402
import jax  # noqa: E402

from jaxto.planning.planner import Planner  # noqa: E402
from jaxto.problem import scenario  # noqa: E402
from jaxto.studies import paper_sweeps  # noqa: E402

jax.config.update("jax_enable_x64", True)

WORKSPACES = (0.5, 0.2, 0.12, 0.1)
POSITIONS = (0.8, 0.6, 0.4)


def _axis_set(raw, section, key, value):
    raw[section][key] = [value if i == 1 else x for i, x in enumerate(raw[section][key])]


def far_end(raw, w, y):
    _axis_set(raw, "robot", "workspace_lo", 1.0 - w)
    _axis_set(raw, "robot", "workspace_hi", 1.0)
    _axis_set(raw, "initial", "ee_position", 0.95)
    _axis_set(raw, "goal", "position", y)


def far_end_nearer(raw, w, y):
    """far_end with the object starting 0.2 m along the motion: it reaches the narrowest boxes within the
    free phase's 2 s (10 segments of at most 0.2 s), which it does not from the origin."""
    far_end(raw, w, y)
    _axis_set(raw, "initial", "position", 0.2)


def far_end_from(start):
    """far_end with the object starting at y = start [m]."""
    def frame(raw, w, y):
        far_end(raw, w, y)
        _axis_set(raw, "initial", "position", start)
    return frame


def ee_box(raw, w, y):
    """The workspace reaching w either side of the end-effector's start at y = 0.9 m (the end-effector's
    travel from its start), y* from the object's start at the origin."""
    _axis_set(raw, "robot", "workspace_lo", 0.9 - w)
    _axis_set(raw, "robot", "workspace_hi", 0.9 + w)
    _axis_set(raw, "initial", "ee_position", 0.9)
    _axis_set(raw, "goal", "position", y)


def box_centre(raw, w, y):
    _axis_set(raw, "robot", "workspace_lo", 0.75 - w / 2)
    _axis_set(raw, "robot", "workspace_hi", 0.75 + w / 2)
    _axis_set(raw, "initial", "ee_position", 0.75)
    _axis_set(raw, "goal", "position", y)


def robot(raw, w, y):
    _axis_set(raw, "robot", "workspace_lo", 0.2)
    _axis_set(raw, "robot", "workspace_hi", 0.2 + w)
    _axis_set(raw, "initial", "ee_position", 0.25)
    _axis_set(raw, "goal", "position", 0.95 - y)


def canonical(raw):
    raw["cost"]["duration"] = 0.0
    raw["force"]["desired"] = {"-1": 20.0, "1": 20.0}


def costs(duration=0.0, push=20.0, force=1e-4):
    def apply(raw):
        raw["cost"].update(duration=duration, force=force)
        raw["force"]["desired"] = {"-1": 20.0, "1": push}
    return apply


def _as_is(raw):
    return None


def base():
    """The raw task the candidates start from: `halt_push_paper` without its time limit and free halting
    force, with a duration cost w_T = 1 instead (the duration-cost candidates' formulation)."""
    raw = scenario.read(paper_sweeps.SCENARIO)
    for sect, key in paper_sweeps.PAPER_ONLY:
        raw[sect].pop(key, None)
    raw["cost"]["duration"] = 1.0
    return raw


def paper(raw):
    """halt_push_paper's formulation in jaxto: the motion within 2.5 s, f_d,−1 in [1, 200] N at 0.1 per N,
    a 6 N push, no duration cost."""
    costs(push=6.0)(raw)
    raw["force"]["desired_range"] = {"-1": [1.0, 200.0]}
    raw["cost"]["desired"] = 0.1
    raw["timing"]["horizon"] = 2.5


# name → (what, frame, formulation, solver, peer options)
CANDIDATES = {
    "far end": ("canonical formulation, workspace back from y = 1 m", far_end, canonical, "jaxto", {}),
    "box centre": ("canonical formulation, box 0.75 ± w/2 m", box_centre, canonical, "jaxto", {}),
    "robot": ("canonical formulation, y* back from y = 0.95 m", robot, canonical, "jaxto", {}),
    "duration": ("far end + w_T = 1", far_end, costs(duration=1.0), "jaxto", {}),
    "duration, 6 N push": ("the duration variant: far end + w_T = 1, f_d,+1 = 6 N", far_end, _as_is, "jaxto", {}),
    "w_T = 0.8": ("the duration variant with w_T = 0.8", far_end, costs(duration=0.8, push=6.0), "jaxto", {}),
    "w_T = 1.25": ("the duration variant with w_T = 1.25", far_end, costs(duration=1.25, push=6.0), "jaxto", {}),
    "force cost": ("far end + w_f = 1e-2", far_end, costs(force=1e-2), "jaxto", {}),
    "free f_d": ("far end, f_d per stage in [1, 200] N at 0.03/N (peer)", far_end, canonical, "peer",
                 {"desired": (1.0, 200.0, 0.03)}),
    "free f_d, from 0.2 m": ("as free f_d, the object starting at y = 0.2 m (peer)", far_end_nearer, canonical, "peer",
                             {"desired": (1.0, 200.0, 0.03)}),
    "goal at halt": ("far end, y_N = y* at the end of the halting stage (peer)", far_end, canonical, "peer",
                     {"goal_stage": -1}),
    "peer check": ("the duration variant in the peer", far_end, _as_is, "peer", {}),
    "free f_d + w_T": ("the duration variant, f_d per stage in [1, 200] N at 0.1/N (peer)", far_end, _as_is, "peer",
                       {"desired": (1.0, 200.0, 0.1)}),
    "free f_d + w_T, from 0.3 m": ("the same, the object starting at y = 0.3 m (peer)", far_end_from(0.3), _as_is,
                                   "peer", {"desired": (1.0, 200.0, 0.1)}),
    "contact priced": ("the duration variant, w_T on the contact phases only (peer)", far_end, _as_is, "peer",
                       {"priced": "contact"}),
    "contact 2 s": ("the duration variant, the contact fixed at 2 s (peer)", far_end, _as_is, "peer", {"contact_time": 2.0}),
    "free ΔT to 0.5 s": ("the duration variant, the free phase's ΔT up to 0.5 s (peer)", far_end, _as_is, "peer",
                         {"dt_free": (0.005, 0.5)}),
    "push ∝ distance": ("the duration variant, f_d,+1 = 20 N/m × the push's distance (peer)", far_end, _as_is, "peer",
                        {"push_per_m": 20.0}),
    "EE box": ("the duration variant, the workspace 0.9 ± w m around the end-effector's start", ee_box, _as_is, "jaxto", {}),
    "horizon": ("y* back from 0.95 m, w_T = 0, 6 N push, the motion within 2.5 s (peer)", robot,
                costs(push=6.0), "peer", {"horizon": (0.0, 2.5)}),
    "horizon + free halt f_d": ("the same, f_d,−1 in [1, 200] N at 0.1/N (peer)", robot, costs(push=6.0), "peer",
                                {"horizon": (0.0, 2.5), "desired": (1.0, 200.0, 0.1), "free_stages": (-1,)}),
    "horizon + free f_d": ("the same, f_d of both stages free (peer)", robot, costs(push=6.0), "peer",
                           {"horizon": (0.0, 2.5), "desired": (1.0, 200.0, 0.1)}),
    "halt_push_paper": ("horizon + free halt f_d in jaxto (the built-in scenario)", robot, paper, "jaxto", {}),
    "horizon 3 s + free halt f_d": ("horizon + free halt f_d within 3 s (peer)", robot, costs(push=6.0), "peer",
                                    {"horizon": (0.0, 3.0), "desired": (1.0, 200.0, 0.1), "free_stages": (-1,)}),
}


class Solver:
    """Solves raw scenario dicts with jaxto (one planner per structure, no hot start) or the CasADi peer."""

    def __init__(self):
        self.planners = {}

    def jaxto(self, raw):
        structure, params = scenario.parse(raw)
        if structure not in self.planners:
            self.planners[structure] = Planner(structure, params, {"hot_start": False})
        p = self.planners[structure].solve(params)
        return {"ok": p.status == "converged", "alpha": p.alpha[-1], "alpha_push": p.alpha[1],
                "peak": p.peak_force, "duration": p.contact_duration}

    def peer(self, raw, options):
        r = casadi_peer.build(raw, **options).solve()
        return {"ok": r["success"], "alpha": r["alpha"]["-1"], "alpha_push": r["alpha"]["1"],
                "peak": r["peak_force"], "duration": r["contact_duration"]}


def measure(solver, name):
    """Both sweeps of one candidate: {"workspace": [point, ...], "desired_position": [...]}."""
    _, frame, formulation, engine, options = CANDIDATES[name]
    start = base()
    out = {}
    for key, points in (("workspace", [(w, 0.8) for w in WORKSPACES]), ("desired_position", [(0.5, y) for y in POSITIONS])):
        rows = []
        for w, y in points:
            raw = copy.deepcopy(start)
            formulation(raw)
            frame(raw, w, y)
            rows.append(solver.jaxto(raw) if engine == "jaxto" else solver.peer(raw, options))
        out[key] = rows
    return out


def _decreasing(values, rows):
    """Every converged point below the one before by more than 0.1 %, and at least two of them."""
    a = np.array([r[values] for r in rows if r["ok"]])
    return len(a) >= 2 and bool(np.all(np.diff(a) < -1e-3 * np.abs(a[:-1])))


def verdict(m):
    """The published statements a candidate's sweeps meet, and its errors against 7.72, 2.23, 1.75."""
    ws, ds = m["workspace"], m["desired_position"]
    ws_up = ws[::-1]                                # growing workspace
    both = ws + ds
    duration = [r["duration"] for r in ds if r["ok"]]

    def err(row, value):
        return row["alpha"] / value - 1 if row["ok"] else None

    return {"all feasible": all(r["ok"] for r in both),
            "alpha_-1 falls with w": _decreasing("alpha", ws_up),
            "alpha_-1 falls with y*": _decreasing("alpha", ds),
            "alpha_+1 = 20": all(abs(r["alpha_push"] - 20.0) < 1e-3 for r in both if r["ok"]),
            "peak falls with w": _decreasing("peak", ws_up), "peak falls with y*": _decreasing("peak", ds),
            "contact within 15 % over y*": len(duration) == len(ds) and max(duration) <= 1.15 * min(duration),
            "errors": [err(ws[WORKSPACES.index(0.1)], 7.72), err(ws[WORKSPACES.index(0.5)], 2.23),
                       err(ds[POSITIONS.index(0.4)], 1.75)]}


def row(name, m, v):
    cell = lambda r: f"{r['alpha']:.2f}" if r["ok"] else "inf"  # noqa: E731
    errors = " / ".join("—" if e is None else f"{e * 100:+.0f} %" for e in v["errors"])
    held = [k for k, ok in v.items() if k != "errors" and ok]
    return (f"| {name} | {' / '.join(cell(r) for r in m['workspace'])} | {' / '.join(cell(r) for r in m['desired_position'])} "
            f"| {errors} | {', '.join(held) or '—'} |")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="+", choices=list(CANDIDATES), help="measure these candidates only")
    ap.add_argument("--json", metavar="FILE", help="also write every point as JSON")
    a = ap.parse_args(argv)
    solver, results = Solver(), {}
    print(f"| candidate | α−1 at w = {' / '.join(f'{w:g}' for w in WORKSPACES)} m (y* = 0.8 m) "
          f"| α−1 at y* = {' / '.join(f'{y:g}' for y in POSITIONS)} m (w = 0.5 m) | error vs 7.72 / 2.23 / 1.75 | holds |")
    print("|---|---|---|---|---|")
    print("| the paper | 2.23 / — / — / 7.72 | 2.23 / — / 1.75 | | every statement |")
    for name in a.only or CANDIDATES:
        m = measure(solver, name)
        results[name] = {"what": CANDIDATES[name][0], **m, "verdict": verdict(m)}
        print(row(name, m, results[name]["verdict"]), flush=True)
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(results, fh, indent=1)


if __name__ == "__main__":
    main()
