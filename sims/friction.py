"""Rolling friction of the object on the table: F = −μ_r M g ẏ / sqrt(|ẏ|² + ε²), the planner's object model and the rollouts'.

The scene has no gravity (the table is implicit), so the rollouts apply this force to the
object's slide joints each step (`qfrc_applied`) when `Scene.rolling_friction` > 0. The law and
its smoothing ε are the planner's object model (docs/formulation.md: jaxto.problem.physics takes
them from here), so a plan for the true μ_r is a plan for the simulated object.
"""
from __future__ import annotations

GRAVITY = 9.81
EPS = 0.01     # m/s: smoothing of the direction near rest


def force(xp, yd, mu, mass):
    """The friction force [N] (..., ν) on an object of `mass` [kg] at velocities yd (..., ν) [m/s].

    xp: numpy or jax.numpy; mu: μ_r, a scalar or broadcasting against yd's leading axes (..., 1).
    With mass 1 it is the friction's share of the object's acceleration [m/s²]."""
    return -mu * mass * GRAVITY * yd / xp.sqrt(xp.sum(yd**2, axis=-1, keepdims=True) + EPS**2)
