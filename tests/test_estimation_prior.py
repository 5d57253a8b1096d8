"""The estimator's prior on μ_r and its covariance: the MAP fit against linear least squares with the prior as one
more row, the reported standard deviations against a Monte Carlo of the noise, and the calibration throw in the
C engine against the scene's true μ_r."""
import numpy as np
import pytest

from jaxto.studies import calibration, experiment
from sims import estimation, friction

U = np.array([0.0, 1.0, 0.0])
SIGMA = 1e-3


def _motion(t, v0=0.66, mu=0.005):
    return np.outer(v0 * t - 0.5 * mu * friction.GRAVITY * t**2, U)


def test_the_map_fit_is_least_squares_with_the_prior_as_a_row():
    t = np.arange(1, 61) * 0.01
    rng = np.random.default_rng(3)
    noisy = _motion(t - t[0]) + SIGMA * rng.standard_normal((len(t), 3))
    prior = estimation.Prior(0.004, 2e-4)
    est = estimation.fit(t, noisy[:, 1:2], prior, SIGMA)
    # independent solution: along one axis the model is linear in (y0, ẏ0, μ); the prior is the row
    # (μ − μ̄) / sd weighed like a sample's residual / σ
    tau = t - t[0]
    A = np.stack([np.ones_like(tau), tau, -0.5 * friction.GRAVITY * tau**2], 1) / SIGMA
    A = np.vstack([A, [0.0, 0.0, 1.0 / prior.sd]])
    b = np.concatenate([noisy[:, 1] / SIGMA, [prior.friction / prior.sd]])
    theta = np.linalg.lstsq(A, b, rcond=None)[0]
    np.testing.assert_allclose([est.position[0], est.velocity[0], est.friction], theta, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(est.covariance, np.linalg.inv(A.T @ A), rtol=1e-5, atol=1e-16)
    free = estimation.fit(t, noisy[:, 1:2], None, SIGMA)
    assert est.covariance[-1, -1] < free.covariance[-1, -1]          # the prior narrows μ_r
    with pytest.raises(ValueError, match="prior"):
        estimation.fit(t, noisy, estimation.Prior(0.005, 0.0))
    with pytest.raises(ValueError, match="noise"):
        estimation.fit(t, noisy, None, -1.0)


def test_the_reported_standard_deviations_match_a_monte_carlo_of_the_noise():
    t = np.arange(1, 71) * 0.01
    at = t[-1] + 0.05                                                 # the prediction to a contact 50 ms on
    rng = np.random.default_rng(0)
    truth = estimation.predict(estimation.Estimate(np.zeros(3), 0.66 * U, 0.005, 0.0, 1.0, 0.0, 0, 0), at)
    for prior in (None, estimation.Prior(0.005, 5e-5)):
        runs = [estimation.fit(t, _motion(t) + SIGMA * rng.standard_normal((len(t), 3)), prior, SIGMA) for _ in range(300)]
        y = np.array([estimation.predict(e, at)[0][0] @ U for e in runs])
        v = np.array([estimation.predict(e, at)[1][0] @ U for e in runs])
        sd = np.mean([estimation.motion_sd(e, at) for e in runs], axis=0)
        assert np.std(y) == pytest.approx(sd[0], rel=0.15) and np.std(v) == pytest.approx(sd[1], rel=0.15)
        assert abs(np.mean(v) - truth[1][0] @ U) < 3 * sd[1] / np.sqrt(len(runs))   # unbiased
    # the prior makes the velocity at the contact about four times more certain
    free, known = (estimation.motion_sd(estimation.fit(t, _motion(t), p, SIGMA), at)[1]
                   for p in (None, estimation.Prior(0.005, 5e-5)))
    assert known < free / 3


def test_the_calibration_throw_recovers_the_scenes_friction():
    ex = experiment.Experiment("halt", robot="point", engine="c", friction=0.008)
    prior = ex.prior(0.66, SIGMA, seed=2)
    assert prior.sd < 1e-4 and abs(prior.friction - 0.008) < 4 * prior.sd + 2e-5    # 2e-5: the law's ε-smoothing
    assert calibration.throw(ex.pipeline(), 0.66, duration=0.0) is None
    with pytest.raises(ValueError, match="calibration"):
        calibration.throw(ex.pipeline(), 0.66, duration=-1.0)
