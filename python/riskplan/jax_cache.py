"""Where riskplan keeps JAX's persistent compilation cache (no JAX import here).

On by default in every entry point (the CLI, ``riskplan.plan``, experiments
and their workers): a new process loads, rather than recompiles, the SCP and
JAX twin functions of a problem size it has seen.

- Location: ``$JAX_COMPILATION_CACHE_DIR`` if set, else
  ``$XDG_CACHE_HOME/riskplan/jax``, by default ``~/.cache/riskplan/jax``.
- Switch: ``RISKPLAN_JAX_CACHE=0`` (or ``off``, ``no``, ``false``) turns it off.
- The folder holds compiled executable code, so it is created owner-only
  (mode 0700), and a folder that others can write to is refused (the cache
  is then off, with a warning).
"""

from __future__ import annotations

import os
import stat
import warnings

_OFF = {"0", "off", "no", "false"}


def compilation_cache_dir() -> str:
    """The cache folder (see the module docstring); it may not exist yet."""
    if os.environ.get("JAX_COMPILATION_CACHE_DIR"):
        return os.environ["JAX_COMPILATION_CACHE_DIR"]
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.join(base, "riskplan", "jax")


def cache_enabled() -> bool:
    return os.environ.get("RISKPLAN_JAX_CACHE", "1").strip().lower() not in _OFF


def prepare_cache_dir() -> str | None:
    """Create the cache folder owner-only and return it; None when the cache is off or the folder is unsafe."""
    if not cache_enabled():
        return None
    folder = compilation_cache_dir()
    try:
        os.makedirs(folder, mode=0o700, exist_ok=True)
        info = os.stat(folder)
    except OSError as e:
        warnings.warn(f"riskplan: JAX compilation cache off: cannot create {folder}: {e.strerror}", stacklevel=2)
        return None
    if info.st_uid == os.getuid() and stat.S_IMODE(info.st_mode) & 0o077:
        os.chmod(folder, 0o700)  # ours: make it owner-only
    elif info.st_uid != os.getuid() or stat.S_IMODE(info.st_mode) & 0o022:
        warnings.warn(f"riskplan: JAX compilation cache off: {folder} is not owned by this user or is writable "
                      "by others (it would hold executable code)", stacklevel=2)
        return None
    return folder
