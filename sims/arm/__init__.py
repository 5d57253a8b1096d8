"""The 7-joint KUKA LWR 4+ arm: its scene (sims.arm.scene), kinematics, IK, controller, engines, steppers and workspace."""
