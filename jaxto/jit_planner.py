"""The planner as one pure JAX function of the task parameters: jit it, vmap it, call it in your code.

    planner = JitPlanner.from_scenario("halt")[0]
    sol = jax.jit(planner.solve)(params)                      # one task
    sols = jax.vmap(planner.solve)(batched_params)            # a batch study

Built once per static structure (modes, knots, dimension, method): the derivative patterns,
their colourings, and the block-banded KKT layout over knots.  `solve` runs the SQP of
`solvers.sqp_jax` (a `lax.while_loop`, QPs by OSQP's ADMM in JAX); in a vmapped batch the
converged members keep their values while the others iterate.  `plan(params)` wraps a jitted
solve into a `Plan`.
"""
from __future__ import annotations

import time
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from solvers.nlp import ScaledNLP
from solvers.result import STATUSES, Result
from solvers.sqp_jax import JaxSQP

from . import models, scenario
from .phases import CONTACT, Structure
from .transcription import FIELDS, Transcription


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

    @property
    def status_names(self):
        return [STATUSES[int(s)] for s in np.atleast_1d(np.asarray(self.status))]


class JitPlanner:
    def __init__(self, structure: Structure, reference_params, options=None):
        """reference_params: a task of this structure (sparsity, scaling and which variables are bounded)."""
        self.structure = structure
        self.tr = Transcription(structure)
        self.options = dict(options or {})
        p = reference_params
        self.nlp = ScaledNLP(self.tr.objective, self.tr.eq, self.tr.ineq, self.tr.n, p,
                             self.tr.typical_scale(p), self.tr.initial_guess(p))
        lo, hi = self.tr.bounds(p)
        bounded = np.flatnonzero(np.isfinite(np.asarray(lo)) | np.isfinite(np.asarray(hi)))
        self.sqp = JaxSQP(self.nlp, bounded, blocks=(structure.n_knots, len(FIELDS) * structure.dim),
                          options=self.options)
        self._contact_phase = jnp.asarray([ph.mode == CONTACT for ph in structure.phases], dtype=float)
        self._knots = jnp.asarray([ph.knots for ph in structure.phases], dtype=float)
        self._plan = jax.jit(self.solve)

    @classmethod
    def from_scenario(cls, source, options=None):
        structure, params = scenario.load(source)
        return cls(structure, params, options), params

    def solve(self, params, x0=None) -> Solution:
        """Plan the task `params` (pure JAX) from the default initial guess, or from x0."""
        lo, hi = self.tr.bounds(params)
        x0 = self.tr.initial_guess(params) if x0 is None else x0
        st = self.sqp.solve(x0, lo, hi, params)
        nlp = self.nlp
        x = st.z * nlp.s
        z = self.tr.unpack(x)
        h = z["dt"][self.structure.segment_phase]
        fn = z["f"] @ models.contact_normal(params)
        return Solution(x=x, objective=st.d["f"] / nlp.obj_scale, status=st.status, iterations=st.it,
                        constraint_violation=st.viol, kkt_residual=st.stat, alpha=z["alpha"], dt=z["dt"],
                        contact_duration=jnp.sum(self._contact_phase * self._knots * z["dt"]),
                        peak_force=jnp.max(fn), impulse=jnp.sum(h / 2 * (fn[:-1] + fn[1:])))

    def plan(self, params, x0=None):
        """A `Plan` of one task, by the jitted solve (compiled on the first call)."""
        from .planner import to_plan

        t0 = time.perf_counter()
        sol = jax.block_until_ready(self._plan(params, x0))
        res = Result(x=np.asarray(sol.x), objective=float(sol.objective), status=STATUSES[int(sol.status)],
                     iterations=int(sol.iterations), constraint_violation=float(sol.constraint_violation),
                     kkt_residual=float(sol.kkt_residual), multipliers={})
        plan = to_plan(self.structure, self.tr, res, params)
        plan.solve_seconds = time.perf_counter() - t0
        return plan
