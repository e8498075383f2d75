"""Import this before any JAX array is made: riskplan computes in float64.

JAX silently truncates to float32 unless x64 is enabled, which would break the
1e-9 parity between the C++ and JAX versions of the same math.
"""

import jax

jax.config.update("jax_enable_x64", True)

__all__ = ["jax"]
