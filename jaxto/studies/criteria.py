"""What counts as a successful rollout, the ε samples it is judged over, and the statistics reported.

A rollout succeeds when the object halted inside the workspace, contact was never lost after the
first touch, the rollout did not diverge, and its peak contact force stayed within FORCE_FACTOR ×
a planned peak (the played plan's; compliance-only, which has no plan: the nominal impact-aware
plan's). The true initial speed of a rollout is the estimated one × (1 + ε).
"""
from __future__ import annotations

import numpy as np

from jaxto.problem.scenario import ScenarioError

FORCE_FACTOR = 3.0     # a successful rollout's peak force is at most FORCE_FACTOR × the planned peak


def epsilons(samples, spread, seed=None) -> np.ndarray:
    """(samples,) velocity-estimation errors ε over ±spread: an even grid (both ends included; one
    sample: ε = 0), or, with an int `seed`, seeded uniform samples.

    ScenarioError names the flag when samples < 1 (--samples) or spread is outside [0, 1) (--spread)."""
    if samples < 1:
        raise ScenarioError("--samples: must be 1 or more")
    if not 0.0 <= spread < 1.0:
        raise ScenarioError(f"--spread: must be in [0, 1) (got {spread})")
    if seed is None:
        return np.linspace(-spread, spread, samples) if samples > 1 else np.zeros(1)
    return np.random.default_rng(seed).uniform(-spread, spread, samples)


def percentiles(x) -> dict:
    """{"p50", "p95", "max"} of the values x (any shape; floats, in x's units)."""
    x = np.asarray(x, np.float64)
    return {"p50": float(np.percentile(x, 50)), "p95": float(np.percentile(x, 95)), "max": float(np.max(x))}


def outcome(m, limit) -> dict:
    """The sims metrics `m` (name → (B,) arrays: success, diverged, peak_force [N], ...) with "success"
    narrowed to this module's: the sims success (halted, contact kept), not diverged and
    peak_force ≤ limit (N; a scalar or (B,), NaN fails)."""
    return {**m, "success": m["success"] & ~m["diverged"] & (m["peak_force"] <= limit)}


def summarise(o) -> dict:
    """The JSON summary of one method's outcomes `o` (`outcome`'s dict): success, contact-lost, halted
    and diverged rates in [0, 1], and `percentiles` of the peak force [N]."""
    return {"success_rate": float(np.mean(o["success"])), "contact_lost_rate": float(np.mean(o["contact_lost"])),
            "halted_rate": float(np.mean(o["halted"])), "diverged_rate": float(np.mean(o["diverged"])),
            "peak_force": percentiles(o["peak_force"])}
