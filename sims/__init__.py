"""MuJoCo MJX simulation of plans (plans arrive as plain arrays; never imports jaxto)."""
