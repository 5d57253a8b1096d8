"""jaxto: impact-aware multi-mode trajectory optimisation in JAX."""
import jax

jax.config.update("jax_enable_x64", True)
