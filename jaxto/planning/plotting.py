"""The figure of a plan: positions along the contact normal, planned force and stiffness over time."""
from __future__ import annotations

import numpy as np

from jaxto import figures


def plot_plan(plan, path, title=""):
    """Draw `plan` (a Plan) to the PNG `path`: object and end-effector positions along the motion [m],
    planned normal force [N] and stiffness [N/m] against time [s], the contact shaded; `title` heads it."""
    t, n = plan.time, -plan.normal
    fig, ax = figures.subplots(3, 1, figsize=(7, 7.5), sharex=True)
    ax[0].plot(t, plan.traj["y"] @ n, label="object y (centre)")
    ax[0].plot(t, plan.traj["c"] @ n, label="end-effector c")
    ax[0].set_ylabel("position along motion [m]")
    ax[1].plot(t, plan.normal_force, color="C3", marker=".")
    ax[1].set_ylabel("planned force n·f [N]")
    ax[2].step(t, np.nan_to_num(plan.stiffness), where="post", color="C2")
    ax[2].set_ylabel("stiffness K = Mα² [N/m]")
    ax[2].set_xlabel("time [s]")
    for a in ax:
        a.axvspan(plan.contact_start, plan.contact_start + plan.contact_duration, color="0.9", zorder=0)
        a.grid(alpha=0.3)
    ax[0].legend(loc="best")
    alphas = ", ".join(f"α{int(k):+d} = {v:.3f}" for k, v in plan.alpha.items())
    fig.suptitle(f"{title}  J = {plan.objective:.4f}  {alphas}")
    figures.save(fig, path)
