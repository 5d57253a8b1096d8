"""Keyframe strips of the studies' rollouts (`jaxto reproduce --out`, `jaxto experiment --out`): one per method compared."""
from __future__ import annotations

import functools
import os

import numpy as np

from jaxto.problem import physics
from jaxto.studies import render, scenes
from sims.point.scene import Scene
from sims.render import GLError
from sims.trace import Trace

SKIPPED = 'keyframes skipped: the render extra is not installed (pip install ".[render]")'


def _write(strips, log) -> list:
    """Write each (path, make_replay, title) strip; at an OpenGL failure, one line and no more. The paths written."""
    written = []
    for path, make, title in strips:
        try:
            render.write_keyframes(path, make(), title=title)
        except GLError as e:
            log(f"keyframes skipped: {e}")
            break
        written.append(path)
    return written


def write_methods(out, source, robot, plans, log=print, methods=render.METHODS) -> list:
    """out/keyframes_METHOD.png for each method of `source` replayed in the C engine on `robot`.

    plans: {method: (plan, params)} already solved (compliance-only takes the aware plan's); the others
    are planned here. Returns the paths written; logs one line instead when the render extra is missing
    or no OpenGL context can be made."""
    if not render.available():
        log(SKIPPED)
        return []

    def make(method):
        given = plans.get("aware" if method == "compliance" else method)
        return lambda: render.play(*given, robot, method) if given else render.replay(source, robot, method)

    return _write(((os.path.join(out, f"keyframes_{m}.png"), make(m), f"{source}: {m}, {robot}") for m in methods), log)


def from_trace(scene, trace: Trace, planned_force, params, method, status="", qpos=None) -> render.Replay:
    """The Replay of one rollout from its Trace (T rows) and its joint positions qpos (T, nq); None: the point
    end-effector's, the object's y and the tip's centre c − r n. planned_force: (T,) [N]."""
    n = physics.direction_against(np.asarray(params["initial"]["velocity"], float))
    if qpos is None:
        qpos = np.concatenate([trace.y, trace.c - scene.tip_radius * n], axis=-1)
    return render.Replay(scene, trace, qpos, np.asarray(planned_force, np.float64), n, scenes.workspace(params),
                         method, status)


def write_runs(out, scene, params, runs, log=print) -> list:
    """out/keyframes_SPEED_{open_loop|replan,compliance}.png of each `Experiment.run` (summary, curves) whose
    curves hold the run's "trace" (members: the impact-aware pipeline, then compliance-only) and, where the
    stepper records them (the arm's C engine), its joint positions "qpos".

    The point end-effector's rollouts are replayed from their Trace (its joints are the object's and the tip's
    positions); the arm's need the recorded joint angles: without them (MJX), and without the render extra or
    OpenGL, one line is logged instead."""
    if not render.available():
        log(SKIPPED)
        return []
    if not isinstance(scene, Scene) and any(curves.get("qpos") is None for _, curves in runs):
        log(f"keyframes skipped: this engine does not record the {scene.robot}'s joint angles (the C engine does)")
        return []

    def strips():
        for summary, curves in runs:
            aware = "replan" if summary["replan_hz"] else "open_loop"
            tr, v = curves["trace"], summary["speed"]
            for b, name in enumerate((aware, "compliance")):
                one = Trace(*(a[b] for a in tr))
                planned = curves["planned_force"] if b == 0 else np.zeros(len(one.force))
                method, status = ("aware", summary["plan_status"]) if b == 0 else ("compliance", "")
                qpos = None if curves.get("qpos") is None else curves["qpos"][b]
                yield (os.path.join(out, f"keyframes_{v:.2f}_{name}.png"),
                       functools.partial(from_trace, scene, one, planned, params, method, status, qpos),
                       f"experiment {v:.2f} m/s: {name.replace('_', ' ')}, {scene.robot}")

    return _write(strips(), log)
