"""halt_push on the arm within its stiffness limit, played in one engine (MJX is too slow for a CPU test).

    PYTHONPATH=. python scripts/arm_halt_push.py [--engine c|mjx] [--robot arm] [--hold 0.2]

Plans `halt_push` for the robot (on the arm, robot.max_stiffness from its model), plays the plan
and prints JSON (jaxto.studies.handover.play): the plan's status, α and K per stage, the limit, the
measured and planned peak force, contact kept through the hand-over, the object's position at the
plan's end against y*, and the seconds taken.
"""
from __future__ import annotations

import argparse
import json
import time

import jax


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--engine", choices=("c", "mjx"), default="c")
    ap.add_argument("--robot", default="arm")
    ap.add_argument("--hold", type=float, default=0.2, help="seconds simulated after the plan")
    a = ap.parse_args()
    jax.config.update("jax_enable_x64", True)
    from jaxto.studies import handover

    t0 = time.perf_counter()
    out = handover.play(a.robot, a.engine, hold=a.hold)
    out["seconds"] = time.perf_counter() - t0
    out["backend"] = jax.default_backend()
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
