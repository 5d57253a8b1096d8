"""Generic NLP machinery: an SQP method on sparse JAX derivatives, with OSQP subproblems.

    solve(objective, x0, *, eq=None, ineq=None, lower=None, upper=None, params=None, options=None)

objective(x, params) → scalar; eq(x, params) = 0; ineq(x, params) ≤ 0; lower ≤ x ≤ upper.
Knows nothing of robots (docs/method.md).

Importing solvers turns on JAX's float64 (``jax_enable_x64``): the SQP's derivatives, scaling and
factorisations are float64 throughout, and JAX creates no float64 array without it.  The JAX SQP
and its implicit derivatives load on first use (PEP 562), so that the osqp planner does not
import them.
"""
import jax

jax.config.update("jax_enable_x64", True)

from solvers.nlp import ScaledNLP  # noqa: E402
from solvers.result import STATUSES, Result  # noqa: E402
from solvers.solve import run, run_jax, solve  # noqa: E402
from solvers.sqp import SQP  # noqa: E402

__all__ = ["solve", "run", "run_jax", "Result", "STATUSES", "ScaledNLP", "SQP", "JaxSQP", "Implicit"]


def __getattr__(name):
    """JaxSQP and Implicit (the jitted SQP and its derivatives), imported on first use."""
    if name == "JaxSQP":
        from solvers.sqp_jax import JaxSQP
        return JaxSQP
    if name == "Implicit":
        from solvers.implicit import Implicit
        return Implicit
    raise AttributeError(f"module 'solvers' has no attribute {name!r}")
