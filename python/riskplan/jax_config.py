"""Import this before any JAX array is made: riskplan computes in float64,
and keeps a persistent compilation cache (riskplan.jax_cache).

JAX silently truncates to float32 unless x64 is enabled, which would break the
1e-9 parity between the C++ and JAX versions of the same math.
"""

import functools

import jax

from riskplan.jax_cache import prepare_cache_dir

jax.config.update("jax_enable_x64", True)

_cache = prepare_cache_dir()
# set either way: JAX also reads $JAX_COMPILATION_CACHE_DIR itself, which the switch or the safety check overrules
jax.config.update("jax_compilation_cache_dir", _cache)
if _cache is not None:
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.5)

# XLA:CPU options for riskplan's compiled SCP functions (riskplan.refine.linearize). Without YNNPACK fusions
# XLA emits its own fused loops for the small batched elementwise work of the rollouts: the linearisation takes
# 10-25% less time, outputs equal to 1e-14 (benchmarks/README.md, "The linearisation's XLA code").
_SCP_COMPILER_OPTIONS = {"xla_cpu_experimental_ynn_fusion_type": ""}


@functools.cache
def scp_jit_options() -> dict:
    """Keyword arguments for ``jax.jit`` of the SCP functions: the options above on the CPU backend, or none
    where this JAX or jaxlib does not know them (checked once, on a one-line function)."""
    if jax.default_backend() != "cpu":
        return {}
    try:
        jax.jit(lambda a: a + 1.0, compiler_options=_SCP_COMPILER_OPTIONS).lower(1.0).compile()
    except Exception:  # noqa: BLE001 - an older jax.jit without compiler_options, or an unknown XLA option
        return {}
    return {"compiler_options": dict(_SCP_COMPILER_OPTIONS)}


__all__ = ["jax", "scp_jit_options"]
