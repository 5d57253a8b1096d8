"""The contact models a scene's tip–object pair may take, as MuJoCo solref values.

"rigid" is every scene's default (solref (0.002 s, 1): stiff, the peak of an unplanned impact is
set by MuJoCo's contact alone). "paper" is a linear, critically damped spring–damper between the
object (mass M) and the end-effector (mass m_e), of the stiffness k_c at which the paper's
compliance-only impact (a 20 kg object at 0.65 m/s against the 2 kg end-effector) peaks at the
paper's 680 N. For such a contact the force at first touch is its damper's, 2 μ ω v, with μ the
reduced mass M m_e / (M + m_e) and ω = √(k_c / μ) its natural frequency; it is the impact's peak.
MuJoCo plays a contact of solref (τ, 1) with the impedance d of solimp as r̈ = −2ω ṙ − ω² r,
ω = d / (d_max τ) (d = d0 at first touch), so the model's solref is τ = d0 / (d_max ω). The
stiffness is a property of the contact, stated once; other masses give other τ.
"""
from __future__ import annotations

import math

CONTACTS = ("rigid", "paper")
RIGID_SOLREF = (0.002, 1.0)   # s, damping ratio: the scenes' default
SOLIMP = (0.9, 0.95)          # MuJoCo's default impedance (d0, d_max); the scenes set no solimp
PAPER_PEAK = 680.0            # N: the paper's compliance-only impact force (Bullet)
PAPER_SPEED = 0.65            # m/s: its impact speed
PAPER_MASSES = (20.0, 2.0)    # kg: the object, and the end-effector it meets


def reduced_mass(object_mass, ee_mass):
    """μ = M m_e / (M + m_e) [kg]."""
    return object_mass * ee_mass / (object_mass + ee_mass)


def peak_stiffness(peak, speed, mass):
    """k_c [N/m] of the critically damped contact whose impact at `speed` [m/s] with reduced mass `mass`
    [kg] peaks at `peak` [N]: peak = 2 μ ω v, ω = √(k_c / μ)."""
    omega = peak / (2.0 * mass * speed)
    return mass * omega**2


PAPER_STIFFNESS = peak_stiffness(PAPER_PEAK, PAPER_SPEED, reduced_mass(*PAPER_MASSES))   # ≈ 1.5e5 N/m


def impact_peak(stiffness, speed, object_mass, ee_mass):
    """The model's impact peak 2 μ ω v [N] of a contact of stiffness [N/m] at `speed` [m/s]."""
    mu = reduced_mass(object_mass, ee_mass)
    return 2.0 * mu * math.sqrt(stiffness / mu) * speed


def solref(contact, object_mass, ee_mass):
    """The (timeconst [s], dampratio) of a contact model (CONTACTS) between these masses [kg]."""
    if contact == "rigid":
        return RIGID_SOLREF
    if contact != "paper":
        raise ValueError(f"contact {contact!r}: one of {CONTACTS}")
    omega = math.sqrt(PAPER_STIFFNESS / reduced_mass(object_mass, ee_mass))
    return (SOLIMP[0] / (SOLIMP[1] * omega), 1.0)
