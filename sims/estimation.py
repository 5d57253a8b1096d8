"""State estimation from tracked object positions (the paper's motion capture at 100 Hz).

The object rolls with rolling friction (sims.friction): while it moves, it decelerates by μ_r g
along its direction of motion u = ẏ0 / |ẏ0|, so that

    y(t) = y0 + ẏ0 τ − ½ μ_r g τ² u,   τ = min(t − t_ref, |ẏ0| / (μ_r g))  (it stops, then rests).

`fit` finds y0, ẏ0 and μ_r by least squares on a window of noisy positions with optax's L-BFGS
(jitted, the whole loop one lax.while_loop stopping on the gradient norm; samples are padded to a
fixed length and masked, so a growing window during re-planning does not recompile) and reports
r² (1 − residual / total sum of squares of the positions), the rms residual and the estimate's
covariance (Gauss–Newton, for position noise σ). With a `Prior` on μ_r (a calibration: `calibrate`
on a long track of the same object) the fit is the maximum a posteriori one: a short window
fixes y0 and ẏ0 well but μ_r badly, and a free μ_r makes the velocity at the window's end about
four times less certain than a known one (100 Hz, σ = 1 mm, 0.7 s: 2.3 against 0.6 mm/s).
`predict` gives the fitted position and velocity at any time (the planner's initial state) and
`motion_sd` their standard deviations along the motion. `track` samples a Trace at
the sensing rate with Gaussian noise σ.
"""
from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import optax

from sims.friction import GRAVITY

SENSING_RATE = 100.0     # Hz (the paper's motion capture)
NOISE = 1e-3             # m: default σ of a position sample
MAX_SAMPLES = 256        # padded window length (2.56 s at 100 Hz)
ITERATIONS = 60          # at most this many L-BFGS iterations (the problem is nearly linear: it converges in a few)
TOLERANCE = 1e-6         # stop once the gradient norm of the loss (mm²) is below this


class Prior(NamedTuple):
    """A Gaussian prior on μ_r: what a calibration knows of the object's rolling friction."""
    friction: float        # mean
    sd: float              # standard deviation (> 0)


class Estimate(NamedTuple):
    position: np.ndarray   # (ν,) fitted y at t_ref
    velocity: np.ndarray   # (ν,) fitted ẏ at t_ref
    friction: float        # fitted μ_r (may come out slightly negative from noise; clip before planning)
    t_ref: float           # time of the window's first sample
    r2: float
    rms: float             # m, rms residual of the positions
    samples: int
    iterations: int        # L-BFGS iterations taken
    covariance: np.ndarray = None   # (2ν+1, 2ν+1) of (y0, ẏ0, μ_r), for the fit's noise σ (and its prior)


def _model(theta, tau):
    """Positions (T, ν) at times tau since t_ref for theta = (y0, ẏ0, μ_r) packed as one vector."""
    nu = (theta.shape[0] - 1) // 2
    y0, v0, mu = theta[:nu], theta[nu:2 * nu], theta[-1]
    speed = jnp.sqrt(jnp.sum(v0**2) + 1e-12)
    stop = jnp.where(mu > 0, speed / (jnp.maximum(mu, 1e-12) * GRAVITY), jnp.inf)
    s = jnp.minimum(tau, stop)[:, None]
    return y0 + v0 * s - 0.5 * mu * GRAVITY * s**2 * (v0 / speed)


