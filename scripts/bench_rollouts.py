"""MJX rollouts per second against MuJoCo's C engine, same scene and closed-loop controller.

    python scripts/bench_rollouts.py [--sizes 1024 4096 16384] [--steps 2000] [--playback time] [--robot point|arm] [--json]

MJX: one jitted vmap of `lax.scan` over `mjx.step` with the impedance controller in the scan,
timed after a compile call. C engine: `sims.rollout(scene, "c")` (the same controller, a Python
loop per step) on one thread, and on all cores with a process pool. `mujoco.rollout` cannot run
a feedback controller; it is timed open loop on the controls recorded from a closed-loop C run,
as an upper bound for the C engine (floating end-effector only). Default sizes: 1024 4096 16384 on GPU,
64 on CPU. --robot arm times the 7-joint arm (sims.arm: IK reference, 200 Hz Cartesian impedance) instead.
"""
from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

_WORK = {}


def setup(steps, robot="point"):
    """The halt plan's Reference (planned on the CPU), its scene and initial state, for the robot."""
    import jax
    jax.config.update("jax_enable_x64", True)
    from jaxto.planning.planner import Planner
    from jaxto.studies import scenes
    with jax.default_device(jax.devices("cpu")[0]):
        planner, params = Planner.from_scenario("halt")
        plan = planner.solve(params)
    sc = scenes.scene(params, robot)
    return sc, scenes.reference(plan, sc, steps), scenes.initial_state(sc, params)


def bench_mjx(sc, ref, state, size, playback):
    import jax

    import sims
    from sims import controller
    rollout = sims.rollout(sc, "mjx", playback)
    refs = controller.stack([ref] * size)
    q0 = np.repeat(state[0][None], size, 0)
    v0 = np.repeat(state[1][None], size, 0) * np.linspace(0.9, 1.1, size, dtype=np.float32)[:, None]
    t0 = time.perf_counter()
    jax.block_until_ready(rollout(refs, q0, v0))
    compile_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    jax.block_until_ready(rollout(refs, q0, v0))
    return compile_s, time.perf_counter() - t0


def _init(sc, ref, state, playback):
    _WORK.update(sc=sc, ref=ref, state=state, playback=playback)


def _one(scale):
    import sims
    from sims import controller
    q0, v0 = _WORK["state"]
    tr = sims.rollout(_WORK["sc"], "c", _WORK["playback"])(controller.stack([_WORK["ref"]]), q0[None], v0[None] * scale)
    return float(tr.force.max())


def bench_c(sc, ref, state, n, workers, playback):
    """Seconds for n closed-loop C rollouts on `workers` processes (1: in this process)."""
    scales = np.linspace(0.9, 1.1, n)
    if workers == 1:
        _init(sc, ref, state, playback)
        t0 = time.perf_counter()
        for s in scales:
            _one(s)
        return time.perf_counter() - t0
    with mp.get_context("spawn").Pool(workers, _init, (sc, ref, state, playback)) as pool:
        pool.map(_one, scales[:workers])                 # warm the workers (imports)
        t0 = time.perf_counter()
        pool.map(_one, scales)
        return time.perf_counter() - t0


