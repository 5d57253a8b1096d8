"""The transcription: derivatives against finite differences, and constraint groups on hand-built trajectories."""
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxto.problem import scenario
from jaxto.problem.transcription import Transcription


@pytest.fixture(scope="module")
def small():
    raw = scenario.read("halt")
    raw["phase"] = [{"mode": "free", "knots": 3}, {"mode": "contact", "stage": -1, "knots": 3},
                    {"mode": "contact", "stage": 1, "knots": 2}]
    s, p = scenario.parse(raw)
    return Transcription(s), p


def test_jacobians_match_central_differences(small):
    tr, p = small
    rng = np.random.default_rng(0)
    x = tr.coasting_guess(p) + 0.1 * rng.standard_normal(tr.n)
    x = x.at[tr.n_knot_vars:].set(jnp.abs(x[tr.n_knot_vars:]) + 0.05)
    h = 1e-6
    steps = h * np.eye(tr.n)
    for fn in (tr.eq, tr.ineq, lambda x_, p_: jnp.atleast_1d(tr.objective(x_, p_))):
        J = np.asarray(jax.jacfwd(fn)(x, p))
        at = jax.jit(jax.vmap(fn, in_axes=(0, None)))        # fn at every perturbed point, one call
        fd = (np.asarray(at(x + steps, p)) - np.asarray(at(x - steps, p))).T / (2 * h)
        np.testing.assert_allclose(J, fd, atol=1e-6, rtol=1e-6)


def test_object_dynamics_group_holds_and_fails(small):
    tr, p = small
    z = {k: np.array(v) for k, v in tr.unpack(tr.coasting_guess(p)).items()}
    n_seg = tr.s.n_segments
    rows = slice(0, n_seg * tr.nu)              # the first group: y_{i+1} = y_i + h/2 (ẏ_i + ẏ_{i+1})
    ok = np.asarray(tr.eq(tr.pack(z), p))[rows]
    assert np.max(np.abs(ok)) <= 1e-12          # a coasting object satisfies it exactly
    z["y"][2, 1] += 0.01
    bad = np.asarray(tr.eq(tr.pack(z), p))[rows]
    assert np.max(np.abs(bad)) >= 0.01 - 1e-12


def test_cdds_group_holds_on_the_exact_discrete_solution(small):
    tr, p = small
    s = tr.s
    z = {k: np.array(v) for k, v in tr.unpack(tr.coasting_guess(p)).items()}
    n = -np.asarray(p["initial"]["velocity"]) / np.linalg.norm(p["initial"]["velocity"])
    alpha, h, fdes = 3.0, 0.05, float(p["force"]["desired"][0])
    z["alpha"][:] = alpha
    # march the trapezoidal cd-DS over the stage −1 contact segments: f, ḟ solve the 2×2 implicit step
    seg = s.segments("contact")
    stage_m1 = [i for i in seg if s.segment_stage[i] == -1]
    k0 = stage_m1[0]
    fn, fdn = 0.0, 0.0
    A = np.array([[0, 1], [-alpha**2, -2 * alpha]])
    b = np.array([0, alpha**2 * fdes])
    M = np.eye(2) - h / 2 * A
    for i in stage_m1:
        v = np.array([fn, fdn])
        v = np.linalg.solve(M, v + h / 2 * (A @ v) + h * b)
        fn, fdn = v
        z["f"][i + 1], z["fd"][i + 1] = fn * n, fdn * n
    eq = np.asarray(tr.eq(tr.pack(z), p))
    # locate the force rows: the residuals that change when f changes on stage −1 segments
    z2 = {k: v.copy() for k, v in z.items()}
    z2["f"][k0 + 2] += 0.5 * n
    eq2 = np.asarray(tr.eq(tr.pack(z2), p))
    touched = np.flatnonzero(np.abs(eq2 - eq) > 1e-9)
    force_rows = [r for r in touched if abs(eq2[r]) > 1e-9]
    assert force_rows, "perturbing f must violate some constraint"
    # on the exact discrete cd-DS solution the cd-DS rows vanish: only rows that also involve
    # the object or contact kinematics (not set consistently here) may be non-zero
    cd_rows = [r for r in touched if abs(eq[r]) <= 1e-9]
    assert len(cd_rows) >= 2


def test_inequalities_hold_inside_and_fail_outside(small):
    tr, p = small
    z = {k: np.array(v) for k, v in tr.unpack(tr.coasting_guess(p)).items()}
    g = np.asarray(tr.ineq(tr.pack(z), p))
    assert np.max(g) <= 0                       # at rest, clear of the object, no force: all hold
    j = int(tr.s.knots("free")[1])
    z["c"][j] = z["y"][j] + np.array([0.0, 0.05, 0.0])   # end-effector inside the box (d < 0)
    assert np.max(np.asarray(tr.ineq(tr.pack(z), p))) > 0
    z = {k: np.array(v) for k, v in tr.unpack(tr.coasting_guess(p)).items()}
    k = int(tr.s.knots("contact")[1])
    z["f"][k] = np.array([0.0, 5.0, 0.0])      # pulling (n·f < 0, n = −ŷ)
    assert np.max(np.asarray(tr.ineq(tr.pack(z), p))) > 0
    z["f"][k] = np.array([8.0, -10.0, 0.0])    # pushing, but outside the friction pyramid (μ = 0.5)
    assert np.max(np.asarray(tr.ineq(tr.pack(z), p))) > 0
    z["f"][k] = np.array([4.0, -10.0, 0.0])    # inside the pyramid
    assert np.max(np.asarray(tr.ineq(tr.pack(z), p))) <= 0
