"""The arm's MJX segment stepper against its C stepper (too slow for a CPU test: 0.5–3 min to compile there).

    PYTHONPATH=. python scripts/check_arm_mjx_stepper.py [--steps 400] [--segment 20] [--latch sensor|force]
                                                         [--playback time|trigger|progress|touch]

The object (0.3 m/s, rolling friction 0.01) hits the arm's tip held stiffly at c0, so the check covers
free motion, an unplanned impact, the latch (the 100 Hz sensor, or the contact force at every step: the
experiment's) and the clock carried across segments.
Prints JSON: the largest C − MJX difference of each Trace field and of the sensor readings, the
peaks, the latch of each, and the MJX seconds (first segment call with its compilation, then the rest).
"""
from __future__ import annotations

import argparse
import json
import time

import jax
import numpy as np

from sims import stream
from sims.arm.scene import ArmScene
from sims.arm.stepping import LATCHES, ArmCStepper, ArmMjxStepper
from sims.controller import PLAYBACKS

U = np.array([0.0, 1.0, 0.0])


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=400)
    ap.add_argument("--segment", type=int, default=20)
    ap.add_argument("--latch", choices=LATCHES, default="sensor")
    ap.add_argument("--playback", choices=PLAYBACKS, default="time")
    a = ap.parse_args()
    jax.config.update("jax_enable_x64", True)
    sc = ArmScene(rolling_friction=0.01)
    ref = sc.adapt(stream.hold(0.5 * U, -U, sc.object_mass, sc.timestep, a.steps, ee_mass=sc.ee_mass))
    q0, v0 = sc.initial_state(0.39 * U, 0.3 * U, 0.5 * U, -U)
    kw = {"playback": a.playback, "latch": a.latch}
    cs, ms = ArmCStepper(sc, q0[None], v0[None], **kw), ArmMjxStepper(sc, q0[None], v0[None], a.segment, **kw)
    c = cs.advance([ref], a.steps)
    t0 = time.perf_counter()
    first = ms.advance([ref], a.segment)
    t1 = time.perf_counter()
    rest = ms.advance([ref], a.steps - a.segment)
    t2 = time.perf_counter()
    m = [np.concatenate([x, y], axis=1) for x, y in zip(first, rest)]
    sc_, sm = np.array(cs.sensed[0]), np.array(ms.sensed[0])
    out = {name: float(np.abs(np.asarray(c[i]) - m[i]).max()) for i, name in enumerate(c._fields)}
    out.update(sensed=float(np.abs(sc_ - sm).max()), peak_force_c=float(c.force.max()),
               peak_force_mjx=float(m[4].max()), latched_c=bool(cs.latched[0]), latched_mjx=bool(ms.latched[0]), mjx_first_s=t1 - t0,
               mjx_rest_s=t2 - t1, device=jax.devices()[0].platform)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
