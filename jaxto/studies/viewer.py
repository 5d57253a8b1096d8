"""A Replay in MuJoCo's interactive viewer (mujoco.viewer.launch_passive): real time, pause and restart."""
from __future__ import annotations

import time
import warnings

import numpy as np

from jaxto.studies.render import Replay, Stage
from sims import render

PAUSE, RESTART = (32,), (82, 259)     # GLFW key codes: space; R, backspace
FRAME_PERIOD = 1 / 60                 # s of wall time between viewer updates


class ViewerError(RuntimeError):
    """The viewer could not open its window (no display, no OpenGL)."""


def open_display():
    """Initialise GLFW (the viewer's windows) here, where a failure raises ViewerError: in the viewer's own
    thread it ends the process."""
    import glfw
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        ok = glfw.init()
    if not ok:
        raise ViewerError(str(caught[-1].message) if caught else "GLFW could not be initialised")


def watch(rp: Replay):
    """Show the replay in real time until the window is closed: space pauses and resumes, R or backspace
    restarts; at the end the last row stays (the viewer's panels: Tab, Shift+Tab). Raises ViewerError when
    the viewer does not start."""
    import mujoco
    import mujoco.viewer

    stage = Stage(rp)
    data = mujoco.MjData(stage.model)
    state = {"paused": False, "restart": True}

    def key(code):
        if code in PAUSE:
            state["paused"] = not state["paused"]
        elif code in RESTART:
            state["restart"] = True

    open_display()
    try:
        handle = mujoco.viewer.launch_passive(stage.model, data, key_callback=key, show_left_ui=False,
                                              show_right_ui=False)
    except Exception as e:          # glfw's and the viewer's own errors
        raise ViewerError(f"{type(e).__name__}: {e}") from e
    dt, last = rp.scene.timestep, len(rp.qpos) - 1
    with handle:
        view = handle.viewport
        cam = stage.camera(view.width / view.height if view is not None and view.height > 0 else 4 / 3)
        handle.cam.lookat[:], handle.cam.distance = cam.lookat, cam.distance
        handle.cam.azimuth, handle.cam.elevation = cam.azimuth, cam.elevation
        shown, tick = 0.0, time.perf_counter()
        while handle.is_running():
            now = time.perf_counter()
            if state["restart"]:
                shown, state["restart"] = 0.0, False
            elif not state["paused"]:
                shown += now - tick
            tick = now
            k = int(np.clip(round(shown / dt) - 1, 0, last))
            with handle.lock():
                data.qpos[:] = rp.qpos[k]
                mujoco.mj_kinematics(stage.model, data)
                handle.user_scn.ngeom = 0
                for d in (*stage.decor, *stage.decor_at(k)):
                    render.draw(handle.user_scn, d)
            handle.sync()
            time.sleep(FRAME_PERIOD)
