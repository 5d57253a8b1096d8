"""α_−1 and contact duration of `halt` against the object's speed ẏ_0, with the tangent lines their
gradients give, and dα_−1/dẏ_0 over the sweep (one vmap of jacrev through the implicit derivative).

    python scripts/study_sensitivity.py [--out docs] [--points 11]

Writes OUT/sensitivity.png and OUT/sensitivity.csv (speed, alpha, d_alpha, contact, d_contact, status).
"""
from __future__ import annotations

import argparse
from pathlib import Path

import jax
import jax.numpy as jnp
import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from jaxto.planning.jit_planner import JitPlanner
from jaxto.problem import scenario

KEY = "initial.velocity.1"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="docs")
    ap.add_argument("--points", type=int, default=11)
    a = ap.parse_args(argv)
    planner, params = JitPlanner.from_scenario("halt")

    def figs(v):
        sol = planner.solve(scenario.set_path(params, KEY, v))
        out = jnp.stack([sol.alpha[0], sol.contact_duration])
        return out, (out, sol.status)

    speeds = jnp.linspace(0.4, 0.9, a.points)
    jac, (val, status) = jax.jit(jax.vmap(jax.jacrev(figs, has_aux=True)))(speeds)
    v, val, jac, status = (np.asarray(t) for t in (speeds, val, jac, status))
    ok = status == 0
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    table = np.column_stack([v, val[:, 0], jac[:, 0], val[:, 1], jac[:, 1], status])
    np.savetxt(out / "sensitivity.csv", table, delimiter=",", header="speed,alpha,d_alpha,contact,d_contact,status",
               comments="", fmt="%.8g")
    fig, ax = plt.subplots(1, 3, figsize=(10, 3), dpi=80)
    half = 0.4 * (v[1] - v[0])
    for k, label in enumerate(["α₋₁ [1/s]", "contact duration [s]"]):
        ax[k].plot(v[ok], val[ok, k], "o", ms=4)
        for vi, fi, gi in zip(v[ok], val[ok, k], jac[ok, k]):
            ax[k].plot([vi - half, vi + half], [fi - gi * half, fi + gi * half], "r-", lw=1)
        ax[k].set(xlabel="ẏ₀ [m/s]", ylabel=label)
    ax[2].plot(v[ok], jac[ok, 0], "o-", ms=4)
    ax[2].set(xlabel="ẏ₀ [m/s]", ylabel="dα₋₁/dẏ₀ [1/m]")
    fig.suptitle("halt: plan vs object speed, tangents from implicit differentiation", fontsize=10)
    fig.tight_layout()
    fig.savefig(out / "sensitivity.png")
    print(f"{int(ok.sum())}/{len(v)} converged; wrote {out / 'sensitivity.png'}, {out / 'sensitivity.csv'}")


if __name__ == "__main__":
    main()
