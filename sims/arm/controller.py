"""The arm's Cartesian impedance controller: the floating end-effector's law on the tool tip, through Jᵀ.

τ = Jₚᵀ F + Jᵣᵀ (K_rot (z × n) − B_rot ω⊥) + N (K_null (q_ref − q) + B_null (q̇_ref − q̇)) + b(q, q̇) + M(q) q̈_ref

F = K(t)(c_ref − c) + B(t)(ċ_ref − ċ) is sims.controller.control along n (the same stiffness
schedule, latch and force push-in as the floating end-effector, no m_e c̈ term: the feed-forward is
M q̈_ref in joint space) and the free-motion gains (K_free, B_free) across n (`cartesian_force`):
a stage's B_l = 2√(M K_l) is matched to the object's mass along n, and across n, where the tip
meets no object, it would act on the tip's own apparent mass (about 1 kg) and, held over a control
period T, diverge once B_l T exceeds twice that mass (docs/arm.md); the tool axis z is held along n
by a rotational spring (the roll about it is free); N = I − J⁺J projects the posture spring onto the null space of the 5-row task (tip
position, tool axis), so it cannot push on the object; b = MuJoCo's qfrc_bias (gravity, Coriolis
and centrifugal forces) and M its mass matrix. q_ref, q̇_ref, q̈_ref come from IK of the plan's tip
points (ArmReference). The law runs at CONTROL_PERIOD (200 Hz, torques held in between); contact
is latched from the tool's force sensor read at SENSING_PERIOD (100 Hz): the sensor's force minus
the tip's own inertia (its accelerometer), i.e. the force the object exerts on the tip.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from sims import controller
from sims.arm import ik
from sims.arm.lwr import TIP_MASS

CONTROL_PERIOD = 0.005
K_ROT, B_ROT = 50.0, 2.0           # N m/rad, N m s/rad: the tool axis held along n
K_NULL, B_NULL = 10.0, 1.0         # N m/rad, N m s/rad: posture in the null space of the task


def ticks(timestep):
    """(physics steps per control tick, control ticks per sensor read) at a physics timestep [s]."""
    return int(round(CONTROL_PERIOD / timestep)), int(round(controller.SENSING_PERIOD / CONTROL_PERIOD))


class ArmReference(NamedTuple):
    """A sims.controller.Reference (the first 12 fields, the same meaning) with joint rows from IK."""
    c: np.ndarray
    cd: np.ndarray
    cdd: np.ndarray
    fn: np.ndarray
    stiffness: np.ndarray
    damping: np.ndarray
    k_free: np.ndarray
    b_free: np.ndarray
    normal: np.ndarray
    contact_time: np.ndarray
    speed: np.ndarray
    coast: np.ndarray
    q: np.ndarray          # (T, 7) joint angles putting the tip at c (tool along n)
    qd: np.ndarray         # (T, 7)
    qdd: np.ndarray        # (T, 7)


def arm_reference(scene, ref: controller.Reference, max_error=1e-3) -> ArmReference:
    """Joint rows by IK of every row's tip point (warm-started, posture kept at the first row's solution).

    scene: a sims.arm.scene.ArmScene (its IK of the first tip point, `joints_at`, seeds the track).

    Raises ValueError when a row is out of the arm's reach (IK error over max_error).
    """
    n = np.asarray(ref.normal, np.float64)
    centres = np.asarray(ref.c, np.float64) - scene.tip_radius * n
    q0 = scene.joints_at(ref.c[0], n)
    q, err, axis_err = ik.track(centres, n, q0)
    worst = int(np.argmax(err))
    if err[worst] > max_error or axis_err.max() > max_error:
        raise ValueError(f"the arm cannot follow the reference: IK error {err[worst]:.3g} m at row {worst} "
                         f"(tip {np.round(ref.c[worst], 3).tolist()})")
    qd = np.gradient(q, scene.timestep, axis=0)
    qdd = np.gradient(qd, scene.timestep, axis=0)
    f32 = lambda a: np.asarray(a, np.float32)  # noqa: E731
    return ArmReference(*ref, f32(q), f32(qd), f32(qdd))


def row_at(xp, ref: ArmReference, clock, t, timestep, hold=None, coast=False, ahead=True) -> ArmReference:
    """sims.controller.row_at, the joint rows sampled and time-scaled alike (q̇ × s, q̈ × s²).

    The planned force and the feed-forward accelerations are the means over the `hold` the torques
    are held for (None: CONTROL_PERIOD), so that a held tick delivers the planned impulse and the
    reference's change of velocity over the tick (q̈ = (q̇(t + hold) − q̇(t)) / hold, c̈ likewise): a plan ending
    with 16 N between ticks would otherwise push on for up to a tick (5 ms × 16 N sets a 20 kg object
    drifting back at 4 mm/s), and an acceleration ending within a tick would be held on to its end.
    ahead=False (the "progress" playback, whose plan time over the coming tick follows the object's
    progress, not yet measured): the accelerations of the row at t itself.
    """
    hold = CONTROL_PERIOD if hold is None else hold
    row = controller.row_at(xp, ref, clock, t, timestep, coast=coast)
    at, s = controller.sampler(xp, clock, t, timestep, ref.fn.shape[0]), clock.rate
    sub = int(round(hold / timestep))
    fn = sum(controller.sampler(xp, clock, t + (i + 0.5) * timestep, timestep, ref.fn.shape[0])(ref.fn)
             for i in range(sub)) / sub
    if coast:
        fn = controller.touch_force(xp, ref, clock, t, timestep, fn)
    if not ahead:
        return row._replace(fn=fn * s**2, q=at(ref.q), qd=at(ref.qd) * s, qdd=at(ref.qdd) * s**2)
    qdd = (controller.sampler(xp, clock, t + hold, timestep, ref.fn.shape[0])(ref.qd) - at(ref.qd)) * s / hold
    cdd = (controller.row_at(xp, ref, clock, t + hold, timestep, coast=coast).cd - row.cd) / hold
    return row._replace(cdd=cdd, fn=fn * s**2, q=at(ref.q), qd=at(ref.qd) * s, qdd=qdd * s)


def task_rows(xp, jacp, jacr, normal):
    """The 5-row task Jacobian (tip position; the tool axis's two directions ⟂ n), for the null projector."""
    return xp.concatenate([jacp, ik.perp(xp, normal) @ jacr], axis=0)


def cartesian_force(xp, row, c, cd, latched):
    """F on the tip [N]: the stage's law (sims.controller.control) along n, the free-motion gains across n.

    row: the tick's reference row (its normal n, a unit vector); c, cd: the tip's point and velocity (3,);
    latched: contact measured (the stage's gains along n from then on)."""
    n = row.normal
    along = controller.control(xp, row, c, cd, latched, 0.0)
    across = controller.control(xp, row, c, cd, False, 0.0)
    return across + n * (n @ (along - across))


def torque(xp, row: ArmReference, c, jacp, jacr, tip_bias, z, q, qd, bias, mass_matrix, latched, coasting=False):
    """Joint torques (7,) at one control tick. jacp, jacr: (3, 7) of the tip; tip_bias: (6,) J̇ q̇ of the tip (linear,
    angular: MuJoCo's mj_jacDot); z: the tool axis; bias: qfrc_bias (7,); mass_matrix: M (7, 7).

    The feed-forward is M q̈_ref (the joint rows: IK of the reference's curve) or, while the "touch" playback
    coasts (`coasting`: the Cartesian row goes on from the plan's contact row, its joint rows do not), the
    coast's own acceleration through the operational-space inertia, Jᵀ Λ (ẍ_ref − J̇ q̇) with J the 5-row
    task and Λ = (J M⁻¹ Jᵀ)⁻¹."""
    f = cartesian_force(xp, row, c, jacp @ qd, latched)
    n = row.normal
    omega = jacr @ qd
    moment = K_ROT * xp.cross(z, n) - B_ROT * (omega - (omega @ z) * z)
    J = task_rows(xp, jacp, jacr, n)
    null = xp.eye(q.shape[0]) - J.T @ xp.linalg.solve(J @ J.T + 1e-9 * xp.eye(5), J)
    posture = null @ (K_NULL * (row.q - q) + B_NULL * (row.qd - qd))
    inertia = xp.linalg.inv(J @ xp.linalg.solve(mass_matrix, J.T))           # Λ (5, 5)
    wanted = xp.concatenate([row.cdd - tip_bias[:3], -ik.perp(xp, n) @ tip_bias[3:]])   # ẍ_ref − J̇ q̇, the tool held
    ff = xp.where(coasting, J.T @ (inertia @ wanted), mass_matrix @ row.qdd)
    return jacp.T @ f + jacr.T @ moment + posture + bias + ff


def sensed_force(xp, site_rot, force_sensor, accelerometer, normal):
    """n·f on the object from the tool's force sensor (site frame) less the tip's inertia: n·R (f_s − m_tip a)."""
    return normal @ (site_rot @ (force_sensor - TIP_MASS * accelerometer))
