"""Hock-Schittkowski test problems for the generic NLP solver (`solvers.solve`).

Every problem is written in the contract's form (see docs/method.md, "The generic solver
contract"):

    minimize objective(x, params)
    s.t.     eq(x, params)   = 0
             ineq(x, params) <= 0      (HS states g(x) >= 0; here these are negated)
             lower <= x <= upper

`params` is unused.  Each function also takes a keyword `m` (default `jax.numpy`) that
supplies `sin, cos, exp, log, sqrt, stack`; passing a namespace of CasADi functions
builds the same expressions symbolically (used by the independent verification with
IPOPT).  Array data is plain float64 numpy, so importing this module before or after
`jax_enable_x64` makes no difference.

Source: W. Hock, K. Schittkowski, "Test Examples for Nonlinear Programming Codes",
LNEMS 187, Springer 1981, and K. Schittkowski's collection of the same problems.
`f_star` is the published optimal value; where HS gives a closed form it is evaluated
exactly, otherwise the published digits are extended by a tight IPOPT / SLSQP solve
that agrees with every published digit.  `x_star` is given where known in closed form or
to the published accuracy; None where the minimizer is not unique.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Optional

import jax.numpy as jnp
import numpy as np

INF = np.inf


@dataclass(frozen=True, eq=False)
class Problem:
    name: str
    objective: Callable
    x0: np.ndarray
    eq: Optional[Callable]
    ineq: Optional[Callable]
    lower: Optional[np.ndarray]
    upper: Optional[np.ndarray]
    f_star: Optional[float]  # None for the infeasible problems
    x_star: Optional[np.ndarray]

    @property
    def n(self) -> int:
        return int(self.x0.shape[0])

    def __repr__(self) -> str:  # short ids in pytest output
        return f"Problem({self.name})"


def _a(*v) -> np.ndarray:
    a = np.asarray(v, dtype=np.float64)
    a.setflags(write=False)
    return a


def _p(name, objective, x0, *, eq=None, ineq=None, lower=None, upper=None,
       f_star=None, x_star=None) -> Problem:
    x0 = _a(*x0)
    return Problem(
        name=name,
        objective=objective,
        x0=x0,
        eq=eq,
        ineq=ineq,
        lower=None if lower is None else _a(*lower),
        upper=None if upper is None else _a(*upper),
        f_star=None if f_star is None else float(f_star),
        x_star=None if x_star is None else _a(*x_star),
    )


def _rosenbrock(x, params=None, m=jnp):
    return 100.0 * (x[1] - x[0] ** 2) ** 2 + (1.0 - x[0]) ** 2


