"""Whether a desktop display exists, and the OpenGL back-end MuJoCo renders with when none does (MUJOCO_GL)."""
from __future__ import annotations

import os
import platform

GL_FIX = ("MuJoCo's renderer needs OpenGL: headless, install Mesa's EGL (Debian: apt-get install libegl1 "
          "libgl1-mesa-dri) and set MUJOCO_GL=egl, or OSMesa (libosmesa6) with MUJOCO_GL=osmesa; "
          "with a display, unset MUJOCO_GL or set MUJOCO_GL=glfw")


def has_display(env=os.environ) -> bool:
    """An X11 or Wayland display is named (DISPLAY or WAYLAND_DISPLAY); on macOS and Windows, always."""
    return platform.system() != "Linux" or bool(env.get("DISPLAY") or env.get("WAYLAND_DISPLAY"))


def choose_gl(env=os.environ):
    """Set MUJOCO_GL=egl on Linux when neither a display nor MUJOCO_GL is set; call before mujoco is imported
    (it reads MUJOCO_GL once). Returns MUJOCO_GL's value (None: unset)."""
    if not has_display(env) and not env.get("MUJOCO_GL"):
        env["MUJOCO_GL"] = "egl"
    return env.get("MUJOCO_GL")