@jax.jit
def _fit(tau, pos, mask, theta0, prior):
    """L-BFGS on the mean squared residual (mm²) from theta0, in coordinates z with θ = θ0 + S z
    where S Sᵀ is the inverse Gauss–Newton Hessian at θ0: the loss's Hessian in z is then near the
    identity, which is also L-BFGS's first inverse-Hessian guess (in θ itself the columns 1, τ, τ²
    of a short window are nearly parallel and L-BFGS took about 20 iterations).  Until the
    gradient is below TOLERANCE or after ITERATIONS: (theta, the fitted positions, iterations, the loss's
    Gauss–Newton Hessian at theta).

    prior: (μ̄, λ) adds λ (μ_r − μ̄)² to the loss (λ = 0: none)."""
    w = mask / jnp.maximum(jnp.sum(mask), 1.0)
    mu_bar, lam = prior

    def loss_at(theta):
        r = (_model(theta, tau) - pos) * 1e3
        return jnp.sum(w * jnp.sum(r**2, axis=-1)) + lam * (theta[-1] - mu_bar) ** 2

    def hessian(theta):
        J = jax.jacfwd(lambda th: (jnp.sqrt(w)[:, None] * _model(th, tau) * 1e3).ravel())(theta)
        return (2.0 * J.T @ J).at[-1, -1].add(2.0 * lam)

    H = hessian(theta0)                     # the loss's Gauss–Newton Hessian
    H = H + (1e-12 * jnp.trace(H) + 1e-300) * jnp.eye(H.shape[0])
    S = jax.scipy.linalg.solve_triangular(jnp.linalg.cholesky(H), jnp.eye(H.shape[0]), lower=True).T
    S = jnp.where(jnp.all(jnp.isfinite(S)), S, jnp.eye(H.shape[0]))
    loss = lambda z: loss_at(theta0 + S @ z)   # noqa: E731

    opt = optax.lbfgs(scale_init_precond=False)
    value_and_grad = optax.value_and_grad_from_state(loss)

    def step(carry):
        z, state, it, _ = carry
        value, grad = value_and_grad(z, state=state)
        updates, state = opt.update(grad, state, z, value=value, grad=grad, value_fn=loss)
        return optax.apply_updates(z, updates), state, it + 1, optax.tree.norm(grad)

    def going(carry):
        return (carry[2] < ITERATIONS) & (carry[3] > TOLERANCE)

    z0 = jnp.zeros_like(theta0)
    z, _, it, _ = jax.lax.while_loop(going, step, (z0, opt.init(z0), 0, jnp.inf))
    theta = theta0 + S @ z
    return theta, _model(theta, tau), it, hessian(theta)


def _start(tau, pos, n):
    """The first guess: a quadratic per coordinate by linear least squares (y0, ẏ0 and an
    acceleration), its acceleration's component against the motion read as μ_r g.  That is the
    optimum itself for motion along one axis that does not stop in the window, so L-BFGS only
    polishes it (4–8 iterations with `_fit`'s whitening, against about 27 from the first sample
    and the mean velocity in scaled units)."""
    t = tau[:n]
    coef = np.linalg.lstsq(np.stack([np.ones_like(t), t, t**2], 1), pos[:n], rcond=None)[0]
    y0, v0, acc = coef[0], coef[1], 2.0 * coef[2]
    speed = np.linalg.norm(v0)
    mu = -float(acc @ v0) / (speed * GRAVITY) if speed > 0 else 0.0
    return np.concatenate([y0, v0, [mu]])


