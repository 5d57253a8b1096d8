"""`jaxto reproduce --out DIR [--quick] [--robot point|arm]`: the paper's simulation studies, planned and played in MuJoCo MJX.

Writes DIR/summary.json, DIR/*.csv, DIR/*.png and DIR/REPORT.md. --quick keeps the sweeps to the
paper's points and the hold after each plan short (a few minutes on a 2-core CPU). The paper's own
halt-push sweeps (jaxto.studies.paper_sweeps) are planned at its points in either mode.
"""
from __future__ import annotations

import dataclasses
import time

from jaxto.cli.exit_codes import EXIT_NOT_CONVERGED, EXIT_OK
from jaxto.problem.scenario import ScenarioError
from sims.robots import NAMES

HELP = "reproduce the paper's simulation studies in MuJoCo MJX (figures, CSV, summary.json, REPORT.md)"


def add_arguments(p):
    p.add_argument("--out", required=True, metavar="DIR", help="output folder (created)")
    p.add_argument("--quick", action="store_true", help="the paper's sweep points only, short holds")
    p.add_argument("--robot", choices=NAMES, default="point",
                   help="point (alias floating): the end-effector on slide joints; arm: the 7-joint LWR arm "
                        "(IK, Cartesian impedance)")
    p.add_argument("--engine", choices=("mjx", "c"),
                   help="MJX (default) or MuJoCo's C engine one rollout at a time (default for the arm on CPU)")


def run(args) -> int:
    import os

    from jaxto.studies import paper_sweeps, reproduce, reproduce_report

    if os.path.exists(args.out) and not os.path.isdir(args.out):
        raise ScenarioError(f"--out {args.out}: exists and is not a folder")
    t0 = time.perf_counter()
    log = lambda msg: print(f"[{time.perf_counter() - t0:6.1f} s] {msg}", flush=True)  # noqa: E731
    planner, params = reproduce.task_planner("halt", args.robot)
    aware = planner.solve(params)
    engine = args.engine or reproduce.default_engine(args.robot)
    sim = reproduce.Sim(params, args.robot, engine)
    log(f"halt planned ({aware.status}); compliance-only")
    summary, curves = {}, {}
    summary["compliance"], curves["compliance"] = reproduce.compliance(sim, params)
    log("compliance-only and impact-aware in the contact calibrated to the paper's impact")
    paper_sim = reproduce.Sim(params, args.robot, engine, contact="paper")
    summary["compliance_paper_contact"], curves["compliance_paper_contact"], summary["aware_paper_contact"] = \
        reproduce.paper_contact(paper_sim, aware, params, hold=0.5 if args.quick else 1.5)
    log("impact-agnostic against impact-aware")
    impact, curves["impact"] = reproduce.aware_vs_agnostic(sim, aware, params, hold=0.5 if args.quick else 1.5)
    summary["cross_check"] = impact.pop("cross_check")
    summary.update(impact)
    log("halt_push sweeps")
    sweep = {} if args.quick else {"workspaces": (1.0, 0.95, 0.9, 0.85, 0.8, 0.75, 0.7),
                                   "goals": (0.25, 0.3, 0.35, 0.4, 0.45)}
    hp, curves["halt_push"] = reproduce.halt_push(sim, hold=0.3 if args.quick else 1.0, **sweep)
    summary.update(hp)
    log("the paper's halt-push sweeps (canonical formulation and paper variant)")
    summary["paper_sweeps"], curves["paper_sweeps"] = paper_sweeps.sweeps()
    summary["scene"] = {**dataclasses.asdict(sim.scene), "robot": sim.scene.robot, "engine": engine}
    reproduce_report.write_all(args.out, summary, curves)
    log(f"wrote {args.out}/summary.json, REPORT.md, figures and CSV")
    from jaxto.studies import study_keyframes
    if strips := study_keyframes.write_methods(args.out, "halt", args.robot, {"aware": (aware, params)}, log):
        log(f"wrote {', '.join(os.path.basename(p) for p in strips)}")
    statuses = [aware.status, summary["agnostic"]["plan_status"], *hp["halt_push"]["status"], *hp["halt_push_goal"]["status"]]
    # the paper's narrowest workspaces are out of reach of a 20 N halt: their status is reported, not required
    return EXIT_OK if all(s == "converged" for s in statuses) else EXIT_NOT_CONVERGED
