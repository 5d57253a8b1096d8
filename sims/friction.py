"""Rolling friction of the object on the table: F = −μ_r M g ẏ / sqrt(|ẏ|² + ε²).

The scene has no gravity (the table is implicit), so the rollouts apply this force to the
object's slide joints each step (`qfrc_applied`) when `Scene.rolling_friction` > 0. The law and
its smoothing ε are the planner's object model (docs/formulation.md), so a plan for the true μ_r is a plan
for the simulated object.
"""
from __future__ import annotations

GRAVITY = 9.81
EPS = 0.01     # m/s: smoothing of the direction near rest


def force(xp, yd, mu, mass):
    """The friction force on the object (ν,) at velocity yd; xp is numpy or jax.numpy."""
    return -mu * mass * GRAVITY * yd / xp.sqrt(xp.sum(yd**2) + EPS**2)
