"""The planner: a Transcription of a static Structure solved by the SQP of `solvers`.

What depends only on the structure (derivative patterns, compiled JAX functions) is built once
per structure and process, and kept on disk where the `jaxto` command turns that on
(`jaxto.planning.builds`); `solve(params)` then plans any task of that structure.
"""
from __future__ import annotations

import time

import jax
import numpy as np

from jaxto.planning.builds import Build
from jaxto.planning.plan import Plan, to_plan
from jaxto.problem import scenario
from jaxto.problem.phases import Structure
from solvers.solve import run
from solvers.sqp import SQP

# outcomes from the default guess worth a second guess: "infeasible" too, since a stationary point of
# the violation is a local certificate only (the coasting guess then often reaches the optimum)
SECOND_GUESS_ON = ("infeasible", "failed", "max_iterations")
OUTCOME = ("converged", "infeasible", "max_iterations", "failed")   # the more conclusive first


class Planner:
    def __init__(self, structure: Structure, reference_params, options=None):
        """reference_params: a task of this structure, used to find sparsity and scaling.

        options: those of the SQP, ``qp``: "osqp" (the OSQP library, a Python-driven loop) or "jax"
        (the whole solve jitted; see `JitPlanner` for jit/vmap from user code), and ``hot_start``
        (osqp; default True): a solve from the default guess solves its first QP on the working sets
        that the last converged such solve's first QP settled on (the default guesses of all tasks
        share their structure) before asking OSQP for a guess (docs/method.md): the same optimum to the
        tolerances (the first QP is nonconvex, so the path may differ).
        A solve that does not converge is solved again as by a planner built for that task alone
        (without the hot start, on its own variable scaling and new QP set-ups), and one from the
        default guess that still does not converge (an "infeasible" too: a stationary point of the
        violation is a local certificate) again from the coasting guess (IPOPT's default); the more
        conclusive outcome is kept ("converged", then "infeasible").  hot_start False: OSQP's guess
        every time."""
        self.structure = structure
        self.build = Build.of(structure, reference_params)
        self.tr = self.build.tr
        self.options = dict(options or {})
        self.qp = self.options.pop("qp", "osqp")
        self.hot_start = bool(self.options.pop("hot_start", True))
        self._hot = None                      # Result.hot_start of the last converged solve from the default guess
        if self.qp not in ("osqp", "jax"):
            raise ValueError(f"options['qp']: unknown QP back-end {self.qp!r} (available: 'osqp', 'jax')")
        p = reference_params
        self.jit = None
        self._sqp = None                      # the last solve's SQP, whose QP set-ups the next one reuses
        self._coasting_fn = None
        if self.qp == "jax":
            from jaxto.planning.jit_planner import JitPlanner  # its JAX SQP only where asked for
            self.jit = JitPlanner.for_structure(structure, p, self.options)
            self.nlp = self.jit.nlp
        else:
            self.options = {"row_labels": self.build.labels, **self.options}
            self.nlp = self.build.nlp(p)

    def _start(self, params):
        """(lower, upper, default guess) of a task as NumPy arrays (one compiled call with one output:
        each output of a call costs a transfer)."""
        return self.build.split(self.build.start(params))[:3]

    @property
    def hot(self):
        """The hot start of the next solve from the default guess (the last converged such solve's
        working sets; None: OSQP's guess).  Assignable: a caller may save one and start later solves
        from it again (`jaxto.replanning.Planning.restart`)."""
        return self._hot

    @hot.setter
    def hot(self, value):
        self._hot = value

    @classmethod
    def from_scenario(cls, source, options=None):
        structure, params = scenario.load(source)
        return cls(structure, params, options), params

    def solve(self, params, x0=None) -> Plan:
        """Plan the task `params` from the default initial guess, or from x0 (e.g. a neighbour's plan.x).

        Raises ``ScenarioError`` (a ValueError) when a parameter is out of range.
        """
        scenario.check_params(params, self.structure)
        if self.jit is not None:
            return self.jit.plan(params, x0)
        t0 = time.perf_counter()
        lo, hi, guess = self._start(params)
        default = x0 is None
        hot = self.hot_start and default
        x0 = guess if default else x0
        alone = None                                   # this task's own NLP, made where a retry needs it

        def solve_from(start, hot_start=None, fresh=False):
            # fresh: as a planner built for this task alone (its own variable scaling, new OSQP set-ups)
            # rather than on the reference task's scaling and the last task's set-ups; the path of
            # a hard task depends on both
            nonlocal alone
            if not fresh:
                self._sqp = SQP(self.nlp, lo, hi, params, self.options, reuse=self._sqp)
                return run(self._sqp, start, hot_start)
            alone = alone or self.build.nlp(params)
            return run(SQP(alone, lo, hi, params, self.options), start)

        first = self._sqp is None                      # this planner's first solve: fresh set-ups, no hot start
        res = solve_from(x0, self._hot if hot else None)
        if res.status != "converged" and not first:
            # never lose a solve to the hot start, the reference's scaling or another task's set-ups
            # that a planner built for this task alone would converge
            res = _more_conclusive(res, solve_from(x0, fresh=True))
        if default and res.status in SECOND_GUESS_ON:
            # the rule's guess led the SQP astray: solve again from the coasting guess, IPOPT's default
            res = _more_conclusive(res, solve_from(self._coasting(params), fresh=True))
        if hot and res.status == "converged" and res.hot_start is not None:
            self._hot = res.hot_start
        plan = self.to_plan(res, params)
        plan.solve_seconds = time.perf_counter() - t0
        return plan

    def _coasting(self, params):
        """The coasting guess (Transcription.coasting_guess), compiled on first use."""
        if self._coasting_fn is None:
            self._coasting_fn = jax.jit(self.tr.coasting_guess)
        return np.asarray(self._coasting_fn(params))

    def to_plan(self, res, params) -> Plan:
        return to_plan(self.structure, self.tr, res, params)


def _more_conclusive(res, res2):
    """Of two results of one task, the one whose outcome is the more conclusive (the first on a tie)."""
    return res2 if OUTCOME.index(res2.status) < OUTCOME.index(res.status) else res


def plan(source, options=None) -> Plan:
    """Plan a scenario file or built-in name in one call."""
    planner, params = Planner.from_scenario(source, options)
    return planner.solve(params)
