"""The result of an NLP solve (the generic solver contract: docs/method.md)."""
from __future__ import annotations

import dataclasses
from typing import Any

STATUSES = ("converged", "infeasible", "max_iterations", "failed")


@dataclasses.dataclass
class Result:
    x: Any                      # solution in the original variables
    objective: float
    status: str                 # one of STATUSES
    iterations: int
    constraint_violation: float  # max violation of eq, ineq and bounds, in the problem's own units
    kkt_residual: float          # scaled stationarity (see solvers.sqp)
    multipliers: dict            # "eq", "ineq" (≥ 0), "bounds" (+ upper, − lower), for the unscaled problem
    info: dict = dataclasses.field(default_factory=dict)
    hot_start: Any = None        # the first QP's working sets (osqp back-end): hot-start a neighbouring solve (SQP.init)

    @property
    def converged(self) -> bool:
        return self.status == "converged"
