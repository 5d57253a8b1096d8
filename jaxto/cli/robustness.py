"""`jaxto robustness FILE_OR_NAME --samples N --spread S... [--seed N] [--engine c|mjx] [--playback P]
[--robust none|upper|select|formulation] [--robot point|arm] [--json] [--out DIR] [--devices N|all]`.

Plans for the scenario's (estimated) velocity and simulates true velocities ẏ_est (1 + ε), ε over
±S, for the impact-aware plan, the impact-agnostic plan and compliance-only. By default the plan is
played by the object's measured progress and planned with the [robust] constraints over the spread
(the configuration that holds), the nominal plan reported beside it (``nominal_aware``);
``--playback time --robust none`` is the paper's. Several spreads give one JSON line each (and the
curves against the spread with --out).
"""
from __future__ import annotations

import json
import sys
import time

from jaxto.cli.exit_codes import EXIT_NOT_CONVERGED, EXIT_OK
from jaxto.problem.scenario import ScenarioError
from sims.robots import NAMES

HELP = "success rate and peak forces under velocity-estimation error (aware, agnostic, compliance-only)"


def add_arguments(p):
    from sims.controller import PLAYBACKS
    p.add_argument("scenario", metavar="FILE_OR_NAME")
    p.add_argument("--samples", type=int, default=21, metavar="N", help="rollouts per method and spread")
    p.add_argument("--spread", type=float, nargs="+", default=[0.05], metavar="S",
                   help="true speed = estimate × (1 + ε), ε over ±S (e.g. 0.05); several values: a sweep")
    p.add_argument("--seed", type=int, help="seeded uniform ε instead of an even grid")
    p.add_argument("--engine", choices=("c", "mjx"),
                   help="MuJoCo's C engine or MJX (default: mjx on GPU or with several --devices, c otherwise)")
    p.add_argument("--playback", choices=PLAYBACKS, default="progress",
                   help="progress (default): the plan indexed by the object's measured progress; time: the plan's "
                        "clock (the paper's); trigger: contact stage from the measured contact (docs/robustness.md)")
    p.add_argument("--robust", choices=("none", "upper", "select", "formulation"), default="formulation",
                   help="formulation (default): plan with the [robust] constraints over the spread (scaled limits); "
                        "none: the nominal plan alone (the paper's); upper: plan for the top of the spread; "
                        "select: best of candidate plans by batched evaluation")
    p.add_argument("--candidates", type=int, default=5, metavar="K", help="--robust select: plans over the spread")
    p.add_argument("--hold", type=float, default=0.5, metavar="SECONDS", help="simulated time after the plan")
    p.add_argument("--chunk", type=int, default=0, metavar="B", help="MJX rollouts per batch (default 4096 GPU, 64 CPU)")
    p.add_argument("--devices", metavar="N|all", help="MJX: shard each batch over N devices or all (default 1); "
                   "several hosts: see README, Scale-out")
    p.add_argument("--robot", choices=NAMES, default="point",
                   help="point (alias floating): the end-effector on slide joints; arm: the 7-joint LWR arm "
                        "(IK, Cartesian impedance)")
    p.add_argument("--json", action="store_true", help="one JSON object per spread")
    p.add_argument("--out", metavar="DIR", help="write CSV and PNG figures")


def run(args) -> int:
    import os

    import jax

    from jaxto.planning import sharding
    from jaxto.studies import criteria, robustness

    sharding.initialize()
    if args.out and os.path.exists(args.out) and not os.path.isdir(args.out):
        raise ScenarioError(f"--out {args.out}: exists and is not a folder")
    if args.candidates < 2:
        raise ScenarioError("--candidates: must be 2 or more")
    for s in args.spread:
        criteria.epsilons(args.samples, s)                        # validate before planning
    gpu = jax.default_backend() != "cpu"
    engine = args.engine or ("mjx" if gpu or sharding.count(args.devices) > 1 else "c")
    chunk = args.chunk or (4096 if gpu else 64)
    t0 = time.perf_counter()
    log = lambda msg: print(f"[{time.perf_counter() - t0:6.1f} s] {msg}", file=sys.stderr, flush=True)  # noqa: E731
    study = robustness.Study(args.scenario, engine, args.playback, args.robust, args.candidates, args.hold,
                             chunk, args.devices, bar=True, log=log, robot=args.robot)
    lead = jax.process_index() == 0                               # several hosts: the first one reports
    summaries, rows = [], []
    for s in args.spread:
        summary, r = study.run(args.samples, s, args.seed)
        summaries.append(summary)
        rows.append(r)
        if lead:
            print(json.dumps(summary) if args.json else human(summary), flush=True)
    if args.out and lead:
        from jaxto.studies.robustness_report import write_all
        write_all(args.out, summaries, rows)
        log(f"wrote {args.out}/rollouts.csv, spreads.csv, summary.json, epsilon.png" + (", spread.png" if len(rows) > 1 else ""))
    statuses = [summaries[0]["aware"]["plan_status"], summaries[0]["agnostic"]["plan_status"]]
    return EXIT_OK if all(st == "converged" for st in statuses) else EXIT_NOT_CONVERGED


def human(s) -> str:
    head = (f"±{s['spread']:.1%}, {s['samples']} samples, {s['engine']} engine, playback {s['playback']}, "
            f"robust {s['robust']}: {s['rollouts_per_second']:.1f} rollouts/s"
            + (f" on {len(s['devices'])} device(s)" if s["devices"] else ""))
    lines = [head]
    for m in ("aware", "agnostic", "compliance", "nominal_aware"):
        if m in s:
            r, f = s[m], s[m]["peak_force"]
            lines.append(f"  {m:14s} success {r['success_rate']:.2f}  contact lost {r['contact_lost_rate']:.2f}  "
                         f"halted {r['halted_rate']:.2f}  peak force p50 {f['p50']:.1f} / p95 {f['p95']:.1f} / max {f['max']:.1f} N")
    if "robust_gain" in s:
        within = s["selection"].get("velocity_interval")
        lines.append(f"  robust option planned for {s['selection']['planned_for']:+.3f}"
                     + (f" over speeds × [{within[0]:.3f}, {within[1]:.3f}]" if within else "") + ": "
                     f"success gain {s['robust_gain']:+.2f} over the nominal plan")
    return "\n".join(lines)
