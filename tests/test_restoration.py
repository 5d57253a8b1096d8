"""The feasibility restoration: Newton's accuracy to a feasible point, a stationary point of the violation otherwise."""
import jax.numpy as jnp
import numpy as np

from solvers.nlp import ScaledNLP
from solvers.restoration import restore
from solvers.sqp import SQP


def _sqp(eq, x0, lower=-np.inf, upper=np.inf):
    x0 = jnp.asarray(x0, dtype=jnp.float64)
    n = x0.shape[0]
    nlp = ScaledNLP(lambda x, p: jnp.sum(x), eq, None, n, None, np.ones(n), x0)
    sqp = SQP(nlp, np.full(n, lower), np.full(n, upper), None)
    st = sqp.init(np.asarray(x0))
    assert sqp._evaluate(st)
    return sqp, st


def test_a_feasible_problem_is_restored_to_the_tolerance():
    """The unit circle from (3, 0.1): feasible to 1e-8, on the circle (checked independently)."""
    sqp, st = _sqp(lambda x, p: jnp.array([x[0] ** 2 + x[1] ** 2 - 1.0]), [3.0, 0.1])
    assert restore(sqp, st) == "feasible"
    assert abs(np.hypot(*st["z"]) - 1.0) <= 1e-8


def test_an_infeasible_problem_ends_at_a_stationary_point_of_its_violation():
    """x = 1 and x² = 0.25: |x − 1| + |x² − 0.25| is least, 0.5 + 0, at x = 0.5 (its only stationary
    point); no point meets both."""
    sqp, st = _sqp(lambda x, p: jnp.array([x[0] - 1.0, x[0] ** 2 - 0.25]), [3.0])
    assert restore(sqp, st) == "infeasible"
    x = st["z"][0]
    assert abs(x - 1.0) + abs(x**2 - 0.25) <= 0.5 * (1 + 1e-4)     # stationary to the certificate's 1e-4


def test_the_bounds_hold_throughout():
    """x = −1 outside the bounds [0, 2]: the violation is stationary at the bound x = 0."""
    sqp, st = _sqp(lambda x, p: jnp.array([x[0] + 1.0]), [1.5], lower=0.0, upper=2.0)
    assert restore(sqp, st) == "infeasible"
    assert 0.0 <= st["z"][0] <= 1e-6
