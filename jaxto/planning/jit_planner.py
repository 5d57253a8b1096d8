"""The planner as one pure JAX function of the task parameters: jit it, vmap it, call it in your code.

    planner = JitPlanner.from_scenario("halt")[0]
    sol = jax.jit(planner.solve)(params)                      # one task
    sols = jax.vmap(planner.solve)(batched_params)            # a batch study

Built once per static structure (modes, knots, dimension, method): the derivative patterns and
their colourings (`jaxto.planning.builds`, shared with `Planner`), and the block-banded KKT layout
over knots.  `JitPlanner.for_structure` keeps one planner per structure, options and reference
task in the process, so that a second one neither builds nor compiles again.  `solve` runs the SQP of
`solvers.sqp_jax` (a `lax.while_loop`, QPs by OSQP's ADMM in JAX, or with options ``{"qp": "ipm"}`` by
an interior-point method: a few iterations, nearly the same for every member, the batched back-end
of `jaxto sweep`); in a vmapped batch the converged members keep their values while the others iterate.  `plan(params)` wraps a jitted
solve into a `Plan`.

`solve` is differentiable in `params`: `jax.grad`, `jax.jacfwd`, `jax.jacrev` of any output
(objective, α, trajectories, contact duration, peak force) take the tangent of the solution
from the implicit function theorem on its KKT system (`solvers.implicit`): one linear solve on
the SQP's own factorisation, never a derivative of the iterations.  `sensitivity_flag` indexes
`solvers.implicit.FLAGS` (weakly active constraint, singular KKT, not converged).
"""
from __future__ import annotations

import time
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from jaxto.planning.builds import Build, digest
from jaxto.planning.plan import to_plan
from jaxto.problem import object_models, scenario
from jaxto.problem.phases import CONTACT, Structure
from solvers.implicit import SINGULAR, Implicit
from solvers.result import STATUSES, Result
from solvers.sqp_jax import JaxSQP


class Solution(NamedTuple):
    """A planner call's outputs as arrays (batched under vmap); `status` indexes STATUSES."""

    x: jax.Array
    objective: jax.Array
    status: jax.Array
    iterations: jax.Array
    constraint_violation: jax.Array
    kkt_residual: jax.Array
    alpha: jax.Array             # per contact stage, in Structure.stages order
    dt: jax.Array                # per phase
    contact_duration: jax.Array
    peak_force: jax.Array
    impulse: jax.Array
    sensitivity_flag: jax.Array  # index into solvers.implicit.FLAGS: what the derivatives mean here

    @property
    def status_names(self):
        return [STATUSES[int(s)] for s in np.atleast_1d(np.asarray(self.status))]


_PLANNERS: dict = {}


def _key(structure, params, options):
    return structure, repr(sorted(dict(options or {}).items())), digest(params)


class JitPlanner:
    def __init__(self, structure: Structure, reference_params, options=None):
        """reference_params: a task of this structure (sparsity, scaling and which variables are bounded)."""
        self.structure = structure
        build = Build.of(structure, reference_params)
        self.tr = build.tr
        self.options = dict(options or {})
        p = reference_params
        self.key = _key(structure, p, options)        # what its compiled functions bake in
        self.nlp = build.nlp(p)
        lo, hi, _, _ = build.split(build.start(p))
        bounded = np.flatnonzero(np.isfinite(lo) | np.isfinite(hi))
        self.sqp = JaxSQP(self.nlp, bounded, blocks=(structure.n_knots, self.tr.n_knot_vars // structure.n_knots),
                          options=self.options)
        self._contact_phase = jnp.asarray([ph.mode == CONTACT for ph in structure.phases], dtype=float)
        self._knots = jnp.asarray([ph.knots for ph in structure.phases], dtype=float)
        self.implicit = Implicit(self.sqp, self.tr.bounds, p, build.mirror)
        self._core = jax.custom_jvp(self._solve_core)
        self._core.defjvp(self._core_jvp)
        self._plan = jax.jit(self.solve)

    @classmethod
    def for_structure(cls, structure: Structure, reference_params, options=None) -> JitPlanner:
        """The process's planner of this structure, options and reference task (built on first use):
        its jitted `solve` and `plan` are compiled once for all of them."""
        k = _key(structure, reference_params, options)
        if k not in _PLANNERS:
            _PLANNERS[k] = cls(structure, reference_params, options)
        return _PLANNERS[k]

    @classmethod
    def from_scenario(cls, source, options=None):
        structure, params = scenario.load(source)
        return cls.for_structure(structure, params, options), params

    def solve(self, params, x0=None) -> Solution:
        """Plan the task `params` (pure JAX, differentiable in params) from the default guess, or from x0."""
        x0 = self.tr.initial_guess(params) if x0 is None else x0
        x, aux = self._core(params, jax.lax.stop_gradient(x0))
        aux = jax.lax.stop_gradient(aux)
        dead = aux[4] >= SINGULAR                       # no derivative here: every figure's is zero
        params = jax.tree_util.tree_map(lambda v: jnp.where(dead, jax.lax.stop_gradient(v), v), params)
        z = self.tr.unpack(x)
        h = z["dt"][self.structure.segment_phase]
        fn = object_models.normal_force(self.tr, z, params)
        return Solution(x=x, objective=self.tr.objective(x, params), status=aux[0].astype(jnp.int32),
                        iterations=aux[1].astype(jnp.int32), constraint_violation=aux[2], kkt_residual=aux[3],
                        alpha=z["alpha"], dt=z["dt"],
                        contact_duration=jnp.sum(self._contact_phase * self._knots * z["dt"]),
                        peak_force=jnp.max(fn), impulse=jnp.sum(h / 2 * (fn[:-1] + fn[1:])),
                        sensitivity_flag=aux[4].astype(jnp.int32))

    def _sqp(self, params, x0):
        lo, hi = self.tr.bounds(params)
        st = self.sqp.solve(x0, lo, hi, params)
        if not self.structure.friction:       # traced μ_r > 0 on a frictionless pattern: not a solution
            wrong = jnp.any(params["object"]["rolling_friction"] > 0)
            st = st._replace(status=jnp.where(wrong, STATUSES.index("failed"), st.status))
        pt = self.implicit.point(st, params, st.status == STATUSES.index("converged"))
        aux = jnp.stack([st.status, st.it, st.viol, st.stat, pt.flag]).astype(float)
        return st, pt, (st.z * self.nlp.s, aux)

    def _solve_core(self, params, x0):
        """(x, [status, iterations, violation, KKT residual, flag]): the SQP, no derivative of its loop."""
        return self._sqp(params, x0)[2]

    def _core_jvp(self, primals, tangents):
        params, x0 = primals
        st, pt, out = self._sqp(params, x0)
        dx = self.implicit.tangent(st, pt, params, tangents[0])
        return out, (dx, jnp.zeros_like(out[1]))

    def plan(self, params, x0=None):
        """A `Plan` of one task, by the jitted solve (compiled on the first call)."""
        scenario.check_params(params, self.structure)
        t0 = time.perf_counter()
        sol = jax.block_until_ready(self._plan(params, x0))
        res = Result(x=np.asarray(sol.x), objective=float(sol.objective), status=STATUSES[int(sol.status)],
                     iterations=int(sol.iterations), constraint_violation=float(sol.constraint_violation),
                     kkt_residual=float(sol.kkt_residual), multipliers={})
        plan = to_plan(self.structure, self.tr, res, params)
        plan.solve_seconds = time.perf_counter() - t0
        return plan
