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

    def strips():
        for summary, curves in runs:
            aware = "replan" if summary["replan_hz"] else "open_loop"
            tr, v = curves["trace"], summary["speed"]
            for b, name in enumerate((aware, "compliance")):
                one = Trace(*(a[b] for a in tr))
                planned = curves["planned_force"] if b == 0 else np.zeros(len(one.force))
                method, status = ("aware", summary["plan_status"]) if b == 0 else ("compliance", "")
                yield (os.path.join(out, f"keyframes_{v:.2f}_{name}.png"),
                       functools.partial(from_trace, scene, one, planned, params, method, status),
                       f"experiment {v:.2f} m/s: {name.replace('_', ' ')}")

    return _write(strips(), log)