def bench_open_loop(sc, ref, state, n, threads):
    """Seconds for n open-loop `mujoco.rollout` runs of recorded closed-loop controls."""
    import mujoco
    from mujoco import rollout

    from sims import controller
    from sims.trace import c_normal_force
    m = sc.model()
    d = mujoco.MjData(m)
    d.qpos[:], d.qvel[:] = state
    steps = len(ref.fn)
    ctrl = np.zeros((steps, m.nu))
    clock = controller.start_clock(np, sc.dim)
    n_ = ref.normal.astype(np.float64)
    for k in range(steps):                              # record the closed-loop controls once
        row = controller.row_at(np, ref._replace(normal=n_), clock, k * sc.timestep, sc.timestep)
        ctrl[k] = controller.control(np, row, d.qpos[sc.dim:] + sc.tip_radius * n_, d.qvel[sc.dim:],
                                     clock.latched, sc.ee_mass)
        d.ctrl[:] = ctrl[k]
        mujoco.mj_step(m, d)
        clock = controller.latch(np, "time", ref, clock, (k + 1) * sc.timestep, d.qpos[sc.dim:] + sc.tip_radius * n_,
                                 c_normal_force(d, n_), sc.timestep)
    d0 = mujoco.MjData(m)
    d0.qpos[:], d0.qvel[:] = state
    x0 = np.zeros(mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_FULLPHYSICS))
    mujoco.mj_getState(m, d0, x0, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    datas = [mujoco.MjData(m) for _ in range(threads)]
    x0s, ctrls = np.repeat(x0[None], n, 0), np.repeat(ctrl[None], n, 0)
    rollout.rollout(m, datas, x0s[:threads], ctrls[:threads])
    t0 = time.perf_counter()
    rollout.rollout(m, datas, x0s, ctrls)
    return time.perf_counter() - t0


def main(argv=None):
    import jax

    from sims.point.scene import Scene
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    gpu = jax.default_backend() != "cpu"
    p.add_argument("--sizes", type=int, nargs="+", default=[1024, 4096, 16384] if gpu else [64])
    p.add_argument("--steps", type=int, default=2000, help="physics steps per rollout (0.5 ms each)")
    p.add_argument("--playback", default="time", choices=("time", "trigger", "progress"))
    p.add_argument("--c-rollouts", type=int, default=32, help="closed-loop C rollouts timed per setting")
    p.add_argument("--workers", type=int, default=os.cpu_count(), help="processes for the pooled C engine")
    p.add_argument("--robot", default="point", choices=("point", "floating", "arm"))
    p.add_argument("--json", action="store_true")
    a = p.parse_args(argv)
    sc, ref, state = setup(a.steps, a.robot)
    rows = []

    def add(engine, size, seconds, compile_s=None):
        rows.append({"engine": engine, "rollouts": size, "steps": a.steps, "seconds": seconds,
                     "rollouts_per_second": size / seconds, "steps_per_second": size * a.steps / seconds,
                     "compile_seconds": compile_s})

    for size in a.sizes:
        c, s = bench_mjx(sc, ref, state, size, a.playback)
        add(f"mjx ({jax.devices()[0].platform})", size, s, c)
    add("c, 1 thread (closed loop)", a.c_rollouts, bench_c(sc, ref, state, a.c_rollouts, 1, a.playback))
    if a.workers > 1:
        n = max(a.c_rollouts, 4 * a.workers)
        add(f"c, {a.workers} processes (closed loop)", n, bench_c(sc, ref, state, n, a.workers, a.playback))
    if isinstance(sc, Scene):                          # the point scene's law is a force per step: replayable
        n = max(a.c_rollouts, 8 * a.workers)
        add(f"mujoco.rollout, {a.workers} threads (open loop, recorded controls)", n,
            bench_open_loop(sc, ref, state, n, a.workers))
    meta = {"device": str(jax.devices()[0]), "jax": jax.__version__, "cpu_count": os.cpu_count(),
            "playback": a.playback, "robot": a.robot}
    if a.json:
        print(json.dumps({**meta, "results": rows}))
    else:
        print(f"{meta['device']}, jax {meta['jax']}, {meta['cpu_count']} CPUs, {a.steps} steps, playback {a.playback}, "
              f"robot {a.robot}")
        print(f"{'engine':58s} {'rollouts':>8s} {'rollouts/s':>11s} {'M steps/s':>10s} {'compile s':>9s}")
        for r in rows:
            cs = "" if r["compile_seconds"] is None else f"{r['compile_seconds']:.1f}"
            print(f"{r['engine']:58s} {r['rollouts']:8d} {r['rollouts_per_second']:11.1f} "
                  f"{r['steps_per_second'] / 1e6:10.3f} {cs:>9s}")


if __name__ == "__main__":
    main()
