"""Keyframe strips of the studies' rollouts (`jaxto reproduce --out`, `jaxto experiment --out`): one per method compared."""
from __future__ import annotations

import os

import numpy as np

from jaxto.problem import physics
from jaxto.studies import render, scenes
from sims.point.scene import Scene
from sims.render import GLError
from sims.trace import Trace

SKIPPED = 'keyframes skipped: the render extra is not installed (pip install ".[render]")'


def write_methods(out, source, robot, plans, log=print, methods=render.METHODS) -> list:
    """out/keyframes_METHOD.png for each method of `source` replayed in the C engine on `robot`.

    plans: {method: (plan, params)} already solved (compliance-only takes the aware plan's); the others
    are planned here. Returns the paths written; logs one line instead when the render extra is missing
    or no OpenGL context can be made."""
    if not render.available():
        log(SKIPPED)
        return []
    written = []
    for method in methods:
        given = plans.get("aware" if method == "compliance" else method)
        rp = render.play(*given, robot, method) if given else render.replay(source, robot, method)
        path = os.path.join(out, f"keyframes_{method}.png")
        try:
            render.write_keyframes(path, rp, title=f"{source}: {method}, {robot}")
        except GLError as e:
            log(f"keyframes skipped: {e}")
            return written
        written.append(path)
    return written


def from_trace(scene: Scene, trace: Trace, planned_force, params, method, status="") -> render.Replay:
    """The Replay of one rollout of the point end-effector's scene from its Trace (T rows): its joint positions
    are the object's y and the tip's centre c − r n. planned_force: (T,) [N]."""
    n = physics.direction_against(np.asarray(params["initial"]["velocity"], float))
    qpos = np.concatenate([trace.y, trace.c - scene.tip_radius * n], axis=-1)
    return render.Replay(scene, trace, qpos, np.asarray(planned_force, np.float64), n, scenes.workspace(params),
                         method, status)


def write_runs(out, scene, params, runs, log=print) -> list:
    """out/keyframes_SPEED_{open_loop|replan,compliance}.png of each `Experiment.run` (summary, curves) whose
    curves hold the run's "trace" (members: the impact-aware pipeline, then compliance-only).

    Only the point end-effector's rollouts can be replayed from a Trace (the arm's joint angles are not
    in it): for other scenes, and without the render extra or OpenGL, one line is logged instead."""
    if not render.available():
        log(SKIPPED)
        return []
    if not isinstance(scene, Scene):
        log(f"keyframes skipped: a Trace does not hold the {scene.robot}'s joint angles (jaxto render replays it)")
        return []
    written = []
    for summary, curves in runs:
        tr = curves["trace"]
        loop = "replan" if summary["replan_hz"] else "open_loop"
        for b, (name, planned) in enumerate(((loop, curves["planned_force"]), ("compliance", None))):
            one = Trace(*(a[b] for a in tr))
            rp = from_trace(scene, one, np.zeros(len(one.force)) if planned is None else planned, params,
                            "compliance" if planned is None else "aware", "" if planned is None else summary["plan_status"])
            path = os.path.join(out, f"keyframes_{summary['speed']:.2f}_{name}.png")
            try:
                render.write_keyframes(path, rp, title=f"experiment {summary['speed']:.2f} m/s: {name.replace('_', ' ')}")
            except GLError as e:
                log(f"keyframes skipped: {e}")
                return written
            written.append(path)
    return written
