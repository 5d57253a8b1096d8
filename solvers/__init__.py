"""Generic NLP machinery: an SQP method on sparse JAX derivatives, with OSQP subproblems.

    solve(objective, x0, *, eq=None, ineq=None, lower=None, upper=None, params=None, options=None)

objective(x, params) → scalar; eq(x, params) = 0; ineq(x, params) ≤ 0; lower ≤ x ≤ upper.
Knows nothing of robots (docs/method.md).

Importing solvers turns on JAX's float64 (``jax_enable_x64``): the SQP's derivatives, scaling and
factorisations are float64 throughout, and JAX creates no float64 array without it.  The names
below load their module on first use (PEP 562), so that a submodule imports only what it needs.
"""
import importlib

import jax

jax.config.update("jax_enable_x64", True)

from solvers.solve import run, run_jax, solve  # noqa: E402, F401 (the function `solve`, not its module)

_EXPORTS = {"solve": "solvers.solve", "run": "solvers.solve", "run_jax": "solvers.solve",
            "Result": "solvers.result", "STATUSES": "solvers.result", "ScaledNLP": "solvers.nlp",
            "SQP": "solvers.sqp", "JaxSQP": "solvers.sqp_jax", "Implicit": "solvers.implicit"}
__all__ = list(_EXPORTS)


def __getattr__(name):
    """A public name of solvers, imported from its module on first use."""
    if name not in _EXPORTS:
        raise AttributeError(f"module 'solvers' has no attribute {name!r}")
    value = getattr(importlib.import_module(_EXPORTS[name]), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted([*globals(), *_EXPORTS])