def fit(times, positions, prior: Prior | None = None, noise=NOISE) -> Estimate:
    """Fit (y0, ẏ0, μ_r) to positions (T, ν) sampled at times (T,), T ≥ 4, at most MAX_SAMPLES (the latest kept).

    prior: a Prior on μ_r (None: μ_r from the window alone); noise: the samples' σ [m], which weighs
    the prior against them and scales the covariance (0: exact samples, the prior weightless). Always from the least-squares first guess
    (`_start`), which is nearer than the previous estimate of a grown window."""
    times, positions = np.asarray(times, np.float64), np.asarray(positions, np.float64)
    if len(times) < 4:
        raise ValueError(f"estimation needs at least 4 samples (got {len(times)})")
    if prior is not None and not (np.isfinite(prior.friction) and np.isfinite(prior.sd) and prior.sd > 0):
        raise ValueError(f"prior: a finite friction and a positive sd (got {prior})")
    if not (np.isfinite(noise) and noise >= 0):
        raise ValueError(f"noise: a non-negative σ in metres (got {noise})")
    times, positions = times[-MAX_SAMPLES:], positions[-MAX_SAMPLES:]
    n, nu = positions.shape
    pad = MAX_SAMPLES - n
    tau = np.concatenate([times - times[0], np.full(pad, times[-1] - times[0])])
    pos = np.concatenate([positions, np.repeat(positions[-1:], pad, 0)])
    mask = np.concatenate([np.ones(n), np.zeros(pad)])
    theta0 = _start(tau, pos, n)
    s2 = (noise * 1e3) ** 2 / n           # σ² (mm²) per sample, over the loss's mean of n samples
    lam = 0.0 if prior is None else s2 / prior.sd**2
    with jax.enable_x64(True):
        theta, pred, it, H = _fit(tau, pos, mask, theta0, (0.0 if prior is None else prior.friction, lam))
    theta, pred = np.asarray(theta), np.asarray(pred)[:n]
    res = np.sum((positions - pred) ** 2)
    tot = np.sum((positions - positions.mean(0)) ** 2)
    # the loss is s2 × (½ the negative log-likelihood): its Gauss–Newton Hessian H is 2 s2 × the NLL's
    covariance = 2.0 * s2 * np.linalg.pinv(np.asarray(H))
    return Estimate(theta[:nu], theta[nu:2 * nu], float(theta[-1]), float(times[0]),
                    float(1.0 - res / tot) if tot > 0 else float("nan"), float(np.sqrt(res / n)), int(n), int(it),
                    covariance)


def predict(est: Estimate, t):
    """(positions (T, ν), velocities (T, ν)) of the fitted motion at absolute times t."""
    t = np.atleast_1d(np.asarray(t, np.float64))
    v0, mu = np.asarray(est.velocity), est.friction
    speed = np.linalg.norm(v0)
    u = v0 / speed
    tau = np.maximum(t - est.t_ref, 0.0)
    s = np.minimum(tau, speed / (mu * GRAVITY)) if mu > 0 else tau
    y = est.position + v0 * s[:, None] - 0.5 * mu * GRAVITY * s[:, None] ** 2 * u
    yd = (speed - mu * GRAVITY * s)[:, None] * u
    return y, yd


def motion_sd(est: Estimate, t) -> tuple[float, float]:
    """The standard deviations [m, m/s] of the fitted position and velocity along the motion at absolute time t
    (before the fitted stop), from the estimate's covariance: y(t)·u = y0·u + |ẏ0| τ − ½ μ_r g τ² and
    ẏ(t)·u = |ẏ0| − μ_r g τ."""
    nu = len(est.position)
    u = np.asarray(est.velocity) / np.linalg.norm(est.velocity)
    tau = max(t - est.t_ref, 0.0)
    z = np.zeros(nu)
    grads = (np.concatenate([u, u * tau, [-0.5 * GRAVITY * tau**2]]), np.concatenate([z, u, [-GRAVITY * tau]]))
    return tuple(float(np.sqrt(max(g @ est.covariance @ g, 0.0))) for g in grads)


def calibrate(times, positions, noise=NOISE) -> Prior:
    """The Prior on μ_r from a long track of the object rolling free (positions (T, ν) at times (T,)):
    the fit's μ_r and its standard deviation."""
    est = fit(times, positions, noise=noise)
    return Prior(est.friction, max(float(np.sqrt(est.covariance[-1, -1])), 1e-12))   # σ = 0: exact (and weightless)


def track(times, positions, sigma=NOISE, rng=None, rate=SENSING_RATE):
    """Samples of a trajectory (positions (T, ν) at times (T,)) at `rate`, with Gaussian noise σ: (t, y)."""
    times, positions = np.asarray(times), np.asarray(positions, np.float64)
    dt = times[1] - times[0]
    every = int(round(1.0 / (rate * dt)))
    idx = np.flatnonzero(np.round(times / dt).astype(int) % every == 0)
    rng = np.random.default_rng() if rng is None else rng
    return times[idx], positions[idx] + sigma * rng.standard_normal(positions[idx].shape)
