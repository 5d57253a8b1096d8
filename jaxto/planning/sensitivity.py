"""Derivatives of a plan's figures w.r.t. named task parameters (dotted keys such as ``object.mass``).

    sens = Sensitivity(planner)                       # a JitPlanner; one compile per number of keys (stored)
    fig, dfig, flag = sens(params, ["object.mass", "initial.velocity.1"])
    dfig["alpha"][k]                                  # dα / d(key k)

The tangents come from `JitPlanner.solve`'s implicit differentiation (forward mode, all keys in
one vmapped tangent solve).  `flag` indexes `solvers.implicit.FLAGS`.
"""
from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from jaxto.planning import store
from jaxto.problem import scenario
from solvers.implicit import FLAGS

FIGURES = ("objective", "alpha", "contact_duration", "peak_force", "impulse", "x")


def figures(sol) -> dict:
    """The differentiable outputs of a Solution."""
    return {k: getattr(sol, k) for k in FIGURES}


def basis(params, keys):
    """Tangent pytrees, stacked on a leading axis: a one at each key, zeros elsewhere."""
    zero = jax.tree_util.tree_map(jnp.zeros_like, params)
    rows = [scenario.set_path(zero, k, 1.0 if k.split(".")[-1].isdigit() else
                              jnp.ones_like(scenario.get_path(params, k))) for k in keys]
    return jax.tree_util.tree_map(lambda *v: jnp.stack(v), *rows)


class Sensitivity:
    """Figures of a plan and their derivatives along dotted keys (a jitted forward-mode call)."""

    def __init__(self, planner):
        self.planner = planner

        def run(params, dparams, x0, cold):
            x0 = jnp.where(cold, planner.tr.initial_guess(params), x0)

            def f(p):
                sol = planner.solve(p, x0)
                return figures(sol), (sol.status, sol.sensitivity_flag)

            fig, tang, aux = jax.vmap(lambda d: jax.jvp(f, (params,), (d,), has_aux=True))(dparams)
            first = lambda t: jax.tree_util.tree_map(lambda a: a[0], t)   # the primal, one SQP for all keys
            return first(fig), tang, *first(aux)

        self._run = jax.jit(run)
        self._compiled = {}

    def __call__(self, params, keys, x0=None):
        """(figures, their derivatives with a leading axis over keys, status, flag); x0 warm-starts."""
        for k in keys:
            scenario.get_path(params, k)                      # ScenarioError on an unknown key
        cold = x0 is None
        x0 = jnp.zeros(self.planner.tr.n) if cold else jnp.asarray(x0)
        args = (params, basis(params, keys), x0, np.asarray(cold))
        if len(keys) not in self._compiled:         # kept by jaxto.planning.store where the command keeps one
            out = jax.tree_util.tree_structure((dict.fromkeys(FIGURES, 0), dict.fromkeys(FIGURES, 0), 0, 0))
            shapes = jax.tree_util.tree_map(lambda a: jax.ShapeDtypeStruct(np.shape(a), a.dtype), args)
            self._compiled[len(keys)] = store.Executable(("sensitivity", *self.planner.key, len(keys)), self._run,
                                                         shapes, out)
        fig, d, status, flag = self._compiled[len(keys)](*args)
        return fig, d, int(status), int(flag)


def report(planner, params, key, sens=None) -> dict:
    """The JSON record of `jaxto sensitivity`: value and derivatives of the figures w.r.t. one key."""
    from solvers.result import STATUSES

    fig, d, status, flag = (sens or Sensitivity(planner))(params, [key])
    stages = planner.structure.stages
    value = np.asarray(scenario.get_path(params, key))
    return {"param": key, "value": value.tolist(), "status": STATUSES[status],
            "sensitivity_flag": FLAGS[flag], "objective": float(fig["objective"]),
            "alpha": {str(s): float(a) for s, a in zip(stages, fig["alpha"])},
            "contact_duration": float(fig["contact_duration"]), "peak_force": float(fig["peak_force"]),
            "d_objective": float(d["objective"][0]),
            "d_alpha": {str(s): float(a) for s, a in zip(stages, d["alpha"][0])},
            "d_contact_duration": float(d["contact_duration"][0]), "d_peak_force": float(d["peak_force"][0])}
