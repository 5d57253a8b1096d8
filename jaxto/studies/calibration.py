"""A calibration throw: the object rolled free, away from the robot, tracked and fitted for a prior on its μ_r.

Before the runs the same object is rolled once with the tip holding still behind it, tracked at
the sensing rate with the runs' noise σ for `duration` seconds, and fitted (sims.estimation.calibrate):
over 2 s at 100 Hz, σ = 1 mm, μ_r is known to about 5e-5, against about 2.5e-3 from a run's own
tracking window of 0.7 s. The runs' fits then take it as their prior (the maximum a posteriori fit),
which makes the velocity they predict for the contact about four times more certain.
"""
from __future__ import annotations

import numpy as np

import sims.engines
from jaxto.studies.pipeline import Pipeline
from sims import estimation, stream

DURATION = 2.0     # s of the calibration throw (0: none)


def throw(pipe: Pipeline, speed, noise=estimation.NOISE, seed=0, duration=DURATION) -> estimation.Prior | None:
    """The Prior on μ_r from a throw at `speed` in the pipeline's scene and engine (None: duration 0).

    The object starts where a run's enters the tracking window, moving the other way (away from the
    tip, which holds still at its start); its tracked positions are fitted from the first sample."""
    if not (np.isfinite(duration) and duration >= 0):
        raise ValueError(f"calibration duration: a non-negative number of seconds (got {duration})")
    if duration == 0:
        return None
    sc, dt, seg = pipe.scene, pipe.scene.timestep, pipe.segment
    steps = int(np.ceil(duration / dt / seg)) * seg
    q0, v0 = sc.initial_state(pipe.entry(speed), -speed * pipe.u, pipe.c0, -pipe.u)
    stepper = sims.engines.stepper(sc, pipe.engine, q0[None], v0[None], seg)
    hold = sc.adapt(stream.hold(pipe.c0, -pipe.u, sc.object_mass, dt, steps, ee_mass=sc.ee_mass))
    trace = stepper.advance([hold], steps)
    times, positions = estimation.track((np.arange(steps) + 1) * dt, trace.y[0], noise,
                                        np.random.default_rng([seed, 1 << 20]))
    return estimation.calibrate(times, positions, noise)
