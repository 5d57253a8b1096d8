"""Reliability across the user envelope (docs/benchmarks.md): jaxto's planner against CasADi + IPOPT on seeded random tasks.

    python scripts/envelope.py [--kind halt halt_push agnostic] [-n 30 | --full] [--band 0.1]
                               [--seed 0] [--json FILE] [--sample FILE]

Kinds: `halt`, `halt_push` and `agnostic` (the impact-agnostic `halt`).  Each task draws mass
5–30 kg, speed 0.3–0.9 m/s (along +y), a workspace 0.5–1.0 m long along the motion (its low end
0.15–0.35 m, the end-effector starting 20–80 % of the way along it), desired force 15–40 N and
acceleration limit 5–15 m/s², each range widened by --band (default 10 %: ×0.9 at its low end,
×1.1 at its high end) so that a band outside the envelope is drawn too; `halt_push` also a goal
y* whose contact point lies 0.05–0.15 m past the workspace's low end.  Both solvers start from
their default initial guess, one planner per kind solving its tasks in sequence (hot start on).
--full: 500 `halt`, 500 `halt_push` and 200 `agnostic` tasks.  Prints one row per task and, per
kind: tasks IPOPT solves, ours converged among them, agreeing with IPOPT's objective to 1e-6
relative, ours "infeasible" where IPOPT is, every other outcome with its task, the tasks where
ours converged to a lower objective, or where IPOPT found no solution, at a point the independent
transcription holds feasible to 1e-6 (counted as solved and agreeing; IPOPT's outcome started from
our plan is reported beside it), and the median and worst iterations and solve times of both.  --sample FILE: IPOPT alone on the drawn tasks, and a
fixed sample of them with its outcomes written (tests/data/envelope_sample.json, the envelope test's data);
where IPOPT's outcome leaves ours unconfirmed (ours lower, or IPOPT without a solution), the independent
transcription's objective and violation at our plan, and IPOPT's outcome started from it.  IPOPT solves the exact bounds (bound_relax_factor 0, scripts/casadi_peer.py).
--rows FILE: each row appended as a JSON line as it is made; --first K: skip the first K tasks
(to split a run over processes); --merge FILE...: the summaries of earlier runs' rows.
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
KINDS = {"halt": ("halt", "aware"), "halt_push": ("halt_push", "aware"), "agnostic": ("halt", "agnostic")}
FULL = {"halt": 500, "halt_push": 500, "agnostic": 200}
RANGES = dict(mass=(5.0, 30.0), speed=(0.3, 0.9), length=(0.5, 1.0), f_d=(15.0, 40.0), a_max=(5.0, 15.0))
AGREE = 1e-6


def draw(kind: str, rng, band: float = 0.1) -> dict:
    """The figures of one random task: each of RANGES widened by band (×(1 − band), ×(1 + band))."""
    task = {k: rng.uniform(lo * (1 - band), hi * (1 + band)) for k, (lo, hi) in RANGES.items()}
    task["lo"] = rng.uniform(0.15, 0.35)
    task["c0"] = task["lo"] + rng.uniform(0.2, 0.8) * task["length"]
    if kind == "halt_push":
        task["y_goal"] = task["lo"] + rng.uniform(0.05, 0.15) - 0.1
    task["inside"] = all(lo <= task[k] <= hi for k, (lo, hi) in RANGES.items())
    return task


def raw_task(kind: str, task: dict) -> dict:
    """The raw scenario dict of a task (draw's figures)."""
    name, method = KINDS[kind]
    raw = copy.deepcopy(scenario.read(name))
    raw["method"] = method
    raw["object"]["mass"] = task["mass"]
    raw["initial"]["velocity"] = [0.0, task["speed"], 0.0]
    raw["initial"]["ee_position"] = [0.0, task["c0"], 0.0]
    raw["robot"]["workspace_lo"][1], raw["robot"]["workspace_hi"][1] = task["lo"], task["lo"] + task["length"]
    raw["robot"]["max_acceleration"] = task["a_max"]
    raw["force"]["desired"] = ({"-1": task["f_d"], "1": task["f_d"]} if isinstance(raw["force"]["desired"], dict)
                               else task["f_d"])
    if "y_goal" in task:
        raw["goal"]["position"] = [0.0, task["y_goal"], 0.0]
    return raw


def run_kind(kind: str, n: int, seed: int, band: float, first: int = 0, options=None, rows_to=None) -> list[dict]:
    """Rows of tasks first..n-1 of a kind's seeded sequence (the draws before first are made and skipped);
    rows_to: a file each row is appended to as a JSON line as soon as it is made."""
    rng = np.random.default_rng([seed, list(KINDS).index(kind)])
    planner = None
    rows = []
    for k in range(n):
        task = draw(kind, rng, band)
        if k < first:
            continue
        raw = raw_task(kind, task)
        structure, params = scenario.parse(raw)
        if planner is None:
            planner = Planner(structure, params, options)
        plan = planner.solve(params)
        ref = exact_peer(raw).solve()
        rel = abs(plan.objective - ref["objective"]) / max(1.0, abs(ref["objective"]))
        rows.append(dict(kind=kind, task=k, **{key: (round(v, 6) if isinstance(v, float) else v)
                                               for key, v in task.items()},
                         status=plan.status, iterations=plan.iterations, objective=plan.objective,
                         seconds=plan.solve_seconds, violation=plan.constraint_violation,
                         blocking=plan.info.get("blocking"), ipopt_status=ref["status"],
                         ipopt_objective=ref["objective"], ipopt_iterations=ref["iterations"],
                         ipopt_seconds=ref["solve_seconds"], rel_diff=rel))
        r = rows[-1]
        if rows_to:
            with open(rows_to, "a") as fh:
                fh.write(json.dumps(r, default=float) + "\n")
        print(f"{kind:9s} {k:3d} M={task['mass']:5.1f} v={task['speed']:.2f} ws=[{task['lo']:.2f},"
              f"{task['lo'] + task['length']:.2f}] c0={task['c0']:.2f} fd={task['f_d']:4.1f} a={task['a_max']:4.1f} "
              f"{'y*=%.2f ' % task['y_goal'] if 'y_goal' in task else ''}| {r['status']:14s} it={r['iterations']:3d} "
              f"J={r['objective']:.8g} t={r['seconds']:.2f}s | ipopt {r['ipopt_status'][:22]:22s} "
              f"J={r['ipopt_objective']:.8g} it={r['ipopt_iterations']} rel={rel:.1e}"
              f"{' blocking=' + str(r['blocking']) if r['blocking'] else ''}", flush=True)
    return rows


def exact_peer(raw):
    """The CasADi + IPOPT transcription of a task, IPOPT on the exact bounds (what the envelope compares against)."""
    import casadi_peer  # the peer only here: draw and raw_task serve machines without CasADi
    return casadi_peer.build(raw, expand=True, exact_bounds=True)


def peer_start(plan, peer):
    """Our plan as the peer's variables (casadi_peer's order)."""
    import casadi_peer  # the peer only here: draw and raw_task serve machines without CasADi
    return np.concatenate([plan.traj[nm].ravel() for nm in casadi_peer.NAMES]
                          + [np.asarray(plan.dt, float), np.array([plan.alpha[k] for k in sorted(plan.alpha)])
                             if peer.stages else np.zeros(0)])


def peer_word(r, plan, raw) -> None:
    """The independent transcription's word on our plan of the task `raw`: its own objective and
    violation there, and IPOPT started from it (rows gain peer_objective, peer_violation,
    ipopt_from_ours_status and ipopt_from_ours_objective)."""
    peer = exact_peer(raw)
    x0 = peer_start(plan, peer)
    r["peer_objective"], r["peer_violation"] = peer.evaluate(x0)
    ref = peer.solve(x0=x0)
    r["ipopt_from_ours_status"], r["ipopt_from_ours_objective"] = ref["status"], ref["objective"]


def needs_word(r) -> bool:
    """Whether IPOPT's outcome from its default guess leaves ours unconfirmed: ours converged to a lower
    objective, or where IPOPT found no solution."""
    if r["status"] != "converged":
        return False
    if r["ipopt_status"] != "Solve_Succeeded":
        return True
    return r["objective"] < r["ipopt_objective"] - AGREE * max(1.0, abs(r["ipopt_objective"]))


def check_disagreements(kind: str, rows: list[dict]) -> None:
    """For each task where ours converged and IPOPT did not agree (`needs_word`): ours again (from the
    row's rounded figures) and the independent transcription's word on that plan (`peer_word`)."""
    planner = None
    for r in rows:
        if not needs_word(r):
            continue
        raw = raw_task(kind, r)
        structure, params = scenario.parse(raw)
        planner = planner or Planner(structure, params)
        plan = planner.solve(params)               # the task again (from the row's rounded figures)
        if plan.status == "converged":
            peer_word(r, plan, raw)


PEER_FEASIBLE = 1e-6       # our plan's largest violation of the independent transcription's constraints


def confirmed(r) -> bool:
    """Ours converged to a point that the independent transcription holds feasible (to PEER_FEASIBLE)
    with an objective no higher than IPOPT's optimum from its default guess, where IPOPT has one."""
    if r["status"] != "converged" or "peer_violation" not in r or r["peer_violation"] > PEER_FEASIBLE:
        return False
    return r["ipopt_status"] != "Solve_Succeeded" or r["peer_objective"] <= r["ipopt_objective"] + AGREE * max(1.0, abs(r["ipopt_objective"]))


def summary(rows: list[dict]) -> dict:
    """The per-kind figures of the module's docstring."""
    solved = [r for r in rows if r["ipopt_status"] in IPOPT_SOLVED or confirmed(r)]
    infeasible = [r for r in rows if r["ipopt_status"] in IPOPT_INFEASIBLE and not confirmed(r)]
    agree = [r for r in solved if r["status"] == "converged" and (r["rel_diff"] <= AGREE or confirmed(r))]
    other = {}
    for r in rows:
        ok = (r in agree) or (r in infeasible and r["status"] == "infeasible")
        if not ok:
            other.setdefault(f"{r['status']} (ipopt {r['ipopt_status']})", []).append(r["task"])

    def spread(key, among):
        v = [r[key] for r in among]
        return {"median": float(np.median(v)), "worst": float(np.max(v))} if v else None

    conv = [r for r in solved if r["status"] == "converged"]
    by_ipopt = [r for r in rows if r["ipopt_status"] in IPOPT_SOLVED]
    return dict(tasks=len(rows), outside_envelope=sum(not r["inside"] for r in rows),
                ipopt_solved=len(by_ipopt), solved_by_ours_feasible_in_the_peer=[r["task"] for r in solved if r not in by_ipopt],
                lower_than_ipopt_feasible_in_the_peer=[r["task"] for r in by_ipopt if confirmed(r)],
                converged=len(conv), agree=len(agree), ipopt_infeasible=len(infeasible),
                infeasible_too=sum(r["status"] == "infeasible" for r in infeasible), other=other,
                iterations=spread("iterations", conv), ipopt_iterations=spread("ipopt_iterations", by_ipopt),
                seconds=spread("seconds", conv), ipopt_seconds=spread("ipopt_seconds", by_ipopt),
                median_time_ratio=(float(np.median([r["ipopt_seconds"] / r["seconds"] for r in conv if r in by_ipopt]))
                                   if conv else None))


def ipopt_rows(kind: str, n: int, seed: int, band: float) -> list[dict]:
    """The first n tasks of a kind's seeded sequence with IPOPT's outcome only (for --sample)."""
    rng = np.random.default_rng([seed, list(KINDS).index(kind)])
    rows = []
    for k in range(n):
        task = draw(kind, rng, band)
        ref = exact_peer(raw_task(kind, task)).solve()
        rows.append(dict(kind=kind, task=k, **task, ipopt_status=ref["status"], ipopt_objective=ref["objective"]))
    return rows


def sample_rows(out: dict, per_kind: dict) -> list[dict]:
    """A fixed test sample: per kind, the lightest and heaviest solved tasks, every infeasible one
    up to a share, and an even spread of the rest (per_kind: how many of each kind)."""
    keep = ("kind", "mass", "speed", "lo", "length", "c0", "f_d", "a_max", "y_goal", "ipopt_status", "ipopt_objective")
    picked = []
    for kind, n in per_kind.items():
        rows = out[kind]["rows"]
        inf = [r for r in rows if r["ipopt_status"] in IPOPT_INFEASIBLE][: max(1, n // 5)]
        ok = sorted((r for r in rows if r["ipopt_status"] in IPOPT_SOLVED), key=lambda r: r["mass"])
        idx = np.unique(np.linspace(0, len(ok) - 1, n - len(inf)).round().astype(int)) if ok else []
        picked += [{k: r[k] for k in keep if k in r} for r in [ok[i] for i in idx] + inf]
    return picked


def confirm_sample(rows: list[dict]) -> None:
    """Ours on each sample task (one planner per kind, in sequence) and, where IPOPT's outcome leaves it
    unconfirmed (`needs_word`), the independent transcription's word on our plan (`peer_word`)."""
    planners = {}
    for r in rows:
        raw = raw_task(r["kind"], r)
        structure, params = scenario.parse(raw)
        if r["kind"] not in planners:
            planners[r["kind"]] = Planner(structure, params)
        planner = planners[r["kind"]]
        plan = planner.solve(params)
        if needs_word({**r, "status": plan.status, "objective": plan.objective}):
            peer_word(r, plan, raw)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--kind", nargs="+", default=list(KINDS), choices=list(KINDS))
    ap.add_argument("-n", type=int, default=30, help="tasks per kind")
    ap.add_argument("--full", action="store_true", help="500 halt, 500 halt_push, 200 agnostic tasks")
    ap.add_argument("--band", type=float, default=0.1, help="share by which each range is widened (default 0.1)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", help="write every row and the summaries to this file")
    ap.add_argument("--sample", help="IPOPT alone on the -n tasks per kind: write a fixed sample of them with its "
                                     "outcomes to this file (the reliability test's data)")
    ap.add_argument("--sample-size", type=int, default=24, help="sample tasks per kind (default 24)")
    ap.add_argument("--first", type=int, default=0, help="skip the tasks before this one (to split a run)")
    ap.add_argument("--rows", help="append each row to this file as a JSON line as soon as it is made")
    ap.add_argument("--merge", nargs="+", metavar="FILE", help="summarise the rows of earlier runs' --json or --rows files")
    a = ap.parse_args(argv)
    counts = {k: (FULL[k] if a.full else a.n) for k in a.kind}
    t0 = time.perf_counter()
    out = {}
    if a.merge:
        for f in a.merge:
            text = Path(f).read_text()
            parts = (json.loads(text).items() if text.lstrip().startswith("{\n") else
                     [(r["kind"], {"rows": [r]}) for r in map(json.loads, text.splitlines())])
            for kind, part in parts:
                out.setdefault(kind, {"rows": []})["rows"] += part["rows"]
        counts = {k: len(out[k]["rows"]) for k in out}
    if a.sample:              # IPOPT alone on the drawn tasks, a fixed sample of them written
        out = {kind: {"rows": ipopt_rows(kind, n, a.seed, a.band)} for kind, n in counts.items()}
        picked = sample_rows(out, {k: a.sample_size for k in counts})
        confirm_sample(picked)
        Path(a.sample).write_text(json.dumps({"made_by": "python scripts/envelope.py " + " ".join(argv or sys.argv[1:]),
                                              "tasks": picked}, indent=1))
        print(f"{len(picked)} tasks written to {a.sample}")
        return 0
    for kind, n in counts.items():
        rows = out[kind]["rows"] if a.merge else run_kind(kind, n, a.seed, a.band, a.first, rows_to=a.rows)
        check_disagreements(kind, rows)
        out[kind] = dict(rows=rows, summary=summary(rows))
    for kind in counts:
        print(kind, json.dumps(out[kind]["summary"]))
    print(f"total {time.perf_counter() - t0:.0f} s")
    if a.json:
        Path(a.json).write_text(json.dumps(out, indent=1, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main())
