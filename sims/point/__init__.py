"""The point end-effector on slide joints: its scene (sims.point.scene), engines and steppers."""
