"""The workspace box the arm can actually reach, with the tool along n, at the speeds and accelerations a plan needs.

A tip point is usable when IK reaches it (error under 1 mm, tool axis within 1 mrad) inside the
joint limits less ik.MARGIN, and a tip velocity of `speed` along ±n (a halting plan moves along n)
needs joint speeds within the LWR's limits (least-norm joint velocities of the 5-row task), and an
acceleration of `acceleration` along ±n from rest needs torques within the LWR's limits (M q̈ plus
gravity, from MuJoCo). `max_speed_at_y` is the top speed along n on the task's centre line.
Points are solved on a grid, each warm-started from its neighbour along y (the arm's posture stays on one branch, as it does when it follows a plan). The report gives the
usable y-interval of the box with the task's x and z extent, and whether the task's box is inside.
"""
from __future__ import annotations

import mujoco
import numpy as np

from sims.arm import ik, lwr


def usable(scene, q, normal, speed, acceleration):
    """Per point (B,): (speed ratio, torque ratio) — the worst joint's need over its limit (≤ 1: usable)."""
    n = np.asarray(normal, float)
    qd = ik.joint_velocity(q, np.tile(n * speed, (len(q), 1)), n)      # −n: the same joint speeds, reversed
    speed_ratio = (np.abs(qd) / lwr.SPEED_LIMITS).max(-1)
    axes = np.stack([n, -n])
    qdd = ik.joint_velocity(np.repeat(q, 2, 0), np.tile(axes * acceleration, (len(q), 1)), n).reshape(len(q), 2, 7)
    m = scene.model()
    d = mujoco.MjData(m)
    M = np.zeros((m.nv, m.nv))
    torque_ratio = np.zeros(len(q))
    for i, qi in enumerate(q):
        d.qpos[lwr.NQ_OBJECT:], d.qvel[:] = qi, 0.0
        mujoco.mj_forward(m, d)
        mujoco.mj_fullM(m, d, M)
        tau = qdd[i] @ M[lwr.NQ_OBJECT:, lwr.NQ_OBJECT:].T + d.qfrc_bias[lwr.NQ_OBJECT:]
        torque_ratio[i] = (np.abs(tau) / lwr.TORQUE_LIMITS).max()
    return speed_ratio, torque_ratio


def reach_grid(scene, normal, xs, ys, zs, start, settle=50):
    """IK over the grid: q (X, Y, Z, 7) and errors, each y-row swept both ways from the y nearest `start`.

    The sweep starts at the IK solution of `start` and moves to (x, ys[j0], z) in `settle` rows first.
    """
    n = np.asarray(normal, float)
    j0 = int(np.argmin(np.abs(ys - start[1])))
    seed = scene.joints_at([start[0], ys[j0], start[2]], n)
    q = np.zeros((len(xs), len(ys), len(zs), 7))
    err = np.zeros((len(xs), len(ys), len(zs)))
    for a, x in enumerate(xs):
        for c, z in enumerate(zs):
            lead = np.linspace([start[0], ys[j0], start[2]], [x, ys[j0], z], settle)
            for order in (np.arange(j0, len(ys)), np.arange(j0, -1, -1)):
                path = np.concatenate([lead, np.stack([np.full(len(order), x), ys[order], np.full(len(order), z)], 1)])
                qs, ep, ea = ik.track(path - scene.tip_radius * n, n, seed, iterations=10)
                q[a, order, c], err[a, order, c] = qs[settle:], np.maximum(ep, ea)[settle:]
    return q, err


def report(scene, task_lo, task_hi, normal, speed, acceleration, step=0.05, margin=0.1, start=None):
    """The usable box around the task's workspace: dict with the grid verdicts and the usable y-interval."""
    lo, hi = np.asarray(task_lo, float), np.asarray(task_hi, float)
    xs, zs = (np.arange(lo[i] - margin, hi[i] + margin + 1e-9, step) for i in (0, 2))
    ys = np.arange(lo[1] - margin, hi[1] + margin + 1e-9, step)
    start = np.asarray((lo + hi) / 2 if start is None else start, float)
    q, err = reach_grid(scene, normal, xs, ys, zs, start)
    flat = q.reshape(-1, 7)
    sr, tr = usable(scene, flat, normal, speed, acceleration)
    reached = (err < 1e-3).reshape(-1)
    ok = (reached & (sr <= 1.0) & (tr <= 1.0)).reshape(err.shape)
    in_x, in_z = ((v >= lo[i] - 1e-9) & (v <= hi[i] + 1e-9) for i, v in ((0, xs), (2, zs)))
    in_xz = in_x[:, None, None] & in_z[None, None, :]
    col = np.all(ok | ~in_xz, axis=(0, 2))                  # every (x, z) of the task's extent usable at this y
    j0 = int(np.argmin(np.abs(ys - start[1])))
    centre = int(np.argmin(np.abs(xs - start[0]))), int(np.argmin(np.abs(zs - start[2])))
    a = b = j0
    while a > 0 and col[a - 1]:
        a -= 1
    while b < len(ys) - 1 and col[b + 1]:
        b += 1
    task_y = (ys >= lo[1] - 1e-9) & (ys <= hi[1] + 1e-9)
    inside = in_xz & task_y[None, :, None]
    return {"speed": speed, "acceleration": acceleration, "grid_step": step,
            "task_box": {"lo": lo.tolist(), "hi": hi.tolist()},
            "task_box_usable": bool(np.all(col[task_y])),
            "usable_y": [float(ys[a]), float(ys[b])] if col[j0] else None,
            "usable_box": {"lo": [lo[0], float(ys[a]), lo[2]], "hi": [hi[0], float(ys[b]), hi[2]]} if col[j0] else None,
            "reached_fraction": float(reached.mean()), "usable_fraction": float(ok.mean()),
            "worst_speed_ratio_in_task_box": float(sr.reshape(err.shape)[inside].max()),
            "worst_torque_ratio_in_task_box": float(tr.reshape(err.shape)[inside].max()),
            "y": ys.tolist(), "usable_at_y": col.tolist(),
            "max_speed_at_y": (speed / sr.reshape(err.shape)[centre[0], :, centre[1]]).tolist()}
