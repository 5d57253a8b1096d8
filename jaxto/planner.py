"""The planner: a Transcription of a static Structure solved by the SQP of `solvers`.

Built once per structure (derivative patterns, compiled JAX functions); `solve(params)` then
plans any task of that structure.
"""
from __future__ import annotations

import time

import numpy as np

import solvers
from solvers.nlp import ScaledNLP
from solvers.sqp import SQP

from . import models, scenario
from .phases import Structure
from .plan import Plan
from .transcription import FIELDS, Transcription


class Planner:
    def __init__(self, structure: Structure, reference_params, options=None):
        """reference_params: a task of this structure, used to find sparsity and scaling."""
        self.structure = structure
        self.tr = Transcription(structure)
        p = reference_params
        self.options = {"row_labels": self.tr.row_labels(p), **(options or {})}
        self.nlp = ScaledNLP(self.tr.objective, self.tr.eq, self.tr.ineq, self.tr.n, p,
                             self.tr.typical_scale(p), self.tr.initial_guess(p))

    @classmethod
    def from_scenario(cls, source, options=None):
        structure, params = scenario.load(source)
        return cls(structure, params, options), params

    def solve(self, params, x0=None) -> Plan:
        """Plan the task `params` from the default initial guess, or from x0 (e.g. a neighbour's plan.x)."""
        t0 = time.perf_counter()
        lo, hi = self.tr.bounds(params)
        x0 = self.tr.initial_guess(params) if x0 is None else x0
        res = solvers.run(SQP(self.nlp, lo, hi, params, self.options), x0)
        plan = self.to_plan(res, params)
        plan.solve_seconds = time.perf_counter() - t0
        return plan

    def to_plan(self, res, params) -> Plan:
        z = {k: np.asarray(v) for k, v in self.tr.unpack(np.asarray(res.x)).items()}
        s = self.structure
        t = np.concatenate([[0.0], np.cumsum(z["dt"][s.segment_phase])])
        return Plan(structure=s, status=res.status, objective=res.objective, iterations=res.iterations,
                    time=t, traj={k: z[k] for k in FIELDS}, dt=z["dt"],
                    alpha={st: float(a) for st, a in zip(s.stages, z["alpha"])},
                    normal=np.asarray(models.contact_normal(params)),
                    mass=float(params["object"]["mass"]),
                    constraint_violation=res.constraint_violation, kkt_residual=res.kkt_residual,
                    x=np.asarray(res.x), info=dict(res.info))


def plan(source, options=None) -> Plan:
    """Plan a scenario file or built-in name in one call."""
    planner, params = Planner.from_scenario(source, options)
    return planner.solve(params)
