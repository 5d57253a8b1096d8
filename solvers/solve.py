"""`solve`: an NLP from its functions in one call, by the SQP (osqp) or the jitted SQP (jax)."""
from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from solvers.diagnosis import diagnose
from solvers.nlp import ScaledNLP
from solvers.result import STATUSES, Result
from solvers.sqp import SQP


def solve(objective, x0, *, eq=None, ineq=None, lower=None, upper=None, params=None, options=None) -> Result:
    """Solve the NLP from x0 by SQP.  options: ``scale`` (typical |x|, default 1), ``qp`` ("osqp";
    "jax": the whole solve jitted, QPs by OSQP's ADMM in JAX; "ipm": jitted, QPs by an interior-point
    method in JAX), ``max_iterations``,
    ``feasibility_tol``, ``stationarity_tol``, ``verbose``, ``row_labels`` ({"eq", "ineq",
    "bounds"} → a group name per row: a failed osqp solve names the group it could not satisfy in
    ``info["blocking"]``)."""
    options = dict(options or {})
    qp = options.pop("qp", "osqp")
    if qp not in ("osqp", "jax", "ipm"):
        raise ValueError(f"options['qp']: unknown QP back-end {qp!r} (available: 'osqp', 'jax', 'ipm')")
    x0 = jnp.asarray(x0, dtype=jnp.float64)
    if x0.ndim != 1:
        raise ValueError(f"x0: expected a 1-D array, got shape {x0.shape}")
    n = x0.shape[0]
    lower = np.full(n, -np.inf) if lower is None else np.broadcast_to(np.asarray(lower, float), (n,))
    upper = np.full(n, np.inf) if upper is None else np.broadcast_to(np.asarray(upper, float), (n,))
    if np.any(lower > upper):
        raise ValueError(f"lower/upper: lower > upper at index {int(np.argmax(lower > upper))}")
    scale = np.broadcast_to(np.asarray(options.pop("scale", 1.0), float), (n,))
    if np.any(scale <= 0) or not np.all(np.isfinite(scale)):
        raise ValueError("options['scale']: must be finite and positive")
    nlp = ScaledNLP(objective, eq, ineq, n, params, scale, x0)
    if qp != "osqp":
        return run_jax(nlp, x0, lower, upper, params, {**options, "qp": "admm" if qp == "jax" else "ipm"})
    return run(SQP(nlp, lower, upper, params, options), x0)


def run_jax(nlp, x0, lower, upper, params, options=None) -> Result:
    """The whole SQP as one jitted function (QPs by ``options["qp"]``: "admm" or "ipm"); the same Result."""
    from solvers.sqp_jax import JaxSQP  # the JAX SQP loads only where it is asked for
    bounded = np.flatnonzero(np.isfinite(lower) | np.isfinite(upper))
    sqp = JaxSQP(nlp, bounded, options={k: v for k, v in (options or {}).items() if k != "verbose"})
    st = jax.jit(sqp.solve)(x0, jnp.asarray(lower), jnp.asarray(upper), params)
    st = jax.device_get(st)
    s = np.asarray(nlp.s)
    mult = {"eq": st.le * np.asarray(nlp.eq_scale) / nlp.obj_scale,
            "ineq": st.li * np.asarray(nlp.in_scale) / nlp.obj_scale,
            "bounds": _scatter(st.lb, bounded, nlp.n) / s / nlp.obj_scale}
    return Result(x=s * st.z, objective=float(st.d["f"]) / nlp.obj_scale, status=STATUSES[int(st.status)],
                  iterations=int(st.it), constraint_violation=float(st.viol), kkt_residual=float(st.stat),
                  multipliers=mult, info={"complementarity": float(st.comp), "penalty": float(st.nu)})


def run(sqp: SQP, x0, hot_start=None) -> Result:
    """Run a built SQP from x0 and package the result in the problem's own units.  hot_start: the
    Result.hot_start of a neighbouring solve on the same NLP (see SQP.init)."""
    st = sqp.run(x0, hot_start)
    nlp = sqp.nlp
    s, es, is_ = nlp.s_np, nlp.eq_scale_np, nlp.in_scale_np
    mult = {"eq": st["le"] * es / nlp.obj_scale, "ineq": st["li"] * is_ / nlp.obj_scale,
            "bounds": _scatter(st["lb"], sqp.bounded, nlp.n) / s / nlp.obj_scale}
    info = {"penalty": st["nu"]}
    if "reason" in st:
        info["reason"] = st["reason"]
    if st["d"] is None:              # not one finite point: nothing to report but the start
        return Result(x=s * st["z"], objective=np.inf, status=st["status"], iterations=st["it"],
                      constraint_violation=np.inf, kkt_residual=np.inf, multipliers=mult, info=info)
    info["complementarity"] = st["comp"]
    if st["status"] != "converged":
        info.update(diagnose(sqp, st))
    return Result(x=s * st["z"], objective=float(st["d"]["f"]) / nlp.obj_scale, status=st["status"],
                  iterations=st["it"], constraint_violation=st["viol"], kkt_residual=st["stat"],
                  multipliers=mult, info=info,
                  hot_start=st["first_working"] if st["first_working"]["convex"] is not None else None)


def _scatter(v, idx, n):
    out = np.zeros(n)
    out[idx] = v
    return out
