"""The rotating-object scene of the rigid model's plans, and its replay (sims.rigid.scene)."""
