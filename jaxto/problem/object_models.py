"""The object models a scenario selects (object.model): which transcription plans it.

"translational" (the default: the canonical formulation, `Transcription`, unchanged) and
"rigid" (orientation, contact torque and shaped surfaces, `RigidTranscription`).
"""
from __future__ import annotations

from jaxto.problem import physics
from jaxto.problem.rigid_transcription import RigidTranscription
from jaxto.problem.transcription import Transcription


def transcription(structure):
    """The Transcription of a Structure: rigid when it has a body."""
    return Transcription(structure) if structure.body is None else RigidTranscription(structure)


def normal_force(tr, z, params):
    """n·f per knot (the push direction rotates with a rigid body)."""
    if isinstance(tr, RigidTranscription):
        return tr.normal_force(z, params)
    return z["f"] @ physics.contact_normal(params)
