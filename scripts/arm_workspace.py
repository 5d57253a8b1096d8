"""The workspace box the arm reaches with the tool along n, at a plan's speed and acceleration (JSON).

    python scripts/arm_workspace.py [SCENARIO] [--speed V] [--acceleration A] [--step S]

Speed and acceleration default to the planned `halt` motion's peaks (|ċ|, |c̈|); the task box is the
scenario's workspace. Prints one JSON object (sims.arm.workspace.report, the per-y rows included).
"""
from __future__ import annotations

import argparse
import json
import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))


def main(argv=None):
    import jax
    jax.config.update("jax_enable_x64", True)
    from jaxto.planning.planner import Planner
    from jaxto.studies import scenes
    from sims.arm import workspace
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("scenario", nargs="?", default="halt")
    p.add_argument("--speed", type=float, help="m/s (default: the plan's peak tip speed)")
    p.add_argument("--acceleration", type=float, help="m/s² (default: the plan's peak tip acceleration)")
    p.add_argument("--step", type=float, default=0.05, help="grid step [m]")
    a = p.parse_args(argv)
    planner, params = Planner.from_scenario(a.scenario)
    plan = planner.solve(params)
    sc = scenes.scene(params, "arm")
    speed = a.speed or float(np.abs(plan.traj["cd"]).max())
    accel = a.acceleration or float(np.abs(plan.traj["cdd"]).max())
    lo, hi = scenes.workspace(params)
    out = workspace.report(sc, lo, hi, plan.normal, speed, accel, step=a.step,
                           start=np.asarray(params["initial"]["ee_position"]))
    print(json.dumps({"scenario": a.scenario, **out}))


if __name__ == "__main__":
    main()
