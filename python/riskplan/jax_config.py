"""Import this before any JAX array is made: riskplan computes in float64,
and keeps a persistent compilation cache (riskplan.jax_cache).

JAX silently truncates to float32 unless x64 is enabled, which would break the
1e-9 parity between the C++ and JAX versions of the same math.
"""

import jax

from riskplan.jax_cache import prepare_cache_dir

jax.config.update("jax_enable_x64", True)

_cache = prepare_cache_dir()
# set either way: JAX also reads $JAX_COMPILATION_CACHE_DIR itself, which the switch or the safety check overrules
jax.config.update("jax_compilation_cache_dir", _cache)
if _cache is not None:
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.5)

__all__ = ["jax"]
