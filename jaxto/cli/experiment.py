"""`jaxto experiment FILE_OR_NAME [--speed V...] [--noise SIGMA] [--replan HZ] [--robot point|arm] [--engine mjx|c] [--json] [--out DIR]`.

The paper's robot experiment in simulation: the object is tracked at 100 Hz (noise σ), its motion
fitted with rolling friction (its prior from a calibration throw), the plan computed (osqp Planner, warm) for its predicted state and
streamed at 200 Hz, re-planned at 20 Hz during the approach by default (``--replan 0``: the
paper's open loop), against the compliance-only baseline (K = 10 N/m) on the same run. One JSON
line per speed. `--spread S...` instead compares open loop and re-planning in batched rollouts
over velocity-estimation errors ε in ±S.
"""
from __future__ import annotations

import json
import os
import sys
import time

from jaxto.cli.exit_codes import EXIT_NOT_CONVERGED, EXIT_OK
from jaxto.problem.scenario import ScenarioError
from sims.robots import NAMES

HELP = "the paper's experiment pipeline (track, estimate, plan, stream) in simulation, re-planning by default"
REPLAN_HZ = 20.0           # the default re-planning rate: the configuration that halts the object


def add_arguments(p):
    p.add_argument("scenario", metavar="FILE_OR_NAME")
    p.add_argument("--speed", type=float, nargs="+", metavar="V",
                   help="the object's speed entering the tracking window, m/s (default: the paper's 0.66 0.88)")
    p.add_argument("--noise", type=float, metavar="SIGMA", help="σ of the tracked positions, m (default 0.001)")
    p.add_argument("--replan", type=float, default=REPLAN_HZ, metavar="HZ",
                   help=f"re-plan during the approach at HZ (default {REPLAN_HZ:g}; 0: open loop, the paper's configuration)")
    p.add_argument("--friction", type=float, metavar="MU", help="the object's true rolling friction μ_r (default 0.005)")
    p.add_argument("--robot", choices=NAMES, default="point",
                   help="the simulated robot: point (alias floating; the end-effector body of sims.point) or arm "
                        "(the 7-joint LWR of sims.arm, through IK and its Cartesian impedance controller; C engine)")
    p.add_argument("--engine", choices=("mjx", "c"),
                   help="MJX (default for point runs) or MuJoCo's C engine (default for --spread and for the arm)")
    p.add_argument("--calibration", type=float, metavar="SECONDS",
                   help="a calibration throw this long before each run fits μ_r, the prior of every run's fit "
                        "(default 2; 0: none, μ_r fitted from each tracking window alone)")
    p.add_argument("--seed", type=int, default=0, help="seed of the tracking noise")
    p.add_argument("--duration", type=float, default=3.0, metavar="SECONDS", help="simulated time per run")
    p.add_argument("--spread", type=float, nargs="+", metavar="S",
                   help="compare open loop and --replan over ε in ±S (batched rollouts at the first --speed)")
    p.add_argument("--samples", type=int, default=11, metavar="N", help="--spread: ε values per spread")
    p.add_argument("--json", action="store_true", help="one JSON object per speed (or spread)")
    p.add_argument("--out", metavar="DIR", help="write the figures (PNG) and data (CSV, JSON)")


def run(args) -> int:
    from jaxto.studies import calibration, criteria, experiment
    from jaxto.studies.experiment_report import write_runs, write_study
    from jaxto.studies.experiment_study import compare
    from sims.estimation import NOISE

    args.speed = args.speed or list(experiment.PAPER_SPEEDS)
    args.noise = NOISE if args.noise is None else args.noise
    args.friction = experiment.FRICTION if args.friction is None else args.friction
    args.calibration = calibration.DURATION if args.calibration is None else args.calibration
    if args.out and os.path.exists(args.out) and not os.path.isdir(args.out):
        raise ScenarioError(f"--out {args.out}: exists and is not a folder")
    experiment.check(robot=args.robot, engine=args.engine)
    engine = args.engine or ("c" if args.spread is not None else experiment.default_engine(args.robot))
    experiment.check(args.speed, args.noise, args.replan, args.friction, args.robot, engine, args.calibration)
    if not args.duration > 0:
        raise ScenarioError(f"--duration: must be positive (got {args.duration})")
    if args.spread is not None:
        if not args.replan > 0:
            raise ScenarioError("--spread: needs --replan HZ (the closed loop to compare with)")
        for s in args.spread:
            criteria.epsilons(args.samples, s)
    t0 = time.perf_counter()
    log = lambda msg: print(f"[{time.perf_counter() - t0:6.1f} s] {msg}", file=sys.stderr, flush=True)  # noqa: E731
    ex = experiment.Experiment(args.scenario, args.robot, engine, args.friction, args.duration, log,
                               calibration=args.calibration)
    if args.spread is not None:
        summaries, rows = [], []
        for s in args.spread:
            summary, r = compare(ex, args.speed[0], s, args.samples, args.replan, args.noise, args.seed, engine, log)
            summaries.append(summary)
            rows.append(r)
            print(json.dumps(summary) if args.json else human_study(summary), flush=True)
        if args.out:
            write_study(args.out, summaries, rows)
            log(f"wrote {args.out}/replan.png, study.json, study_*.csv")
        return EXIT_OK
    runs = []
    for v in args.speed:
        summary, curves = ex.run(v, args.noise, args.replan, args.seed)
        runs.append((summary, curves))
        print(json.dumps(summary) if args.json else human(summary), flush=True)
    if args.out:
        write_runs(args.out, runs)
        log(f"wrote {args.out}/force.png, positions.png, experiment_*.csv, summary.json")
        from jaxto.studies import study_keyframes
        if strips := study_keyframes.write_runs(args.out, ex.scene, ex.params, runs, log):
            log(f"wrote {', '.join(os.path.basename(p) for p in strips)}")
    return EXIT_OK if all(s["plan_status"] == "converged" for s, _ in runs) else EXIT_NOT_CONVERGED


def human(s) -> str:
    loop = f"re-planning {s['replan_hz']:g} Hz ({s['plans']} plans)" if s["replan_hz"] else "open loop"
    return (f"{s['speed']:.2f} m/s, {loop}: estimated {s['estimated_velocity']:.3f} m/s (r² {s['r2']:.4f}), "
            f"latency {s['latency_ms']:.0f} ms, plan {s['plan_status']}; peak {s['peak_force']:.1f} N against "
            f"{s['baseline_peak_force']:.1f} N compliance-only (×{s['ratio']:.1f}); contact lost {s['contact_lost']}, "
            f"halted {s['halted']}")


def human_study(s) -> str:
    lines = [f"{s['speed']:.2f} m/s, ε over ±{s['spread']:.0%}, {s['samples']} samples, re-planning {s['replan_hz']:g} Hz"]
    for m in ("open_loop", "replan"):
        r, f = s[m], s[m]["peak_force"]
        lines.append(f"  {m:10s} success {r['success_rate']:.2f}  within 50 % of plan {r['within_bound_rate']:.2f}  "
                     f"contact lost {r['contact_lost_rate']:.2f}  "
                     f"halted {r['halted_rate']:.2f}  peak p50 {f['p50']:.1f} / p95 {f['p95']:.1f} / max {f['max']:.1f} N")
    return "\n".join(lines)
