"""`mjx` (mujoco.mjx) and its `jac_dot`, imported without the notice it prints when its optional Warp back-end is absent.

mujoco.mjx.warp prints "Failed to import warp: ..." and "Failed to import mujoco_warp: ..." to
stdout on import; those two lines are dropped, anything else printed meanwhile is passed on.
"""
from __future__ import annotations

import contextlib
import io
import sys

_NOTICES = ("Failed to import warp:", "Failed to import mujoco_warp:")

with contextlib.redirect_stdout(io.StringIO()) as _printed:
    from mujoco import mjx  # noqa: E402
    from mujoco.mjx._src.support import jac_dot  # noqa: E402  (J̇ of a point, not exported by mujoco.mjx)
for _line in _printed.getvalue().splitlines(keepends=True):
    if not _line.startswith(_NOTICES):
        sys.stdout.write(_line)

__all__ = ["jac_dot", "mjx"]
