"""Static structure of a multi-mode problem: phases, modes, stages and the knot tables.

A phase has a mode (0 free motion, 1 contact), in contact a stage (-1 deformation/halting,
+1 restitution/pushing), and a number of segments with one step length ΔT_p.  Knot i takes
the mode of segment i; the last knot that of the last segment.  Everything here is plain
numpy and hashable so that it can be a static argument of jitted code.
"""
from __future__ import annotations

import dataclasses
from functools import cached_property

import numpy as np

FREE, CONTACT = 0, 1
METHODS = ("aware", "agnostic")


@dataclasses.dataclass(frozen=True)
class Phase:
    mode: int          # FREE or CONTACT
    stage: int         # 0 in free motion, -1 or +1 in contact
    knots: int         # number of segments in the phase

    def __post_init__(self):
        if self.mode not in (FREE, CONTACT):
            raise ValueError(f"phase mode must be free or contact, got {self.mode!r}")
        if self.mode == FREE and self.stage != 0:
            raise ValueError("a free phase has no stage")
        if self.mode == CONTACT and self.stage not in (-1, 1):
            raise ValueError(f"a contact phase needs stage -1 or 1, got {self.stage!r}")
        if int(self.knots) < 1:
            raise ValueError(f"a phase needs at least one knot, got {self.knots!r}")


@dataclasses.dataclass(frozen=True)
class Structure:
    """The static part of a task: what jit specialises on."""

    phases: tuple[Phase, ...]
    dim: int = 3
    method: str = "aware"
    goal_velocity: bool = True
    goal_position: bool = False
    body: object = None           # jaxto.problem.body.Body: the rotating object (object.model = "rigid"); None translates
    robust: object = None         # jaxto.problem.robust_approach.Robust: the [robust] section's constraints; None: canonical
    friction: bool = True         # derivative patterns with rolling friction (μ_r > 0 allowed); False:
                                  # μ_r = 0 only, a narrower problem (20-35 % faster solves)
    stiffness_limit: bool = False  # robot.max_stiffness given: α_l ≤ √(K_max / M) (physics.alpha_range)
    free_desired: tuple[int, ...] = ()  # the stages of force.desired_range: their f_d a decision variable
    horizon: bool = False          # timing.horizon given: Σ n_p ΔT_p ≤ the horizon

    def __post_init__(self):
        if self.dim not in (1, 2, 3):
            raise ValueError(f"dimension must be 1, 2 or 3, got {self.dim!r}")
        if self.method not in METHODS:
            raise ValueError(f"method must be one of {METHODS}, got {self.method!r}")
        if not self.phases:
            raise ValueError("at least one phase is needed")
        if not (self.goal_velocity or self.goal_position):
            raise ValueError("the goal needs a velocity and/or a position")

    # --- sizes -------------------------------------------------------------------------
    @property
    def n_segments(self) -> int:
        return sum(p.knots for p in self.phases)

    @property
    def n_knots(self) -> int:
        return self.n_segments + 1

    @property
    def n_phases(self) -> int:
        return len(self.phases)

    @cached_property
    def stages(self) -> tuple[int, ...]:
        """Contact stages in order of first appearance; one α each (none when agnostic)."""
        return () if self.method == "agnostic" else self.force_stages

    @cached_property
    def force_stages(self) -> tuple[int, ...]:
        """Stages that carry a desired force (the contact stages, whatever the method)."""
        out = []
        for p in self.phases:
            if p.mode == CONTACT and p.stage not in out:
                out.append(p.stage)
        return tuple(out)

    # --- knot tables (numpy, static) -----------------------------------------------------
    @cached_property
    def segment_phase(self) -> np.ndarray:
        return np.repeat(np.arange(self.n_phases), [p.knots for p in self.phases])

    @cached_property
    def segment_mode(self) -> np.ndarray:
        return np.array([self.phases[p].mode for p in self.segment_phase], dtype=int)

    @cached_property
    def segment_stage(self) -> np.ndarray:
        return np.array([self.phases[p].stage for p in self.segment_phase], dtype=int)

    @cached_property
    def knot_mode(self) -> np.ndarray:
        return np.append(self.segment_mode, self.segment_mode[-1])

    @cached_property
    def knot_stage(self) -> np.ndarray:
        return np.append(self.segment_stage, self.segment_stage[-1])

    @cached_property
    def segment_alpha_index(self) -> np.ndarray:
        """Index into α of each segment's stage (0 where the segment has no α)."""
        idx = {s: i for i, s in enumerate(self.stages)}
        return np.array([idx.get(s, 0) for s in self.segment_stage], dtype=int)

    @cached_property
    def segment_force_index(self) -> np.ndarray:
        idx = {s: i for i, s in enumerate(self.force_stages)}
        return np.array([idx.get(s, 0) for s in self.segment_stage], dtype=int)

    def segments(self, kind: str) -> np.ndarray:
        """Indices of segments by kind: 'free' (free→free), 'transition', 'contact' (contact→contact)."""
        a, b = self.knot_mode[:-1], self.knot_mode[1:]
        mask = {"free": (a == FREE) & (b == FREE),
                "transition": a != b,
                "contact": (a == CONTACT) & (b == CONTACT)}[kind]
        return np.flatnonzero(mask)

    def knots(self, kind: str) -> np.ndarray:
        """Indices of knots by kind: 'free', 'contact', 'first_contact', 'handover'."""
        m, s = self.knot_mode, self.knot_stage
        prev_m = np.concatenate([[FREE], m[:-1]])
        prev_s = np.concatenate([[0], s[:-1]])
        mask = {"free": m == FREE,
                "contact": m == CONTACT,
                "first_contact": (m == CONTACT) & (prev_m == FREE),
                "handover": (m == CONTACT) & (prev_m == CONTACT) & (prev_s == -1) & (s == 1)}[kind]
        return np.flatnonzero(mask)
